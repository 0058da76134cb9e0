"""Paired statistics against textbook values."""

import numpy as np
import pytest

from diffusebot_cli.design.stats import paired


def test_paired_t_interval_and_p_values_match_the_textbook():
    # d = 1..5: mean 3, sd sqrt(2.5), se 0.7071, t(0.975, 4) = 2.7764 -> [1.0368, 4.9632]; t = 4.2426,
    # two-sided p = 0.01324; all five differences positive -> exact Wilcoxon p = 2 / 2^5 = 0.0625
    b = np.array([0.3, -1.0, 2.0, 0.0, 5.0])
    r = paired(b + [1, 2, 3, 4, 5], b)
    assert r["n"] == 5 and r["mean_diff"] == pytest.approx(3.0)
    assert r["ci95"] == pytest.approx([1.0368, 4.9632], abs=1e-4)
    assert r["p_t"] == pytest.approx(0.01324, abs=1e-5)
    assert r["p_wilcoxon"] == pytest.approx(0.0625)
    assert r["wins"] == 5


def test_the_sign_of_the_difference_is_a_minus_b():
    a = np.linspace(0, 1, 20)
    r = paired(a, a + 0.1 + 0.01 * np.sin(np.arange(20)))
    assert r["mean_diff"] < 0 and r["ci95"][1] < 0 and r["wins"] == 0 and r["p_wilcoxon"] < 1e-4


def test_identical_scores_are_no_difference_and_unequal_lengths_are_refused():
    a = [0.1, 0.2, 0.3]
    r = paired(a, a)
    assert r["mean_diff"] == 0 and r["p_t"] == 1.0 and r["p_wilcoxon"] == 1.0
    with pytest.raises(ValueError):
        paired([1.0, 2.0], [1.0])
