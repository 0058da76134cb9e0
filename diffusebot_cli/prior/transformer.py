"""Point-E's permutation-invariant point diffusion transformer.

The parameter names and shapes match Point-E's ``CLIPImagePointDiffusionTransformer`` with
``time_token_cond=True`` (the ``base_40m_textvec`` layout), so one class runs both the shipped
prior and a user's Point-E checkpoint.  Points are passed as ``(B, P, C)``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import torch
import torch.nn.functional as F
from torch import nn


@dataclass(frozen=True)
class TransformerConfig:
    """Architecture fields; the defaults are the Point-E ``base_40m_textvec`` layout."""

    input_channels: int = 6
    output_channels: int = 12
    n_ctx: int = 1024
    width: int = 512
    layers: int = 12
    heads: int = 8
    cond_dim: int = 768
    init_scale: float = 0.25

    def to_dict(self) -> dict:
        return asdict(self)

    @property
    def learned_variance(self) -> bool:
        return self.output_channels == 2 * self.input_channels


def _init_linear(layer: nn.Linear, std: float) -> None:
    nn.init.normal_(layer.weight, std=std)
    nn.init.zeros_(layer.bias)


class MLP(nn.Module):
    def __init__(self, width: int, init_scale: float):
        super().__init__()
        self.c_fc = nn.Linear(width, width * 4)
        self.c_proj = nn.Linear(width * 4, width)
        _init_linear(self.c_fc, init_scale)
        _init_linear(self.c_proj, init_scale)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.c_proj(F.gelu(self.c_fc(x)))


class MultiheadAttention(nn.Module):
    def __init__(self, width: int, heads: int, init_scale: float):
        super().__init__()
        self.heads = heads
        self.c_qkv = nn.Linear(width, width * 3)
        self.c_proj = nn.Linear(width, width)
        _init_linear(self.c_qkv, init_scale)
        _init_linear(self.c_proj, init_scale)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        bs, n_ctx, width = x.shape
        # Point-E splits qkv per head: the 3W channels are viewed as (heads, 3 * d_head),
        # not as (3, heads, d_head); loading its weights depends on this order.
        qkv = self.c_qkv(x).view(bs, n_ctx, self.heads, -1)
        q, k, v = torch.split(qkv, width // self.heads, dim=-1)
        out = F.scaled_dot_product_attention(q.transpose(1, 2), k.transpose(1, 2), v.transpose(1, 2))
        return self.c_proj(out.transpose(1, 2).reshape(bs, n_ctx, width))


class ResidualAttentionBlock(nn.Module):
    def __init__(self, width: int, heads: int, init_scale: float):
        super().__init__()
        self.ln_1 = nn.LayerNorm(width)
        self.attn = MultiheadAttention(width, heads, init_scale)
        self.ln_2 = nn.LayerNorm(width)
        self.mlp = MLP(width, init_scale)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = x + self.attn(self.ln_1(x))  # pre-LayerNorm residual blocks
        return x + self.mlp(self.ln_2(x))


class Transformer(nn.Module):
    def __init__(self, width: int, layers: int, heads: int, init_scale: float):
        super().__init__()
        self.resblocks = nn.ModuleList(
            ResidualAttentionBlock(width, heads, init_scale) for _ in range(layers)
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        for block in self.resblocks:
            x = block(x)
        return x


def timestep_embedding(t: torch.Tensor, dim: int, max_period: float = 10000.0) -> torch.Tensor:
    """Sinusoidal embedding of (possibly fractional) timesteps, as in Point-E / GLIDE."""
    half = dim // 2
    freqs = torch.exp(
        -math.log(max_period) * torch.arange(half, dtype=torch.float32, device=t.device) / half
    )
    args = t.float()[:, None] * freqs[None]
    emb = torch.cat([torch.cos(args), torch.sin(args)], dim=-1)
    if dim % 2:
        emb = torch.cat([emb, torch.zeros_like(emb[:, :1])], dim=-1)
    return emb


class PointDiffusionTransformer(nn.Module):
    """epsilon_theta(x_t, t, c) over a set of points.

    Tokens are [condition, time, points] with no positional embedding, so the model is
    permutation-equivariant over points.  ``forward`` returns ``(B, P, output_channels)``; the first
    ``input_channels`` are epsilon, the rest (if any) the learned-variance interpolation.
    """

    def __init__(self, config: TransformerConfig):
        super().__init__()
        self.config = config
        w = config.width
        init_scale = config.init_scale * math.sqrt(1.0 / w)
        self.time_embed = MLP(w, init_scale)
        self.ln_pre = nn.LayerNorm(w)
        self.backbone = Transformer(w, config.layers, config.heads, init_scale)
        self.ln_post = nn.LayerNorm(w)
        self.input_proj = nn.Linear(config.input_channels, w)
        self.output_proj = nn.Linear(w, config.output_channels)
        self.clip_embed = nn.Linear(config.cond_dim, w)
        with torch.no_grad():  # zero-init output so the untrained model predicts eps = 0
            self.output_proj.weight.zero_()
            self.output_proj.bias.zero_()

    def forward(self, x: torch.Tensor, t: torch.Tensor, cond: torch.Tensor) -> torch.Tensor:
        """x: (B, P, C) noisy points; t: (B,) timesteps on the original 0..T-1 scale;
        cond: (B, D) condition vector (zeros = unconditional)."""
        t_emb = self.time_embed(timestep_embedding(t, self.config.width))
        c_emb = self.clip_embed(cond.to(x.dtype))
        h = self.input_proj(x)
        h = torch.cat([c_emb[:, None], t_emb[:, None].to(h.dtype), h], dim=1)
        h = self.ln_post(self.backbone(self.ln_pre(h)))
        return self.output_proj(h[:, 2:])
