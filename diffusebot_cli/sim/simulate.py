"""A robot + a task -> a simulated rollout: the one-call evaluator the design loops use
(``evaluate(robot, recipe)`` returns the metric and loss of the prescribed, or a given,
controller's rollout) and the loaders of robot and design artifacts. The rollout artifact and
its video are :mod:`diffusebot_cli.runs.simulate`'s.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from diffusebot_cli.artifacts import read_artifact
from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.recipes import Recipe
from diffusebot_cli.sim.constants import MAX_GROUPS
from diffusebot_cli.sim.controllers import Controller, controller_from_artifact, load_controller
from diffusebot_cli.sim.rollout import Trajectory
from diffusebot_cli.sim.tasks import Episode, RobotSpec, get_task
from diffusebot_cli.sim.tasks.base import spacing_of


@dataclass
class SimResult:
    """A finished rollout with its score."""

    episode: Episode
    trajectory: Trajectory
    metric: float
    loss: float

    @property
    def failed(self) -> bool:
        return self.trajectory.failed


def evaluate(
    robot: RobotSpec,
    recipe: Recipe,
    controller: Controller | None = None,
    frames: int | None = None,
    arch: str | None = None,
    on_frame: Callable[[int], None] | None = None,
) -> SimResult:
    """Simulate ``robot`` on the recipe's task (forward only) and score it.

    A failed rollout (blow-up, particles leaving the grid) gets metric ``nan`` and loss ``inf``.
    """
    task = get_task(recipe.task)
    ep = task.build(robot, recipe, arch=arch or recipe.sim.arch, frames=frames)
    with torch.no_grad():
        traj = ep.run(controller=controller, on_frame=on_frame)
        if traj.failed:
            return SimResult(ep, traj, float("nan"), float("inf"))
        return SimResult(ep, traj, task.metric(traj, ep), float(task.loss(traj, ep)))


# how many times the task's workspace a robot file may span
OVERSIZE = 4.0


def load_robot(path: str | Path, recipe: Recipe) -> tuple[RobotSpec, Controller | None]:
    """Read a robot (or design) artifact, checked against the recipe's particle lattice, and the
    controller a design stores (None for a robot)."""
    art = read_artifact(path, ("robot", "design"))
    stored = (art.config or {}).get("sim") or {}
    if stored.get("dx") and stored.get("particles_per_cell"):
        built = stored["dx"] / stored["particles_per_cell"]
        if not np.isclose(built, spacing_of(recipe), rtol=1e-6):
            raise DiffusebotError(
                f"{path}: robot was built at particle spacing {built:g} but the recipe simulates at "
                f"{spacing_of(recipe):g}; robotize it again with the same `profile`"
            )
    robot = RobotSpec.from_data(art.data)
    extent = float(np.ptp(robot.positions, axis=0).max())
    # a robot made for this task fits its workspace; far larger ones (hand-edited or rescaled
    # files) would ask for a grid of billions of cells
    if extent > OVERSIZE * max(recipe.setup.workspace):
        raise DiffusebotError(f"{path}: the robot spans {extent:g}, far beyond the {recipe.task} workspace "
                              f"{list(recipe.setup.workspace)}; robotize it for this task")
    if robot.actuator.max() >= MAX_GROUPS or robot.actuator.min() < -1:
        raise DiffusebotError(f"{path}: actuator ids must lie in -1..{MAX_GROUPS - 1}, found "
                              f"{int(robot.actuator.min())}..{int(robot.actuator.max())}")
    return robot, controller_from_artifact(art)


def simulate_file(
    robot_path: str | Path,
    recipe: Recipe,
    controller_path: str | Path | None = None,
    frames: int | None = None,
    arch: str | None = None,
    on_frame: Callable[[int], None] | None = None,
) -> SimResult:
    """What ``diffusebot simulate`` runs: load, simulate, score."""
    robot, stored = load_robot(robot_path, recipe)
    # --controller wins; a design's own (co-optimised) controller comes next; else the prescribed one
    controller = load_controller(controller_path) if controller_path else stored
    groups = int(recipe.setup.actuator_groups)
    if controller is None and groups > 0 and robot.n_act != groups:
        raise DiffusebotError(f"{robot_path}: the robot has {robot.n_act} actuator groups but the {recipe.task} task's "
                              f"prescribed controller drives {groups}; robotize it with `task` {recipe.task} or "
                              f"pass `controller`")
    if controller is not None and controller.n_act != max(robot.n_act, 1):
        raise DiffusebotError(
            f"{controller_path or robot_path}: controller drives {controller.n_act} actuators, the robot has {robot.n_act}"
        )
    return evaluate(robot, recipe, controller, frames, arch, on_frame)


def simulate_artifact(path: str | Path, arch: str | None = None, frames: int | None = None) -> SimResult:
    """Simulate a design (or robot) artifact with the recipe and controller it stores."""
    from diffusebot_cli.recipes import recipe_from_dict

    art = read_artifact(path, ("design", "robot"))
    if not art.config:
        raise DiffusebotError(f"{path}: stores no recipe to simulate it with")
    recipe = recipe_from_dict(art.config)
    return evaluate(RobotSpec.from_data(art.data), recipe, controller_from_artifact(art), frames=frames, arch=arch)


def rollout_positions(res: SimResult) -> tuple[np.ndarray, np.ndarray]:
    """(T, N, 3) finite per-frame positions of every particle and each particle's body id."""
    return frames_and_actuation(res)[0], res.episode.sim.particles.body


def frames_and_actuation(res: SimResult) -> tuple[np.ndarray, np.ndarray]:
    """Finite per-frame positions and the actuation at each stored frame (T rows each)."""
    traj = res.trajectory
    states = traj.states
    if not np.isfinite(states[-1].numpy()).all():
        states = states[:-1]  # the frame that blew up holds NaN; keep the frames before it
    pos = np.stack([s[:, 0:3].numpy() for s in states]).astype(np.float32)
    acts = [a.detach().numpy() for a in traj.actions]
    n_act = acts[0].shape[0] if acts else max(res.episode.sim.particles.n_actuators, 1)
    rows = np.zeros((len(pos), n_act), dtype=np.float32)
    for i in range(min(len(acts), len(pos))):
        rows[i] = acts[i]
    if len(acts) and len(pos) > len(acts):
        rows[len(acts):] = acts[-1]  # the final frame shows the last applied actuation
    return pos, rows
