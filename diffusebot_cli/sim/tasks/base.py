"""What every task shares: the robot as simulator particles, scene construction from the recipe,
objects on the particle lattice, and the episode a task builds.

Frame conventions (paper appendix): x is length (left/right, the travel axis), y is height
(gravity along -y), z is width. The ground is the plane y = 0. A robot arrives in its workspace
frame (bounding box centred at the origin, as ``robotize`` writes it) and each task places it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.lattice import particle_lattice
from diffusebot_cli.sim.controllers import Controller, prescribed_controller
from diffusebot_cli.sim.mpm import Simulation
from diffusebot_cli.sim.rollout import Trajectory, rollout
from diffusebot_cli.sim.scene import Box, Particles, Scene, lame

DTYPES = {"float32": "f32", "float64": "f64", "f32": "f32", "f64": "f64"}


@dataclass
class RobotSpec:
    """The robot artifact's datasets the simulator needs (workspace frame)."""

    positions: np.ndarray  # (N, 3)
    actuator: np.ndarray  # (N,) int32, -1 passive
    fibre: np.ndarray  # (N, 3)
    stiffness: np.ndarray  # (N,)
    fill: np.ndarray | None = None  # (N,) share of its lattice cell each particle fills; ones when None

    def __post_init__(self):
        self.positions = np.asarray(self.positions, dtype=np.float64).reshape(-1, 3)
        n = len(self.positions)
        self.actuator = np.asarray(self.actuator, dtype=np.int32).reshape(n)
        self.fibre = np.asarray(self.fibre, dtype=np.float64).reshape(n, 3)
        self.stiffness = np.asarray(self.stiffness, dtype=np.float64).reshape(n)
        self.fill = np.ones(n) if self.fill is None else np.asarray(self.fill, dtype=np.float64).reshape(n)
        if n == 0:
            raise DiffusebotError("robot: positions is empty")
        if not (self.fill.min() > 0 and self.fill.max() <= 1):
            raise DiffusebotError("robot: fill must lie in (0, 1]")

    @staticmethod
    def from_data(data: dict[str, np.ndarray]) -> RobotSpec:
        return RobotSpec(data["positions"], data["actuator"], data["fibre"], data["stiffness"], data.get("fill"))

    @property
    def n_act(self) -> int:
        return int(self.actuator.max()) + 1 if self.actuator.max() >= 0 else 0


@dataclass
class Episode:
    """A task instance ready to simulate: the simulation, where things are, and the controller."""

    task: str
    sim: Simulation
    frames: int
    controller: Controller | None
    n_robot: int  # the first n_robot particles are the designed robot (as given, after placement)
    offset: np.ndarray  # workspace frame -> scene frame translation of the designed robot
    info: dict[str, Any] = field(default_factory=dict)
    # particles n_robot..2 n_robot mirror the designed ones through this x plane (gripping's finger)
    mirror_x: float | None = None
    # (N, 3 + A) material of the last run that was given one (its mass column weights ``com``)
    material: torch.Tensor | None = None

    def initial_positions(self, designed: torch.Tensor) -> torch.Tensor:
        """(N, 3) scene-frame start of every particle, with the designed robot at ``designed``
        (workspace frame, differentiable): a mirrored copy follows it, other bodies stay put."""
        dtype = self.sim.torch_dtype
        rest = torch.from_numpy(self.sim.initial_state()[:, 0:3]).to(dtype)
        placed = designed.to(dtype) + torch.as_tensor(self.offset, dtype=dtype)
        parts = [placed]
        if self.mirror_x is not None:
            flip = torch.tensor([-1.0, 1.0, 1.0], dtype=dtype)
            parts.append(placed * flip + torch.tensor([2 * self.mirror_x, 0.0, 0.0], dtype=dtype))
        return torch.cat(parts + [rest[len(parts) * self.n_robot :]])

    def material_scaled(self, ratio: torch.Tensor) -> torch.Tensor:
        """(N, 3 + A) material (mass, mu, lambda, actuator-group weights) with the designed robot's
        rows, and their mirror's, multiplied by ``ratio`` (n_robot,): all four scale with a
        particle's fill, so ``ratio = fill / fill.detach()`` carries d/dfill at unchanged values."""
        p, n = self.sim.particles, self.n_robot
        weights = self.sim.actuation_weights()[:, : p.n_actuators]
        base = torch.from_numpy(np.concatenate([p.mass[:, None], p.mu[:, None], p.lam[:, None], weights], axis=1))
        ratio = ratio.to(base.dtype)
        copies = 2 if self.mirror_x is not None else 1
        scale = torch.cat([ratio] * copies + [torch.ones(p.n - copies * n, dtype=base.dtype)])
        return base * scale[:, None]

    def run(
        self,
        x0: torch.Tensor | None = None,
        v0: torch.Tensor | None = None,
        controller: Controller | None = None,
        frames: int | None = None,
        on_frame=None,
        material: torch.Tensor | None = None,
    ) -> Trajectory:
        """Roll out; ``x0`` (scene frame, all particles) and ``v0`` default to the task's start.

        ``material`` (N, 3 + A) replaces every particle's mass, mu, lambda and actuator-group
        weights, differentiably (``sim.rollout.rollout``).
        """
        ctrl = self.controller if controller is None else controller
        if ctrl is not None:
            p = self.sim.particles
            ctrl.bind(p.actuator, p.body)
        self.material = material
        return rollout(self.sim, ctrl, self.frames if frames is None else frames, x0=x0, v0=v0, on_frame=on_frame,
                       material=material)


