"""The co-optimisation driver with a stand-in simulator: budget, updates, the final design of the
best initialisation, failures, and the design artifact it writes."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from diffusebot_cli.artifacts import read_artifact
from diffusebot_cli.design.baselines.run import Outcome, run_baseline
from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.recipes import load_recipe
from diffusebot_cli.runs.baseline import write_baseline
from tests.design.baselines.test_representations import TINY


class StandIn:
    """Score: mean x of the kept particles plus the controller's first actuation; loss its negative."""

    worst_score = -1.0

    sign = -1.0  # the loss is -score: the optimisation raises the score

    def __init__(self, fail_at: int | None = None):
        self.calls, self.grads, self.fail_at = 0, [], fail_at
        self.robots, self.controllers = [], []  # what each call simulated

    def __call__(self, robot, mat, controller, grad):
        self.calls += 1
        self.robots.append(robot)
        self.controllers.append(controller.arrays())
        if self.fail_at is not None and self.calls >= self.fail_at:
            return Outcome(self.worst_score, failure="stand-in blow-up")
        x = torch.as_tensor(robot.positions[:, 0], dtype=mat.density.dtype)
        objective = (mat.density * x).mean() + (mat.stiffness * mat.density).mean() * 1e-6
        objective = objective + controller(0, 0.01).sum() * 1e-2
        with torch.set_grad_enabled(grad):
            loss = self.sign * objective
        self.grads.append(grad)
        return Outcome(float(objective.detach()), loss if grad else loss.detach())


class Falling(StandIn):
    """The loss is +score: every step lowers the score, so step 0 is the best and the last the worst."""

    sign = 1.0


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
    assert res.score == max(res.init_scores) and res.init_steps == [3, 3] and res.failure == ""
    assert res.score == pytest.approx(float(res.history["score"][-1]))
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


def test_reports_the_final_design_not_the_best_step(recipe):
    sim = Falling()
    res = run_baseline("particle", recipe, seed=0, inits=1, simulator=sim)
    scores = res.history["score"]
    assert np.all(np.diff(scores) < 0)  # the stand-in's score fell at every step
    assert res.init_steps == [3] and res.score == pytest.approx(float(scores[-1])) and res.score < scores.max()
    # the design and controller of the last (forward-only) simulation, not of step 0
    np.testing.assert_array_equal(res.robot.positions, sim.robots[-1].positions)
    np.testing.assert_array_equal(res.robot.stiffness, sim.robots[-1].stiffness)
    for name, arr in res.controller.arrays().items():
        np.testing.assert_array_equal(arr, sim.controllers[-1][name])
    assert not np.array_equal(res.controller.arrays()["amplitude"], sim.controllers[0]["amplitude"])


def test_failed_rollout_stops_the_initialisation(recipe):
    sim = StandIn(fail_at=2)
    res = run_baseline("voxel", recipe, seed=0, inits=1, simulator=sim)
    assert sim.calls == 2  # the failure gave no gradient, so nothing further ran
    assert res.init_scores[0] > sim.worst_score  # the first, successful evaluation is kept
    assert res.init_steps == [0] and res.failure == "step 1: stand-in blow-up"
    assert "loss" not in res.history  # a failed step has no loss, and artifacts hold no NaN


def test_failed_final_rollout_falls_back_to_the_last_sound_step(recipe):
    sim = Falling(fail_at=4)  # steps 0-2 simulate, the final forward-only run (step 3) fails
    res = run_baseline("particle", recipe, seed=0, inits=1, simulator=sim)
    assert sim.calls == 4 and res.init_steps == [2] and res.failure == "step 3: stand-in blow-up"
    assert res.score == pytest.approx(float(res.history["score"][2])) and res.history["score"][3] == sim.worst_score
    np.testing.assert_array_equal(res.robot.positions, sim.robots[2].positions)
    for name, arr in res.controller.arrays().items():
        np.testing.assert_array_equal(arr, sim.controllers[2][name])


def test_non_finite_gradient_stops_without_poisoning(recipe):
    class NanGrad(StandIn):
        def __call__(self, robot, mat, controller, grad):
            out = super().__call__(robot, mat, controller, grad)
            return Outcome(out.score, out.loss * torch.tensor(float("nan")) if grad else out.loss)

    sim = NanGrad()
    res = run_baseline("particle", recipe, seed=0, inits=1, simulator=sim)
    assert sim.calls == 1 and np.isfinite(res.score)
    assert res.init_steps == [0] and res.failure == "step 0: non-finite simulator gradient"
    assert np.allclose(res.controller.arrays()["amplitude"], recipe.setup.controller.amplitude)


def test_bad_method_and_inits(recipe):
    with pytest.raises(DiffusebotError, match="^method: unknown baseline"):
        run_baseline("mesh", recipe, seed=0, simulator=StandIn())
    with pytest.raises(DiffusebotError, match="^inits must be at least 1"):
        run_baseline("particle", recipe, seed=0, inits=0, simulator=StandIn())


def test_written_design_round_trips(recipe, tmp_path):
    res = run_baseline("diffaqua", recipe, seed=0, inits=2, simulator=StandIn())
    path = write_baseline(tmp_path / "design.h5", res, recipe, seed=0)
    art = read_artifact(path, "design")
    assert art.attrs["method"] == "diffaqua" and art.attrs["controller_kind"] == "sine"
    assert art.attrs["score"] == pytest.approx(res.score)
    assert list(art.attrs["init_scores"]) == pytest.approx(res.init_scores)
    assert list(art.attrs["init_steps"]) == res.init_steps == [3, 3] and art.attrs["failure"] == ""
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
