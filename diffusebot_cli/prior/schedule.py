"""Gaussian diffusion with Point-E's cosine schedule (T = 1024, epsilon prediction).

Paper Sec. 2.2: q(x_t | x_0) = N(sqrt(abar_t) x_0, (1 - abar_t) I); the denoising loss (Eq. 2,
``denoise_objective``) and the predicted clean sample x0_hat (Eq. 4, ``predicted_clean_sample``).
"""

from __future__ import annotations

import math

import numpy as np
import torch

T_DEFAULT = 1024


def cosine_betas(T: int = T_DEFAULT, max_beta: float = 0.999) -> np.ndarray:
    """Nichol & Dhariwal's cosine schedule, as Point-E: abar(t) = cos^2(((t/T)+s)/(1+s) * pi/2)."""

    def abar(t: float) -> float:
        return math.cos((t + 0.008) / 1.008 * math.pi / 2) ** 2

    return np.array([min(1 - abar((i + 1) / T) / abar(i / T), max_beta) for i in range(T)], np.float64)


class Schedule:
    """Per-step quantities of a (possibly respaced) diffusion.

    ``timesteps[k]`` is the original-scale timestep of step k (what the model is fed); for the
    full schedule it is k itself.  All arrays are float64 numpy; ``*_t`` helpers index them with a
    torch tensor of step indices and return float32 tensors broadcastable to (B, P, C).
    """

    def __init__(self, betas: np.ndarray, timesteps: np.ndarray | None = None):
        self.betas = np.asarray(betas, np.float64)
        self.T = len(self.betas)
        self.timesteps = np.arange(self.T) if timesteps is None else np.asarray(timesteps)
        alphas = 1.0 - self.betas
        self.alpha_bar = np.cumprod(alphas)
        self.alpha_bar_prev = np.append(1.0, self.alpha_bar[:-1])
        # posterior q(x_{t-1} | x_t, x_0) variance: (1 - abar_{t-1}) / (1 - abar_t) * beta_t (Eq. 10, ddpm_sampling)
        self.posterior_variance = self.betas * (1 - self.alpha_bar_prev) / (1 - self.alpha_bar)
        self.posterior_log_variance = np.log(np.append(self.posterior_variance[1], self.posterior_variance[1:]))

    @classmethod
    def cosine(cls, T: int = T_DEFAULT) -> Schedule:
        return cls(cosine_betas(T))

    def respaced(self, n_steps: int) -> Schedule:
        """A schedule over ``n_steps`` evenly spaced original timesteps with the same abar there
        (the respacing of improved DDPM / Point-E)."""
        if not 1 <= n_steps <= self.T:
            raise ValueError(f"steps must be in 1..{self.T}, got {n_steps}")
        use = np.unique(np.round(np.linspace(0, self.T - 1, n_steps)).astype(np.int64))
        abar = self.alpha_bar[use]
        betas = 1 - abar / np.append(1.0, abar[:-1])
        return Schedule(betas, self.timesteps[use])

    @staticmethod
    def _take(arr: np.ndarray, t: torch.Tensor) -> torch.Tensor:
        out = torch.as_tensor(arr, dtype=torch.float32, device=t.device)[t.long()]
        return out.view(-1, 1, 1)

    def alpha_bar_t(self, t: torch.Tensor) -> torch.Tensor:
        return self._take(self.alpha_bar, t)

    def model_t(self, t: torch.Tensor) -> torch.Tensor:
        """The original-scale timestep fed to the model for step indices ``t``."""
        return torch.as_tensor(self.timesteps, device=t.device)[t.long()].float()

    def q_sample(self, x0: torch.Tensor, t: torch.Tensor, noise: torch.Tensor) -> torch.Tensor:
        """x_t = sqrt(abar_t) x_0 + sqrt(1 - abar_t) eps (Sec. 2.2)."""
        ab = self.alpha_bar_t(t)
        return ab.sqrt() * x0 + (1 - ab).sqrt() * noise

    def x0_from_eps(self, x_t: torch.Tensor, t: torch.Tensor, eps: torch.Tensor) -> torch.Tensor:
        """x0_hat = (x_t - sqrt(1 - abar_t) eps) / sqrt(abar_t) (Eq. 4, predicted_clean_sample)."""
        ab = self.alpha_bar_t(t)
        return (x_t - (1 - ab).sqrt() * eps) / ab.sqrt()

    def eps_from_x0(self, x_t: torch.Tensor, t: torch.Tensor, x0: torch.Tensor) -> torch.Tensor:
        """Inverse of ``x0_from_eps``: the epsilon a given x0_hat implies at x_t (used by DDIM and
        by co-design after it rewrites x0_hat)."""
        ab = self.alpha_bar_t(t)
        return (x_t - ab.sqrt() * x0) / (1 - ab).sqrt()

    def posterior_mean(self, x0: torch.Tensor, x_t: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        """Mean of q(x_{t-1} | x_t, x0); with x0 = x0_hat this equals Eq. 10's
        (x_t - beta_t / sqrt(1 - abar_t) eps) / sqrt(alpha_t)."""
        b = self._take(self.betas, t)
        ab = self._take(self.alpha_bar, t)
        ab_prev = self._take(self.alpha_bar_prev, t)
        c0 = b * ab_prev.sqrt() / (1 - ab)
        ct = (1 - ab_prev) * (1 - b).sqrt() / (1 - ab)
        return c0 * x0 + ct * x_t