class Task:
    """A task: builds an episode from a robot and a recipe; scores a trajectory.

    ``metric`` is the appendix's performance measure (higher is better); ``loss`` is a
    differentiable surrogate (lower is better) of the same quantity for gradient-based design.
    """

    name = "base"

    def build(self, robot: RobotSpec, recipe: Any, arch: str = "auto", frames: int | None = None) -> Episode:
        raise NotImplementedError

    def placement(self, robot: RobotSpec, recipe: Any) -> np.ndarray:
        """Workspace -> scene translation of the designed robot, a function of its
        :func:`solid_bounds` (so of the fill of the particles on them)."""
        return on_ground(robot, recipe, x_center=0.0)

    def metric(self, traj: Trajectory, ep: Episode) -> float:
        raise NotImplementedError

    def loss(self, traj: Trajectory, ep: Episode) -> torch.Tensor:
        raise NotImplementedError


# ---------------------------------------------------------------------------- helpers


def spacing_of(recipe: Any) -> float:
    """Particle spacing: ``sim.dx / sim.particles_per_cell`` (the lattice robotize fills)."""
    return recipe.sim.dx / recipe.sim.particles_per_cell


def make_scene(recipe: Any, lower, upper, colliders: tuple[Box, ...] = ()) -> Scene:
    """The task-sized grid covering ``[lower, upper]`` (scene frame) with the recipe's numbers."""
    s = recipe.sim
    return Scene.around(
        lower,
        upper,
        s.dx,
        ground_y=0.0,
        dt=s.dt,
        substeps=s.substeps,
        friction=s.friction,
        actuation_strength=s.actuation_strength,
        spacing=spacing_of(recipe),
        gravity=(0.0, s.gravity, 0.0),
        colliders=colliders,
    )


def robot_particles(robot: RobotSpec, recipe: Any, offset: np.ndarray, glued: np.ndarray | None = None) -> Particles:
    """The designed robot as body 0, translated by ``offset`` into the scene."""
    s = recipe.sim
    mu, lam = lame(robot.stiffness, s.poisson_ratio)
    h = spacing_of(recipe)
    n = len(robot.positions)
    return Particles(
        x=robot.positions + offset,
        mass=s.density * h**3 * robot.fill,
        mu=mu,
        lam=lam,
        actuator=robot.actuator,
        fibre=robot.fibre,
        glued=np.zeros(n, bool) if glued is None else glued,
        body=np.zeros(n, np.int32),
        fill=robot.fill,
    )


def cube_particles(center, size, recipe: Any, body: int, glued: bool = False) -> Particles:
    """A stiff object (or glued block) filling a box on the particle lattice."""
    h = spacing_of(recipe)
    c, half = np.asarray(center, float), np.asarray(size, float) / 2
    x = particle_lattice(c - half, c + half, h)
    if len(x) == 0:
        raise DiffusebotError(f"object of size {list(size)} holds no particle at spacing {h:g}")
    s = recipe.sim
    return Particles.solid(
        x, h, s.object_youngs_modulus, s.poisson_ratio, s.object_density, body=body,
        glued=np.full(len(x), glued),
    )


