"""Point cloud (a diffusion sample x0_hat) -> robot: the full robotizing of paper Sec. 2.3.

drop far strays -> normalise into the workspace -> PCA normals (where those leave the surface
open: PCA normals signed by the neighbourhood centroid, then centroid normals for blurred blobs)
-> DPSR -> Shape-As-Points (modified Chamfer; ``robotize.sap_iterations``, 0 at the quick
profile) -> marching cubes, largest component, no speck and no overshoot (else the next normals) ->
particles on the lattice, each with the share of its cell the solid fills -> k-means actuators.
The returned :class:`Robot` keeps the source points and the normalisation, which is all that
:func:`~diffusebot_cli.robotize.gradmap.solid_from_sample` needs to carry d loss / d solid back
to d loss / d x0_hat.
"""

from __future__ import annotations

import numpy as np
import torch
import trimesh

from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.recipes import Recipe
from diffusebot_cli.robotize.dpsr import interpolate
from diffusebot_cli.robotize.normals import (
    centroid_normals,
    estimate_normals,
    locally_signed_pca_normals,
    signed_pca_normals,
    stray_mask,
)
from diffusebot_cli.robotize.primitives import fit_to_workspace
from diffusebot_cli.robotize.robot import Robot, SurfaceFit, build_robot, particle_spacing
from diffusebot_cli.robotize.sap import ReconstructionError, shape_as_points

# The workspace spans this fraction of DPSR's periodic unit cube, leaving a margin so the
# smoothed field of one side does not wrap around onto the other.
DOMAIN_FILL = 0.8
MIN_POINTS = 32


def check_points(points: np.ndarray, where: str) -> np.ndarray:
    """A (P, 3) finite float64 cloud with enough points and extent in all three axes."""
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3:
        raise DiffusebotError(f"{where}: expected a (P, 3) point cloud, got shape {points.shape}")
    if not np.all(np.isfinite(points)):
        raise DiffusebotError(f"{where}: the point cloud contains NaN or Inf")
    if len(points) < MIN_POINTS:
        raise DiffusebotError(f"{where}: {len(points)} points are too few to robotize (need at least {MIN_POINTS})")
    size = points.max(axis=0) - points.min(axis=0)
    if size.min() <= 1e-6 * max(size.max(), 1e-300):
        raise DiffusebotError(f"{where}: the point cloud is flat or degenerate (extent {np.round(size, 6).tolist()})")
    return points


# the fallback chain, in order; ``local_pca`` is tried only when the recipe names it first
FALLBACKS = ("pca", "signed_pca", "centroid")
NORMALS = FALLBACKS + ("local_pca",)


