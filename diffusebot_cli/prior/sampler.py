"""Reverse diffusion: ancestral DDPM (Eq. 10, ddpm_sampling) and respaced DDIM, with classifier-free guidance
(Eq. 3, guidance) over one or several weighted conditions and a per-step hook for co-design."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import torch

from .schedule import Schedule

Hook = Callable[[int, torch.Tensor, torch.Tensor], "torch.Tensor | None"]


class GuidedDenoiser:
    """eps_hat(x_t, t) = eps(x_t, t, 0) + sum_i s_i (eps(x_t, t, c_i) - eps(x_t, t, 0)).

    With one condition this is Eq. 3 (``guidance``); several weighted conditions compose the
    physics embedding with a human text prompt (appendix "Incorporating human feedback").  The
    null condition is the zero vector.  ``conds`` are (B, D) or (D,) tensors, ``scales`` floats.
    Gradients flow to ``x_t`` and to any condition that requires grad.
    """

    def __init__(self, model: torch.nn.Module, conds: Sequence[torch.Tensor], scales: Sequence[float]):
        if len(conds) != len(scales):
            raise ValueError("one guidance scale per condition")
        self.model = model
        self.conds = list(conds)
        self.scales = [float(s) for s in scales]
        self.channels = model.config.input_channels

    def _cond_batch(self, c: torch.Tensor, b: int) -> torch.Tensor:
        return c.expand(b, -1) if c.dim() == 1 else c

    def __call__(self, x_t: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        """x_t: (B, P, C); t: (B,) original-scale timesteps.  Returns eps (B, P, C)."""
        b = x_t.shape[0]
        conds = [self._cond_batch(c, b) for c in self.conds]
        if not conds:  # unconditional
            return self.model(x_t, t, torch.zeros(b, self.model.config.cond_dim, device=x_t.device))[..., : self.channels]
        if len(conds) == 1 and self.scales[0] == 1.0:  # s = 1 is exactly the conditional model
            return self.model(x_t, t, conds[0])[..., : self.channels]
        null = torch.zeros_like(conds[0])
        k = len(conds) + 1
        out = self.model(x_t.repeat(k, 1, 1), t.repeat(k), torch.cat([null] + conds))[..., : self.channels]
        parts = out.chunk(k)
        eps = parts[0]
        for s, e in zip(self.scales, parts[1:]):
            eps = eps + s * (e - parts[0])
        return eps


@dataclass
class SampleResult:
    x0: torch.Tensor  # (B, P, 3) final sample (xyz)
    x: torch.Tensor   # (B, P, C) final sample, all channels


def sample(
    model: torch.nn.Module,
    cond: torch.Tensor | None,
    *,
    n: int | None = None,
    steps: int = 128,
    method: str = "ddpm",
    guidance: float = 3.0,
    extra: Sequence[tuple[torch.Tensor, float]] = (),
    generator: torch.Generator | None = None,
    n_points: int | None = None,
    hook: Hook | None = None,
    eta: float = 0.0,
    schedule: Schedule | None = None,
    clip: float = 1.0,
    on_step: Callable[[], None] | None = None,
    precision: str = "fp32",
) -> SampleResult:
    """Draw samples from the prior.

    Parameters
    ----------
    cond : (B, D) or (D,) condition (text or optimised embedding); None: unconditional.
    n : batch size when ``cond`` is (D,) or None.
    steps : number of reverse steps on the respaced schedule (1024 with ``ddpm`` = full ancestral).
    method : ``ddim`` (deterministic for ``eta=0``) or ``ddpm`` (ancestral, Eq. 10).
    guidance : classifier-free guidance scale s for ``cond`` (Eq. 3).
    extra : further (condition, scale) pairs composed with ``cond`` (human feedback).
    generator : all randomness (x_T and per-step noise) comes from it, so a seed fixes the result.
    hook : ``hook(t, x_t, x0_hat)`` before each step, t the original-scale timestep; if it returns a
        tensor, x_t is replaced by it and eps / x0_hat are recomputed there (co-design, Eq. 6-7).
    clip : x0_hat is clamped to [-clip, clip] before the update (Point-E's clip_denoised); 0: off.
    precision : ``fp32``, or ``bf16`` to run the network under bfloat16 autocast (2.4x faster on
        a CPU with AMX; the schedule arithmetic stays float32, samples differ from fp32 slightly).
    """
    if method not in ("ddim", "ddpm"):
        raise ValueError(f"method must be ddim or ddpm, got {method!r}")
    if precision not in ("fp32", "bf16"):
        raise ValueError(f"precision must be fp32 or bf16, got {precision!r}")
    cfg = model.config
    base = schedule or Schedule.cosine()
    sched = base.respaced(steps) if steps != base.T else base
    conds, scales = [], []
    if cond is not None:
        conds.append(cond)
        scales.append(guidance)
    for c, s in extra:
        conds.append(c)
        scales.append(s)
    if n is None:
        n = next((c.shape[0] for c in conds if c.dim() == 2), 1)
    device = next(model.parameters()).device
    guided = GuidedDenoiser(model, [c.to(device) for c in conds], scales)
    p = n_points or cfg.n_ctx

    def denoise(x_t: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        with torch.autocast(device.type, dtype=torch.bfloat16, enabled=precision == "bf16"):
            return guided(x_t, t).float()

    x = torch.randn((n, p, cfg.input_channels), generator=generator).to(device)
    for k in reversed(range(sched.T)):
        kk = torch.full((n,), k, dtype=torch.long, device=device)
        t_model = sched.model_t(kk)
        with torch.no_grad():
            eps = denoise(x, t_model)
        x0 = sched.x0_from_eps(x, kk, eps)
        if hook is not None:
            new = hook(int(sched.timesteps[k]), x, x0)
            if new is not None:
                x = new.detach()
                with torch.no_grad():
                    eps = denoise(x, t_model)
                x0 = sched.x0_from_eps(x, kk, eps)
        if clip > 0:
            x0 = x0.clamp(-clip, clip)
            eps = sched.eps_from_x0(x, kk, x0)
        if method == "ddpm":
            mean = sched.posterior_mean(x0, x, kk)
            if k > 0:
                std = torch.exp(0.5 * Schedule._take(sched.posterior_log_variance, kk))
                x = mean + std * torch.randn(x.shape, generator=generator).to(device)
            else:
                x = mean
        else:
            ab = sched.alpha_bar_t(kk)
            ab_prev = Schedule._take(sched.alpha_bar_prev, kk)
            # DDIM (Song et al. 2020, Eq. 12): x_{t-1} = sqrt(abar') x0_hat + dir(x_t) + sigma z
            sigma = eta * ((1 - ab_prev) / (1 - ab) * (1 - ab / ab_prev)).sqrt()
            x = ab_prev.sqrt() * x0 + (1 - ab_prev - sigma**2).clamp(min=0).sqrt() * eps
            if eta > 0 and k > 0:
                x = x + sigma * torch.randn(x.shape, generator=generator).to(device)
        if on_step is not None:
            on_step()
    return SampleResult(x0=x[..., :3].detach(), x=x.detach())
