"""The baselines' bridge to the simulator: the material tensor equals what the task simulates
(placement, relabelled groups, a mirrored finger) and carries the design's gradient; slow: one
real co-optimisation step per representation gives finite, nonzero design gradients."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from diffusebot_cli.design.baselines.run import (
    METHODS,
    build_representation,
    design_robot,
    materialize,
    workspace_lattice,
)
from diffusebot_cli.design.baselines.simulate import (
    TaskSimulator,
    group_permutation,
    has_material_gradients,
    material_tensor,
)
from diffusebot_cli.design.objective import robot_spec
from diffusebot_cli.recipes import load_recipe
from diffusebot_cli.sim.controllers import prescribed_controller
from diffusebot_cli.sim.tasks import get_task


def test_group_permutation():
    design = np.array([0, 0, 1, 2, 2, 1])
    sim = np.array([2, 2, 0, 1, 1, 0])
    assert group_permutation(design, sim, 3).tolist() == [2, 0, 1]
    # a group with no particle gets the channel nobody uses
    assert group_permutation(np.array([0, 2]), np.array([1, 0]), 3).tolist() == [1, 2, 0]


@pytest.mark.parametrize("task", ["crawling", "gripping", "balancing"])
def test_material_matches_the_simulated_robot(task):
    recipe = load_recipe(task, overrides=["baseline.diffaqua_points=64"])
    lattice = workspace_lattice(recipe)
    rep = build_representation("voxel", recipe, lattice, torch.Generator().manual_seed(2))
    mat = materialize(rep(), recipe.baseline.threshold)
    robot = design_robot(recipe, lattice, mat)
    episode = get_task(task).build(robot_spec(robot), recipe, arch="cpu")
    material = material_tensor(episode, recipe, mat)
    p = episode.sim.particles
    a = mat.onehot.shape[1]
    assert material.shape == (p.n, 3 + a)
    m = material.detach().numpy()
    np.testing.assert_allclose(m[:, 0], p.mass, rtol=1e-12)
    np.testing.assert_allclose(m[:, 1], p.mu, rtol=1e-6)
    np.testing.assert_allclose(m[:, 2], p.lam, rtol=1e-6)
    onehot = np.zeros((p.n, a))
    on = p.actuator >= 0
    onehot[np.flatnonzero(on), p.actuator[on]] = 1.0
    np.testing.assert_array_equal(m[:, 3:], onehot)
    material[:, 0].sum().backward()  # every designed copy (gripping: both fingers) reaches the design
    copies = 2 if task == "gripping" else 1
    g = next(rep.parameters()).grad
    assert g is not None and torch.isfinite(g).all() and g.abs().sum() > 0
    assert copies * len(robot.positions) <= p.n


needs_material = pytest.mark.skipif(not has_material_gradients(), reason="simulator without material gradients")


@pytest.mark.slow
@needs_material
@pytest.mark.parametrize("method", METHODS)
def test_one_real_step_gives_design_gradients(method):
    recipe = load_recipe("crawling", overrides=["sim.frames=3", "baseline.diffaqua_points=128"])
    lattice = workspace_lattice(recipe)
    rep = build_representation(method, recipe, lattice, torch.Generator().manual_seed(0))
    mat = materialize(rep(), recipe.baseline.threshold)
    controller = prescribed_controller(recipe.setup, 4, recipe.sim.frames)
    out = TaskSimulator(recipe, arch="cpu")(design_robot(recipe, lattice, mat), mat, controller, grad=True)
    assert out.loss is not None, out.failure
    out.loss.backward()
    flat = torch.cat([p.grad.reshape(-1) for p in rep.parameters() if p.grad is not None])
    assert torch.isfinite(flat).all() and flat.abs().max() > 0
    assert controller.amplitude.grad is not None and controller.amplitude.grad.abs().sum() > 0