def robotize_points(
    points: np.ndarray,
    recipe: Recipe,
    *,
    where: str = "point cloud",
    progress=None,
    normals: str | None = None,
) -> Robot:
    """Turn a surface point cloud into a robot for the recipe's task.

    Parameters
    ----------
    points : (P, 3) surface points (x0_hat) in their own frame.
    recipe : task setup (workspace, actuators), ``robotize`` section (grid, SAP, normals) and
        ``sim`` (particle spacing, stiffness).
    where : names the input in error messages.
    progress : optional callable advanced once per SAP iteration.
    normals : the normal estimator tried first, one of :data:`NORMALS` (default: the recipe's
        ``robotize.normals``); the others of :data:`FALLBACKS` follow in their order when the
        reconstructed field leaks.
        The robot records the one used.

    Returns
    -------
    The robot, with ``mesh`` (workspace frame), ``source_points`` (all of ``points``, strays
    included: the gradient map's kernel gives far points almost no weight) and the normalisation.
    """
    points = check_points(points, where)
    cfg = recipe.robotize
    strays = stray_mask(points, cfg.normal_neighbours, cfg.outlier_z)
    core = points[~strays]
    core = check_points(core, f"{where} (without its {len(points) - len(core)} stray points)")
    workspace = np.asarray(recipe.setup.workspace, dtype=np.float64)
    center, scale = fit_to_workspace(core, workspace)
    local = (core - center) * scale
    length = workspace.max() / DOMAIN_FILL  # workspace frame -> DPSR unit cube
    target = local / length + 0.5

    def fit(normals: np.ndarray):
        return shape_as_points(
            target,
            normals,
            res=cfg.grid_resolution,
            sigma=cfg.dpsr_sigma,
            iterations=cfg.sap_iterations,
            lr=cfg.sap_lr,
            lambda_mesh=cfg.lambda_mesh,
            lambda_target=cfg.lambda_target,
            inside_weight=cfg.inside_weight,
            progress=progress,
        )

    estimators = {
        "pca": lambda: estimate_normals(local, cfg.normal_neighbours),
        # for thin legs, where the spanning-tree walk flips a patch inward and the field leaks
        "signed_pca": lambda: signed_pca_normals(local, cfg.normal_neighbours),
        # for a blurred, volume-filling sample, where PCA normals disagree and the field leaks out
        # of the grid: neighbourhood-centroid normals orient such a blob outward
        "centroid": lambda: centroid_normals(local, 2 * cfg.normal_neighbours),
        # PCA normals signed point by point: no walk whose one flip turns a whole patch
        "local_pca": lambda: locally_signed_pca_normals(local, cfg.normal_neighbours),
    }
    normals = normals or cfg.normals
    tried = (normals,) + tuple(n for n in FALLBACKS if n != normals)
    spacing = particle_spacing(recipe)
    result, used = None, ""
    for name in tried:
        try:
            result, used = fit(estimators[name]()), name
            check_volume(abs(result.mesh.volume) * length**3, workspace)
            check_bloat(result.mesh.vertices, target, spacing / length)
            break
        except ReconstructionError as exc:
            if name == tried[-1]:
                raise DiffusebotError(f"{where}: {exc}") from None
    mesh = trimesh.Trimesh((np.asarray(result.mesh.vertices) - 0.5) * length, result.mesh.faces, process=False)
    robot = build_robot(mesh, recipe, where=where, source_points=points, center=center, scale=scale,
                        depth=field_depth(result.phi, length))
    robot.normal_estimator = used
    robot.core_mask = ~strays
    robot.surface = SurfaceFit(offset=(result.points - target).astype(np.float32), normals=result.normals.astype(np.float32),
                               res=cfg.grid_resolution, sigma=cfg.dpsr_sigma, length=float(length),
                               spacing=spacing)
    return robot


# A rebuilt solid under this share of the workspace's volume is a speck left of a sample DPSR did
# not resolve: on landing, embedding optimisation drew noisy sticks a few DPSR cells thick whose
# solids kept 0.07-0.13% of the workspace (8-13 particles at the quick profile) and scored above
# every whole robot. The thinnest whole robots measured, balancing's rods from its shipped
# condition, fill 0.3-5%; crawling, landing and hurdling samples 2-60% (docs/RESULTS.md).
MIN_VOLUME_SHARE = 0.002


def check_volume(volume: float, workspace: np.ndarray) -> None:
    """Raise :class:`ReconstructionError` for a solid under ``MIN_VOLUME_SHARE`` of the workspace."""
    share = volume / float(np.prod(workspace))
    if share < MIN_VOLUME_SHARE:
        raise ReconstructionError(f"the rebuilt solid fills {share:.2%} of the workspace (need {MIN_VOLUME_SHARE:.1%}): "
                                  "most of the sample is thinner than the DPSR grid resolves")


# A solid may overshoot its sample's bounding box by at most this many particle spacings along an
# axis: centroid-signed PCA normals of a single flat sheet are noise, and closed a blob half the
# workspace thick around it; DPSR thickened balancing's shipped rods by up to 3.2 (seeds 0-5).
MAX_OVERSHOOT_SPACINGS = 4


