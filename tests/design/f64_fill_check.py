"""Finite-difference check, in float64, of the loss gradient w.r.t. the particles' fill, run as its
own process (``python -m tests.design.f64_fill_check``; ``test_objective.py`` reads its JSON line).

For crawling and landing: a box robot, 6 frames; the gradient along a random direction over the
part-filled particles against the central difference of the loss of robots rebuilt with the moved
fill, so the placement the task computes from the fill moves too. The fill changes the particles'
mass, moduli and muscle and, through the solid's bounds, where the task places the robot: without
the placement term crawling's gradient had the wrong sign.
"""

from __future__ import annotations

import copy
import json

import numpy as np
import torch
import trimesh

from diffusebot_cli.design.objective import TaskObjective
from diffusebot_cli.recipes import load_recipe
from diffusebot_cli.robotize.points import robotize_points

H = 1e-5


def check(task: str, frames: int = 6, seed: int = 0) -> tuple[float, float]:
    recipe = load_recipe(task, "quick", [f"sim.frames={frames}", "sim.dtype=float64"])
    objective = TaskObjective(recipe, arch="cpu")
    robot = robotize_points(trimesh.creation.box(extents=(1.0, 0.5, 1.0)).sample(1024, seed=0), recipe)
    fill = torch.tensor(robot.fill, dtype=torch.float64, requires_grad=True)
    loss, _ = objective(robot, torch.as_tensor(robot.positions, dtype=torch.float64), fill)
    loss.backward()
    part = (robot.fill > 0.05) & (robot.fill < 0.95)
    direction = np.where(part, np.random.default_rng(seed).standard_normal(len(robot.fill)), 0.0)

    def at(step: float) -> float:
        moved = copy.copy(robot)
        moved.fill = robot.fill.astype(np.float64) + step * direction
        episode, traj = objective.rollout(moved)
        return float(objective.task.loss(traj, episode).detach())

    return float(fill.grad.numpy() @ direction), (at(H) - at(-H)) / (2 * H)


if __name__ == "__main__":
    print(json.dumps({task: check(task) for task in ("crawling", "landing")}))
