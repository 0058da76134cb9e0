"""``diffusebot embed-opt`` as a run: checkpoints every epoch (resumable, keyed by content), the
worker pool that scores the samples, progress, the run folder's config and learning curve. The
algorithm (Algorithm 1, Eq. 5) is :mod:`diffusebot_cli.design.embed_opt`."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch

from diffusebot_cli import console
from diffusebot_cli.artifacts import atomic_path, read_artifact, sha256_file, write_artifact
from diffusebot_cli.design.buffer import Buffer
from diffusebot_cli.design.cache_key import Parts, code_hash, condition_hash, key_mismatch, key_record, recipe_hash, weights_hash
from diffusebot_cli.design.embed_opt import HISTORY_COLUMNS, MODES, EmbedOptState, optimise_embedding
from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.prior.caption_space import BASIS_FILE
from diffusebot_cli.prior.weights import load_prior, save_weights
from diffusebot_cli.recipes import Recipe, recipe_to_dict
from diffusebot_cli.runs.evaluate import Evaluator, evaluate_all, idle_worker_threads


def checkpoint_parts(
    recipe: Recipe, *, seed: int, weights_sha256: str, prompt_embedding: np.ndarray | None
) -> dict[str, str | int]:
    """The parts of a checkpoint's content key: recipe, seed, prior weights, starting condition and
    the scoring code (resuming across a simulator change would mix two simulators' scores); with
    ``embed_opt.space: captions`` the caption basis too."""
    parts = {
        "recipe": recipe_hash(recipe),
        "seed": seed,
        "weights": weights_sha256,
        "condition": condition_hash(prompt_embedding),
        "code": code_hash(),
    }
    if recipe.embed_opt.space == "captions":
        parts["basis"] = sha256_file(BASIS_FILE)
    return parts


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
    if state.coordinates is not None:
        data["coordinates"] = state.coordinates.astype(np.float32)
    if state.incumbent is not None:
        data["incumbent"] = state.incumbent.astype(np.float32)
        data.update({f"incumbent_{k}": v for k, v in state.incumbent_optimizer.items()})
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
            "step_scale": state.step_scale,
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
    incumbent_optimizer = {k.removeprefix("incumbent_"): v for k, v in d.items() if k.startswith("incumbent_optimizer/")}
    state = EmbedOptState(d["embedding"], buffer, int(art.attrs["epochs_done"]), history, optimizer,
                          d.get("coordinates"), d.get("incumbent"), incumbent_optimizer,
                          float(art.attrs.get("step_scale", 1.0)))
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
    """Run Algorithm 1 (:func:`~diffusebot_cli.design.embed_opt.optimise_embedding`) to
    ``recipe.embed_opt.epochs`` epochs, checkpointing to ``out`` every epoch.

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
        raise DiffusebotError(f"`mode` must be one of {', '.join(MODES)}, got '{mode}'")
    if mode == "text" and prompt_embedding is None:
        raise DiffusebotError("`mode` text needs `prompt`")
    parts = checkpoint_parts(recipe, seed=seed, weights_sha256=weights_sha256, prompt_embedding=prompt_embedding)
    if resume:
        if not out.exists():
            raise DiffusebotError(f"{out}: no checkpoint to resume")
        state, _ = load_state(out, recipe, mode=mode)
        stale = checkpoint_mismatch(out, parts)
        if stale:
            raise DiffusebotError(f"{out}: checkpoint was made with other settings ({stale}); resume with the same ones")
    else:
        start = np.zeros(model.config.cond_dim, np.float32) if prompt_embedding is None else prompt_embedding
        state = EmbedOptState(np.asarray(start, np.float32), Buffer.empty(model.config.n_ctx))

    def evaluate(samples: list[np.ndarray], epoch: int):
        return evaluate_all(evaluator_factory, samples, workers=workers, ray_address=ray_address,
                            description=f"epoch {epoch + 1}: simulating")

    with console.progress(f"embed-opt {recipe.task} ({mode})", recipe.embed_opt.epochs) as bar:
        bar.advance(state.epochs_done)

        def on_epoch(state: EmbedOptState, opt: torch.optim.Optimizer | None) -> None:
            save_state(out, state, recipe, seed=seed, mode=mode, prompt=prompt, parts=parts)
            if mode == "finetune":
                _save_finetuned(out, model, opt, state.epochs_done)
            bar.update(description=f"embed-opt {recipe.task}: mean {state.history['mean_score'][-1]:.4f} "
                                   f"max {state.history['max_score'][-1]:.4f}")
            bar.advance()

        restore = (lambda opt: _load_finetuned(out, model, opt)) if resume and mode == "finetune" else None
        return optimise_embedding(recipe, state, evaluate, model=model, seed=seed, mode=mode,
                                  prompt_embedding=prompt_embedding, restore=restore, on_epoch=on_epoch,
                                  stop_after=stop_after,
                                  sampling_threads=idle_worker_threads(workers, ray_address))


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
    from diffusebot_cli.sim.runtime import check_arch

    if mode not in MODES:
        raise DiffusebotError(f"`mode` must be one of {', '.join(MODES)}, got '{mode}'")
    check_text(prompt, "`prompt`")
    if mode == "text" and not prompt.strip():
        raise DiffusebotError("`mode` text needs a non-empty `prompt`")
    arch = check_arch(arch or recipe.sim.arch)
    if resume and force:
        raise DiffusebotError("give `resume` (continue the run) or `force` (start it over), not both")
    if resume and not Path(out).exists():
        raise DiffusebotError(f"{out}: no checkpoint to resume")
    if Path(out).exists() and not (resume or force):
        raise DiffusebotError(f"{out}: holds an embed-opt run already; pass `resume` to continue it or `force` "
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
