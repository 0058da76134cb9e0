"""benchmarks/baseline_freedoms.py reruns Table 2 attempts with some freedoms held at their start."""

import numpy as np
import pytest
import torch

from diffusebot_cli.design.baselines.run import run_baseline
from diffusebot_cli.recipes import load_recipe
from tests.design.baselines.test_representations import TINY
from tests.design.baselines.test_run import StandIn

from .conftest import load_benchmark

baseline_freedoms = load_benchmark("baseline_freedoms")


@pytest.fixture(scope="module")
def recipe():
    return load_recipe("crawling", overrides=TINY + ["baseline.steps=3"])


@pytest.mark.parametrize("method", baseline_freedoms.METHODS)
def test_holding_nothing_is_the_table_2_attempt_and_start_its_step_0(method, recipe):
    for seed in (0, 5):
        attempt = run_baseline(method, recipe, seed=seed, inits=1, simulator=StandIn())
        assert baseline_freedoms.held_score(method, recipe, StandIn(), seed, "all").score == attempt.score
        start = baseline_freedoms.held_score(method, recipe, StandIn(), seed, "start").score
        assert start == pytest.approx(float(attempt.history["score"][0]), abs=1e-6)
        assert start != pytest.approx(attempt.score, abs=1e-6)


@pytest.mark.parametrize("method", baseline_freedoms.METHODS)
def test_held_channels_stay_at_their_start_and_the_others_move(method, recipe):
    for channels, moving in ((slice(1, None), slice(0, 1)), (slice(0, 1), slice(1, 2))):
        with baseline_freedoms.holding(channels) as built:
            run_baseline(method, recipe, seed=3, inits=1, simulator=StandIn())
        (rep, start), = built
        with torch.no_grad():
            logits = rep.logits()
        assert torch.equal(logits[:, channels], start[:, channels])
        assert not torch.equal(logits[:, moving], start[:, moving])  # the stand-in's loss reaches both
        if method in ("particle", "voxel"):  # per-channel maps: the held parameters never moved
            assert rep.raw.grad is None or not rep.raw.grad[:, channels].any()
    with baseline_freedoms.holding(slice(1, None)) as built:
        pass
    assert built == []  # the builder is restored on leaving
    run_baseline(method, recipe, seed=3, inits=1, simulator=StandIn())
    assert built == []


def test_the_shape_arm_holds_the_controller_and_shape_control_moves_it(recipe):
    for arm, held in (("shape", True), ("shape_control", False)):
        sim = StandIn()
        baseline_freedoms.held_score("voxel", recipe, sim, 2, arm)
        first, last = sim.controllers[0], sim.controllers[-1]
        same = all(np.array_equal(first[k], last[k]) for k in first)
        assert same == held, arm

