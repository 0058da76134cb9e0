"""The design loops' view of the simulator on a real (short) crawling episode."""

import copy

import numpy as np
import pytest
import torch
import trimesh

from diffusebot_cli.design.objective import TaskObjective, evaluator_factory
from diffusebot_cli.recipes import load_recipe
from diffusebot_cli.robotize.gradmap import solid_from_sample
from diffusebot_cli.robotize.points import robotize_points

SHORT = ["sim.frames=4"]


def box_cloud():
    return trimesh.creation.box(extents=(1.0, 0.5, 1.0)).sample(1024, seed=0)


def test_evaluator_scores_a_sample_and_fails_softly():
    recipe = load_recipe("crawling", "quick", SHORT)
    evaluator = evaluator_factory(recipe)()
    result = evaluator(box_cloud())
    assert not result.failed and np.isfinite(result.score) and result.score >= 0
    assert result.loss == -result.score  # crawling's loss is minus the distance travelled


def test_objective_gradient_reaches_the_sample_and_the_controller():
    recipe = load_recipe("crawling", "quick", SHORT)
    objective = TaskObjective(recipe, arch="cpu")
    cloud = box_cloud()
    robot = robotize_points(cloud, recipe)
    x0_hat = torch.tensor(cloud, dtype=torch.float32, requires_grad=True)
    loss, score = objective(robot, solid_from_sample(x0_hat, robot))
    loss.backward()
    assert np.isfinite(score)
    assert torch.isfinite(x0_hat.grad).all() and x0_hat.grad.abs().sum() > 0
    grads = [p.grad for p in objective.controller_parameters()]
    assert grads and all(g is not None and torch.isfinite(g).all() for g in grads)
    assert any(g.abs().sum() > 0 for g in grads)


def fill_loss_and_gradient(task, direction_seed=0, frames=6):
    """The loss gradient w.r.t. the particles' fill along a random direction, and the central finite
    difference of the loss of robots rebuilt with the moved fill (placement recomputed), float64."""
    recipe = load_recipe(task, "quick", [f"sim.frames={frames}", "sim.dtype=float64"])
    objective = TaskObjective(recipe, arch="cpu")
    robot = robotize_points(box_cloud(), recipe)
    fill = torch.tensor(robot.fill, dtype=torch.float64, requires_grad=True)
    loss, _ = objective(robot, torch.as_tensor(robot.positions, dtype=torch.float64), fill)
    loss.backward()
    rng = np.random.default_rng(direction_seed)
    part = (robot.fill > 0.05) & (robot.fill < 0.95)
    direction = np.where(part, rng.standard_normal(len(robot.fill)), 0.0)
    h = 1e-5

    def at(step):
        moved = copy.copy(robot)
        moved.fill = (robot.fill.astype(np.float64) + step * direction).astype(np.float64)
        episode, traj = objective.rollout(moved)
        return float(objective.task.loss(traj, episode).detach())

    return float(fill.grad.numpy() @ direction), (at(h) - at(-h)) / (2 * h)


@pytest.mark.parametrize("task", ["crawling", "landing"])
def test_fill_gradient_matches_rebuilt_robots(task):
    # the fill changes the particles' mass, moduli and muscle and, through the solid's bounds, where
    # the task places the robot: without the placement term crawling's gradient had the wrong sign
    predicted, finite = fill_loss_and_gradient(task)
    assert predicted != 0
    assert finite == pytest.approx(predicted, rel=0.02, abs=1e-9)
