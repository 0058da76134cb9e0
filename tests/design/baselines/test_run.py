"""The co-optimisation driver with a stand-in simulator: budget, updates, best of initialisations,
failures, and the design artifact it writes."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from diffusebot_cli.artifacts import read_artifact
from diffusebot_cli.design.baselines.run import Outcome, run_baseline, write_baseline
from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.recipes import load_recipe
from tests.design.baselines.test_representations import TINY


class StandIn:
    """Score: mean x of the kept particles plus the controller's first actuation; loss its negative."""

    worst_score = -1.0

    def __init__(self, fail_at: int | None = None):
        self.calls, self.grads, self.fail_at = 0, [], fail_at

    def __call__(self, robot, mat, controller, grad):
        self.calls += 1
        if self.fail_at is not None and self.calls >= self.fail_at:
            return Outcome(self.worst_score, failure="stand-in blow-up")
        x = torch.as_tensor(robot.positions[:, 0], dtype=mat.density.dtype)
        objective = (mat.density * x).mean() + (mat.stiffness * mat.density).mean() * 1e-6
        objective = objective + controller(0, 0.01).sum() * 1e-2
        with torch.set_grad_enabled(grad):
            loss = -objective
        self.grads.append(grad)
        return Outcome(float(objective.detach()), loss if grad else loss.detach())


@pytest.fixture(scope="module")
def recipe():
    return load_recipe("crawling", overrides=TINY + ["baseline.steps=3"])


@pytest.mark.parametrize("method", ["particle", "cppn"])
def test_budget_updates_and_history(method, recipe):
    sim = StandIn()
    calls = []
    res = run_baseline(method, recipe, seed=0, inits=2, simulator=sim, progress=lambda i, s, sc: calls.append((i, s)))
    # 3 gradient steps and one forward-only evaluation of the final design, per initialisation
    assert sim.calls == 8 and sim.grads == [True, True, True, False] * 2
    assert calls == [(i, s) for i in range(2) for s in range(4)]
    assert res.steps == 3 and len(res.init_scores) == 2
    assert res.score == max(res.init_scores)
    assert res.score == pytest.approx(float(res.history["score"].max()))
    assert res.history["t"].tolist() == [0, 1, 2, 3] and np.isfinite(res.history["loss"]).all()
    # the controller was trained (Eq. 7 with gamma): it left the prescribed sines
    assert res.controller is not None
    assert not np.allclose(res.controller.arrays()["amplitude"], recipe.setup.controller.amplitude)


def test_scores_change_with_the_design(recipe):
    res = run_baseline("particle", recipe, seed=0, inits=1, simulator=StandIn())
    assert len(set(np.round(res.history["score"], 12))) > 1


def test_seed_reproducible_and_inits_differ(recipe):
    a = run_baseline("implicit", recipe, seed=5, inits=2, simulator=StandIn())
    b = run_baseline("implicit", recipe, seed=5, inits=2, simulator=StandIn())
    assert a.init_scores == b.init_scores
    assert a.init_scores[0] != a.init_scores[1]


def test_failed_rollout_stops_the_initialisation(recipe):
    sim = StandIn(fail_at=2)
    res = run_baseline("voxel", recipe, seed=0, inits=1, simulator=sim)
    assert sim.calls == 2  # the failure gave no gradient, so nothing further ran
    assert res.init_scores[0] > sim.worst_score  # the first, successful evaluation is kept
    assert "loss" not in res.history  # a failed step has no loss, and artifacts hold no NaN


def test_non_finite_gradient_stops_without_poisoning(recipe):
    class NanGrad(StandIn):
        def __call__(self, robot, mat, controller, grad):
            out = super().__call__(robot, mat, controller, grad)
            return Outcome(out.score, out.loss * torch.tensor(float("nan")) if grad else out.loss)

    sim = NanGrad()
    res = run_baseline("particle", recipe, seed=0, inits=1, simulator=sim)
    assert sim.calls == 1 and np.isfinite(res.score)
    assert np.allclose(res.controller.arrays()["amplitude"], recipe.setup.controller.amplitude)


def test_bad_method_and_inits(recipe):
    with pytest.raises(DiffusebotError, match="--method"):
        run_baseline("mesh", recipe, seed=0, simulator=StandIn())
    with pytest.raises(DiffusebotError, match="--inits"):
        run_baseline("particle", recipe, seed=0, inits=0, simulator=StandIn())


def test_written_design_round_trips(recipe, tmp_path):
    res = run_baseline("diffaqua", recipe, seed=0, inits=2, simulator=StandIn())
    path = write_baseline(tmp_path / "design.h5", res, recipe, seed=0)
    art = read_artifact(path, "design")
    assert art.attrs["method"] == "diffaqua" and art.attrs["controller_kind"] == "sine"
    assert art.attrs["score"] == pytest.approx(res.score)
    assert list(art.attrs["init_scores"]) == pytest.approx(res.init_scores)
    np.testing.assert_array_equal(art.data["positions"], res.robot.positions)
    for name, arr in res.controller.arrays().items():
        np.testing.assert_allclose(art.data[f"controller/{name}"], arr)


def test_passive_task_has_no_controller_and_no_groups():
    recipe = load_recipe("balancing", overrides=TINY + ["baseline.steps=1"])

    class Passive(StandIn):
        def __call__(self, robot, mat, controller, grad):
            assert controller is None and mat.onehot.shape[1] == 0 and (robot.actuator == -1).all()
            loss = -(mat.density * mat.stiffness).mean() * 1e-6
            return Outcome(float(-loss.detach()), loss if grad else loss.detach())

    res = run_baseline("implicit", recipe, seed=0, inits=1, simulator=Passive())
    assert res.controller is None and res.history["score"].shape == (2,)
