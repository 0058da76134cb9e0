"""Diffusion as co-design (paper Sec. 2.4, Algorithm 2, Eq. 6-7, appendix Eq. 12-13, Table 4).

The prior's sampler runs from x_T. At the diffusion times t_max, t_max - delta_t, ..., >= t_min
(each taken at the first sampler step at or below it), K Langevin steps rewrite x_t:

    x0_hat  = (x_t - sqrt(1 - abar_t) eps_hat) / sqrt(abar_t)                     (Eq. 4)
    g       = dL/dx_t = dL/dsolid . dsolid/dx0_hat . dx0_hat/dx_t                  (Sec. 2.3)
            (simulator -> Gaussian-kernel map -> 1/sqrt(abar_t), eps held fixed)
    x_t    <- x_t + sigma^2/2 (score(x_t) - cap(kappa g)) + sigma z              (Eq. 6)
    phi    <- phi - gamma * RMS(phi) * Adam(dL/dphi)                                (Eq. 7)

with score(x_t) = -eps_hat / sqrt(1 - abar_t) (the denoiser's score, Eq. 12-13, of which Eq. 6
writes the epsilon form) and the physics term kappa g capped at ``renorm_scale`` times the RMS of
eps_hat (Table 4's kappa = 1e4 and renorm scale 10: the appendix sets them so the two terms are
"roughly in the similar magnitude"). The simulator gradient's RMS varies by 100x across steps
(7e-4 to 7e-2 per point on crawling), so kappa g often reaches the cap: the physics term measured
5-9 eps in RMS against the score term's 1.5-3.3 eps at t = 400-100 (docs/RESULTS.md); it used to
be rescaled to 10 eps and then multiplied by kappa, 2e4-6e4 times the score term. The MCMC variance is
sigma^2 = sigma_scale * beta_t, with beta_t the sampled schedule's (the respaced step that reaches
t, ``prior.steps`` of them, not the 1,024-step schedule's). Every co-design step records the RMS
of both terms (``CodesignStep.score_term``, ``physics_term``). The controller step descends the
loss (Eq. 7 writes the ascent form of the same update) with Adam, whose normalised steps, scaled
by each parameter tensor's RMS, make gamma the relative step (``controller_optimizer``).

Langevin noise comes from its own generator, so the sampler's random stream is untouched: with
kappa = 0 and gamma = 0 co-design is off and the result equals the plain sampler's for the seed.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
import torch

from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.prior.sampler import GuidedDenoiser, sample
from diffusebot_cli.prior.schedule import Schedule
from diffusebot_cli.recipes import CodesignConfig, Recipe
from diffusebot_cli.robotize.gradmap import fill_from_sample, solid_from_sample
from diffusebot_cli.robotize.robot import Robot


class Objective(Protocol):
    """A task's differentiable loss on a robot, with the controller it optimises (Eq. 7)."""

    worst_score: float
    task: Any  # the task: ``metric`` and ``loss`` of a trajectory (controller fine-tuning)

    def controller_parameters(self) -> list[torch.Tensor]: ...

    def rollout(self, robot: Robot, solid: torch.Tensor | None = None, fill: torch.Tensor | None = None) -> tuple:
        """(episode, trajectory) of ``robot`` under the current controller."""
        ...

    def reset_controller(self) -> None: ...

    def __call__(self, robot: Robot, solid: torch.Tensor, fill: torch.Tensor | None = None) -> tuple[torch.Tensor, float]:
        """(loss tensor differentiable in ``solid``, ``fill`` and the controller, task score)."""
        ...


Robotizer = Callable[[np.ndarray], Robot]


@dataclass
class CodesignStep:
    """One co-design step: the diffusion time, the design before it, its loss and score, and the
    mean RMS over its K Langevin steps of Eq. 6's score term and physics term (kappa g, capped)."""

    t: int
    x0_hat: np.ndarray
    loss: float
    score: float
    score_term: float = math.nan
    physics_term: float = math.nan
    control_change: float = math.nan  # Eq. 7's K steps: |phi_after - phi_before| / |phi_before|


@dataclass
class CodesignResult:
    x0: np.ndarray  # (P, 3) the final sample
    history: list[CodesignStep] = field(default_factory=list)
    simulations: int = 0  # differentiable simulations run (the budget post-hoc is matched to)
    skipped: list[str] = field(default_factory=list)  # co-design steps whose x0_hat could not be robotized


