"""``diffusebot generate``: sample point clouds from the prior for a prompt, an optimised
embedding or a task, optionally composed with human feedback text."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from ..errors import DiffusebotError
from .device import resolve_device
from .sampler import sample
from .text import check_text, embed_prompts
from .weights import load_prior

EMBEDDINGS_DIR = Path(__file__).parent / "embeddings"


@dataclass
class Generated:
    points: np.ndarray  # (S, P, 3) float32
    embedding: np.ndarray  # (D,) float32, the primary condition
    attrs: dict = field(default_factory=dict)
    parents: list[Path] = field(default_factory=list)


def load_embedding_file(path: Path, dim: int) -> np.ndarray:
    """A condition vector from an embedding artifact (``.h5`` from embed-opt) or a ``.npy``."""
    path = Path(path)
    if not path.is_file():
        raise DiffusebotError(f"{path}: no such embedding file")
    if path.suffix == ".npy":
        try:
            vec = np.load(path, allow_pickle=False)
        except (OSError, ValueError) as exc:
            raise DiffusebotError(f"{path}: not a readable .npy array ({exc})") from None
    else:
        from ..artifacts import read_artifact

        vec = read_artifact(path, kind=("embedding", "samples")).data.get("embedding")
        if vec is None:
            raise DiffusebotError(f"{path}: holds no 'embedding' dataset")
    vec = np.asarray(vec)
    if vec.dtype.kind != "f" or vec.shape != (dim,):
        raise DiffusebotError(f"{path}: embedding must be a float vector of shape ({dim},), got "
                              f"{vec.dtype} {vec.shape}")
    if not np.all(np.isfinite(vec)):
        raise DiffusebotError(f"{path}: embedding holds NaN or Inf")
    return vec.astype(np.float32)


def task_embedding_path(task: str) -> Path:
    return EMBEDDINGS_DIR / f"{task.replace('-', '_')}.npy"


MAX_SAMPLES = 10_000
POINTS_RANGE = (32, 65_536)


def _text(prompt: str, what: str, encoder_name: str) -> np.ndarray:
    check_text(prompt, what)
    if not prompt.strip():
        raise DiffusebotError(f"{what} is empty: give some text, e.g. \"a four-legged animal\"")
    if encoder_name != "all-MiniLM-L6-v2":
        raise DiffusebotError(f"{what}: these weights need the {encoder_name} text encoder, which is not "
                              f"available offline; pass `embedding` FILE instead")
    return embed_prompts([prompt.strip()])[0]


def generate_samples(
    prompt: str | None = None,
    *,
    n: int = 4,
    seed: int = 0,
    steps: int = 128,
    method: str = "ddpm",
    guidance: float = 3.0,
    embedding: Path | str | None = None,
    task: str | None = None,
    feedback: str | None = None,
    feedback_scale: float = 1.0,
    weights: Path | None = None,
    n_points: int | None = None,
    on_step=None,
    precision: str = "fp32",
    device: str = "cpu",
) -> Generated:
    """Draw ``n`` samples.  Exactly one of ``prompt``, ``embedding`` (a file, or ``"null"`` for the
    null condition, zeros) or ``task`` (a shipped task embedding) is the primary condition, guided
    with scale ``guidance`` (Eq. 3); ``feedback`` text is composed with it at ``feedback_scale``
    (appendix "Incorporating human feedback")."""
    given = [name for name, v in (("`prompt`", prompt), ("`embedding`", embedding), ("`task`", task))
             if v is not None]
    if len(given) != 1:
        raise DiffusebotError("give exactly one of `prompt`, `embedding` or `task`"
                              + (f" (got {', '.join(given)})" if given else ""))
    if not 1 <= n <= MAX_SAMPLES:
        raise DiffusebotError(f"`n` must be in 1..{MAX_SAMPLES}, got {n}")
    if n_points is not None and not POINTS_RANGE[0] <= n_points <= POINTS_RANGE[1]:
        raise DiffusebotError(f"`points` must be in {POINTS_RANGE[0]}..{POINTS_RANGE[1]}, got {n_points}")
    if not (np.isfinite(guidance) and np.isfinite(feedback_scale)):
        raise DiffusebotError(f"`guidance` and `feedback_scale` must be finite numbers, got {guidance} and {feedback_scale}")
    if not 1 <= steps <= 1024:
        raise DiffusebotError(f"`steps` must be in 1..1024, got {steps}")
    if precision not in ("fp32", "bf16"):
        raise DiffusebotError(f"`precision` must be fp32 or bf16, got '{precision}'")
    where = resolve_device(device)
    model, meta = load_prior(weights)
    model.to(where)
    dim = model.config.cond_dim
    parents: list[Path] = []
    if prompt is not None:
        cond = _text(prompt, "`prompt`", meta["encoder"])
    elif embedding == "null":
        cond = np.zeros(dim, np.float32)
    elif embedding is not None:
        cond = load_embedding_file(embedding, dim)
        parents.append(Path(embedding))
    else:
        path = task_embedding_path(task)
        if not path.is_file():
            raise DiffusebotError(f"`task` {task}: no shipped embedding at {path}; run "
                                  f"embedding optimisation for it and pass `embedding` FILE")
        cond = load_embedding_file(path, dim)
    extra = []
    if feedback is not None:
        extra.append((torch.from_numpy(_text(feedback, "`feedback`", meta["encoder"])), feedback_scale))
    gen = torch.Generator().manual_seed(int(seed))
    with torch.no_grad():
        res = sample(model, torch.from_numpy(cond), n=n, steps=steps, method=method, guidance=guidance,
                     extra=extra, generator=gen, n_points=n_points, on_step=on_step, precision=precision)
    name = meta.get("name", Path(meta["source"]).name)
    if "step" in meta:
        name += f" (step {meta['step']})"
    attrs = {"prompt": prompt or "", "model": name, "encoder": meta["encoder"], "sampler": method,
             "steps": steps, "precision": precision, "guidance": float(guidance), "feedback": feedback or "",
             "feedback_scale": float(feedback_scale), "task": task or ""}
    return Generated(res.x0.cpu().numpy().astype(np.float32), cond.astype(np.float32), attrs, parents)
