import torch

from diffusebot_cli.prior.transformer import PointDiffusionTransformer, TransformerConfig


def tiny_model(seed: int = 0, cond_dim: int = 8, channels: int = 3) -> PointDiffusionTransformer:
    """A small random model whose output layer is not zero (so conditions matter)."""
    torch.manual_seed(seed)
    m = PointDiffusionTransformer(TransformerConfig(channels, channels, 32, 16, 2, 2, cond_dim))
    torch.nn.init.normal_(m.output_proj.weight, std=0.5)
    return m.eval()