def check_bloat(vertices: np.ndarray, points: np.ndarray, spacing: float) -> None:
    """Raise :class:`ReconstructionError` when the solid overshoots the points' bounding box by more
    than ``MAX_OVERSHOOT_SPACINGS`` particle spacings (``spacing`` in the same units) along an axis."""
    excess = float((np.ptp(np.asarray(vertices), axis=0) - np.ptp(np.asarray(points), axis=0)).max()) / spacing
    if excess > MAX_OVERSHOOT_SPACINGS:
        raise ReconstructionError(f"the rebuilt solid overshoots the sample by {excess:.1f} particle spacings")


def field_depth(phi: np.ndarray, length: float):
    """Signed depth below the surface (inside positive, workspace units) from SAP's indicator field,
    as a callable on (M, 3) workspace points (:func:`indicator_depth` on ``phi``)."""
    field = torch.from_numpy(np.asarray(phi, np.float64))
    return lambda points: indicator_depth(field, torch.from_numpy(np.asarray(points, np.float64)), length).numpy()


def indicator_depth(phi: torch.Tensor, points: torch.Tensor, length: float) -> torch.Tensor:
    """phi / |grad phi| at workspace points, both trilinearly interpolated, so the depth, and the
    particles' fill made from it, move continuously with the sample (the mesh is phi's zero level
    set); differentiable in ``phi``.

    Parameters
    ----------
    phi : (res, res, res) indicator on DPSR's unit cube (node i at i / res), inside positive.
    points : (M, 3) workspace points.
    length : workspace length of the unit cube.
    """
    res = phi.shape[0]
    slopes = torch.gradient(phi, spacing=1.0 / res)  # central differences, one-sided at the faces
    u = points / length + 0.5
    grad = torch.stack([interpolate(g, u) for g in slopes], dim=1)
    norm = torch.linalg.vector_norm(grad, dim=1).clamp_min(1e-6)
    return interpolate(phi, u) / norm * length


class RunRobotizer:
    """Robotizing for one design run (co-design's steps and its final sample): the robot must change
    continuously with the sample, so each robot's choices carry over to the next one.

    * the normal estimator (PCA or centroid) that worked last is tried first for the next robot:
      the fallback between the two flipped under a 1e-3 perturbation and changed 166 particles to
      484 (the other one is still tried when the preferred one leaves the surface open, since x0_hat
      changes from a blurred slab at t = 400 to the final shape);
    * actuator labels are assigned by k-means once, then carried from each robot to the next by
      nearest neighbour (workspace frame), so a particle keeps the group of the material it was;
      when the body has changed so much that a carried group would hold less than a quarter of an
      even share (x0_hat grows from a blurred slab at t = 400 into legs), the robot keeps its own
      k-means labels instead: carried through a whole run, the demo's crawler lost a group.
    """

    def __init__(self, recipe: Recipe, where: str = "sample"):
        self.recipe, self.where = recipe, where
        self.normals = recipe.robotize.normals
        self.previous: Robot | None = None

    def __call__(self, points: np.ndarray) -> Robot:
        robot = robotize_points(points, self.recipe, where=self.where, normals=self.normals)
        self.normals = robot.normal_estimator
        groups = int(self.recipe.setup.actuator_groups)
        if self.previous is not None and groups > 0:
            carried = carry_labels(self.previous.positions, self.previous.actuator, robot.positions)
            counts = np.bincount(carried[carried >= 0], minlength=groups)
            if counts.min() >= 0.25 * len(carried) / groups:
                robot.actuator = carried
        self.previous = robot
        return robot


def carry_labels(old_positions: np.ndarray, old_labels: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """The label of each of ``positions``' nearest neighbour among ``old_positions``."""
    from scipy.spatial import cKDTree

    _, nearest = cKDTree(np.asarray(old_positions, np.float64)).query(np.asarray(positions, np.float64))
    return np.asarray(old_labels, np.int32)[nearest]
