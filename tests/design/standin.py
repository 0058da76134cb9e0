"""A stand-in task with a cheap analytic score, for testing the design loops without the simulator."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import torch

from diffusebot_cli.design.objective import EvalResult
from diffusebot_cli.prior.schedule import Schedule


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


class CentroidEvaluator:
    """Score = the mean x of the points (a shape further to the right scores higher)."""

    worst_score = -1.0

    def __call__(self, points: np.ndarray) -> EvalResult:
        score = float(np.asarray(points)[:, 0].mean())
        return EvalResult(score=score, loss=-score)


class GaussianPrior(torch.nn.Module):
    """The exact epsilon-predictor of x0 ~ N(mu(c), s^2 I) per point, mu(c) = (c_0, 0, 0).

    A prior whose samples move with the condition in a known way: Eq. 5 fitted on samples whose
    mean x is m drives c_0 towards m (through the guided mean), so training on the best samples of
    :class:`CentroidEvaluator` raises the score and training on the worst lowers it.
    """

    def __init__(self, n_ctx: int = 16, cond_dim: int = 8, s: float = 0.3):
        super().__init__()
        self.config = SimpleNamespace(input_channels=3, output_channels=3, n_ctx=n_ctx, cond_dim=cond_dim)
        self.s = s
        self.alpha_bar = torch.from_numpy(Schedule.cosine().alpha_bar).float()
        self.device_anchor = torch.nn.Parameter(torch.zeros(()), requires_grad=False)  # the sampler asks for a device

    def forward(self, x: torch.Tensor, t: torch.Tensor, cond: torch.Tensor) -> torch.Tensor:
        abar = self.alpha_bar[t.round().long().clamp(0, len(self.alpha_bar) - 1)].to(x.dtype)[:, None, None]
        mu = torch.zeros(x.shape[0], 1, 3, dtype=x.dtype)
        mu[:, 0, 0] = cond[:, 0].to(x.dtype)
        # E[eps | x_t] for Gaussian data: sqrt(1 - abar) (x_t - sqrt(abar) mu) / (abar s^2 + 1 - abar)
        return (1 - abar).sqrt() * (x - abar.sqrt() * mu) / (abar * self.s**2 + 1 - abar)
