"""Embedding optimisation (paper Sec. 2.4, Algorithm 1, Eq. 5, Table 3).

Each epoch draws samples x0 ~ p(x0 | c) from the frozen prior, scores them in the simulator with
the task's prescribed controller, adds them to the online dataset D (Filter: newest plus top-k),
and, once D holds ``min_buffer_size`` samples, takes ``train_iters_per_epoch`` Adam steps on the
denoising loss of Eq. 5 over batches of D, updating only the condition c.

Eq. 5's batches are drawn from the Filter's top-k list (``embed_opt.train_on``: ``topk``, the
paper's "sampling distribution biased toward higher task performance"; ``weighted`` draws from all
of D with score-softmax weights), so c is fitted to the samples selected for their score.
``epoch`` fits each step to the top-k of that epoch's own samples instead (not in the paper): the
best-ever list changes little from epoch to epoch, so after the paired rule undoes a step the
next step is fitted to nearly the same samples and points the same way (docs/RESULTS.md).
``advantage`` is a policy gradient instead: each step lowers sum_i a_i L_i over the epoch's fresh
samples, a_i their z-scored scores and L_i Eq. 5's loss, all samples at the same t and noise. Since
-L bounds log p(x0 | c), this follows grad_c E[score] = E[(score - mean) grad_c log p(x0 | c)];
as sum_i a_i = 0, the pull that every sample shares cancels within each step, and samples below the
mean push c away from them. Unlike the top-k list it holds no old samples that the sampler has
moved away from. On crawling with prior v2 it beat the null condition in none of three runs
(docs/RESULTS.md, "A policy gradient for Eq. 5"), so ``topk`` stays the default.

``embed_opt.space: captions`` trains coordinates w of c = c_start + w B instead of c itself, B the
captions' leading principal directions (:mod:`diffusebot_cli.prior.caption_space`), so c stays in
the span of the conditions the prior was trained on.

``embed_opt.accept: paired`` sizes the steps by evidence (not in the paper): each epoch after a
step samples the new c and the c it came from with the same x_T and sampler noise, and keeps the
step only if the new c's mean score is higher on those pairs (by ``accept_margin`` standard errors
of the differences); otherwise c and Adam's moments go back and the learning rate shrinks
(``accept_shrink``). Both sets join D, so an epoch scores twice ``samples_per_epoch``; the last
epoch only tests, so the returned c is one that won its test (or the start). Random directions
of a trained step's size lower crawling's score with prior v2 (docs/RESULTS.md), so with 24
scores an epoch the paper's rule takes harmful steps as readily as useful ones.

``embed_opt.baseline: fresh`` subtracts from each batch's loss the same loss (same t and noise) on
as many of the epoch's fresh samples. For samples drawn from p(x0 | c) the expected gradient of
log p(x0 | c) in c is zero (the score identity), so for a prior consistent with its sampler the
baseline changes nothing in expectation. Ours is not: at the null condition Eq. 5's gradient on
crawling's best 6 samples has cosine 0.87 with the gradient on its worst 6, a pull toward the
sampler's own output that fitting the top-k follows whatever the score. Removing it did not make
the runs beat the null condition more often (one of three on crawling either way; docs/RESULTS.md),
so ``none`` stays the default.

All randomness of epoch e comes from generators seeded with (seed, stream, e, purpose), where the
stream is a hash of the task and the starting condition, so two tasks (or two prompts) run with the
same seed draw different samples, and a run killed after epoch e and resumed from its checkpoint
gives the same results as an uninterrupted run.
Ablations of Table 5: ``mode="finetune"`` trains the prior's weights with c fixed at the null
condition; ``mode="text"`` fixes c to a prompt's embedding and trains nothing.

This module is the algorithm; checkpoint files, the worker pool, progress and the learning curve
are :mod:`diffusebot_cli.runs.embed_opt`'s.
"""

from __future__ import annotations

import hashlib
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import torch

from diffusebot_cli.design.buffer import Buffer
from diffusebot_cli.design.cache_key import condition_hash
from diffusebot_cli.design.objective import EvalResult
from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.prior.caption_space import load_basis
from diffusebot_cli.prior.device import torch_threads
from diffusebot_cli.prior.sampler import sample
from diffusebot_cli.prior.schedule import Schedule
from diffusebot_cli.prior.train import denoising_loss
from diffusebot_cli.recipes import Recipe

MODES = ("embedding", "finetune", "text")
HISTORY_COLUMNS = ("mean_score", "max_score", "topk_mean_score", "failed", "loss", "paired_gain", "step_scale",
                   "wall_s")


def run_stream(task: str, condition: np.ndarray | None) -> int:
    """A 32-bit stream id of (task, starting condition): separates the random draws of runs that
    share a seed but optimise for another task or from another prompt."""
    return int(hashlib.sha256(f"{task}:{condition_hash(condition)}".encode()).hexdigest()[:8], 16)


