"""Diffusion as co-design: seeded equivalence at kappa = gamma = 0, a Langevin step that lowers a
stand-in loss through the whole gradient chain, and bad settings refused by name."""

import math

import numpy as np
import pytest
import torch
import trimesh

from diffusebot_cli.design.codesign import _DesignStepper, codesign_times, run_codesign
from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.prior.sampler import sample
from diffusebot_cli.prior.schedule import Schedule
from diffusebot_cli.recipes import load_recipe
from diffusebot_cli.robotize.points import robotize_points

from .test_embed_opt import tiny_prior


class FlatnessObjective:
    """Stand-in loss var(y) / var(x) of the solid particles: lower is a flatter, wider robot."""

    worst_score = -math.inf

    def __init__(self):
        self.calls = 0

    def controller_parameters(self):
        return []

    def reset_controller(self):
        pass

    def __call__(self, robot, solid, fill=None):
        self.calls += 1
        loss = solid[:, 1].var() / solid[:, 0].var()
        return loss, -float(loss.detach())


def test_kappa_gamma_zero_equals_plain_sampler():
    model = tiny_prior()
    recipe = load_recipe("crawling", "quick", ["codesign.kappa=0", "codesign.gamma=0", "prior.steps=8"])
    cond = torch.randn(8, generator=torch.Generator().manual_seed(1))
    objective = FlatnessObjective()
    result = run_codesign(recipe, model, cond, objective, robotize=None, seed=11)
    plain = sample(model, cond, n=1, steps=8, method=recipe.prior.sampler, guidance=recipe.prior.guidance_scale,
                   precision=recipe.prior.precision,
                   generator=torch.Generator().manual_seed(11))
    np.testing.assert_array_equal(result.x0, plain.x0[0].numpy())
    assert objective.calls == 0 and result.simulations == 0


def test_one_langevin_step_lowers_the_loss_through_the_whole_chain():
    recipe = load_recipe("crawling", "quick", ["robotize.sap_iterations=20", "codesign.gradient_map=kernel",
                                              "codesign.kappa=1e4", "codesign.sigma_scale=1.0"])
    box = trimesh.creation.box(extents=(0.6, 0.6, 0.6))
    x0 = torch.tensor(box.sample(512, seed=0), dtype=torch.float32)

    def robotize(points):
        return robotize_points(points, recipe)

    objective = FlatnessObjective()
    stepper = _DesignStepper(recipe.codesign, objective, robotize, alpha=20.0, noise=torch.Generator().manual_seed(0))
    schedule = Schedule.cosine()
    t = 300
    abar, beta = float(schedule.alpha_bar[t]), float(schedule.betas[t])
    eps = torch.randn(x0.shape, generator=torch.Generator().manual_seed(2))
    x_t = math.sqrt(abar) * x0 + math.sqrt(1 - abar) * eps
    loss0, _, g0 = stepper.loss_and_grad(x0)
    assert torch.isfinite(g0).all() and g0.abs().sum() > 0
    new_x_t, _, _ = stepper.langevin(x_t, eps, abar, beta, g0 / math.sqrt(abar))
    new_x0 = (new_x_t - math.sqrt(1 - abar) * eps) / math.sqrt(abar)  # Eq. 4 with the same (oracle) eps
    loss1, _, _ = stepper.loss_and_grad(new_x0)
    assert loss1 < loss0 - 0.01, (loss0, loss1)


def test_codesign_times_follow_table_4():
    recipe = load_recipe("crawling", "paper")
    assert codesign_times(recipe.codesign) == [400, 350, 300, 250, 200, 150, 100, 50, 0]
    assert len(codesign_times(load_recipe("landing", "paper").codesign)) == 7


@pytest.mark.parametrize("override, message", [
    ("codesign.kappa=-1", "kappa and codesign.gamma must not be negative"),
])
def test_bad_settings_are_refused(override, message):
    recipe = load_recipe("crawling", "quick", [override])
    with pytest.raises(DiffusebotError, match=message):
        run_codesign(recipe, tiny_prior(), None, FlatnessObjective(), robotize=None, seed=0)


