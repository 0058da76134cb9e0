"""Actuator regions for fabrication: one watertight mesh per actuator group, a surface PLY coloured
by region, and each region's fibre direction and centroid (paper appendix "Hardware design and
fabrication": "Given the actuator placement, tendons can be aligned with the prescribed
(contiguous) regions").

Regions partition the exported solid: a grid at half the particle spacing is filled where it is
inside the surface, each inside voxel takes the actuator label of its nearest particle, and each
label's voxels are meshed on their own at the iso-level that encloses the region's share of the
whole's volume, so the region volumes add up to the whole.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.export.mesh import ExportFrame, make_printable, mesh_occupancy, particle_spacing_of
from diffusebot_cli.lattice import particle_lattice
from diffusebot_cli.robotize.solidify import inside_lattice_points

# Region grid cells per particle spacing: at 2 a 552-particle sphere's regions, contoured at a
# fixed level, already summed to 98.9% of the whole; the volume matching below does the rest.
_SUPERSAMPLE = 2

# Tab10-like colours, one per region; passive material is grey.
_PALETTE = np.array(
    [[31, 119, 180], [255, 127, 14], [44, 160, 44], [214, 39, 40], [148, 103, 189],
     [140, 86, 75], [227, 119, 194], [188, 189, 34], [23, 190, 207], [127, 127, 127]],
    dtype=np.uint8,
)
_PASSIVE = np.array([170, 170, 170], dtype=np.uint8)


def region_colour(label: int) -> np.ndarray:
    """RGB of an actuator label (-1 passive)."""
    return _PASSIVE if label < 0 else _PALETTE[label % len(_PALETTE)]


@dataclass
class Region:
    """One actuator region in the export frame (mm)."""

    label: int  # actuator group, -1 for passive material
    mesh: trimesh.Trimesh
    particles: int
    centroid_mm: np.ndarray  # (3,) centroid of the region's particles
    fibre: np.ndarray  # (3,) unit mean fibre direction
    span_mm: tuple[np.ndarray, np.ndarray]  # ends of the region's extent along its fibre, through the centroid

    @property
    def name(self) -> str:
        return "passive" if self.label < 0 else f"actuator_{self.label}"

    def record(self, filename: str) -> dict[str, object]:
        """The region's entry in ``regions.json``."""
        return {
            "label": self.label,
            "name": self.name,
            "mesh": filename,
            "particles": self.particles,
            "volume_mm3": round(float(self.mesh.volume), 3),
            "centroid_mm": np.round(self.centroid_mm, 3).tolist(),
            "fibre_direction": np.round(self.fibre, 6).tolist(),
            "tendon_span_mm": [np.round(end, 3).tolist() for end in self.span_mm],
            "colour_rgb": region_colour(self.label).tolist(),
        }


def split_regions(
    surface: trimesh.Trimesh, positions: np.ndarray, actuator: np.ndarray, fibre: np.ndarray, frame: ExportFrame
) -> list[Region]:
    """Mesh each actuator group of a solid on its own.

    Parameters
    ----------
    surface : the printable whole, in workspace units.
    positions, actuator, fibre : the artifact's particles, labels and fibre directions.
    frame : the workspace -> mm map the whole is exported with.

    Returns
    -------
    Regions ordered by label (passive first when present).
    """
    positions = np.asarray(positions, dtype=np.float64)
    spacing = particle_spacing_of(positions) / _SUPERSAMPLE
    lower, upper = surface.bounds
    cells = particle_lattice(lower - spacing, upper + spacing, spacing)
    cells = cells[inside_lattice_points(surface, cells, spacing)]
    if len(cells) == 0:
        raise DiffusebotError("actuator regions: no grid cell lies inside the surface")
    _, nearest = cKDTree(positions).query(cells)
    cell_label = actuator[nearest]
    pad = 3
    lo = cells.min(axis=0)
    cell_idx = np.rint((cells - lo) / spacing).astype(np.int64) + pad
    shape = cell_idx.max(axis=0) + pad + 1
    regions = []
    for label in np.unique(actuator):
        mine = cell_label == label
        members = actuator == label
        if not mine.any():
            continue
        grid = np.zeros(shape, dtype=np.float32)
        grid[tuple(cell_idx[mine].T)] = 1.0
        # Each region encloses its share (by cell count) of the whole's volume: a cell count is
        # a biased volume estimate for boxes that do not align with the lattice (up to 7% here).
        share = surface.volume * mine.sum() / len(cells)
        body = mesh_occupancy(grid, lo - pad * spacing, spacing, share)
        body = make_printable(body, f"actuator region {label}", largest_only=False)
        direction = fibre[members].mean(axis=0)
        direction = direction / max(np.linalg.norm(direction), 1e-12)
        centroid = positions[members].mean(axis=0)
        along = (positions[members] - centroid) @ direction
        mm_dir = frame.directions(direction[None])[0]
        regions.append(
            Region(
                label=int(label),
                mesh=frame.mesh(body),
                particles=int(members.sum()),
                centroid_mm=frame.points(centroid[None])[0],
                fibre=mm_dir,
                span_mm=(
                    frame.points((centroid + along.min() * direction)[None])[0],
                    frame.points((centroid + along.max() * direction)[None])[0],
                ),
            )
        )
    return regions


def coloured_surface(surface_mm: trimesh.Trimesh, positions_mm: np.ndarray, actuator: np.ndarray) -> trimesh.Trimesh:
    """The whole surface with each vertex coloured by its nearest particle's region."""
    _, nearest = cKDTree(positions_mm).query(surface_mm.vertices)
    labels = actuator[nearest]
    colours = np.array([region_colour(int(k)) for k in labels], dtype=np.uint8)
    out = surface_mm.copy()
    out.visual = trimesh.visual.ColorVisuals(out, vertex_colors=np.c_[colours, np.full(len(colours), 255, np.uint8)])
    return out
