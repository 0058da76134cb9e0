"""Paired comparisons of two methods scored on the same seeds."""

from __future__ import annotations

import numpy as np
from scipy import stats


def paired(a, b) -> dict:
    """Paired comparison of ``a - b`` (same seeds, same order).

    Returns
    -------
    dict
        ``n``, ``mean_diff``, ``ci95`` (Student t interval of the mean difference), ``p_t`` (paired
        t-test), ``p_wilcoxon`` (Wilcoxon signed-rank on the non-zero differences) and ``wins``
        (seeds where ``a > b``).
    """
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    if a.shape != b.shape or a.ndim != 1:
        raise ValueError(f"paired scores must be two vectors of one length, got {a.shape} and {b.shape}")
    d = a - b
    n = len(d)
    if n < 2:
        nan = float("nan")
        return {"n": n, "mean_diff": float(d.mean()) if n else nan, "ci95": [nan, nan], "p_t": nan,
                "p_wilcoxon": nan, "wins": int((d > 0).sum())}
    half = stats.t.ppf(0.975, n - 1) * d.std(ddof=1) / np.sqrt(n)
    nonzero = d[d != 0]
    p_t = float(stats.ttest_rel(a, b).pvalue) if d.std() > 0 else (1.0 if d.mean() == 0 else 0.0)
    return {
        "n": n,
        "mean_diff": float(d.mean()),
        "ci95": [float(d.mean() - half), float(d.mean() + half)],
        "p_t": p_t,
        "p_wilcoxon": float(stats.wilcoxon(nonzero).pvalue) if len(nonzero) > 1 else 1.0,
        "wins": int((d > 0).sum()),
    }


def describe(r: dict) -> str:
    """One line: ``+0.0013 [-0.0092, +0.0119], p_t 0.79, p_wilcoxon 0.43, better on 11 of 20``."""
    return (f"{r['mean_diff']:+.5f} [{r['ci95'][0]:+.5f}, {r['ci95'][1]:+.5f}], p_t {r['p_t']:.3g}, "
            f"p_wilcoxon {r['p_wilcoxon']:.3g}, better on {r['wins']} of {r['n']}")