def test_langevin_score_term_samples_the_denoisers_distribution():
    # Eq. 6 with the physics term off is Langevin dynamics on the denoiser's score: on the Gaussian
    # stand-in prior (x0 ~ N(mu, s^2)) x_t must settle at N(sqrt(abar) mu, abar s^2 + 1 - abar);
    # a score with the wrong sign drives it away instead
    from .standin import GaussianPrior

    prior = GaussianPrior(n_ctx=256, s=0.3)
    cfg = load_recipe("crawling", "quick", ["codesign.kappa=0", "codesign.sigma_scale=1.0"]).codesign
    stepper = _DesignStepper(cfg, FlatnessObjective(), robotize=None, alpha=20.0,
                             noise=torch.Generator().manual_seed(0))
    t, mu = 300, 0.5
    abar = float(Schedule.cosine().alpha_bar[t])
    cond = torch.tensor([[mu] + [0.0] * 7])
    x = torch.full((1, 256, 3), 3.0)
    for _ in range(400):
        eps = prior(x, torch.tensor([float(t)]), cond)
        new, _, _ = stepper.langevin(x[0], eps[0], abar, 0.05, torch.zeros_like(x[0]))
        x = new.unsqueeze(0)
    want_mean, want_var = math.sqrt(abar) * mu, abar * 0.3**2 + 1 - abar
    assert abs(float(x[0, :, 0].mean()) - want_mean) < 0.1
    assert abs(float(x[0, :, 1:].var()) / want_var - 1) < 0.2


def points_robot(points):
    """A robotizer stand-in: the sample's own points are the solid (no meshing), normalised as
    robotizing normalises a sample, so the gradient chain is the real one."""
    from diffusebot_cli.robotize.primitives import fit_to_workspace
    from diffusebot_cli.robotize.robot import Robot

    workspace = np.array([0.08, 0.08, 0.08])
    center, scale = fit_to_workspace(points, workspace)
    n = len(points)
    return Robot("crawling", ((points - center) * scale).astype(np.float32), np.zeros(n, np.int32),
                 np.tile(np.float32([0, 1, 0]), (n, 1)), np.ones(n, np.float32), workspace,
                 source_points=points, normalisation_center=center, normalisation_scale=scale,
                 core_mask=np.ones(n, bool))


def test_codesign_end_to_end_lowers_the_loss_against_the_same_seeds_without_it():
    # Algorithm 2 through run_codesign on the Gaussian stand-in prior and a stand-in loss (var y /
    # var x: flatter is better): with kappa > 0 every seed's final design must be flatter than the
    # same seed's plain sample (a sign flipped at the sampler hook fails this)
    from .standin import GaussianPrior

    prior = GaussianPrior(n_ctx=64, s=0.3)
    cond = torch.tensor([0.2] + [0.0] * 7)
    settings = ["prior.steps=32", "prior.guidance_scale=1.0", "codesign.t_max=300", "codesign.delta_t=100",
                "codesign.mcmc_steps=3", "codesign.sigma_scale=1.0", "codesign.gamma=0", "codesign.gradient_map=kernel"]
    losses = {}
    for kappa in (0.0, 1e4):
        recipe = load_recipe("crawling", "quick", settings + [f"codesign.kappa={kappa}"])
        losses[kappa] = []
        for seed in range(4):
            x0 = run_codesign(recipe, prior, cond, FlatnessObjective(), points_robot, seed=seed).x0
            losses[kappa].append(float(np.var(x0[:, 1]) / np.var(x0[:, 0])))
    gain = np.array(losses[0.0]) - np.array(losses[1e4])
    assert (gain > 0).all(), losses


def test_eq7_moves_every_controller_parameter_by_gamma_of_its_scale():
    """Adam's first step is lr per element: with lr = gamma x RMS each tensor moves by gamma of its
    own scale, the 30 Hz frequencies as much as the 0.3 amplitude (one lr for all moved the
    frequencies by 0.03% and the amplitude by 3%)."""
    from diffusebot_cli.design.codesign import controller_optimizer
    from diffusebot_cli.sim.controllers import SineController

    ctrl = SineController(frequency=30.0, amplitude=np.full((1, 4), 0.3), phase=np.array([[1.57, 4.71, 0.0, 3.14]]))
    params = list(ctrl.parameters())
    before = [p.detach().clone() for p in params]
    opt = controller_optimizer(params, 0.01)
    sum((p * torch.linspace(1, 2, p.numel()).reshape(p.shape)).sum() for p in params).backward()
    opt.step()
    for p, b in zip(params, before):
        rel = float((p.detach() - b).norm() / b.norm())
        assert rel == pytest.approx(0.01, rel=0.02), (p.shape, rel)
