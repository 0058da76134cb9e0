"""The design loops' view of the simulator on a real (short) crawling episode."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest
import torch
import trimesh

from diffusebot_cli.design.objective import TaskObjective, evaluator_factory
from diffusebot_cli.recipes import load_recipe
from diffusebot_cli.robotize.gradmap import solid_from_sample
from diffusebot_cli.robotize.points import robotize_points

from ..conftest import REPO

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


def test_fill_gradient_matches_rebuilt_robots():
    # float64 needs its own process (Taichi picks its float type once): tests/design/f64_fill_check.py
    env = dict(os.environ, PYTHONPATH=str(REPO))
    proc = subprocess.run([sys.executable, "-m", "tests.design.f64_fill_check"], cwd=REPO, env=env,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    for task, (predicted, finite) in json.loads(proc.stdout.strip().splitlines()[-1]).items():
        assert predicted != 0, task
        assert finite == pytest.approx(predicted, rel=0.02, abs=1e-9), task
