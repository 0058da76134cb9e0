"""The design loops' view of the simulator on a real (short) crawling episode."""

import numpy as np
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