def epoch_generator(seed: int, stream: int, epoch: int, purpose: int) -> torch.Generator:
    """The generator of one (stream, epoch, purpose): counter-based, so no RNG state needs saving."""
    entropy = [seed, stream, epoch, purpose]
    return torch.Generator().manual_seed(int(np.random.SeedSequence(entropy).generate_state(1)[0]))


@dataclass
class EmbedOptState:
    """Everything a run needs to continue: what ``embedding.h5`` stores each epoch."""

    embedding: np.ndarray
    buffer: Buffer
    epochs_done: int = 0
    history: dict[str, list[float]] = field(default_factory=lambda: {c: [] for c in HISTORY_COLUMNS})
    optimizer: dict[str, np.ndarray] = field(default_factory=dict)
    coordinates: np.ndarray | None = None  # w of c = c_start + w B (``embed_opt.space: captions``)
    incumbent: np.ndarray | None = None  # ``accept: paired``: the trained tensor before its untested step
    incumbent_optimizer: dict[str, np.ndarray] = field(default_factory=dict)  # and Adam's moments then
    step_scale: float = 1.0  # ``accept: paired``: the learning rate's factor, times accept_shrink per undone step


def adam_arrays(opt: torch.optim.Adam, params: list[torch.Tensor]) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    for i, p in enumerate(params):
        st = opt.state.get(p)
        if st:
            out[f"optimizer/{i}/exp_avg"] = st["exp_avg"].detach().numpy().astype(np.float32)
            out[f"optimizer/{i}/exp_avg_sq"] = st["exp_avg_sq"].detach().numpy().astype(np.float32)
            out[f"optimizer/{i}/step"] = np.asarray([float(st["step"])], np.float32)
    return out


def load_adam_arrays(opt: torch.optim.Adam, params: list[torch.Tensor], saved: dict[str, np.ndarray]) -> None:
    for i, p in enumerate(params):
        if f"optimizer/{i}/step" in saved:
            opt.state[p] = {
                "step": torch.tensor(float(saved[f"optimizer/{i}/step"][0])),
                "exp_avg": torch.from_numpy(saved[f"optimizer/{i}/exp_avg"].copy()).reshape(p.shape),
                "exp_avg_sq": torch.from_numpy(saved[f"optimizer/{i}/exp_avg_sq"].copy()).reshape(p.shape),
            }


