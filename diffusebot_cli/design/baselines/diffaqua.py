"""DiffAqua-style representation: a Wasserstein barycenter of solid basis shapes with trainable
barycentric weights (Ma et al. 2021, adapted as in the paper's Table 2).

The paper interpolated bunny, car, cat, cow, avocado, dog, horse and sofa meshes. We ship no
such meshes, so the basis is solids of families of our procedural corpus (``shapes/``):
by default quadruped, camel, horned, biped, turtle, ball, box and table (animals and objects
of roughly those kinds). Each basis is ``points`` uniform samples of the solid (rejection
sampling of the union of the family's primitives), fitted into the task workspace.

Barycenter: linearised optimal transport about a common reference measure (``points`` uniform
samples of the workspace box). The exact discrete W2 map from the reference to each basis shape
is an assignment (equal masses), solved once with the Hungarian method; the barycenter of
weights w is then the push-forward of the reference by ``sum_k w_k T_k``:

    X_i(w) = sum_k w_k T_k(r_i)

which is exact for two shapes when the reference is one of them (McCann's displacement
interpolation) and the standard linearised-OT approximation of the W2 barycenter otherwise.
Geometry on the lattice is a kernel density of X(w): ``occ(q) = 1 - exp(-S(q) / kappa)``,
``S(q) = sum_i exp(-|q - X_i|^2 / (2 sigma^2))``, with sigma the larger of the barycenter's
point spacing h (the weighted mean of the bases') and the lattice spacing, and kappa chosen so
that occ = 1/2 where S is a quarter of its interior value (2 pi)^{3/2} (sigma / h)^3: a flat
surface sees half of it, so this dilates slightly and keeps limbs as thin as one lattice spacing.
Stiffness and actuator logits ride on the transported points (trainable per point) and reach
the lattice as kernel-weighted averages.
"""

from __future__ import annotations

import math

import numpy as np
import torch
from scipy.optimize import linear_sum_assignment
from torch import nn

from diffusebot_cli.design.baselines.representations import DTYPE, Design, Head, Lattice, Representation
from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.shapes import FAMILIES

DEFAULT_SHAPES = ("quadruped", "camel", "horned", "biped", "turtle", "ball", "box", "table")


def solid_points(family: str, n: int, workspace: np.ndarray, index: int = 0) -> tuple[np.ndarray, float]:
    """``n`` uniform points inside the solid of corpus shape ``(family, index)``, fitted into the
    workspace (bounding box centred, largest uniform scale that fits); and the solid's volume."""
    if family not in FAMILIES:
        raise DiffusebotError(f"baseline.diffaqua_shapes: unknown shape family {family!r} (known: {', '.join(FAMILIES)})")
    rng = np.random.default_rng([*family.encode(), index])
    prims, _ = FAMILIES[family](rng)
    surface = np.concatenate([p.sample(256, rng) for p in prims])
    lo, hi = surface.min(0), surface.max(0)
    kept: list[np.ndarray] = []
    total, tries = 0, 0
    while total < n and tries < 200:
        cand = rng.uniform(lo, hi, size=(4 * n, 3))
        inside = np.zeros(len(cand), bool)
        for prim in prims:
            inside |= prim.inside(cand, 0.0)
        kept.append(cand[inside])
        total += int(inside.sum())
        tries += 1
    pts = np.concatenate(kept)[:n]
    if len(pts) < n:
        raise DiffusebotError(f"baseline.diffaqua_shapes: could not sample the solid of {family!r}")
    fraction = total / (tries * 4 * n)
    centre = (pts.min(0) + pts.max(0)) / 2
    extent = np.maximum(pts.max(0) - pts.min(0), 1e-9)
    scale = float(np.min(np.asarray(workspace) / extent))
    volume = fraction * float(np.prod(hi - lo)) * scale**3
    return (pts - centre) * scale, volume


class DiffAquaRep(Representation):
    """Trainable barycentric weights over basis solids, plus per-point stiffness/membership logits."""

    name = "diffaqua"

    def __init__(self, lattice: Lattice, n_groups: int, head: Head, generator: torch.Generator,
                 shapes: tuple[str, ...] = DEFAULT_SHAPES, points: int = 512, init_std: float = 1.0):
        super().__init__(lattice, n_groups, head)
        if len(shapes) < 2:
            raise DiffusebotError("baseline.diffaqua_shapes: a barycenter needs at least two shapes")
        ws = np.asarray(lattice.workspace, dtype=np.float64)
        ref = np.random.default_rng(0).uniform(-ws / 2, ws / 2, size=(points, 3))
        maps, spacing = [], []
        for family in shapes:
            pts, volume = solid_points(family, points, ws)
            cost = ((ref[:, None, :] - pts[None, :, :]) ** 2).sum(-1)
            rows, cols = linear_sum_assignment(cost)  # the W2-optimal matching of equal-mass samples
            maps.append(pts[cols[np.argsort(rows)]])
            spacing.append((volume / points) ** (1 / 3))
        self.register_buffer("maps", torch.as_tensor(np.stack(maps), dtype=DTYPE), persistent=False)  # (K, P, 3)
        self.register_buffer("spacing", torch.as_tensor(spacing, dtype=DTYPE), persistent=False)  # (K,)
        self.register_buffer("sites", torch.as_tensor(lattice.positions, dtype=DTYPE), persistent=False)
        sites = np.asarray(lattice.positions)
        self.site_spacing = float(np.min(np.abs(np.diff(np.unique(sites[:, 0]))))) if len(np.unique(sites[:, 0])) > 1 else 0.0
        self.shapes = tuple(shapes)
        self.weight_logits = nn.Parameter(init_std * torch.randn(len(shapes), generator=generator, dtype=DTYPE))
        self.point_raw = nn.Parameter(init_std * torch.randn((points, self.channels - 1), generator=generator, dtype=DTYPE))

    def weights(self) -> torch.Tensor:
        """Barycentric weights on the simplex."""
        return torch.softmax(self.weight_logits, 0)

    def barycenter(self) -> torch.Tensor:
        """(P, 3) support of the linearised-OT barycenter."""
        return torch.einsum("k,kpd->pd", self.weights(), self.maps)

    def forward(self) -> Design:
        w = self.weights()
        x = self.barycenter()
        h = (w * self.spacing).sum()
        sigma = torch.clamp(h, min=self.site_spacing)  # a kernel narrower than the lattice would miss sites
        d2 = ((self.sites[:, None, :] - x[None, :, :]) ** 2).sum(-1)
        k = torch.exp(-d2 / (2 * sigma**2))  # (M, P)
        s = k.sum(1)
        kappa = (2 * math.pi) ** 1.5 * (sigma / h) ** 3 / (4 * math.log(2.0))
        occ = 1 - torch.exp(-s / kappa)
        carried = (k @ self.point_raw) / (s[:, None] + 1e-12)
        raw = torch.cat([torch.zeros_like(carried[:, :1]), carried], dim=1)
        return self.head(raw, occupancy=occ)
