"""The printable surface of a robot: watertight, manifold, outward-oriented, in millimetres.

Paper appendix "Hardware design and fabrication": the method outputs geometry, actuator
placements and an open-loop controller, and "we can easily convert the point cloud into a 3D
triangle mesh". The mesh comes from the artifact's reconstructed surface (``mesh/vertices`` and
``mesh/faces``, written by robotizing) when present, else from the solid particles themselves.

Export frame: millimetres, z up (the workspace's y, against gravity, becomes +z so slicers see
the robot standing as simulated), x unchanged, y = -workspace z (a proper rotation), and the
main part's bounding box starting at the origin.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh
from scipy import ndimage
from scipy.optimize import brentq
from scipy.spatial import cKDTree
from skimage import measure

from diffusebot_cli.artifacts import Artifact, atomic_path, read_artifact
from diffusebot_cli.errors import ArtifactError, DiffusebotError

MESH_FORMATS = ("stl", "obj", "ply")

# Workspace (x, y up, z) -> export (x, -z, y up); det = +1, so no winding flip.
_Y_UP_TO_Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])

# Gaussian smoothing of the particle occupancy, in voxels: removes the staircase of a binary
# grid without merging features one particle apart.
_OCCUPANCY_SIGMA = 0.5


def load_solid(path: str | os.PathLike) -> Artifact:
    """Read a robot or design artifact; any other kind is refused with a hint."""
    try:
        return read_artifact(path, ("robot", "design"))
    except ArtifactError as exc:
        if "artifact, expected" in str(exc):
            raise ArtifactError(
                f"{path}: holds no solid robot ({exc}); run `diffusebot robotize` on it first"
            ) from None
        raise


def particle_spacing_of(positions: np.ndarray) -> float:
    """The lattice spacing of solid particles: the median nearest-neighbour distance."""
    positions = np.asarray(positions, dtype=np.float64)
    if len(positions) < 2:
        raise DiffusebotError("a solid needs at least two particles to infer its lattice spacing")
    dist, _ = cKDTree(positions).query(positions, k=2)
    return float(np.median(dist[:, 1]))


def occupancy_grid(points: np.ndarray, spacing: float, pad: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Binary voxel grid with one voxel per lattice point.

    Returns
    -------
    grid : (I, J, K) float32, 1 at occupied voxels, ``pad`` empty voxels on every side.
    origin : (3,) position of voxel (0, 0, 0)'s centre.
    """
    lo = points.min(axis=0)
    idx = np.rint((points - lo) / spacing).astype(np.int64) + pad
    grid = np.zeros(idx.max(axis=0) + pad + 1, dtype=np.float32)
    grid[tuple(idx.T)] = 1.0
    return grid, lo - pad * spacing


def _contour(field: np.ndarray, level: float, spacing: float, origin: np.ndarray) -> trimesh.Trimesh:
    verts, faces, _, _ = measure.marching_cubes(field, level, spacing=(spacing,) * 3)
    mesh = trimesh.Trimesh(verts + origin, faces, process=True)
    if mesh.volume < 0:  # skimage's winding points inward for a field that is high inside
        mesh.invert()
    return mesh


def mesh_occupancy(grid: np.ndarray, origin: np.ndarray, spacing: float, volume: float) -> trimesh.Trimesh:
    """Marching cubes of a (lightly smoothed) occupancy grid, at the level enclosing ``volume``.

    Each MPM particle stands for a cube of side ``spacing``, so the simulated solid's volume is
    ``N * spacing**3``; a fixed 0.5 level would shave the corners of the voxel staircase (3-5% of
    a small sphere), so the iso-level is solved for instead.
    """
    field = ndimage.gaussian_filter(grid, _OCCUPANCY_SIGMA) if _OCCUPANCY_SIGMA else grid
    peak = float(field.max())

    def excess(level: float) -> float:
        return _contour(field, level * peak, spacing, origin).volume - volume

    lo, hi = 0.05, 0.95
    if excess(lo) < 0 or excess(hi) > 0:
        level = 0.5
    else:
        level = brentq(excess, lo, hi, xtol=1e-3)
    return _contour(field, level * peak, spacing, origin)


def mesh_particles(positions: np.ndarray, spacing: float | None = None) -> trimesh.Trimesh:
    """A closed surface around solid particles on a lattice, enclosing their total volume.

    Parameters
    ----------
    positions : (N, 3) particles on one regular lattice.
    spacing : the lattice spacing; inferred from the particles when None.
    """
    positions = np.asarray(positions, dtype=np.float64)
    spacing = particle_spacing_of(positions) if spacing is None else float(spacing)
    grid, origin = occupancy_grid(positions, spacing)
    return mesh_occupancy(grid, origin, spacing, len(positions) * spacing**3)


