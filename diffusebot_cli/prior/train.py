"""Training the shipped prior on the procedural shape corpus (``diffusebot train-prior``).

Loss: Eq. 2 (``denoise_objective``), the simple epsilon MSE with t uniform over the T steps;
the condition is dropped (set to the zero null vector) with probability ``cond_drop`` so the one
network also gives the unconditional score that classifier-free guidance (Eq. 3) needs.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from pathlib import Path

import torch
import yaml

from ..recipes import RecipeError, _apply_override, _build, _merge
from .schedule import Schedule
from .transformer import TransformerConfig


@dataclass
class CorpusConfig:
    per_family: int = 400
    points: int = 1024  # stored per shape; each step draws ``TrainConfig.points`` of them
    seed: int = 0
    file: str = ""  # a packed corpus (``train-prior --pack``): points and caption vectors, nothing to build


@dataclass
class ModelConfig:
    width: int = 128
    layers: int = 4
    heads: int = 4


@dataclass
class TrainConfig:
    """One training run; ``recipes/prior.yaml`` holds the numbers of the shipped prior."""

    corpus: CorpusConfig = field(default_factory=CorpusConfig)
    model: ModelConfig = field(default_factory=ModelConfig)
    points: int = 512
    sample_points: int = 512  # default point count at generation (the model is a set model)
    batch_size: int = 32
    lr: float = 5e-4
    min_lr_frac: float = 0.1
    weight_decay: float = 0.01
    warmup_steps: int = 200
    max_steps: int = 20000
    max_minutes: float = 0.0  # 0: no wall-clock budget
    ema_decay: float = 0.999
    cond_drop: float = 0.1
    grad_clip: float = 1.0
    bf16: bool = True
    device: str = "auto"  # auto (CUDA when there is a GPU), cpu, cuda or cuda:N
    threads: int = 1
    seed: int = 0
    init: str = ""  # weights file the model and its EMA start from (fine-tuning); "shipped": the package's prior
    log_every: int = 25
    checkpoint_every: int = 250
    sheet_every: int = 1000
    sheet_prompts: list[str] = field(default_factory=lambda: [
        "a four-legged animal", "a six-legged insect", "a ball", "a table", "a spring", "an arch"])


def load_train_config(path: Path, profile: str = "full", overrides: list[str] | tuple[str, ...] = ()) -> TrainConfig:
    """``recipes/prior.yaml``: a ``train:`` base section merged with ``profiles.<profile>``."""
    path = Path(path)
    if not path.exists():
        raise RecipeError(f"{path}: no such recipe file")
    try:
        raw = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as exc:
        raise RecipeError(f"{path}: not valid YAML ({exc.__class__.__name__})") from None
    profiles = raw.get("profiles") or {}
    if profile not in profiles:
        raise RecipeError(f"{path}: no profile '{profile}' (has {', '.join(profiles) or 'none'})")
    tree = _merge(raw.get("train") or {}, profiles[profile] or {})
    for o in overrides:
        _apply_override(tree, o)
    corpus = _build(CorpusConfig, tree.pop("corpus", {}) or {}, "corpus")
    model = _build(ModelConfig, tree.pop("model", {}) or {}, "model")
    cfg = _build(TrainConfig, tree, "")
    cfg.corpus, cfg.model = corpus, model
    if cfg.points > cfg.corpus.points and not cfg.corpus.file:
        raise RecipeError(f"{path}: points ({cfg.points}) exceeds corpus.points ({cfg.corpus.points})")
    return cfg


def model_config(cfg: TrainConfig, cond_dim: int) -> TransformerConfig:
    return TransformerConfig(input_channels=3, output_channels=3, n_ctx=cfg.points, width=cfg.model.width,
                             layers=cfg.model.layers, heads=cfg.model.heads, cond_dim=cond_dim)


def denoising_loss(model, x0: torch.Tensor, cond: torch.Tensor, t: torch.Tensor, noise: torch.Tensor,
                   schedule: Schedule | None = None, per_sample: bool = False) -> torch.Tensor:
    """E||eps - eps_theta(x_t(x0, eps, t), t, c)||^2 (Eq. 2; Eq. 5 when x0 are the model's own
    samples and only ``cond`` requires grad, as embedding optimisation does).  ``t`` are
    original-scale integer timesteps; returns the mean over batch, points and channels, or with
    ``per_sample`` one mean per batch element, shape (B,)."""
    schedule = schedule or Schedule.cosine()
    x_t = schedule.q_sample(x0, t, noise)
    out = model(x_t, t.float(), cond)
    squared = (out[..., : x0.shape[-1]].float() - noise) ** 2
    return squared.flatten(1).mean(1) if per_sample else torch.mean(squared)


class EMA:
    """Exponential moving average of parameters, with the usual warm-up of the decay."""

    def __init__(self, model: torch.nn.Module, decay: float):
        self.decay = decay
        self.model = copy.deepcopy(model).eval()
        for p in self.model.parameters():
            p.requires_grad_(False)

    @torch.no_grad()
    def update(self, model: torch.nn.Module, step: int) -> None:
        d = min(self.decay, (1 + step) / (10 + step))
        for pe, p in zip(self.model.parameters(), model.parameters()):
            pe.mul_(d).add_(p.detach(), alpha=1 - d)


def lr_at(cfg: TrainConfig, step: int, elapsed_s: float) -> float:
    """Linear warm-up, then cosine decay to ``min_lr_frac`` over the budget: whichever of
    ``max_steps`` or ``max_minutes`` runs out first sets how far along the decay we are."""
    if step < cfg.warmup_steps:
        return cfg.lr * (step + 1) / cfg.warmup_steps
    frac = step / cfg.max_steps
    if cfg.max_minutes > 0:
        frac = max(frac, elapsed_s / (60 * cfg.max_minutes))
    frac = min(frac, 1.0)
    return cfg.lr * (cfg.min_lr_frac + (1 - cfg.min_lr_frac) * 0.5 * (1 + math.cos(math.pi * frac)))
