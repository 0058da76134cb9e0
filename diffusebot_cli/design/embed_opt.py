"""Embedding optimisation (paper Sec. 2.4, Algorithm 1, Eq. 5, Table 3).

Each epoch draws samples x0 ~ p(x0 | c) from the frozen prior, scores them in the simulator with
the task's prescribed controller, adds them to the online dataset D (Filter: newest plus top-k),
and, once D holds ``min_buffer_size`` samples, takes ``train_iters_per_epoch`` Adam steps on the
denoising loss of Eq. 5 over batches of D, updating only the condition c.

Eq. 5's batches are drawn from the Filter's top-k list (``embed_opt.train_on``: ``topk``, the
paper's "sampling distribution biased toward higher task performance"; ``weighted`` draws from all
of D with score-softmax weights), so c is fitted to the samples selected for their score.

All randomness of epoch e comes from generators seeded with (seed, stream, e, purpose), where the
stream is a hash of the task and the starting condition, so two tasks (or two prompts) run with the
same seed draw different samples, and a run killed after epoch e and resumed from its checkpoint
gives the same results as an uninterrupted run.
Ablations of Table 5: ``mode="finetune"`` trains the prior's weights with c fixed at the null
condition; ``mode="text"`` fixes c to a prompt's embedding and trains nothing.
"""

from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from diffusebot_cli import console
from diffusebot_cli.artifacts import atomic_path, read_artifact, write_artifact
from diffusebot_cli.design.buffer import Buffer
from diffusebot_cli.design.cache_key import Parts, code_hash, condition_hash, key_mismatch, key_record, recipe_hash, weights_hash
from diffusebot_cli.design.evaluate import Evaluator, evaluate_all
from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.prior.sampler import sample
from diffusebot_cli.prior.schedule import Schedule
from diffusebot_cli.prior.train import denoising_loss
from diffusebot_cli.prior.weights import load_prior, save_weights
from diffusebot_cli.recipes import Recipe, recipe_to_dict

MODES = ("embedding", "finetune", "text")
HISTORY_COLUMNS = ("mean_score", "max_score", "topk_mean_score", "failed", "loss", "wall_s")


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


def _adam_state(opt: torch.optim.Adam, params: list[torch.Tensor]) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    for i, p in enumerate(params):
        st = opt.state.get(p)
        if st:
            out[f"optimizer/{i}/exp_avg"] = st["exp_avg"].detach().numpy().astype(np.float32)
            out[f"optimizer/{i}/exp_avg_sq"] = st["exp_avg_sq"].detach().numpy().astype(np.float32)
            out[f"optimizer/{i}/step"] = np.asarray([float(st["step"])], np.float32)
    return out


def _load_adam_state(opt: torch.optim.Adam, params: list[torch.Tensor], saved: dict[str, np.ndarray]) -> None:
    for i, p in enumerate(params):
        if f"optimizer/{i}/step" in saved:
            opt.state[p] = {
                "step": torch.tensor(float(saved[f"optimizer/{i}/step"][0])),
                "exp_avg": torch.from_numpy(saved[f"optimizer/{i}/exp_avg"].copy()).reshape(p.shape),
                "exp_avg_sq": torch.from_numpy(saved[f"optimizer/{i}/exp_avg_sq"].copy()).reshape(p.shape),
            }


def checkpoint_parts(
    recipe: Recipe, *, seed: int, weights_sha256: str, prompt_embedding: np.ndarray | None
) -> dict[str, str | int]:
    """The parts of a checkpoint's content key: recipe, seed, prior weights, starting condition and
    the scoring code (resuming across a simulator change would mix two simulators' scores)."""
    return {
        "recipe": recipe_hash(recipe),
        "seed": seed,
        "weights": weights_sha256,
        "condition": condition_hash(prompt_embedding),
        "code": code_hash(),
    }


def checkpoint_mismatch(path: Path, parts: Parts) -> str | None:
    """None if the checkpoint at ``path`` was made from ``parts``, else the difference in words."""
    saved = read_artifact(path, "embedding").attrs.get("content_key")
    return key_mismatch(json.loads(saved) if saved else {}, parts)