def check_codesign(cfg: CodesignConfig) -> None:
    """Refuse settings Algorithm 2 cannot run, naming the field."""
    if cfg.mcmc_steps < 0:
        raise DiffusebotError(f"codesign.mcmc_steps (K) must not be negative, got {cfg.mcmc_steps}")
    if cfg.t_min > cfg.t_max:
        raise DiffusebotError(f"codesign.t_min ({cfg.t_min}) must not exceed codesign.t_max ({cfg.t_max})")
    if cfg.delta_t <= 0:
        raise DiffusebotError(f"codesign.delta_t must be positive, got {cfg.delta_t}")
    if cfg.kappa < 0 or cfg.gamma < 0:
        raise DiffusebotError("codesign.kappa and codesign.gamma must not be negative")


GRADIENTS = ("true", "flipped", "random")


def placebo_gradient(g: torch.Tensor, mode: str, generator: torch.Generator) -> torch.Tensor:
    """``g`` itself, its negative, or a random direction of the same norm (the placebo benchmark)."""
    if mode == "flipped":
        return -g
    if mode == "random":
        r = torch.randn(g.shape, generator=generator, dtype=g.dtype)
        return r * (g.norm() / r.norm().clamp_min(1e-30))
    return g


def _flat(params: Sequence[torch.Tensor]) -> torch.Tensor:
    return torch.cat([p.detach().flatten() for p in params]) if params else torch.zeros(0)


def sampled_beta(sampled: Schedule, t: int) -> float:
    """beta of the sampled (respaced) step that reaches original timestep ``t``: the step from the
    sampled timestep above it down to the largest one at or below ``t``."""
    idx = int(np.searchsorted(sampled.timesteps, t, side="right")) - 1
    return float(sampled.betas[max(idx, 0)])


def codesign_times(cfg: CodesignConfig) -> list[int]:
    """t_max, t_max - delta_t, ..., down to t_min (Algorithm 2's "perform co-design" times)."""
    return list(range(cfg.t_max, cfg.t_min - 1, -cfg.delta_t))


def controller_optimizer(params: list[torch.Tensor], gamma: float) -> torch.optim.Adam | None:
    """Eq. 7's optimiser: Adam with a learning rate of gamma times each parameter tensor's RMS, so
    gamma is the relative step. With one learning rate gamma for all, a sine controller moved by
    0.02-0.1% of its norm per co-design step: its 30 Hz frequencies set the norm and shifted by
    0.03%, while its 0.3 amplitude changed by 3% (docs/RESULTS.md). None when nothing is learned."""
    if not params or gamma <= 0:
        return None
    groups = [{"params": [p], "lr": gamma * max(float(p.detach().pow(2).mean().sqrt()), 1e-3)} for p in params]
    return torch.optim.Adam(groups)


def design_gradient(
    objective: Objective, robot: Robot, x0_hat: torch.Tensor, gradient_map: str, alpha: float
) -> tuple[float, float, torch.Tensor]:
    """Loss, score and dL/dx0_hat of ``robot`` made from ``x0_hat`` (P, 3) (Sec. 2.3's chain, with
    the map ``gradient_map`` of ``robotize/gradmap.py``); dL/dphi accumulates on the controller."""
    x0_var = x0_hat.detach().clone().requires_grad_(True)
    if gradient_map == "fill":
        solid = torch.as_tensor(robot.positions, dtype=x0_var.dtype)
    else:
        solid = solid_from_sample(x0_var, robot, alpha=alpha)
    fill = fill_from_sample(x0_var, robot) if gradient_map in ("fill", "both") else None
    loss, score = objective(robot, solid, fill)
    loss.backward()
    grad = x0_var.grad if x0_var.grad is not None else torch.zeros_like(x0_var)
    return float(loss.detach()), float(score), grad


