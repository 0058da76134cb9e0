"""The baseline design representations of the paper's Table 2 (Sec. 3.2, appendix "baselines").

Every representation maps the task workspace's particle lattice (M sites, ``lattice.py``) to
a per-site design: occupancy in [0, 1] (geometry), Young's modulus (stiffness) and a membership
over the task's A actuator groups (softmax; A = 0 for passive tasks). They differ only in how
the M x (2 + A) raw design values are parameterised:

* ``particle``: one free value per lattice site and channel;
* ``voxel``: a coarser voxel grid, trilinearly interpolated to the sites;
* ``implicit``: a shared MLP (Linear-Tanh-Linear, hidden 32) of the site's coordinate features;
* ``cppn``: Diff-CPPN, 5 hidden layers of 28 nodes whose activations cycle through Sin, Sigmoid,
  Tanh, Gaussian, SELU, Softplus and Clamped;
* ``diffaqua``: a Wasserstein barycenter of solid basis shapes (``diffaqua.py``).

Coordinate features (implicit, cppn): x, y, z in the local workspace frame, the distances to the
workspace centre on the xy, xz and yz planes, and the radius, all divided by the largest
half-extent of the workspace so they lie in about [-1, 1].

Random start: every parameter is drawn N(0, 1) from the initialisation's generator; for the four
logit-based representations (particle, voxel, implicit, cppn) :func:`centre_occupancy` then
offsets the occupancy logit so that the median lattice site sits exactly at the occupancy
threshold, so a start occupies half the sites in the pattern of its random parameters
(independent sites for particle, blobs of the voxel size for voxel, smooth random fields for
implicit and cppn). Without the offset, the implicit and cppn outputs' N(0, 1) biases dominate:
11 and 16 of 40 starts on crawling's quick lattice were a full workspace block or (near) empty.
DiffAqua's start is the barycentre of its basis solids under random weights (on average 18% of a
cubic workspace's sites with the default basis).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

DTYPE = torch.float64


@dataclass
class Design:
    """A per-site design on the lattice (all differentiable in the representation's parameters)."""

    occupancy: torch.Tensor  # (M,) in [0, 1]
    stiffness: torch.Tensor  # (M,) Young's modulus
    membership: torch.Tensor  # (M, A) rows sum to 1; (M, 0) for a passive task


@dataclass(frozen=True)
class Lattice:
    """The workspace particle lattice: site positions (workspace frame) and the workspace extent."""

    positions: np.ndarray  # (M, 3) float64
    workspace: np.ndarray  # (3,)

    @property
    def half(self) -> float:
        return float(np.max(self.workspace)) / 2

    def features(self) -> torch.Tensor:
        """(M, 7) inputs of the implicit function and Diff-CPPN (appendix "baselines")."""
        p = torch.as_tensor(self.positions / self.half, dtype=DTYPE)
        x, y, z = p[:, 0], p[:, 1], p[:, 2]
        planes = [torch.sqrt(x**2 + y**2), torch.sqrt(x**2 + z**2), torch.sqrt(y**2 + z**2)]
        radius = torch.sqrt(x**2 + y**2 + z**2)
        return torch.stack([x, y, z, *planes, radius], dim=1)


class Head:
    """Raw channels -> design: occupancy sigmoid, log-interpolated stiffness, membership softmax.

    ``offset`` is a constant added to the occupancy logit (set once, by :func:`centre_occupancy`).
    Stiffness is ``E0 * lo * (hi / lo) ** sigmoid(raw)``, so raw 0 gives ``E0 * sqrt(lo * hi)``.
    """

    def __init__(self, youngs_modulus: float, stiffness_range: tuple[float, float]):
        self.e0, (self.lo, self.hi), self.offset = float(youngs_modulus), stiffness_range, 0.0

    def __call__(self, raw: torch.Tensor, occupancy: torch.Tensor | None = None) -> Design:
        occ = torch.sigmoid(raw[:, 0] + self.offset) if occupancy is None else occupancy
        stiff = self.e0 * self.lo * (self.hi / self.lo) ** torch.sigmoid(raw[:, 1])
        member = torch.softmax(raw[:, 2:], dim=1) if raw.shape[1] > 2 else raw[:, 2:]
        return Design(occ, stiff, member)


class Representation(nn.Module):
    """Base class: ``forward()`` gives the :class:`Design` of every lattice site."""

    name = "base"

    def __init__(self, lattice: Lattice, n_groups: int, head: Head):
        super().__init__()
        self.lattice, self.n_groups, self.head = lattice, int(n_groups), head
        self.channels = 2 + self.n_groups

    def logits(self) -> torch.Tensor:
        """(M, 2 + A) raw design values of the sites, before the head."""
        raise NotImplementedError

    def forward(self) -> Design:
        return self.head(self.logits())


def centre_occupancy(rep: Representation, threshold: float) -> None:
    """Offset ``rep``'s occupancy logit so that its median site has occupancy ``threshold``.

    After this, half the lattice sites (the upper half of the logits, ties aside) are particles,
    whatever the random parameters' overall level.
    """
    with torch.no_grad():
        median = float(rep.logits()[:, 0].median())
    rep.head.offset = math.log(threshold / (1 - threshold)) - median


class ParticleRep(Representation):
    """One free occupancy, stiffness and membership logit per lattice site."""

    name = "particle"

    def __init__(self, lattice: Lattice, n_groups: int, head: Head, generator: torch.Generator, init_std: float = 1.0):
        super().__init__(lattice, n_groups, head)
        m = len(lattice.positions)
        self.raw = nn.Parameter(init_std * torch.randn((m, self.channels), generator=generator, dtype=DTYPE))

    def logits(self) -> torch.Tensor:
        return self.raw


class VoxelRep(Representation):
    """Free logits on a voxel grid of edge ``voxel`` (coarser than the lattice), trilinear to the sites."""

    name = "voxel"

    def __init__(self, lattice: Lattice, n_groups: int, head: Head, generator: torch.Generator, voxel: float,
                 init_std: float = 1.0):
        super().__init__(lattice, n_groups, head)
        w = np.asarray(lattice.workspace, dtype=np.float64)
        self.shape = tuple(int(max(2, math.ceil(e / voxel) + 1)) for e in w)  # nodes per axis, corners included
        gx, gy, gz = self.shape
        # grid_sample's layout: (batch, channel, depth=z, height=y, width=x)
        self.raw = nn.Parameter(init_std * torch.randn((1, self.channels, gz, gy, gx), generator=generator, dtype=DTYPE))
        unit = torch.as_tensor(lattice.positions / (w / 2), dtype=DTYPE).clamp(-1, 1)  # workspace -> [-1, 1]^3
        self.register_buffer("grid", unit.reshape(1, -1, 1, 1, 3), persistent=False)

    def logits(self) -> torch.Tensor:
        values = F.grid_sample(self.raw, self.grid, mode="bilinear", align_corners=True)  # trilinear in 5-D
        return values.reshape(self.channels, -1).T


class ImplicitRep(Representation):
    """A shared 2-layer MLP (Linear-Tanh-Linear, hidden 32) from coordinate features to the raw
    design. Weights and biases are drawn N(0, 1) (PyTorch's default initialisation gives a
    near-constant output, i.e. the same cube with one actuator for every random start)."""

    name = "implicit"

    def __init__(self, lattice: Lattice, n_groups: int, head: Head, generator: torch.Generator, hidden: int = 32):
        super().__init__(lattice, n_groups, head)
        self.register_buffer("inputs", lattice.features(), persistent=False)
        self.net = nn.Sequential(nn.Linear(7, hidden), nn.Tanh(), nn.Linear(hidden, self.channels)).to(DTYPE)
        _init_normal(self.net, generator)

    def logits(self) -> torch.Tensor:
        return self.net(self.inputs)


def _gaussian(x: torch.Tensor) -> torch.Tensor:
    return torch.exp(-x * x)


CPPN_ACTIVATIONS = {
    "sin": torch.sin,
    "sigmoid": torch.sigmoid,
    "tanh": torch.tanh,
    "gaussian": _gaussian,
    "selu": F.selu,
    "softplus": F.softplus,
    "clamped": lambda x: torch.clamp(x, -1.0, 1.0),
}


class CPPNRep(Representation):
    """Diff-CPPN: ``layers`` fully connected hidden layers of ``nodes`` nodes, each node with its
    own activation. A layer's nodes are split into 7 near-equal contiguous blocks, one per
    activation of :data:`CPPN_ACTIVATIONS` (the order of nodes in a dense layer is immaterial).
    Weights and biases are drawn N(0, 1), the usual CPPN initialisation, so random starts give
    varied patterns rather than PyTorch's near-constant default output."""

    name = "cppn"

    def __init__(self, lattice: Lattice, n_groups: int, head: Head, generator: torch.Generator,
                 layers: int = 5, nodes: int = 28):
        super().__init__(lattice, n_groups, head)
        self.register_buffer("inputs", lattice.features(), persistent=False)
        sizes = [7] + [nodes] * layers
        self.hidden = nn.ModuleList(nn.Linear(a, b).to(DTYPE) for a, b in zip(sizes[:-1], sizes[1:]))
        self.out = nn.Linear(nodes, self.channels).to(DTYPE)
        edges = np.linspace(0, nodes, len(CPPN_ACTIVATIONS) + 1).round().astype(int)
        self.blocks = [(fn, slice(int(a), int(b))) for fn, a, b in zip(CPPN_ACTIVATIONS.values(), edges[:-1], edges[1:])]
        _init_normal(self, generator)

    def logits(self) -> torch.Tensor:
        h = self.inputs
        for linear in self.hidden:
            pre = linear(h)
            h = torch.cat([fn(pre[:, block]) for fn, block in self.blocks], dim=1)
        return self.out(h)


def _init_normal(module: nn.Module, generator: torch.Generator) -> None:
    """Every Linear's weights and biases drawn N(0, 1) from ``generator``."""
    for layer in module.modules():
        if isinstance(layer, nn.Linear):
            with torch.no_grad():
                layer.weight.copy_(torch.randn(layer.weight.shape, generator=generator, dtype=DTYPE))
                layer.bias.copy_(torch.randn(layer.bias.shape, generator=generator, dtype=DTYPE))


@dataclass
class Materialized:
    """A design after the occupancy threshold: which sites are particles and their (STE) material.

    ``density`` and ``onehot`` are 1/0 and one-hot in the forward pass (so the simulated robot is
    exactly the robot that gets written) and carry the gradients of ``occupancy`` and of the
    membership softmax in the backward pass (straight-through estimators).
    """

    keep: np.ndarray  # (M,) bool, occupancy >= threshold
    density: torch.Tensor  # (K,) for the kept sites
    stiffness: torch.Tensor  # (K,)
    onehot: torch.Tensor  # (K, A)
    actuator: np.ndarray  # (K,) int32 argmax group, -1 when passive


def materialize(design: Design, threshold: float) -> Materialized:
    """Apply the occupancy threshold: sites below it are removed from the robot.

    The particles a design keeps are simulated with density ``1`` (the forward value of
    ``hard + (occ - occ.detach())``), so the gradient of the loss with respect to a kept site's
    density (through its mass, Lame parameters and actuation, which all scale with it) is passed
    to its occupancy unchanged. Removed sites are not simulated, so they get no gradient of
    their own; representations with shared parameters (voxel, implicit, cppn, diffaqua) still
    move them through the gradients of their kept neighbours.
    """
    occ = design.occupancy
    keep_t = occ.detach() >= threshold
    idx = torch.nonzero(keep_t).reshape(-1)
    o = occ[idx]
    density = keep_t[idx].to(o.dtype) + (o - o.detach())
    member = design.membership[idx]
    if member.shape[1]:
        arg = member.detach().argmax(1)
        hard = F.one_hot(arg, member.shape[1]).to(member.dtype)
        onehot = hard + (member - member.detach())
        actuator = arg.numpy().astype(np.int32)
    else:
        onehot = member
        actuator = np.full(len(idx), -1, np.int32)
    return Materialized(keep_t.numpy(), density, design.stiffness[idx], onehot, actuator)