def optimise_embedding(
    recipe: Recipe,
    state: EmbedOptState,
    evaluate: Callable[[list[np.ndarray], int], list[EvalResult]],
    *,
    model: torch.nn.Module,
    seed: int = 0,
    mode: str = "embedding",
    prompt_embedding: np.ndarray | None = None,
    restore: Callable[[torch.optim.Optimizer], None] | None = None,
    on_epoch: Callable[[EmbedOptState, torch.optim.Optimizer | None], None] | None = None,
    stop_after: int | None = None,
    sampling_threads: int | None = None,
) -> EmbedOptState:
    """Algorithm 1 from ``state`` to ``recipe.embed_opt.epochs`` epochs.

    Parameters
    ----------
    state : where the run stands (a fresh one starts at the null condition or the prompt's).
    evaluate : ``evaluate(samples, epoch)`` -> one :class:`EvalResult` per sample (robotize + simulate).
    model : the prior; frozen except in ``finetune`` mode, where it is trained in place.
    mode : ``embedding`` (train c), ``finetune`` (train the prior) or ``text`` (c = prompt, no training).
    prompt_embedding : the starting condition; hashed into the run's random stream.
    restore : called once with the optimiser of a resumed ``finetune`` run (embedding mode keeps
        its Adam state in ``state.optimizer``).
    on_epoch : ``on_epoch(state, optimiser)`` after every epoch (checkpoints, progress).
    stop_after : stop after this many epochs in this call (a test's stand-in for a kill).
    sampling_threads : torch's CPU threads while the prior samples an epoch's batch (None: as set).
        Evaluation workers are idle then, so a run that fans out samples on every core.
    """
    if mode not in MODES:
        raise DiffusebotError(f"`mode` must be one of {', '.join(MODES)}, got '{mode}'")
    cfg = recipe.embed_opt
    cond_dim = model.config.cond_dim
    if state.embedding.shape != (cond_dim,):
        raise DiffusebotError(f"embedding has shape {state.embedding.shape}, the prior expects ({cond_dim},)")
    schedule = Schedule.cosine()
    to_condition, params = _condition(cfg, state, mode, prompt_embedding, cond_dim)
    trained = params[0] if params else None  # c, or w with space captions; None outside embedding mode

    def condition() -> torch.Tensor:
        return to_condition(trained)

    paired = cfg.accept == "paired" and mode == "embedding"
    for p in model.parameters():
        p.requires_grad_(mode == "finetune")
    if mode == "finetune":
        params = list(model.parameters())
    lr = cfg.finetune_learning_rate if mode == "finetune" else cfg.learning_rate * state.step_scale
    opt = torch.optim.Adam(params, lr=lr) if params else None
    if opt is not None and mode == "embedding" and state.optimizer:
        load_adam_arrays(opt, params, state.optimizer)
    if opt is not None and restore is not None:
        restore(opt)

    stream = run_stream(recipe.task, prompt_embedding)

    def draw(c: torch.Tensor, epoch: int) -> np.ndarray:
        # Algorithm 1: generate x0 ~ p(x0 | c) with classifier-free guidance (Eq. 3).
        with torch_threads(sampling_threads):
            out = sample(model, c.detach(), n=cfg.samples_per_epoch, steps=recipe.prior.steps,
                         method=recipe.prior.sampler, guidance=recipe.prior.guidance_scale,
                         generator=epoch_generator(seed, stream, epoch, 0), precision=recipe.prior.precision)
        return out.x0.numpy().astype(np.float32)

    epochs_this_call = 0
    while state.epochs_done < cfg.epochs:
        if stop_after is not None and epochs_this_call >= stop_after:
            break
        epoch = state.epochs_done
        started = time.perf_counter()
        model.eval()
        tested = paired and state.incumbent is not None
        x0 = draw(condition(), epoch)
        if tested:
            # the same x_T and sampler noise under the c the step came from: a paired test of the step
            x0 = np.concatenate([x0, draw(to_condition(torch.from_numpy(state.incumbent)), epoch)])
        # Evaluate with physics-based simulation, then D <- Filter(D u {x0, l}).
        results = evaluate(list(x0), epoch)
        scores = np.array([r.score for r in results], np.float32)
        gain = 0.0
        if tested:
            n = cfg.samples_per_epoch
            diff = scores[:n].astype(np.float64) - scores[n:]
            gain = float(diff.mean())
            margin = cfg.accept_margin * (diff.std(ddof=1) / np.sqrt(n) if n > 1 else 0.0)
            if not gain > margin:  # the step did not help on shared noise: undo it, and take the next smaller
                with torch.no_grad():
                    trained.copy_(torch.from_numpy(state.incumbent))
                # Adam's moments too: kept, they would steer the next step along the undone one
                opt.state.clear()
                load_adam_arrays(opt, params, state.incumbent_optimizer)
                state.step_scale *= cfg.accept_shrink
                for group in opt.param_groups:
                    group["lr"] = cfg.learning_rate * state.step_scale
            state.incumbent, state.incumbent_optimizer = None, {}
        state.buffer = state.buffer.add(x0, scores).filter(cfg.buffer_size, cfg.top_k)
        loss_value = float("nan")
        # with accept paired the last epoch only tests: an untested step is not returned
        trains = not paired or epoch < cfg.epochs - 1
        if opt is not None and trains and len(state.buffer) >= cfg.min_buffer_size:
            if paired:
                state.incumbent = trained.detach().numpy().astype(np.float32).copy()
                state.incumbent_optimizer = adam_arrays(opt, params)
            gen = epoch_generator(seed, stream, epoch, 1)
            if cfg.train_on == "advantage":
                loss_value = _train_advantage(model, condition, opt, x0, scores, cfg.batch_size,
                                              cfg.train_iters_per_epoch, schedule, gen)
            else:
                pool, rule = state.buffer, cfg.train_on
                if cfg.train_on == "epoch":  # this epoch's samples only, not the best-ever list
                    pool, rule = Buffer.empty(x0.shape[1]).add(x0, scores), "topk"
                loss_value = _train(model, condition, opt, pool, pool.training_weights(cfg.top_k, rule),
                                    x0 if cfg.baseline == "fresh" else None, cfg.batch_size,
                                    cfg.train_iters_per_epoch, schedule, gen)
        top = np.sort(state.buffer.scores)[::-1][: cfg.top_k]
        row = {
            "mean_score": float(scores.mean()),
            "max_score": float(scores.max()),
            "topk_mean_score": float(top.mean()),
            "failed": float(sum(r.failed for r in results)),
            "loss": loss_value,
            "paired_gain": gain,
            "step_scale": state.step_scale,
            "wall_s": time.perf_counter() - started,
        }
        for name in HISTORY_COLUMNS:
            state.history[name].append(row[name])
        state.embedding = condition().detach().numpy().astype(np.float32)
        if cfg.space == "captions" and mode == "embedding":
            state.coordinates = trained.detach().numpy().astype(np.float32)
        state.optimizer = adam_arrays(opt, params) if opt is not None and mode == "embedding" else {}
        state.epochs_done += 1
        epochs_this_call += 1
        if on_epoch is not None:
            on_epoch(state, opt)
    return state