def save_state(
    path: Path, state: EmbedOptState, recipe: Recipe, *, seed: int, mode: str, prompt: str, parts: Parts
) -> Path:
    """Write the run state atomically (the checkpoint of every epoch), keyed by ``parts``."""
    data: dict[str, np.ndarray] = {"embedding": state.embedding.astype(np.float32)}
    if len(state.buffer):
        data["buffer/points"] = state.buffer.points
        data["buffer/scores"] = state.buffer.scores
        data["buffer/order"] = state.buffer.order
    if state.epochs_done:
        for name, values in state.history.items():
            data[f"history/{name}"] = np.asarray(values, np.float32)
    data.update(state.optimizer)
    return write_artifact(
        path,
        "embedding",
        data,
        config=recipe_to_dict(recipe),
        seed=seed,
        attrs={
            "task": recipe.task,
            "mode": mode,
            "prompt": prompt,
            "epochs_done": state.epochs_done,
            "content_key": json.dumps(key_record(**parts)),
        },
    )


def load_state(path: Path, recipe: Recipe, *, mode: str) -> tuple[EmbedOptState, int]:
    """The state and seed of a checkpoint, refusing one from another task, profile or mode."""
    art = read_artifact(path, "embedding")
    if art.attrs.get("mode") != mode or art.config.get("task") != recipe.task:
        raise DiffusebotError(
            f"{path}: checkpoint is a {art.attrs.get('mode')} run of {art.config.get('task')}, "
            f"cannot resume it as a {mode} run of {recipe.task}"
        )
    if art.config.get("embed_opt") != recipe_to_dict(recipe)["embed_opt"]:
        raise DiffusebotError(f"{path}: checkpoint was made with other embed_opt settings; resume with the same recipe")
    d = art.data
    if "buffer/points" not in d or "buffer/order" not in d:
        raise DiffusebotError(f"{path}: checkpoint holds no buffer (not written by embed-opt?)")
    buffer = Buffer(d["buffer/points"], d["buffer/scores"], d["buffer/order"])
    history = {c: d[f"history/{c}"].tolist() if f"history/{c}" in d else [] for c in HISTORY_COLUMNS}
    optimizer = {k: v for k, v in d.items() if k.startswith("optimizer/")}
    state = EmbedOptState(d["embedding"], buffer, int(art.attrs["epochs_done"]), history, optimizer)
    return state, int(art.seed or 0)


