"""Voronoi-lattice infill: soften a printed robot with an open-cell foam inside a solid shell.

Paper appendix "Hardware design and fabrication": the authors "infilled the finger body with a
Voronoi lattice structure ... with point spacing of 2.5mm, and a beam thickness of 0.4 mm". Here:

1. the core is the solid shrunk by the shell thickness (marching cubes of the Euclidean distance
   transform of the solid's occupancy on a grid at half the shell thickness);
2. seeds on a jittered grid at the point spacing cover the core and one spacing beyond it, so
   cells at the core boundary are complete;
3. the finite edges of the seeds' Voronoi diagram (scipy) that reach the core become beams (the
   convex hull of two octahedra with the cross-section area of a round beam of the diameter);
4. with manifold3d: voids = core - union(beams), lattice = solid - voids, so the outer surface is
   untouched, the foam is clipped to the core and every beam end is fused into the shell.

The foam's cells are open to each other, so the voids form one cavity sealed by the shell (a
DLP print needs drain holes cut by hand). Loose beam fragments that touch nothing are removed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import manifold3d as mf
import numpy as np
import trimesh
from scipy import ndimage
from scipy.spatial import Voronoi
from skimage import measure

from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.lattice import particle_lattice
from diffusebot_cli.robotize.solidify import inside_lattice_points

# Seeds move up to this fraction of a spacing from their grid site along each axis: irregular
# (isotropic on average) cells while neighbours stay at least 0.4 spacing apart.
_JITTER = 0.3

# Beams per union batch (one progress step each).
_BATCH = 512

# The distance grid never gets more cells than this along its longest side.
_MAX_GRID = 320


@dataclass
class Lattice:
    """A lattice-infilled solid in mm."""

    mesh: trimesh.Trimesh
    relative_density: float  # lattice volume / solid volume
    seeds: int
    beams: int
    spacing_mm: float
    beam_mm: float
    shell_mm: float

    def record(self) -> dict[str, object]:
        """The lattice's entry in the export manifest."""
        return {
            "relative_density": round(self.relative_density, 5),
            "spacing_mm": self.spacing_mm,
            "beam_mm": self.beam_mm,
            "shell_mm": self.shell_mm,
            "seeds": self.seeds,
            "beams": self.beams,
        }


def to_manifold(mesh: trimesh.Trimesh) -> mf.Manifold:
    """A manifold3d solid from a watertight trimesh."""
    solid = mf.Manifold(mf.Mesh(np.asarray(mesh.vertices, np.float32), np.asarray(mesh.faces, np.uint32)))
    if solid.status() != mf.Error.NoError:
        raise DiffusebotError(f"lattice: the solid is not a valid manifold ({solid.status().name})")
    return solid


def from_manifold(solid: mf.Manifold) -> trimesh.Trimesh:
    """A trimesh of a manifold3d solid (every shell, cavities included)."""
    mesh = solid.to_mesh()
    return trimesh.Trimesh(np.asarray(mesh.vert_properties[:, :3], np.float64), np.asarray(mesh.tri_verts), process=True)


def _depth_grid(solid: trimesh.Trimesh, cell: float) -> tuple[np.ndarray, np.ndarray]:
    """Distance from each inside grid point to the nearest outside one (0 outside), and the origin."""
    lo, hi = solid.bounds
    points = particle_lattice(lo - 2 * cell, hi + 2 * cell, cell)
    inside = inside_lattice_points(solid, points, cell)
    origin = points.min(axis=0)
    idx = np.rint((points - origin) / cell).astype(np.int64)
    mask = np.zeros(idx.max(axis=0) + 1, dtype=bool)
    mask[tuple(idx[inside].T)] = True
    return ndimage.distance_transform_edt(mask) * cell, origin


def _sample(depth: np.ndarray, origin: np.ndarray, cell: float, points: np.ndarray) -> np.ndarray:
    """Depth at the nearest grid point of each point; -inf outside the grid."""
    index = np.rint((points - origin) / cell).astype(np.int64)
    valid = np.all((index >= 0) & (index < depth.shape), axis=1)
    out = np.full(len(points), -np.inf)
    out[valid] = depth[tuple(index[valid].T)]
    return out


