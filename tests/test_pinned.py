"""Pinned numbers (diffusers-style): a seeded sample, one robotize, a short rollout's score and design
gradient, one Eq. 5 loss and gradient, one Langevin step. A change of behaviour anywhere in the
chain changes one of them; a refactor must leave them as they are. Update a value only with a
change that means to alter it, and say so in its commit."""

from pathlib import Path

import numpy as np
import pytest
import torch
import trimesh
from scipy.spatial import cKDTree

from diffusebot_cli.design.codesign import _DesignStepper, run_codesign
from diffusebot_cli.design.objective import TaskObjective
from diffusebot_cli.prior.sampler import sample
from diffusebot_cli.prior.train import denoising_loss
from diffusebot_cli.prior.weights import load_prior
from diffusebot_cli.recipes import load_recipe
from diffusebot_cli.robotize.gradmap import fill_from_sample, solid_from_sample
from diffusebot_cli.robotize.points import robotize_points
from diffusebot_cli.robotize.primitives import primitive_mesh


@pytest.fixture(scope="module")
def prior():
    return load_prior(None)[0]


# noisy_sample(primitive_mesh("quadruped", [1, 1, 1]), seed=0), frozen as made with manifold3d 3.5.5: the same
# union triangulated otherwise (4.0 merges a vertex) moves every surface sample, so the chain starts from the file
QUADRUPED_SAMPLE = Path(__file__).parent / "data" / "quadruped_noisy_sample.npy"


@pytest.fixture(scope="module")
def quadruped():
    recipe = load_recipe("crawling", "quick", ["sim.frames=5"])
    points = np.load(QUADRUPED_SAMPLE)
    return recipe, points, robotize_points(points, recipe)


def test_the_frozen_sample_lies_on_the_quadruped_made_today():
    # the file must stay a sample of the shape the generator makes, however it is triangulated: 90% of its
    # points within 0.04 of today's surface (0.026 measured; a box's sample 0.125, a sphere's 0.169)
    mesh = primitive_mesh("quadruped", [1.0, 1.0, 1.0])
    surface = trimesh.sample.sample_surface(mesh, 20000, seed=1)[0]
    distance = cKDTree(surface).query(np.load(QUADRUPED_SAMPLE))[0]
    assert np.quantile(distance, 0.9) < 0.04


def test_seeded_sample(prior):
    x0 = sample(prior, torch.zeros(384), n=1, steps=8, precision="fp32", generator=torch.Generator().manual_seed(0),
                n_points=64).x0
    assert float(x0.sum()) == pytest.approx(9.888200, rel=1e-4)
    assert float(x0.abs().mean()) == pytest.approx(0.3568403, rel=1e-4)
    np.testing.assert_allclose(x0[0, 0].numpy(), [-0.0746329, 0.0472727, 0.2596942], rtol=1e-3, atol=1e-5)


def test_robotize(quadruped):
    _, _, robot = quadruped
    assert len(robot.positions) == 3112
    assert float(robot.fill.sum()) == pytest.approx(2576.587, rel=1e-5)
    np.testing.assert_allclose(robot.positions.astype(np.float64).mean(0), [1.462e-4, 7.0292e-3, 6.748e-5], rtol=1e-3, atol=1e-7)
    assert np.bincount(robot.actuator).tolist() == [768, 787, 788, 769]


def test_rollout_score_and_design_gradient(quadruped):
    recipe, points, robot = quadruped
    objective = TaskObjective(recipe, arch="cpu")
    x = torch.tensor(points, dtype=torch.float32, requires_grad=True)
    loss, score = objective(robot, solid_from_sample(x, robot), fill_from_sample(x, robot))
    loss.backward()
    assert score == pytest.approx(4.51312e-05, rel=1e-3)
    assert float(x.grad.abs().sum()) == pytest.approx(0.0335146, rel=1e-3)


def test_eq5_loss_and_gradient(prior, quadruped):
    _, points, _ = quadruped
    c = torch.zeros(384, requires_grad=True)
    batch = torch.from_numpy(points[:64].astype(np.float32))[None].repeat(2, 1, 1)
    noise = torch.randn(batch.shape, generator=torch.Generator().manual_seed(0))
    loss = denoising_loss(prior, batch, c.expand(2, -1) + 0.1, torch.tensor([100, 400]), noise)
    loss.backward()
    assert float(loss.detach()) == pytest.approx(0.4980949, rel=1e-4)
    assert float(c.grad.norm()) == pytest.approx(0.2300199, rel=1e-3)


def test_langevin_step(quadruped):
    recipe, _, _ = quadruped
    # the step's settings pinned here, not read from the recipe (whose co-design defaults are measured choices)
    pinned = ["codesign.sigma_scale=0.1", "codesign.kappa=1e4", "codesign.renorm_scale=10"]
    cfg = load_recipe("crawling", "quick", pinned).codesign
    stepper = _DesignStepper(cfg, TaskObjective(recipe, arch="cpu"), None, 20.0,
                             torch.Generator().manual_seed(0))
    x_t, eps, grad = (torch.randn(64, 3, generator=torch.Generator().manual_seed(s)) for s in (1, 2, 3))
    new, score_rms, physics_rms = stepper.langevin(x_t, eps, 0.8, 0.01, grad)
    assert float(new.sum()) == pytest.approx(3.610441, rel=1e-4)
    assert score_rms == pytest.approx(2.131044, rel=1e-5)
    assert physics_rms == pytest.approx(9.530318, rel=1e-5)


def test_codesign_run_on_stand_ins():
    # Algorithm 2 end to end (in-diffusion and post-hoc) on the Gaussian stand-in prior and loss
    from .design.standin import GaussianPrior
    from .design.test_codesign import FlatnessObjective, points_robot

    recipe = load_recipe("crawling", "quick", ["prior.steps=32", "prior.guidance_scale=1.0", "codesign.kappa=1e4",
                                               "codesign.delta_t=100", "codesign.mcmc_steps=2", "codesign.sigma_scale=1.0",
                                               "codesign.t_max=400", "codesign.t_min=0", "codesign.gradient_map=kernel"])
    prior, cond = GaussianPrior(n_ctx=64, s=0.3), torch.tensor([0.2] + [0.0] * 7)
    inside = run_codesign(recipe, prior, cond, FlatnessObjective(), points_robot, seed=5)
    assert float(inside.x0.sum()) == pytest.approx(12.257599, rel=1e-5)
    np.testing.assert_allclose([h.physics_term for h in inside.history], [9.557107, 10.50547, 10.753428, 6.952509, 0.267096],
                               rtol=1e-5)
    post_hoc = run_codesign(recipe, prior, cond, FlatnessObjective(), points_robot, seed=5, post_hoc=True)
    assert float(post_hoc.x0.sum()) == pytest.approx(16.814857, rel=1e-5)