def sim_for(recipe: Any, scene: Scene, particles: Particles, arch: str) -> Simulation:
    return Simulation(scene, particles, arch=arch, dtype=DTYPES[recipe.sim.dtype])


def solid_bounds(robot: RobotSpec, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper corners of the solid, each half a spacing beyond the outermost particles for
    full particles and ``fill - 1/2`` spacings for part-filled ones (a surface particle's fill is
    ``1/2`` plus its depth below the surface): a particle that appears at fill 0 leaves the bounds,
    and so every placement made from them, unchanged."""
    reach = (robot.fill[:, None] - 0.5) * spacing
    return (robot.positions - reach).min(0), (robot.positions + reach).max(0)


def placement_jacobian(task: Task, robot: RobotSpec, recipe: Any) -> tuple[np.ndarray, np.ndarray]:
    """The particles whose fill sets the task's placement and d placement / d fill for each.

    Placement is piecewise affine in :func:`solid_bounds`, which moves only with the particles that
    attain a bound, so a one-sided difference on those few particles is its derivative. Returns
    ``(index (k,), jacobian (k, 3))``. Without this term the crawling gradient of
    ``tests/design/f64_fill_check.py`` had the wrong sign (docs/RESULTS.md).
    """
    h = spacing_of(recipe)
    reach = (robot.fill[:, None] - 0.5) * h
    index = np.unique(np.concatenate([(robot.positions - reach).argmin(0), (robot.positions + reach).argmax(0)]))
    base = task.placement(robot, recipe)
    jacobian = np.zeros((len(index), 3))
    for row, j in enumerate(index):
        step = -1e-6 if robot.fill[j] > 0.5 else 1e-6  # stays inside (0, 1]
        fill = robot.fill.copy()
        fill[j] += step
        moved = RobotSpec(robot.positions, robot.actuator, robot.fibre, robot.stiffness, fill)
        jacobian[row] = (task.placement(moved, recipe) - base) / step
    return index, jacobian


def on_ground(robot: RobotSpec, recipe: Any, x_center: float, z_center: float = 0.0) -> np.ndarray:
    """Offset that puts the robot's solid on the ground, centred at (x, z): full particles at the
    bottom rest half a spacing above the ground."""
    lo, hi = solid_bounds(robot, spacing_of(recipe))
    return np.array([x_center - (lo[0] + hi[0]) / 2, -lo[1], z_center - (lo[2] + hi[2]) / 2])


def default_controller(robot: RobotSpec, recipe: Any, frames: int) -> Controller | None:
    return prescribed_controller(recipe.setup, robot.n_act, frames)


def com(x: torch.Tensor, ep: Episode, mask: np.ndarray) -> torch.Tensor:
    """Centre of mass of the masked particles of ``ep``'s simulation, (..., 3)."""
    idx = np.flatnonzero(mask)
    if ep.material is not None:  # differentiable in the designed fill
        mass = ep.material[:, 0].index_select(0, torch.from_numpy(idx)).to(x.dtype)
    else:
        mass = torch.as_tensor(ep.sim.particles.mass[idx], dtype=x.dtype)
    return (x.index_select(-2, torch.from_numpy(idx)) * mass[:, None]).sum(-2) / mass.sum()


def frame_positions(traj: Trajectory, frame: int) -> torch.Tensor:
    return traj.states[frame][:, 0:3]


def order_groups_by(robot: RobotSpec, axis: int, descending: bool) -> RobotSpec:
    """Relabel actuator groups so group 0 has the largest (or smallest) centroid along ``axis``."""
    ids = robot.actuator
    cent = [np.average(robot.positions[ids == g, axis], weights=robot.fill[ids == g]) if (ids == g).any() else 0.0
            for g in range(robot.n_act)]
    order = np.argsort(cent)[::-1] if descending else np.argsort(cent)
    remap = np.full(robot.n_act + 1, -1, np.int32)
    remap[order] = np.arange(len(order))
    new = np.where(ids >= 0, remap[np.maximum(ids, 0)], -1).astype(np.int32)
    return RobotSpec(robot.positions, new, robot.fibre, robot.stiffness, robot.fill)
