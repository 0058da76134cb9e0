"""The Gaussian-kernel gradient map from solid particles back to x0_hat."""

import copy

import numpy as np
import pytest
import torch

from diffusebot_cli.recipes import load_recipe
from diffusebot_cli.robotize.gradmap import GaussianKernelMap, fill_from_sample, recomputed_fill, solid_from_sample
from diffusebot_cli.robotize.points import robotize_points
from diffusebot_cli.robotize.primitives import primitive_mesh
from diffusebot_cli.robotize.synthetic import noisy_sample


def test_kernel_weights_match_the_formula_by_hand():
    v = torch.tensor([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 2.0, 0.0]], dtype=torch.float64, requires_grad=True)
    u = torch.tensor([[0.5, 0.0, 0.0]], dtype=torch.float64)
    out = GaussianKernelMap.apply(v, u, 20.0, 1.0)
    assert torch.equal(out, u)
    out[0, 1].backward()
    e = np.exp(-20 * np.array([0.25, 0.25, 0.25 + 4.0]))
    assert torch.allclose(v.grad[:, 1], torch.tensor(e / e.sum()))
    assert torch.all(v.grad[:, [0, 2]] == 0)


@pytest.fixture(scope="module")
def crawler():
    recipe = load_recipe("crawling", overrides=["robotize.sap_iterations=5"])
    points = noisy_sample(primitive_mesh("quadruped", [1.0, 1.0, 1.0]), seed=0)
    return points, robotize_points(points, recipe)


def test_sum_of_solid_x_spreads_positive_gradient_that_sums_to_n(crawler):
    points, robot = crawler
    fixed = copy.copy(robot)
    fixed.core_mask = None  # the kernel map alone: normalisation held constant
    x0 = torch.tensor(points, dtype=torch.float64, requires_grad=True)
    scale = fixed.normalisation_scale
    # undo the workspace normalisation so the loss is on the source-frame solid
    solid_src = solid_from_sample(x0, fixed) / scale
    solid_src[:, 0].sum().backward()
    gx = x0.grad[:, 0]
    assert torch.all(gx > 0)
    assert gx.sum().item() == pytest.approx(len(robot.positions), rel=1e-9)
    assert torch.all(x0.grad[:, 1:] == 0)


def test_solid_from_sample_returns_the_robot_and_chains_the_normalisation(crawler):
    # robotizing re-centres every sample into the workspace, so moving x0_hat as a whole leaves the
    # robot unchanged: the chain must give a translation no gradient (treated as a constant, the
    # normalisation let 16-28% of |g|^2 on balancing be a translation). The kernel map's rows sum
    # to one, so this holds exactly; it is not scale-equivariant, so uniform scaling is not checked.
    points, robot = crawler
    x0 = torch.tensor(points, dtype=torch.float64, requires_grad=True)
    solid = solid_from_sample(x0, robot, alpha=20.0)
    assert torch.allclose(solid, torch.tensor(robot.positions, dtype=torch.float64), atol=1e-6)
    w = torch.randn(solid.shape, generator=torch.Generator().manual_seed(0), dtype=torch.float64)
    (solid * w).sum().backward()
    g = x0.grad
    assert g.abs().sum() > 0
    np.testing.assert_allclose(g.sum(0).numpy(), 0.0, atol=1e-9 * float(g.abs().sum()))
    # a solid particle pulls hardest on the surface points next to it
    u = torch.tensor(robot.positions[:1] / robot.normalisation_scale + robot.normalisation_center)
    x1 = torch.tensor(points, dtype=torch.float64, requires_grad=True)
    GaussianKernelMap.apply(x1, u, 20.0, max(robot.workspace) / robot.normalisation_scale)[:, 2].sum().backward()
    nearest = torch.argmin(((x1.detach() - u) ** 2).sum(1))
    assert torch.argmax(x1.grad[:, 2]) == nearest


# --- the fill map: the derivative of the part-filled particles robotizing builds ---------------


@pytest.fixture(scope="module", params=[0, 5], ids=["dpsr", "sap5"])
def filled(request):
    recipe = load_recipe("crawling", overrides=[f"robotize.sap_iterations={request.param}"])
    points = noisy_sample(primitive_mesh("quadruped", [1.0, 1.0, 1.0]), seed=0)
    return points, robotize_points(points, recipe)


def test_recomputed_fill_is_robotizings_fill(filled):
    points, robot = filled
    fill = recomputed_fill(torch.tensor(points, dtype=torch.float64), robot)
    assert float((fill - torch.from_numpy(robot.fill.astype(np.float64))).abs().max()) < 1e-5
    value = fill_from_sample(torch.tensor(points, dtype=torch.float64), robot)
    assert np.array_equal(value.numpy(), robot.fill.astype(np.float64))


def test_fill_gradient_matches_finite_differences(filled):
    points, robot = filled
    rng = np.random.default_rng(0)
    direction, weights = rng.standard_normal(points.shape), torch.from_numpy(rng.random(len(robot.positions)))
    x0 = torch.tensor(points, dtype=torch.float64, requires_grad=True)
    (weights * fill_from_sample(x0, robot)).sum().backward()
    predicted = float((x0.grad.numpy() * direction).sum())
    h = 1e-6

    def at(x):
        return float((weights * recomputed_fill(torch.tensor(x), robot)).sum())

    finite = (at(points + h * direction) - at(points - h * direction)) / (2 * h)
    assert predicted != 0
    assert finite == pytest.approx(predicted, rel=0.02)


def test_fill_gradient_of_a_translation_is_zero(filled):
    # robotizing re-centres the sample, so a translation of x0_hat leaves every fill unchanged:
    # with the normalisation held constant the translation would carry most of the gradient
    points, robot = filled
    x0 = torch.tensor(points, dtype=torch.float64, requires_grad=True)
    fill_from_sample(x0, robot).sum().backward()
    total = x0.grad.sum(0)
    assert float(total.abs().max()) < 1e-6 * float(x0.grad.abs().sum())
