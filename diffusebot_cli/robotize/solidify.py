"""Solid geometry: fill a watertight surface mesh with particles on the simulator's lattice.

Paper Sec. 2.3, "Solid Geometry": after mesh reconstruction the solid geometry Psi_geo "is then
sampled evenly within the mesh, with sufficient density to support the MPM-based simulation".
"""

from __future__ import annotations

import numpy as np
import trimesh

from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.lattice import particle_lattice

# Columns are cast a tiny, irrational fraction of a spacing off the lattice so a ray never runs
# exactly through a mesh edge or vertex (which would count one crossing twice).
_JITTER = np.array([1.234567e-6, 2.345679e-6])


def inside_lattice_points(mesh: trimesh.Trimesh, points: np.ndarray, spacing: float) -> np.ndarray:
    """Which lattice points lie inside a closed mesh, by ray parity along +z per lattice column.

    Every (x, y) column of the lattice is one ray; each triangle is intersected only with the
    columns under its xy bounding box, so the cost is about (faces + columns crossings), not
    faces x points as a generic point-in-mesh test would be.

    Parameters
    ----------
    mesh : a watertight triangle mesh.
    points : (M, 3) points of one regular lattice (as from :func:`particle_lattice`).
    spacing : the lattice spacing.

    Returns
    -------
    (M,) bool mask.
    """
    points = np.asarray(points, dtype=np.float64)
    if len(points) == 0:
        return np.zeros(0, dtype=bool)
    origin = points[:, :2].min(axis=0)
    ij = np.rint((points[:, :2] - origin) / spacing).astype(np.int64)
    n_i, n_j = ij.max(axis=0) + 1
    col_of_point = ij[:, 0] * n_j + ij[:, 1]

    tri = np.asarray(mesh.triangles, dtype=np.float64)  # (F, 3, 3)
    offset = origin + _JITTER * spacing
    txy = (tri[:, :, :2] - offset) / spacing  # triangle corners in column-index units
    lo = np.clip(np.ceil(txy.min(axis=1)).astype(np.int64), 0, [n_i, n_j])
    hi = np.clip(np.floor(txy.max(axis=1)).astype(np.int64), -1, [n_i - 1, n_j - 1])
    cnt = np.maximum(hi - lo + 1, 0)
    per_tri = cnt[:, 0] * cnt[:, 1]
    keep = per_tri > 0
    if not keep.any():
        return np.zeros(len(points), dtype=bool)
    t_idx = np.repeat(np.nonzero(keep)[0], per_tri[keep])
    # local running index within each triangle's block of candidate columns
    starts = np.repeat(np.cumsum(per_tri[keep]) - per_tri[keep], per_tri[keep])
    local = np.arange(len(t_idx)) - starts
    cj = cnt[t_idx, 1]
    ci = lo[t_idx, 0] + local // cj
    cjj = lo[t_idx, 1] + local % cj

    # 2D barycentric coordinates of the column in the triangle's xy projection
    a, b, c = txy[t_idx, 0], txy[t_idx, 1], txy[t_idx, 2]
    q = np.stack([ci, cjj], axis=1).astype(np.float64)
    v0, v1, v2 = b - a, c - a, q - a
    den = v0[:, 0] * v1[:, 1] - v1[:, 0] * v0[:, 1]
    ok = np.abs(den) > 1e-14
    den = np.where(ok, den, 1.0)
    l1 = (v2[:, 0] * v1[:, 1] - v1[:, 0] * v2[:, 1]) / den
    l2 = (v0[:, 0] * v2[:, 1] - v2[:, 0] * v0[:, 1]) / den
    hit = ok & (l1 >= 0) & (l2 >= 0) & (l1 + l2 <= 1)
    z = tri[t_idx, 0, 2] * (1 - l1 - l2) + tri[t_idx, 1, 2] * l1 + tri[t_idx, 2, 2] * l2
    hit_col = (ci * n_j + cjj)[hit]
    hit_z = z[hit]

    # Parity of crossings below each point along its column: odd means inside.
    zmin = min(hit_z.min(), points[:, 2].min()) if len(hit_z) else 0.0
    zspan = max(hit_z.max() if len(hit_z) else 0.0, points[:, 2].max()) - zmin + 1.0
    key = hit_col + (hit_z - zmin) / zspan
    key.sort()
    qkey = col_of_point + (points[:, 2] - zmin) / zspan
    below = np.searchsorted(key, qkey) - np.searchsorted(key, col_of_point.astype(np.float64))
    return (below % 2) == 1


