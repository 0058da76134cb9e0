"""The one place the baselines meet the simulator: a thresholded design -> task score and a loss
differentiable in the design's per-particle material and the controller.

The task builds its episode from the design's robot exactly as it would from the written design
artifact (placement, objects, a mirrored finger, group relabelling). The designed particles'
material is then handed to the rollout as a tensor, ``(mass, mu, lambda, group weights)`` per
particle, so the simulator returns its gradient (``sim.rollout.rollout(material=...)``):

    mass = d m0,  mu = d mu(E),  lambda = d lambda(E),  w_j = d onehot_j

with d the straight-through density and onehot the straight-through membership of
``materialize``; both are exactly 1 / one-hot in the forward pass, so the rollout equals the
artifact's.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import torch

from diffusebot_cli.design.baselines.representations import Materialized
from diffusebot_cli.design.objective import robot_spec, worst_score
from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.recipes import Recipe
from diffusebot_cli.robotize.robot import Robot, particle_spacing
from diffusebot_cli.sim.controllers import Controller
from diffusebot_cli.sim.tasks import Episode, get_task


@dataclass
class Outcome:
    """One simulation of a design: its score, its loss (graph attached when asked for a gradient;
    None when the rollout failed) and why it failed."""

    score: float
    loss: torch.Tensor | None = None
    failure: str = ""


class Simulator(Protocol):
    worst_score: float

    def __call__(self, robot: Robot, mat: Materialized, controller: Controller | None, grad: bool) -> Outcome: ...

def has_material_gradients() -> bool:
    """Whether this simulator's rollouts take a differentiable per-particle ``material``."""
    return "material" in inspect.signature(Episode.run).parameters

def design_rows(episode: Episode, recipe: Recipe) -> np.ndarray:
    """For every simulated particle, the designed particle it copies (-1: not designed).

    The first ``n_robot`` particles are the design; gripping's mirrored finger (the next
    ``n_robot``) is the same design reflected, so it shares the design's material.
    """
    n, total = episode.n_robot, episode.sim.n
    rows = np.full(total, -1, np.int64)
    rows[:n] = np.arange(n)
    if recipe.task == "gripping" and getattr(recipe.setup, "mirror_finger", False):
        rows[n:2 * n] = np.arange(n)
    return rows

def group_permutation(design_ids: np.ndarray, sim_ids: np.ndarray, n_groups: int) -> np.ndarray:
    """``perm[g]``: the simulator's channel of design group g (tasks relabel groups by position)."""
    perm = np.full(n_groups, -1, np.int64)
    for g in range(n_groups):
        hit = sim_ids[design_ids == g]
        if len(hit):
            perm[g] = int(hit[0])
    free = [c for c in range(n_groups) if c not in set(perm.tolist())]
    perm[perm < 0] = free[: int((perm < 0).sum())]
    return perm

def material_tensor(episode: Episode, recipe: Recipe, mat: Materialized) -> torch.Tensor:
    """(N, 3 + A) per-particle mass, mu, lambda, group weights; designed rows carry the design's graph."""
    p = episode.sim.particles
    a = mat.onehot.shape[1]
    const = np.zeros((p.n, 3 + a))
    const[:, 0], const[:, 1], const[:, 2] = p.mass, p.mu, p.lam
    on = p.actuator >= 0
    const[np.flatnonzero(on), 3 + p.actuator[on]] = 1.0
    nu = recipe.sim.poisson_ratio
    d = mat.density
    e = mat.stiffness
    m0 = recipe.sim.density * particle_spacing(recipe) ** 3
    perm = group_permutation(mat.actuator, p.actuator[: episode.n_robot], a)
    weights = torch.zeros_like(mat.onehot)
    if a:
        weights = weights.index_copy(1, torch.as_tensor(perm), mat.onehot)
    designed = torch.cat([
        (d * m0)[:, None],
        (d * e / (2 * (1 + nu)))[:, None],  # Lame mu(E)
        (d * e * nu / ((1 + nu) * (1 - 2 * nu)))[:, None],  # Lame lambda(E)
        d[:, None] * weights,
    ], dim=1)
    rows = design_rows(episode, recipe)
    sim_rows = torch.as_tensor(np.flatnonzero(rows >= 0))
    src = torch.as_tensor(rows[rows >= 0])
    return torch.as_tensor(const, dtype=designed.dtype).index_copy(0, sim_rows, designed.index_select(0, src))

class TaskSimulator:
    """The recipe's task as a baseline simulator: build, roll out with the design's material, score."""

    def __init__(self, recipe: Recipe, arch: str = "auto"):
        if not has_material_gradients():
            raise DiffusebotError("this simulator build has no per-particle material gradients "
                                  "(Episode.run(material=...)); baselines cannot co-optimise designs with it")
        self.recipe, self.arch = recipe, arch
        self.task = get_task(recipe.task)
        self.worst_score = worst_score(recipe.task)

    def __call__(self, robot: Robot, mat: Materialized, controller: Controller | None, grad: bool) -> Outcome:
        try:
            episode = self.task.build(robot_spec(robot), self.recipe, arch=self.arch)
        except DiffusebotError as exc:
            return Outcome(self.worst_score, failure=str(exc))
        with torch.set_grad_enabled(grad):
            material = material_tensor(episode, self.recipe, mat) if grad else None
            traj = episode.run(controller=controller, material=material)
            if traj.failed:
                return Outcome(self.worst_score, failure=traj.failure)
            loss = self.task.loss(traj, episode)
            score = float(self.task.metric(traj, episode))
        if not np.isfinite(score) or not torch.isfinite(loss):
            return Outcome(self.worst_score, failure="non-finite score or loss")
        return Outcome(score, loss)
