"""benchmarks/eo_fit_depth.py: which pool samples c is fitted to, and the loss it compares them by."""

import numpy as np
import pytest
import torch

from diffusebot_cli.prior.schedule import Schedule

from .conftest import load_benchmark
from .prior.helpers import tiny_model

eo_fit_depth = load_benchmark("eo_fit_depth")


def test_top_targets_are_the_best_k_and_random_ones_k_distinct_seeded_samples():
    scores = np.array([0.3, 0.9, 0.1, 0.7, 0.5, 0.2])
    assert eo_fit_depth.target_indices("top", scores, 3).tolist() == [1, 3, 4]
    drawn = eo_fit_depth.target_indices("random", scores, 3)
    assert len(set(drawn.tolist())) == 3 and drawn.max() < 6
    assert drawn.tolist() == eo_fit_depth.target_indices("random", scores, 3).tolist()
    with pytest.raises(SystemExit):
        eo_fit_depth.target_indices("worst", scores, 3)


def test_fixed_loss_compares_conditions_on_the_same_draws():
    model = tiny_model(seed=1, cond_dim=8)
    points = np.random.default_rng(0).normal(size=(2, 32, 3)).astype(np.float32)
    schedule = Schedule.cosine()
    c = torch.zeros(8)
    assert eo_fit_depth.fixed_loss(model, points, c, schedule) == eo_fit_depth.fixed_loss(model, points, c, schedule)
    assert eo_fit_depth.fixed_loss(model, points, c, schedule) != eo_fit_depth.fixed_loss(model, points, c + 1.0, schedule)