def _condition(
    cfg, state: EmbedOptState, mode: str, prompt_embedding: np.ndarray | None, cond_dim: int
) -> tuple[Callable[[torch.Tensor | None], torch.Tensor], list[torch.Tensor]]:
    """The condition c as a function of the trained tensor, and that tensor (none outside
    ``embedding`` mode): c itself, or with ``space: captions`` the coordinates w of
    c = c_start + w B."""
    if mode != "embedding":
        fixed = torch.tensor(state.embedding)
        return (lambda _: fixed), []
    if cfg.space == "full":
        return (lambda c: c), [torch.tensor(state.embedding, requires_grad=True)]
    basis = torch.from_numpy(load_basis(cfg.rank))
    if basis.shape[1] != cond_dim:
        raise DiffusebotError(f"the caption basis has {basis.shape[1]} dimensions, the prior's condition {cond_dim}")
    start = torch.zeros(cond_dim) if prompt_embedding is None else torch.from_numpy(np.asarray(prompt_embedding, np.float32))
    w = torch.tensor(np.zeros(cfg.rank, np.float32) if state.coordinates is None else state.coordinates,
                     requires_grad=True)
    return (lambda coords: start + coords @ basis), [w]


def _train(
    model: torch.nn.Module,
    condition: Callable[[], torch.Tensor],
    opt: torch.optim.Adam,
    buffer: Buffer,
    weights: np.ndarray,
    baseline: np.ndarray | None,
    batch_size: int,
    iters: int,
    schedule: Schedule,
    gen: torch.Generator,
) -> float:
    """``iters`` Adam steps of Eq. 5 on batches drawn from the buffer with probabilities ``weights``
    (with replacement), less the same loss on ``baseline`` samples if given; returns the mean Eq. 5
    loss (without the baseline)."""
    losses = []
    p = torch.from_numpy(weights)
    for _ in range(iters):
        idx = torch.multinomial(p, batch_size, replacement=True, generator=gen)
        x0 = torch.from_numpy(buffer.points[idx.numpy()])
        t = torch.randint(0, schedule.T, (batch_size,), generator=gen)
        noise = torch.randn(x0.shape, generator=gen)
        cond = condition().expand(batch_size, -1)
        # Eq. 5: min_c E ||eps - eps_theta(x_t(x0, eps, t), t, c)||^2 over x0 from D's top-k (its best samples)
        loss = denoising_loss(model, x0, cond, t, noise, schedule)
        objective = loss
        if baseline is not None:
            own = torch.randint(0, len(baseline), (batch_size,), generator=gen)
            # the control variate: the loss of the epoch's own samples at the same t and noise
            objective = loss - denoising_loss(model, torch.from_numpy(baseline[own.numpy()]), cond, t, noise, schedule)
        opt.zero_grad(set_to_none=True)
        objective.backward()
        opt.step()
        losses.append(float(loss.detach()))
    return float(np.mean(losses))


def _train_advantage(
    model: torch.nn.Module,
    condition: Callable[[], torch.Tensor],
    opt: torch.optim.Adam,
    points: np.ndarray,
    scores: np.ndarray,
    repeats: int,
    iters: int,
    schedule: Schedule,
    gen: torch.Generator,
) -> float:
    """``iters`` Adam steps on mean_r mean_i a_i L(x_i, t_r, eps_r), with a_i the z-scored ``scores``
    of the epoch's samples ``points`` and ``repeats`` draws of (t, eps) shared by all samples;
    returns the mean Eq. 5 loss (unweighted). Equal scores give a = 0: c gets no gradient."""
    s = scores.astype(np.float64)
    spread = s.std()
    a = torch.from_numpy(((s - s.mean()) / spread if spread > 0 else np.zeros_like(s)).astype(np.float32))
    n = len(points)
    x0 = torch.from_numpy(np.asarray(points, np.float32)).repeat(repeats, 1, 1)  # repeat-major
    weights = a.repeat(repeats)
    losses = []
    for _ in range(iters):
        t = torch.randint(0, schedule.T, (repeats,), generator=gen).repeat_interleave(n)
        noise = torch.randn((repeats, *x0.shape[1:]), generator=gen).repeat_interleave(n, dim=0)
        loss = denoising_loss(model, x0, condition().expand(len(x0), -1), t, noise, schedule, per_sample=True)
        # the policy gradient of E[score] with Eq. 5's loss as -log p(x0 | c): good samples' loss down, poor ones' up
        objective = torch.mean(weights * loss)
        opt.zero_grad(set_to_none=True)
        objective.backward()
        opt.step()
        losses.append(float(loss.detach().mean()))
    return float(np.mean(losses))