def run_embed_opt(
    recipe: Recipe,
    out: Path,
    evaluator_factory: Callable[[], Evaluator],
    *,
    model: torch.nn.Module,
    weights_sha256: str,
    seed: int = 0,
    mode: str = "embedding",
    prompt_embedding: np.ndarray | None = None,
    prompt: str = "",
    resume: bool = False,
    workers: int = 0,
    ray_address: str | None = None,
    stop_after: int | None = None,
) -> EmbedOptState:
    """Run Algorithm 1 to ``recipe.embed_opt.epochs`` epochs, checkpointing to ``out`` every epoch.

    Parameters
    ----------
    evaluator_factory : builds the evaluator that scores one sample (robotize + simulate).
    model : the prior; frozen except in ``finetune`` mode, where it is trained in place.
    weights_sha256 : SHA-256 of the weights file ``model`` was loaded from (part of the checkpoint's key).
    mode : ``embedding`` (train c), ``finetune`` (train the prior) or ``text`` (c = prompt, no training).
    prompt_embedding : the condition of ``text`` mode (also the starting c of ``embedding`` mode if given).
    resume : continue from the checkpoint at ``out``; refused if it was made from another recipe,
        seed, weights or condition.
    stop_after : stop after this many epochs in this call (a test's stand-in for a kill).
    """
    if mode not in MODES:
        raise DiffusebotError(f"--mode must be one of {', '.join(MODES)}, got '{mode}'")
    if mode == "text" and prompt_embedding is None:
        raise DiffusebotError("--mode text needs --prompt")
    cfg = recipe.embed_opt
    cond_dim = model.config.cond_dim
    schedule = Schedule.cosine()
    parts = checkpoint_parts(recipe, seed=seed, weights_sha256=weights_sha256, prompt_embedding=prompt_embedding)
    if resume:
        if not out.exists():
            raise DiffusebotError(f"{out}: no checkpoint to resume")
        state, _ = load_state(out, recipe, mode=mode)
        stale = checkpoint_mismatch(out, parts)
        if stale:
            raise DiffusebotError(f"{out}: checkpoint was made with other settings ({stale}); resume with the same ones")
    else:
        start = np.zeros(cond_dim, np.float32) if prompt_embedding is None else np.asarray(prompt_embedding, np.float32)
        state = EmbedOptState(start, Buffer.empty(model.config.n_ctx))
    if state.embedding.shape != (cond_dim,):
        raise DiffusebotError(f"{out}: embedding has shape {state.embedding.shape}, the prior expects ({cond_dim},)")

    c = torch.tensor(state.embedding, requires_grad=(mode == "embedding"))
    for p in model.parameters():
        p.requires_grad_(mode == "finetune")
    params = [c] if mode == "embedding" else list(model.parameters()) if mode == "finetune" else []
    lr = cfg.finetune_learning_rate if mode == "finetune" else cfg.learning_rate
    opt = torch.optim.Adam(params, lr=lr) if params else None
    if opt is not None and resume:
        if mode == "embedding":
            _load_adam_state(opt, params, state.optimizer)
        else:
            _load_finetuned(out, model, opt)

    stream = run_stream(recipe.task, prompt_embedding)
    epochs_this_call = 0
    with console.progress(f"embed-opt {recipe.task} ({mode})", cfg.epochs) as bar:
        bar.advance(state.epochs_done)
        while state.epochs_done < cfg.epochs:
            if stop_after is not None and epochs_this_call >= stop_after:
                break
            epoch = state.epochs_done
            started = time.perf_counter()
            model.eval()
            # Algorithm 1: generate x0 ~ p(x0 | c) with classifier-free guidance (Eq. 3).
            x0 = (
                sample(
                    model,
                    c.detach(),
                    n=cfg.samples_per_epoch,
                    steps=recipe.prior.steps,
                    method=recipe.prior.sampler,
                    guidance=recipe.prior.guidance_scale,
                    generator=epoch_generator(seed, stream, epoch, 0),
                    precision=recipe.prior.precision,
                )
                .x0.numpy()
                .astype(np.float32)
            )
            # Evaluate with physics-based simulation, then D <- Filter(D u {x0, l}).
            results = evaluate_all(
                evaluator_factory,
                list(x0),
                workers=workers,
                ray_address=ray_address,
                description=f"epoch {epoch + 1}: simulating",
            )
            scores = np.array([r.score for r in results], np.float32)
            state.buffer = state.buffer.add(x0, scores).filter(cfg.buffer_size, cfg.top_k)
            loss_value = float("nan")
            if opt is not None and len(state.buffer) >= cfg.min_buffer_size:
                loss_value = _train(
                    model,
                    c,
                    opt,
                    state.buffer,
                    state.buffer.training_weights(cfg.top_k, cfg.train_on),
                    cfg.batch_size,
                    cfg.train_iters_per_epoch,
                    schedule,
                    epoch_generator(seed, stream, epoch, 1),
                )
            top = np.sort(state.buffer.scores)[::-1][: cfg.top_k]
            row = {
                "mean_score": float(scores.mean()),
                "max_score": float(scores.max()),
                "topk_mean_score": float(top.mean()),
                "failed": float(sum(r.failed for r in results)),
                "loss": loss_value,
                "wall_s": time.perf_counter() - started,
            }
            for name in HISTORY_COLUMNS:
                state.history[name].append(row[name])
            state.embedding = c.detach().numpy().astype(np.float32)
            state.optimizer = _adam_state(opt, params) if opt is not None and mode == "embedding" else {}
            state.epochs_done += 1
            epochs_this_call += 1
            save_state(out, state, recipe, seed=seed, mode=mode, prompt=prompt, parts=parts)
            if mode == "finetune":
                _save_finetuned(out, model, opt, state.epochs_done)
            bar.update(description=f"embed-opt {recipe.task}: mean {row['mean_score']:.4f} max {row['max_score']:.4f}")
            bar.advance()
    return state


def _train(
    model: torch.nn.Module,
    c: torch.Tensor,
    opt: torch.optim.Adam,
    buffer: Buffer,
    weights: np.ndarray,
    batch_size: int,
    iters: int,
    schedule: Schedule,
    gen: torch.Generator,
) -> float:
    """``iters`` Adam steps of Eq. 5 on batches drawn from the buffer with probabilities ``weights``
    (with replacement); returns the mean loss."""
    losses = []
    p = torch.from_numpy(weights)
    for _ in range(iters):
        idx = torch.multinomial(p, batch_size, replacement=True, generator=gen)
        x0 = torch.from_numpy(buffer.points[idx.numpy()])
        t = torch.randint(0, schedule.T, (batch_size,), generator=gen)
        noise = torch.randn(x0.shape, generator=gen)
        # Eq. 5: min_c E ||eps - eps_theta(x_t(x0, eps, t), t, c)||^2 over x0 from D's top-k (its best samples)
        loss = denoising_loss(model, x0, c.expand(batch_size, -1), t, noise, schedule)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
    return float(np.mean(losses))