class _DesignStepper:
    """The K Langevin steps of Eq. 6 and the controller updates of Eq. 7 at one diffusion time."""

    def __init__(self, cfg: CodesignConfig, objective: Objective, robotize: Robotizer, alpha: float, noise: torch.Generator):
        self.cfg, self.objective, self.robotize, self.alpha, self.noise = cfg, objective, robotize, alpha, noise
        params = objective.controller_parameters()
        self.control_opt = controller_optimizer(params, cfg.gamma)
        self.simulations = 0

    def loss_and_grad(self, x0_hat: torch.Tensor) -> tuple[float, float, torch.Tensor]:
        """Loss, score and dL/dx0_hat of one design; also accumulates dL/dphi on the controller."""
        robot = self.robotize(x0_hat.detach().numpy())
        if self.control_opt is not None:
            self.control_opt.zero_grad(set_to_none=True)
        self.simulations += 1
        return design_gradient(self.objective, robot, x0_hat, self.cfg.gradient_map, self.alpha)

    def control_step(self) -> None:
        # Eq. 7: phi <- phi - gamma * (Adam-normalised) dL/dphi
        if self.control_opt is not None:
            self.control_opt.step()

    def langevin(
        self, x_t: torch.Tensor, eps: torch.Tensor, abar: float, beta: float, grad_xt: torch.Tensor
    ) -> tuple[torch.Tensor, float, float]:
        """One step of Eq. 6 on a single sample (P, C); returns x_t and the RMS of the score term
        and of the physics term."""
        cfg = self.cfg
        sigma2 = cfg.sigma_scale * beta
        score = -eps / math.sqrt(1.0 - abar)
        physics = cfg.kappa * grad_xt
        cap = cfg.renorm_scale * eps.pow(2).mean().sqrt()
        physics_rms = physics.pow(2).mean().sqrt()
        if physics_rms > cap:
            physics = physics * (cap / physics_rms)
        z = torch.randn(x_t.shape, generator=self.noise)
        step = x_t + 0.5 * sigma2 * (score - physics) + math.sqrt(sigma2) * z
        return step, float(score.pow(2).mean().sqrt()), float(physics.pow(2).mean().sqrt())


@dataclass
class _CodesignSteps:
    """Algorithm 2's design steps for one sample: at a diffusion time t, K Langevin steps of Eq. 6
    with the controller steps of Eq. 7 between them, recorded in ``history``."""

    stepper: _DesignStepper
    denoise: GuidedDenoiser
    schedule: Schedule
    sampled: Schedule
    gradient: str
    placebo: torch.Generator
    on_design: Callable[[int, float], None] | None = None
    history: list[CodesignStep] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)

    def __call__(self, t: int, x_t: torch.Tensor, step_t: int | None = None) -> torch.Tensor:
        """K steps of Eq. 6-7 at diffusion time t; ``step_t`` sets the step size (default t)."""
        stepper, objective, cfg, history = self.stepper, self.stepper.objective, self.stepper.cfg, self.history
        abar = float(self.schedule.alpha_bar[t])
        beta = sampled_beta(self.sampled, t if step_t is None else step_t)
        tt = torch.full((x_t.shape[0],), float(t))
        terms = []
        phi_before = _flat(objective.controller_parameters())
        for k in range(cfg.mcmc_steps):
            if cfg.reset_controller and k == 0:
                objective.reset_controller()
            with torch.no_grad():
                eps = self.denoise(x_t, tt)
            # Eq. 4: the predicted clean sample the robot is made from
            x0_hat = (x_t - math.sqrt(1 - abar) * eps) / math.sqrt(abar)
            try:
                loss, score, g0 = stepper.loss_and_grad(x0_hat[0, :, :3])
            except DiffusebotError as exc:
                # an under-developed x0_hat that encloses no volume gives no design gradient at this t
                self.skipped.append(f"t={t}: {exc}")
                break
            if k == 0:
                history.append(CodesignStep(t, x0_hat[0, :, :3].numpy().copy(), loss, score))
                if self.on_design is not None:
                    self.on_design(t, score)
            g0 = placebo_gradient(g0, self.gradient, self.placebo)
            grad_xt = torch.zeros_like(x_t)
            grad_xt[0, :, :3] = g0 / math.sqrt(abar)  # dx0_hat/dx_t = 1/sqrt(abar_t) (Eq. 4, eps fixed)
            stepper.control_step()
            new, score_term, physics_term = stepper.langevin(x_t[0], eps[0], abar, beta, grad_xt[0])
            x_t = new.unsqueeze(0)
            terms.append((score_term, physics_term))
        if terms and history and history[-1].t == t:
            history[-1].score_term, history[-1].physics_term = (float(v) for v in np.mean(terms, axis=0))
            if len(phi_before):
                moved = _flat(objective.controller_parameters()) - phi_before
                history[-1].control_change = float(moved.norm() / phi_before.norm().clamp_min(1e-12))
        return x_t