def make_printable(mesh: trimesh.Trimesh, where: str, *, largest_only: bool = True) -> trimesh.Trimesh:
    """Repair a surface into a watertight, manifold, outward-oriented solid, or refuse it.

    Merges duplicate vertices, drops degenerate and duplicate triangles, keeps the largest
    connected component (by area) unless ``largest_only`` is False (an actuator region may be
    several pieces), fills small holes and makes the winding consistent and outward.

    Raises
    ------
    DiffusebotError
        The mesh is still open or non-manifold after the repair.
    """
    mesh = trimesh.Trimesh(np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces), process=True)
    mesh.update_faces(mesh.nondegenerate_faces())
    mesh.update_faces(mesh.unique_faces())
    mesh.remove_unreferenced_vertices()
    if len(mesh.faces) == 0:
        raise DiffusebotError(f"{where}: the surface mesh has no triangles")
    if largest_only:
        parts = mesh.split(only_watertight=False)
        if len(parts) > 1:
            mesh = max(parts, key=lambda part: part.area)
    trimesh.repair.fill_holes(mesh)
    trimesh.repair.fix_normals(mesh, multibody=not largest_only)
    if not (mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0):
        open_edges = len(trimesh.grouping.group_rows(mesh.edges_sorted, require_count=1))
        raise DiffusebotError(
            f"{where}: the surface mesh cannot be made watertight ({open_edges} open edges after repair); "
            "use `from_particles` to mesh the solid particles instead"
        )
    return mesh


def surface_of(artifact: Artifact, *, from_particles: bool = False) -> trimesh.Trimesh:
    """The artifact's printable surface in workspace units.

    Parameters
    ----------
    artifact : a robot or design artifact.
    from_particles : mesh the solid particles even when a reconstructed mesh is stored.
    """
    where = str(artifact.path)
    if not from_particles and "mesh/vertices" in artifact.data and "mesh/faces" in artifact.data:
        faces = artifact.data["mesh/faces"]
        if faces.min() < 0 or faces.max() >= len(artifact.data["mesh/vertices"]):
            raise ArtifactError(f"{where}: dataset 'mesh/faces' indexes vertices that do not exist")
        raw = trimesh.Trimesh(artifact.data["mesh/vertices"].astype(np.float64), faces, process=False)
        return make_printable(raw, f"{where} (mesh/vertices, mesh/faces)")
    return make_printable(mesh_particles(artifact.data["positions"]), f"{where} (solid particles)")


@dataclass(frozen=True)
class ExportFrame:
    """The similarity map from workspace units to the millimetre export frame.

    ``x_mm = scale * R @ x_workspace + offset`` with R the y-up to z-up rotation.
    """

    scale: float  # mm per workspace unit
    offset: np.ndarray  # (3,) mm

    @classmethod
    def fit(cls, mesh: trimesh.Trimesh, size_mm: float, scale: float | None = None) -> ExportFrame:
        """The frame in which ``mesh``'s longest side is ``size_mm`` (or that has ``scale`` mm per
        workspace unit, when given) and its bounding box starts at 0."""
        if scale is None:
            if not size_mm > 0:
                raise DiffusebotError(f"`size_mm` must be positive, got {size_mm:g}")
            scale = size_mm / float(np.ptp(mesh.vertices, axis=0).max())
        elif not scale > 0:
            raise DiffusebotError(f"`scale` must be positive, got {scale:g}")
        rotated = scale * np.asarray(mesh.vertices) @ _Y_UP_TO_Z_UP.T
        return cls(scale=scale, offset=-rotated.min(axis=0))

    @property
    def matrix(self) -> np.ndarray:
        """(4, 4) homogeneous workspace -> mm transform."""
        out = np.eye(4)
        out[:3, :3] = self.scale * _Y_UP_TO_Z_UP
        out[:3, 3] = self.offset
        return out

    def points(self, xyz: np.ndarray) -> np.ndarray:
        """Map (N, 3) workspace points to mm."""
        return self.scale * np.asarray(xyz, dtype=np.float64) @ _Y_UP_TO_Z_UP.T + self.offset

    def directions(self, vec: np.ndarray) -> np.ndarray:
        """Rotate (N, 3) direction vectors (no scale, no offset)."""
        return np.asarray(vec, dtype=np.float64) @ _Y_UP_TO_Z_UP.T

    def mesh(self, mesh: trimesh.Trimesh) -> trimesh.Trimesh:
        """A copy of ``mesh`` in mm."""
        out = mesh.copy()
        out.apply_transform(self.matrix)
        return out


def mesh_report(mesh: trimesh.Trimesh) -> dict[str, object]:
    """Watertightness, volume (mm^3), bounding box (mm) and triangle count of an exported mesh."""
    return {
        "watertight": bool(mesh.is_watertight),
        "manifold": bool(mesh.is_watertight and mesh.is_winding_consistent),
        "volume_mm3": round(float(mesh.volume), 3),
        "bbox_mm": np.round(np.ptp(mesh.vertices, axis=0), 3).tolist(),
        "triangles": int(len(mesh.faces)),
    }


def write_mesh(path: str | os.PathLike, mesh: trimesh.Trimesh) -> Path:
    """Write a mesh atomically as binary STL, OBJ or binary PLY, chosen by the file suffix."""
    path = Path(path)
    fmt = path.suffix.lower().lstrip(".")
    if fmt not in MESH_FORMATS:
        raise DiffusebotError(f"{path}: unknown mesh format '.{fmt}' (expected .stl, .obj or .ply)")
    with atomic_path(path) as tmp:
        mesh.export(tmp, file_type=fmt)
    return path