def _core(depth: np.ndarray, origin: np.ndarray, cell: float, shell: float) -> trimesh.Trimesh | None:
    # An inside grid point's EDT value overestimates its distance to the surface by about half a cell.
    level = shell + cell / 2
    if depth.max() <= level:
        return None
    verts, faces, _, _ = measure.marching_cubes(depth, level, spacing=(cell,) * 3)
    core = trimesh.Trimesh(verts + origin, faces, process=True)
    if core.volume < 0:  # skimage's winding points inward for a field that is high inside
        core.invert()
    return core


def _drop_debris(mesh: trimesh.Trimesh, tiny: float) -> trimesh.Trimesh:
    """Keep the main body and its cavities; drop other bodies (beam fragments floating in a void).

    Shells with positive signed volume are bodies, negative ones cavities; slivers under ``tiny``
    mm^3 either way are dropped too.
    """
    shells = mesh.split(only_watertight=False)
    if len(shells) == 1:
        return mesh
    # signed volume by the divergence theorem (trimesh's own divides by it for the centre of mass)
    volume = [float(np.einsum("ij,ij->i", s.triangles[:, 0], np.cross(s.triangles[:, 1], s.triangles[:, 2])).sum() / 6)
              for s in shells]
    main = int(np.argmax(volume))
    cavities = [shell for shell, v in zip(shells, volume) if v < -tiny]
    return trimesh.util.concatenate([shells[main], *cavities])


def _voronoi_edges(
    core: trimesh.Trimesh, spacing: float, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray, int]:
    """Voronoi vertices, the (E, 2) finite edges and the seed count of jittered seeds covering the core."""
    lo, hi = core.bounds
    sites = particle_lattice(lo - spacing, hi + spacing, spacing)
    seeds = sites + rng.uniform(-_JITTER, _JITTER, sites.shape) * spacing
    if len(seeds) < 5:
        raise DiffusebotError(f"lattice: `spacing_mm` {spacing:g} is too coarse for this part (under 5 Voronoi seeds)")
    vor = Voronoi(seeds)
    pairs = []
    for ridge in vor.ridge_vertices:
        if -1 in ridge:
            continue  # unbounded ridges belong to outer seeds beyond the core
        ring = np.asarray(ridge)
        pairs.append(np.stack([ring, np.roll(ring, -1)], axis=1))
    edges = np.unique(np.sort(np.concatenate(pairs), axis=1), axis=0)
    return vor.vertices, edges, len(seeds)


class Progress(Protocol):
    def update(self, *, description: str = ..., total: int | None = ...) -> None: ...

    def advance(self) -> None: ...


class _Silent:
    def update(self, **kwargs) -> None:
        pass

    def advance(self) -> None:
        pass