def run_codesign(
    recipe: Recipe,
    model: torch.nn.Module,
    cond: torch.Tensor | None,
    objective: Objective,
    robotize: Robotizer,
    *,
    seed: int,
    extra: Sequence[tuple[torch.Tensor, float]] = (),
    post_hoc: bool = False,
    gradient: str = "true",
    on_step: Callable[[], None] | None = None,
    on_design: Callable[[int, float], None] | None = None,
) -> CodesignResult:
    """Sample one design with diffusion as co-design (or with the same budget after sampling).

    Parameters
    ----------
    cond : the physics-optimised embedding c (or a text condition); None for unconditional.
    objective : the task loss with its controller; the controller is updated in place (Eq. 7).
    robotize : x0_hat (P, 3) -> Robot, the non-differentiable forward of Sec. 2.3.
    seed : seeds the sampler (x_T and its noise) and, separately, the Langevin noise.
    extra : further (condition, scale) pairs, e.g. human text feedback composed with c.
    post_hoc : run plain sampling, then the same number of simulator-gradient steps on x0 (ablation).
    gradient : ``true``; or a placebo of the same norm, ``flipped`` (-g) or ``random`` (a random
        direction), for ``benchmarks/codesign_placebo.py``.
    on_step : called after each sampler step and each post-hoc co-design step (progress).
    on_design : ``on_design(t, score)`` at each co-design step, with the score of its x0_hat.
    """
    cfg = recipe.codesign
    check_codesign(cfg)
    if gradient not in GRADIENTS:
        raise DiffusebotError(f"gradient must be one of {', '.join(GRADIENTS)}, got {gradient!r}")
    schedule = Schedule.cosine()
    sampled = schedule.respaced(recipe.prior.steps)
    active = (cfg.kappa > 0 or cfg.gamma > 0) and cfg.mcmc_steps > 0
    times = codesign_times(cfg)
    pending = list(times)
    noise = torch.Generator().manual_seed(int(np.random.SeedSequence([seed, 1]).generate_state(1)[0]))
    placebo = torch.Generator().manual_seed(int(np.random.SeedSequence([seed, 2]).generate_state(1)[0]))
    conds = ([cond] if cond is not None else []) + [c for c, _ in extra]
    scales = ([recipe.prior.guidance_scale] if cond is not None else []) + [s for _, s in extra]
    stepper = _DesignStepper(cfg, objective, robotize, recipe.robotize.kernel_alpha, noise)
    design_steps = _CodesignSteps(stepper, GuidedDenoiser(model, conds, scales), schedule, sampled, gradient, placebo,
                                  on_design)

    def hook(t: int, x_t: torch.Tensor, x0_hat: torch.Tensor) -> torch.Tensor | None:
        due = [s for s in pending if s >= t]
        if not due or t < cfg.t_min:
            return None
        for s in due:
            pending.remove(s)
        return design_steps(t, x_t)

    use_hook = active and not post_hoc
    steps = recipe.prior.steps
    out = sample(
        model,
        cond,
        n=1,
        steps=steps,
        method=recipe.prior.sampler,
        guidance=recipe.prior.guidance_scale,
        extra=extra,
        generator=torch.Generator().manual_seed(seed),
        hook=hook if use_hook else None,
        on_step=on_step,
        precision=recipe.prior.precision,
    )
    x0 = out.x0
    if post_hoc and active:
        # The same simulator budget after sampling: the co-design steps run on the final sample (t = 0),
        # each with the step size it would have had inside the diffusion.
        x = out.x
        for t in times:
            x = design_steps(0, x, step_t=t)
            if on_step is not None:
                on_step()
        x0 = x[..., :3]
    return CodesignResult(x0=x0[0].numpy().astype(np.float32), history=design_steps.history,
                          simulations=stepper.simulations, skipped=design_steps.skipped)


def finetune_controller(objective: Objective, robot: Robot, steps: int, lr: float) -> float:
    """Adam on the controller for ``steps`` simulations of the final robot; returns the final score."""
    opt = controller_optimizer(objective.controller_parameters(), lr) if steps > 0 else None
    for _ in range(steps if opt is not None else 0):
        episode, traj = objective.rollout(robot)
        if traj.failed:
            break
        opt.zero_grad(set_to_none=True)
        objective.task.loss(traj, episode).backward()
        opt.step()
    with torch.no_grad():
        episode, traj = objective.rollout(robot)
    return objective.worst_score if traj.failed else objective.task.metric(traj, episode)
