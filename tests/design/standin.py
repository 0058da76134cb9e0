"""A stand-in task with a cheap analytic score, for testing the design loops without the simulator."""

from __future__ import annotations

import numpy as np

from diffusebot_cli.design.evaluate import EvalResult


class SpreadEvaluator:
    """Score = spread of the points along x (a wider shape scores higher); fails on NaN points."""

    worst_score = -1.0

    def __call__(self, points: np.ndarray) -> EvalResult:
        points = np.asarray(points)
        if not np.all(np.isfinite(points)):
            raise FloatingPointError("simulation blew up (NaN positions)")
        spread = float(points[:, 0].max() - points[:, 0].min())
        return EvalResult(score=spread, loss=-spread)


def spread_factory() -> SpreadEvaluator:
    return SpreadEvaluator()
