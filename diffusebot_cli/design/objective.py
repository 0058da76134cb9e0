"""The simulator as the design loops see it: a score for a sample (embedding optimisation) and a
differentiable loss for a robot (co-design), both on the recipe's task.

:class:`TaskEvaluator` robotizes a sample and simulates it with the task's prescribed controller
(Algorithm 1 keeps the controller fixed). :class:`TaskObjective` simulates a robot from solid
particles that carry gradients back to x0_hat (Sec. 2.3) and owns the controller that Eq. 7 trains.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from diffusebot_cli.recipes import Recipe, recipe_from_dict, recipe_to_dict
from diffusebot_cli.robotize.points import robotize_points
from diffusebot_cli.robotize.robot import Robot
from diffusebot_cli.sim.controllers import Controller, prescribed_controller
from diffusebot_cli.sim.simulate import evaluate
from diffusebot_cli.sim.tasks import RobotSpec, get_task
from diffusebot_cli.sim.tasks.base import placement_jacobian


@dataclass(frozen=True)
class EvalResult:
    """The outcome of simulating one sample.

    Parameters
    ----------
    score : the task metric (higher is better); the task's worst score when the rollout failed.
    loss : the differentiable loss the task minimises (NaN when failed).
    failed : whether robotizing or the simulation failed.
    message : why it failed, one line.
    """

    score: float
    loss: float = math.nan
    failed: bool = False
    message: str = ""


def robot_spec(robot: Robot) -> RobotSpec:
    return RobotSpec(robot.positions, robot.actuator, robot.fibre, robot.stiffness, robot.fill)


def worst_score(task_name: str) -> float:
    """The score a failed sample gets: the task's own floor when it declares one, else 0."""
    return float(getattr(get_task(task_name), "worst_score", 0.0))


@dataclass
class TaskEvaluator:
    """Score of one sample: robotize, simulate with the prescribed controller, the task metric.

    Built from the resolved config (plain data), so it pickles to worker processes and Ray actors.
    """

    config: dict[str, Any]
    arch: str | None = None  # None: the recipe's sim.arch

    def __post_init__(self):
        self.recipe = recipe_from_dict(self.config)
        self.arch = self.arch or self.recipe.sim.arch
        self.task = get_task(self.recipe.task)
        self.worst_score = worst_score(self.recipe.task)

    def __call__(self, points: np.ndarray) -> EvalResult:
        robot = robotize_points(points, self.recipe, where="sample")
        result = evaluate(robot_spec(robot), self.recipe, arch=self.arch)
        if result.failed:
            return EvalResult(score=self.worst_score, failed=True, message=result.trajectory.failure)
        return EvalResult(score=result.metric, loss=result.loss)


def evaluator_factory(recipe: Recipe, arch: str | None = None) -> TaskEvaluatorFactory:
    """A picklable zero-argument factory for :func:`~diffusebot_cli.runs.evaluate.evaluate_all`."""
    return TaskEvaluatorFactory(recipe_to_dict(recipe), arch or recipe.sim.arch)


@dataclass(frozen=True)
class TaskEvaluatorFactory:
    config: dict[str, Any]
    arch: str

    def __call__(self) -> TaskEvaluator:
        return TaskEvaluator(self.config, self.arch)


class TaskObjective:
    """The task loss of a robot whose designed particles are ``solid`` (workspace frame, differentiable).

    Parameters
    ----------
    recipe : the task and its simulation settings.
    controller : the controller Eq. 7 trains; default the task's prescribed one (None when passive).
    arch : Taichi backend (None: the recipe's ``sim.arch``).
    """

    def __init__(self, recipe: Recipe, controller: Controller | None = None, arch: str | None = None):
        self.recipe, self.arch = recipe, arch or recipe.sim.arch
        self.task = get_task(recipe.task)
        self.worst_score = worst_score(recipe.task)
        self.initial = controller if controller is not None else self._prescribed()
        self.controller = self.initial
        self._initial_state = None if self.initial is None else {k: v.clone() for k, v in self.initial.state_dict().items()}
        self.last_failure = ""

    def _prescribed(self) -> Controller | None:
        return prescribed_controller(self.recipe.setup, self.recipe.setup.actuator_groups, self.recipe.sim.frames)

    def controller_parameters(self) -> list[torch.Tensor]:
        return [] if self.controller is None else list(self.controller.parameters())

    def reset_controller(self) -> None:
        """Back to phi_T^(0) (Eq. 7's reset option), in place so optimisers keep their parameters."""
        if self.controller is not None and self._initial_state is not None:
            self.controller.load_state_dict(self._initial_state)

    def rollout(self, robot: Robot, solid: torch.Tensor | None = None, fill: torch.Tensor | None = None):
        """The episode and trajectory of ``robot``, its designed particles at ``solid`` and with the
        fill ``fill`` (both differentiable, values as the robot's) when given."""
        spec = robot_spec(robot)
        episode = self.task.build(spec, self.recipe, arch=self.arch)
        material = None
        if fill is not None:
            material = episode.material_scaled(fill / fill.detach())
            # the task places the robot by its solid's bounds, which move with the fill on them
            index, jacobian = placement_jacobian(self.task, spec, self.recipe)
            lift = fill[index] - fill[index].detach()
            moved = (lift[:, None] * torch.from_numpy(jacobian)).sum(0)
            base = torch.as_tensor(robot.positions) if solid is None else solid
            solid = base + moved.to(base.dtype)
        x0 = None if solid is None else episode.initial_positions(solid)
        return episode, episode.run(x0=x0, controller=self.controller, material=material)

    def __call__(self, robot: Robot, solid: torch.Tensor, fill: torch.Tensor | None = None) -> tuple[torch.Tensor, float]:
        episode, traj = self.rollout(robot, solid, fill)
        if traj.failed:
            self.last_failure = traj.failure
            # no usable gradient from a blown-up rollout: a zero loss attached to the graph
            return solid.sum() * 0.0, self.worst_score
        loss = self.task.loss(traj, episode)
        score = self.task.metric(traj, episode)
        return loss, score if math.isfinite(score) else self.worst_score