def _save_finetuned(out: Path, model: torch.nn.Module, opt: torch.optim.Adam, epochs_done: int) -> None:
    """The finetune ablation's weights (and optimiser state for resuming) beside the checkpoint."""
    meta: dict[str, Any] = {"model": model.config.to_dict(), "source": "embed-opt finetune", "epochs": epochs_done}
    save_weights(out.with_name("finetuned.safetensors"), model.state_dict(), meta)
    with atomic_path(out.with_name("finetune_optimizer.pt")) as tmp:
        torch.save(opt.state_dict(), tmp)


def _load_finetuned(out: Path, model: torch.nn.Module, opt: torch.optim.Adam) -> None:
    weights, opt_path = out.with_name("finetuned.safetensors"), out.with_name("finetune_optimizer.pt")
    if not (weights.exists() and opt_path.exists()):
        raise DiffusebotError(f"{out.parent}: finetune run has no finetuned.safetensors/finetune_optimizer.pt to resume")
    trained, _ = load_prior(weights)
    model.load_state_dict(trained.state_dict())
    opt.load_state_dict(torch.load(opt_path, weights_only=True))


def save_learning_curve(state: EmbedOptState, path: Path, title: str) -> Path:
    """Mean, max and top-k mean score per epoch (and the Eq. 5 loss) as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    epochs = np.arange(1, state.epochs_done + 1)
    fig, (ax, ax_loss) = plt.subplots(1, 2, figsize=(9, 3.2))
    for name, style in (("mean_score", "-o"), ("max_score", "--"), ("topk_mean_score", ":")):
        ax.plot(epochs, state.history[name], style, label=name.replace("_", " "), markersize=3)
    ax.set_xlabel("epoch")
    ax.set_ylabel("task score")
    ax.legend(fontsize=8)
    ax_loss.plot(epochs, state.history["loss"], "-o", markersize=3, color="tab:red")
    ax_loss.set_xlabel("epoch")
    ax_loss.set_ylabel("Eq. 5 loss")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return path


def embed_opt_for_task(
    recipe: Recipe,
    out: Path,
    *,
    mode: str = "embedding",
    prompt: str = "",
    seed: int = 0,
    resume: bool = False,
    force: bool = False,
    workers: int = 0,
    ray_address: str | None = None,
    arch: str | None = None,
) -> EmbedOptState:
    """``diffusebot embed-opt``: the prior, the task evaluator and Algorithm 1, with the run folder's
    resolved config and learning curve written beside ``out`` (``arch`` None: the recipe's ``sim.arch``).
    An existing checkpoint at ``out`` is continued (``resume``) or replaced (``force``), never
    overwritten silently; nothing is written before the arguments are checked."""
    import yaml

    from diffusebot_cli.design.objective import evaluator_factory
    from diffusebot_cli.prior.text import check_text, embed_prompts
    from diffusebot_cli.sim.mpm import check_arch

    if mode not in MODES:
        raise DiffusebotError(f"--mode must be one of {', '.join(MODES)}, got '{mode}'")
    check_text(prompt, "--prompt")
    if mode == "text" and not prompt.strip():
        raise DiffusebotError("--mode text needs a non-empty --prompt")
    arch = check_arch(arch or recipe.sim.arch)
    if resume and force:
        raise DiffusebotError("give --resume (continue the run) or --force (start it over), not both")
    if resume and not Path(out).exists():
        raise DiffusebotError(f"{out}: no checkpoint to resume")
    if Path(out).exists() and not (resume or force):
        raise DiffusebotError(f"{out}: holds an embed-opt run already; pass --resume to continue it or --force "
                              f"to start it over")
    model, _ = load_prior(recipe.prior.weights or None)
    prompt_embedding = embed_prompts([prompt.strip()])[0] if prompt.strip() else None
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(out.with_name("config.yaml")) as tmp:
        tmp.write_text(yaml.safe_dump(recipe_to_dict(recipe), sort_keys=False))
    state = run_embed_opt(
        recipe,
        out,
        evaluator_factory(recipe, arch),
        model=model,
        weights_sha256=weights_hash(recipe.prior.weights or None),
        seed=seed,
        mode=mode,
        prompt_embedding=prompt_embedding,
        prompt=prompt,
        resume=resume,
        workers=workers,
        ray_address=ray_address,
    )
    save_learning_curve(state, out.with_suffix(".png"), f"embedding optimisation: {recipe.task} ({mode})")
    return state
