"""The three evaluation backends return identical results in order; a failing sample is scored, not fatal."""

import os

import numpy as np
import pytest

from diffusebot_cli.runs.evaluate import evaluate_all, idle_worker_threads

from .standin import spread_factory


def items():
    rng = np.random.default_rng(0)
    out = [rng.standard_normal((16, 3)).astype(np.float32) * (i + 1) for i in range(5)]
    out[2][3, 0] = np.nan  # this one "blows up"
    return out


def key(results):
    """Results as comparable tuples (NaN losses of failed samples compare equal)."""
    return [(r.score, r.failed, r.message, None if r.failed else r.loss) for r in results]


def test_in_process_scores_and_failure():
    results = evaluate_all(spread_factory, items())
    assert [r.failed for r in results] == [False, False, True, False, False]
    assert results[2].score == -1.0 and "NaN positions" in results[2].message
    expected = [float(p[:, 0].max() - p[:, 0].min()) for p in items()]
    for i in (0, 1, 3, 4):
        assert results[i].score == pytest.approx(expected[i])


def test_process_pool_matches_in_process():
    assert key(evaluate_all(spread_factory, items(), workers=2)) == key(evaluate_all(spread_factory, items()))


def test_ray_local_matches_in_process():
    ray = pytest.importorskip("ray")
    ray_results = evaluate_all(spread_factory, items(), workers=2, ray_address="local")
    ray.shutdown()
    assert key(ray_results) == key(evaluate_all(spread_factory, items()))


def test_sampling_takes_every_core_only_when_the_evaluations_fan_out():
    assert idle_worker_threads(0, None) is None  # in process: torch keeps its own setting
    assert idle_worker_threads(2, None) == os.cpu_count()
    assert idle_worker_threads(0, "auto") == os.cpu_count()  # a Ray cluster's actors wait too