def _check_closed(mesh: trimesh.Trimesh, where: str) -> None:
    if len(mesh.faces) == 0:
        raise DiffusebotError(f"{where}: the mesh has no faces")
    if not mesh.is_watertight:
        raise DiffusebotError(f"{where}: the mesh is not watertight, so it has no well-defined interior")


def solidify(mesh: trimesh.Trimesh, spacing: float, *, where: str = "mesh", min_particles: int = 8) -> np.ndarray:
    """Solid particles evenly inside a watertight mesh, on the simulator's particle lattice.

    Parameters
    ----------
    mesh : watertight mesh in the workspace frame.
    spacing : particle spacing (the recipe's particle density).
    where : names the input in error messages.
    min_particles : fewer inside points than this is an error (a mesh with no interior).

    Returns
    -------
    (N, 3) float32 particle positions.
    """
    _check_closed(mesh, where)
    lower, upper = mesh.bounds
    lattice = particle_lattice(lower, upper, spacing)
    inside = lattice[inside_lattice_points(mesh, lattice, spacing)]
    if len(inside) < min_particles:
        raise DiffusebotError(
            f"{where}: only {len(inside)} particles fit inside the mesh at spacing {spacing:g} "
            f"(need at least {min_particles}); the shape has no usable interior"
        )
    return inside.astype(np.float32)


# A particle filling less of its cell than this is dropped: the robot then changes by at most 1%
# of one particle's mass when a particle leaves or joins.
MIN_FILL = 0.01


def soft_solidify(
    mesh: trimesh.Trimesh,
    spacing: float,
    depth,
    *,
    where: str = "mesh",
    min_particles: int = 8,
) -> tuple[np.ndarray, np.ndarray]:
    """Particles on the lattice with the share of their cell the solid fills, so the particle set
    changes continuously with the surface.

    A lattice point at signed depth ``d`` below the surface fills ``clip(1/2 + d / spacing, 0, 1)``
    of its cell (1/2 on the surface, the share a plane through it leaves inside). Candidates are the
    points inside the mesh (ray parity), the points nearest its vertices, and their 26 lattice
    neighbours, so a separate shell of the field (a speck the mesh's largest component dropped) adds
    nothing. The particle count is checked on the part-filled set: a thin plate with fewer than
    ``min_particles`` sites inside it, or none, still has enough particles around it.

    Parameters
    ----------
    mesh : watertight mesh in the workspace frame (the surface of ``depth``'s zero level).
    spacing : particle spacing.
    depth : callable (M, 3) workspace points -> (M,) signed depth below the surface (inside positive).
    where, min_particles : as :func:`solidify`.

    Returns
    -------
    positions : (N, 3) float32.
    fill : (N,) float32 in [MIN_FILL, 1].
    """
    from scipy.ndimage import binary_dilation

    _check_closed(mesh, where)
    lower, upper = mesh.bounds
    lattice = particle_lattice(lower - spacing, upper + spacing, spacing)
    inside = inside_lattice_points(mesh, lattice, spacing)
    origin = lattice.min(axis=0)
    ijk = np.rint((lattice - origin) / spacing).astype(np.int64)
    grid = np.zeros(ijk.max(axis=0) + 1, dtype=bool)
    grid[tuple(ijk[inside].T)] = True
    # and the site nearest each surface vertex: a plate thinner than a spacing can lie between two
    # lattice planes with no site inside it (landing's embedding optimisation drove samples there)
    surface = np.rint((np.asarray(mesh.vertices, np.float64) - origin) / spacing).astype(np.int64)
    grid[tuple(np.clip(surface, 0, np.array(grid.shape) - 1).T)] = True
    near = binary_dilation(grid, structure=np.ones((3, 3, 3), bool))[tuple(ijk.T)]
    fill = np.zeros(len(lattice))
    fill[near] = np.clip(0.5 + np.asarray(depth(lattice[near]), np.float64) / spacing, 0.0, 1.0)
    keep = fill >= MIN_FILL
    if keep.sum() < min_particles:
        raise DiffusebotError(f"{where}: only {int(keep.sum())} particles fill the mesh at spacing {spacing:g} "
                              f"(need at least {min_particles}); the shape has no usable interior")
    return lattice[keep].astype(np.float32), fill[keep].astype(np.float32)
