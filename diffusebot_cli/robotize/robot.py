"""A robot: solid particles with actuators, fibres and stiffness (paper Sec. 2.3, Psi = (Psi_geo,
Psi_act, Psi_st)), built from a mesh and written as a ``robot`` artifact."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import trimesh

from diffusebot_cli.recipes import Recipe
from diffusebot_cli.robotize.actuators import assign_actuators
from diffusebot_cli.robotize.primitives import fit_to_workspace
from diffusebot_cli.robotize.solidify import soft_solidify, solidify


@dataclass
class SurfaceFit:
    """The DPSR fit a point-cloud robot's fill was read from, enough to differentiate the fill with
    respect to the sample (``gradmap.fill_from_sample``): the field is DPSR of the core points (in
    DPSR's unit cube) plus ``offset`` (SAP's correction of them; zero when it ran no iterations),
    with ``normals``; a particle's depth is read from it at ``position / length + 1/2``."""

    offset: np.ndarray  # (C, 3) float32, C = core points
    normals: np.ndarray  # (C, 3) float32, oriented as DPSR used them
    res: int
    sigma: float
    length: float  # workspace length of DPSR's unit cube
    spacing: float  # particle spacing (fill = clip(1/2 + depth / spacing, 0, 1))


@dataclass
class Robot:
    """A simulatable soft robot in the task's workspace frame.

    ``positions = (source - normalisation_center) * normalisation_scale`` maps the source frame
    (a mesh file's or a sample's coordinates) to the workspace frame.
    """

    task: str
    positions: np.ndarray  # (N, 3) float32
    actuator: np.ndarray  # (N,) int32, -1 passive
    fibre: np.ndarray  # (N, 3) float32 unit
    stiffness: np.ndarray  # (N,) float32
    workspace: np.ndarray  # (3,) the task's workspace extent
    mesh: trimesh.Trimesh | None = None
    source_points: np.ndarray | None = None  # (P, 3) float32, source frame
    normalisation_center: np.ndarray = field(default_factory=lambda: np.zeros(3))
    normalisation_scale: float = 1.0
    normal_estimator: str = ""  # robotize_points: the normal estimator used (points.NORMALS)
    core_mask: np.ndarray | None = None  # robotize_points: the source points the normalisation was fitted to
    fill: np.ndarray | None = None  # (N,) float32 share of its lattice cell each particle fills; ones when None
    surface: SurfaceFit | None = None  # robotize_points: the DPSR fit the fill was read from

    def __post_init__(self):
        if self.fill is None:
            self.fill = np.ones(len(self.positions), dtype=np.float32)

    def artifact_data(self) -> dict[str, np.ndarray]:
        """Datasets of the ``robot`` artifact kind."""
        data = {
            "positions": self.positions.astype(np.float32),
            "actuator": self.actuator.astype(np.int32),
            "fibre": self.fibre.astype(np.float32),
            "stiffness": self.stiffness.astype(np.float32),
            "fill": self.fill.astype(np.float32),
        }
        if self.mesh is not None:
            data["mesh/vertices"] = np.asarray(self.mesh.vertices, dtype=np.float32)
            data["mesh/faces"] = np.asarray(self.mesh.faces, dtype=np.int32)
        if self.source_points is not None:
            data["source_points"] = self.source_points.astype(np.float32)
        return data

    def artifact_attrs(self) -> dict[str, object]:
        """Root attributes of the ``robot`` artifact kind."""
        return {
            "task": self.task,
            "normalisation_center": np.asarray(self.normalisation_center, dtype=np.float64),
            "normalisation_scale": float(self.normalisation_scale),
            "workspace": np.asarray(self.workspace, dtype=np.float64),
            "n_actuators": int(self.actuator.max() + 1) if len(self.actuator) else 0,
        }


def particle_spacing(recipe: Recipe) -> float:
    """The MPM particle spacing of a recipe: ``dx / particles_per_cell``."""
    return recipe.sim.dx / recipe.sim.particles_per_cell


def build_robot(
    mesh: trimesh.Trimesh,
    recipe: Recipe,
    *,
    where: str = "mesh",
    source_points: np.ndarray | None = None,
    center: np.ndarray | None = None,
    scale: float = 1.0,
    depth=None,
) -> Robot:
    """Fill a workspace-frame mesh with particles and give them actuators and stiffness.

    Parameters
    ----------
    mesh : watertight mesh, already in the workspace frame.
    recipe : supplies the particle spacing, the task's k-means layout and Young's modulus.
    where : names the input in error messages.
    source_points, center, scale : the source point cloud and the normalisation that produced
        ``mesh`` (stored so the map can be undone).
    depth : optional callable, workspace points -> signed depth below the surface: particles then
        carry the share of their cell the solid fills (:func:`soft_solidify`); without it every
        lattice point inside the mesh is a full particle.
    """
    if depth is None:
        positions = solidify(mesh, particle_spacing(recipe), where=where)
        fill = np.ones(len(positions), dtype=np.float32)
    else:
        positions, fill = soft_solidify(mesh, particle_spacing(recipe), depth, where=where)
    setup = recipe.setup
    actuator, fibre = assign_actuators(positions, setup.actuator_groups, setup.actuator_axes, setup.fibre_direction,
                                       weights=fill)
    # Paper Sec. 2.3: constant stiffness, Psi_st = const (so d Psi_st / d x0_hat = 0).
    stiffness = np.full(len(positions), recipe.sim.youngs_modulus, dtype=np.float32)
    return Robot(
        task=recipe.task,
        positions=positions,
        actuator=actuator,
        fibre=fibre,
        stiffness=stiffness,
        workspace=np.asarray(setup.workspace, dtype=np.float64),
        mesh=mesh,
        source_points=None if source_points is None else np.asarray(source_points, dtype=np.float32),
        normalisation_center=np.zeros(3) if center is None else np.asarray(center, dtype=np.float64),
        normalisation_scale=float(scale),
        fill=fill,
    )


def robot_from_mesh(mesh: trimesh.Trimesh, recipe: Recipe, *, where: str = "mesh") -> Robot:
    """Centre and scale a source-frame mesh into the task's workspace, then :func:`build_robot`."""
    center, scale = fit_to_workspace(mesh.vertices, np.asarray(recipe.setup.workspace))
    fitted = trimesh.Trimesh(vertices=(np.asarray(mesh.vertices) - center) * scale, faces=mesh.faces, process=False)
    return build_robot(fitted, recipe, where=where, center=center, scale=scale)
