"""benchmarks/baseline_start.py scores the very design each Table 2 attempt starts from."""

import pytest

from diffusebot_cli.design.baselines.run import run_baseline
from diffusebot_cli.recipes import load_recipe
from tests.design.baselines.test_representations import TINY
from tests.design.baselines.test_run import StandIn

from .conftest import load_benchmark

baseline_start = load_benchmark("baseline_start")


@pytest.mark.parametrize("method", ["particle", "cppn"])
def test_the_start_is_step_0_of_the_table_2_attempt_of_the_same_seed(method):
    recipe = load_recipe("crawling", overrides=TINY + ["baseline.steps=2"])
    for seed in (0, 7):
        attempt = run_baseline(method, recipe, seed=seed, inits=1, simulator=StandIn())
        start = baseline_start.start_score(method, recipe, StandIn(), seed)
        assert start.score == pytest.approx(float(attempt.history["score"][0]), abs=1e-6)
        assert start.score != pytest.approx(attempt.score, abs=1e-6)  # the attempt's steps moved it
