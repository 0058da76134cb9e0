"""Weights: Point-E layout loads strictly, wrong shapes are refused by key, shipped weights work."""

import pytest
import torch

from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.prior.sampler import sample
from diffusebot_cli.prior.transformer import PointDiffusionTransformer, TransformerConfig
from diffusebot_cli.prior.weights import SHIPPED, load_prior


@pytest.fixture(scope="module")
def point_e_state(tmp_path_factory):
    """A randomly initialised full-size base_40m_textvec state_dict saved as Point-E does."""
    torch.manual_seed(0)
    model = PointDiffusionTransformer(TransformerConfig())
    state = model.state_dict()
    path = tmp_path_factory.mktemp("pe") / "base_40m_textvec.pt"
    torch.save(state, path)
    return path, state


def test_point_e_layout_loads_strictly(point_e_state):
    path, state = point_e_state
    assert state["backbone.resblocks.11.attn.c_qkv.weight"].shape == (1536, 512)
    assert state["clip_embed.weight"].shape == (512, 768)
    assert state["input_proj.weight"].shape == (512, 6) and state["output_proj.weight"].shape == (12, 512)
    assert abs(sum(v.numel() for v in state.values()) / 1e6 - 40.5) < 0.5  # "40M"
    model, meta = load_prior(path)
    assert meta["encoder"] == "clip-vit-l14" and model.config.learned_variance
    assert torch.equal(model.state_dict()["backbone.resblocks.3.mlp.c_fc.weight"],
                       state["backbone.resblocks.3.mlp.c_fc.weight"])


def test_wrong_shape_and_missing_key_are_named(point_e_state, tmp_path):
    _, state = point_e_state
    bad = dict(state)
    bad["backbone.resblocks.2.attn.c_qkv.weight"] = torch.zeros(1536, 256)
    torch.save(bad, tmp_path / "bad.pt")
    with pytest.raises(DiffusebotError, match=r"backbone\.resblocks\.2\.attn\.c_qkv\.weight \(1536, 256\) "
                                              r"\(expected \(1536, 512\)\)"):
        load_prior(tmp_path / "bad.pt")
    del bad["ln_post.bias"]
    torch.save(bad, tmp_path / "missing.pt")
    with pytest.raises(DiffusebotError, match="missing keys ln_post.bias"):
        load_prior(tmp_path / "missing.pt")
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(DiffusebotError, match="junk.pt: not a readable"):
        load_prior(tmp_path / "junk.pt")


def test_shipped_weights_load_and_sample():
    assert SHIPPED.is_file(), "the package must ship trained prior weights"
    model, meta = load_prior()
    assert meta["encoder"] == "all-MiniLM-L6-v2" and meta["step"] > 0
    cond = torch.zeros(model.config.cond_dim)
    out = sample(model, cond, n=4, steps=4, generator=torch.Generator().manual_seed(0), n_points=128).x0
    assert out.shape == (4, 128, 3) and torch.isfinite(out).all()