def _beams(vertices: np.ndarray, edges: np.ndarray, beam_mm: float, progress: Progress) -> mf.Manifold:
    """The union of one beam per edge, built in spatially coherent batches (one progress step each).

    A beam is the convex hull of two octahedra at its ends whose square cross-section has the
    area of a round beam of diameter ``beam_mm`` (octahedra halve the triangles of icosahedra
    and the union runs about a third faster).
    """
    radius = beam_mm / 2 * np.sqrt(np.pi / 2)
    tip = np.vstack([np.eye(3), -np.eye(3)]) * radius
    mid = (vertices[edges[:, 0]] + vertices[edges[:, 1]]) / 2
    length = np.linalg.norm(vertices[edges[:, 0]] - vertices[edges[:, 1]], axis=1)
    block = np.floor((mid - mid.min(axis=0)) / (4 * np.median(length))).astype(np.int64)
    order = np.lexsort(block.T[::-1])
    batches = np.array_split(order, max(1, len(order) // _BATCH))
    progress.update(description=f"lattice: {len(edges)} beams", total=len(batches) + 4)  # + core, edges, voids, lattice
    parts = []
    for batch in batches:
        hulls = [mf.Manifold.hull_points(np.vstack([vertices[a] + tip, vertices[b] + tip])) for a, b in edges[batch]]
        part = mf.Manifold.batch_boolean(hulls, mf.OpType.Add)
        part.num_tri()
        parts.append(part)
        progress.advance()
    return mf.Manifold.batch_boolean(parts, mf.OpType.Add)


def voronoi_lattice(
    solid: trimesh.Trimesh,
    spacing_mm: float = 2.5,
    beam_mm: float = 0.4,
    shell_mm: float = 1.0,
    *,
    seed: int = 0,
    progress: Progress | None = None,
) -> Lattice:
    """Infill a watertight solid (in mm) with a Voronoi foam inside a solid shell.

    Parameters
    ----------
    solid : the printable part, in mm.
    spacing_mm : seed point spacing (paper: 2.5 mm).
    beam_mm : beam diameter (paper: 0.4 mm).
    shell_mm : thickness of the solid outer wall.
    seed : seeds the jitter of the Voronoi sites.
    progress : told the number of steps (``update(total=...)``) and each one done (``advance()``).
    """
    progress = progress or _Silent()
    if not beam_mm > 0:
        raise DiffusebotError(f"`beam_mm` must be positive, got {beam_mm:g}")
    if not spacing_mm > 2 * beam_mm:
        raise DiffusebotError(f"`spacing_mm` ({spacing_mm:g}) must exceed twice `beam_mm` ({beam_mm:g})")
    if not shell_mm > 0:
        raise DiffusebotError(f"`shell_mm` must be positive, got {shell_mm:g}")
    extent = float(np.ptp(solid.vertices, axis=0).max())
    cell = max(min(shell_mm, spacing_mm) / 2, extent / _MAX_GRID)
    depth, origin = _depth_grid(solid, cell)
    core = _core(depth, origin, cell, shell_mm)
    if core is None:
        raise DiffusebotError(
            f"lattice: the part is nowhere thicker than twice `shell_mm` ({shell_mm:g} mm); no room for a lattice"
        )
    progress.advance()
    vertices, edges, n_seeds = _voronoi_edges(core, spacing_mm, np.random.default_rng(seed))
    # Keep the edges that reach into the core; the rest would be clipped away. Depth is
    # 1-Lipschitz, so an edge (under about spacing/2 long) whose ends and midpoint are all
    # more than spacing/2 outside the core cannot reach it.
    ends = vertices[edges]  # (E, 2, 3)
    samples = np.concatenate([ends, ends.mean(axis=1, keepdims=True)], axis=1)
    reach = _sample(depth, origin, cell, samples.reshape(-1, 3)).reshape(-1, 3).max(axis=1)
    length = np.linalg.norm(ends[:, 0] - ends[:, 1], axis=1)
    edges = edges[(reach > shell_mm - np.maximum(spacing_mm / 2, length / 2)) & (length < 3 * spacing_mm)]
    progress.advance()
    foam = _beams(vertices, edges, beam_mm, progress)
    # The beams' union stays lazy: manifold3d flushes it while subtracting it from the core.
    # voids is evaluated before the next boolean (a fully lazy tree was several times slower).
    voids = to_manifold(core) - foam
    voids.num_tri()
    part = to_manifold(solid)
    lattice = part - voids
    lattice.num_tri()
    progress.advance()
    mesh = _drop_debris(from_manifold(lattice), tiny=1e-3 * beam_mm**3)
    if not (mesh.is_watertight and mesh.is_winding_consistent):
        raise DiffusebotError("lattice: the boolean result is not watertight; try a larger `beam_mm` or `shell_mm`")
    return Lattice(
        mesh=mesh,
        relative_density=float(mesh.volume / part.volume()),
        seeds=n_seeds,
        beams=len(edges),
        spacing_mm=float(spacing_mm),
        beam_mm=float(beam_mm),
        shell_mm=float(shell_mm),
    )
