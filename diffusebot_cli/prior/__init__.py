"""The generative prior: Point-E's point diffusion transformer, its schedule and samplers, text
conditioning, and the shipped weights.

APIs the design loops use:
- ``load_prior(weights=None) -> (model, meta)``; ``model(x_t, t, cond)`` is eps_theta.
- ``GuidedDenoiser(model, conds, scales)(x_t, t)``: guided eps (Eq. 3, composition).
- ``Schedule.cosine()``: ``alpha_bar``, ``q_sample``, ``x0_from_eps`` (Eq. 4), ``eps_from_x0``.
- ``sample(model, cond, ..., hook=...)``: DDIM / DDPM with a per-step hook that may rewrite x_t.
- ``embed_prompts(prompts) -> (N, D)``; ``denoising_loss(model, x0, cond, t, noise)`` (Eq. 2 / 5).
"""

from .sampler import GuidedDenoiser, SampleResult, sample
from .schedule import Schedule
from .text import embed_prompts
from .train import denoising_loss
from .transformer import PointDiffusionTransformer, TransformerConfig
from .weights import SHIPPED, load_prior


def describe_shipped_prior() -> str:
    """One line about the shipped weights for ``diffusebot info``."""
    if not SHIPPED.is_file():
        return f"missing ({SHIPPED})"
    _, meta = load_prior()
    m = meta["model"]
    return (f"{SHIPPED.name}: width {m['width']}, {m['layers']} layers, step {meta.get('step', '?')}, "
            f"{meta['encoder']} text encoder")


__all__ = ["GuidedDenoiser", "PointDiffusionTransformer", "SHIPPED", "SampleResult", "Schedule",
           "TransformerConfig", "denoising_loss", "describe_shipped_prior", "embed_prompts", "load_prior",
           "sample"]
