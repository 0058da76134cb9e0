"""The training recipe: a quick run checkpoints, resumes, and its EMA weights load and sample."""

import json

import numpy as np
import pytest
import torch

from diffusebot_cli.errors import DiffusebotError, RecipeError
from diffusebot_cli.prior.sampler import sample
from diffusebot_cli.prior.train import EMA, load_train_config
from diffusebot_cli.prior.weights import load_prior
from diffusebot_cli.runs.train_prior import train_prior

from ..conftest import REPO

RECIPE = REPO / "recipes" / "prior.yaml"


def test_quick_run_checkpoints_resumes_and_loads(tmp_path):
    cfg = load_train_config(RECIPE, "quick", ["max_steps=10", "corpus.per_family=2", "log_every=5"])
    path = train_prior(cfg, tmp_path, log=lambda m: None)
    rows = [json.loads(x) for x in (tmp_path / "train.log.jsonl").read_text().splitlines()]
    assert [r["step"] for r in rows] == [5, 10] and all(r["loss"] > 0 for r in rows)
    cfg.max_steps = 15
    train_prior(cfg, tmp_path, resume=True, log=lambda m: None)
    assert torch.load(tmp_path / "checkpoint.pt", weights_only=False)["step"] == 15
    model, meta = load_prior(path)
    assert meta["step"] == 15 and meta["final"] and model.config.width == cfg.model.width
    out = sample(model, torch.zeros(384), n=2, steps=2, generator=torch.Generator().manual_seed(0)).x0
    assert out.shape == (2, cfg.sample_points, 3)


def test_resume_is_bit_exact(tmp_path):
    # 12 steps in one run and 6 + 6 across a resume: the same model, EMA, optimiser state and stream
    # (a constant learning rate after warm-up, since the cosine's length is max_steps)
    cfg = load_train_config(RECIPE, "quick", ["max_steps=12", "corpus.per_family=2", "checkpoint_every=6",
                                              "device=cpu", "min_lr_frac=1.0"])
    train_prior(cfg, tmp_path / "straight", log=lambda m: None)
    cfg.max_steps = 6
    train_prior(cfg, tmp_path / "split", log=lambda m: None)
    cfg.max_steps = 12
    train_prior(cfg, tmp_path / "split", resume=True, log=lambda m: None)
    a, b = (torch.load(tmp_path / d / "checkpoint.pt", weights_only=False) for d in ("straight", "split"))
    assert a["step"] == b["step"] == 12 and torch.equal(a["gen"], b["gen"])
    for part in ("model", "ema"):
        for name, value in a[part].items():
            assert torch.equal(value, b[part][name]), (part, name)
    for key, state in a["opt"]["state"].items():
        for name, value in state.items():
            assert torch.equal(torch.as_tensor(value), torch.as_tensor(b["opt"]["state"][key][name])), (key, name)


def test_recipe_refuses_unknown_keys_and_profiles():
    with pytest.raises(RecipeError, match="unknown recipe key 'model.depth'"):
        load_train_config(RECIPE, "quick", ["model.depth=3"])
    with pytest.raises(RecipeError, match="no profile 'huge'"):
        load_train_config(RECIPE, "huge")


def test_ema_moves_toward_the_weights():
    lin = torch.nn.Linear(2, 2)
    ema = EMA(lin, 0.5)
    with torch.no_grad():
        lin.weight.add_(1.0)
    before = ema.model.weight.clone()
    ema.update(lin, step=100)  # decay min(0.5, 101/110) = 0.5: halfway
    torch.testing.assert_close(ema.model.weight, 0.5 * before + 0.5 * lin.weight)


def test_init_starts_the_model_and_its_ema_from_a_weights_file(tmp_path):
    cfg = load_train_config(RECIPE, "quick", ["max_steps=5", "corpus.per_family=2"])
    first = train_prior(cfg, tmp_path / "first", log=lambda m: None)
    cfg = load_train_config(RECIPE, "quick", ["max_steps=0", "corpus.per_family=2", "seed=1", f"init={first}"])
    second = train_prior(cfg, tmp_path / "second", log=lambda m: None)
    a, b = load_prior(first)[0].state_dict(), load_prior(second)
    trained = torch.load(tmp_path / "second" / "checkpoint.pt", weights_only=False)["model"]
    for name, value in a.items():
        assert torch.equal(value, b[0].state_dict()[name]) and torch.equal(value, trained[name]), name
    assert len(b[1]["init_sha256"]) == 64 and b[1]["init_step"] == 5
    wide = load_train_config(RECIPE, "quick", ["max_steps=0", "corpus.per_family=2", "model.width=64", f"init={first}"])
    with pytest.raises(DiffusebotError, match="is not the recipe's"):
        train_prior(wide, tmp_path / "wide", log=lambda m: None)


def test_a_packed_corpus_trains_without_the_shape_code_or_the_text_encoder(tmp_path, monkeypatch, run_cli):
    from diffusebot_cli.runs import train_prior as module

    packed = tmp_path / "corpus.npz"
    proc = run_cli("train-prior", "--recipe", RECIPE, "--profile", "quick", "--set", "corpus.per_family=2",
                   "--pack", packed, "--pack-points", "192")
    assert proc.returncode == 0, proc.stderr
    with np.load(packed) as z:
        assert z["points"].shape[1:] == (192, 3) and z["points"].dtype == np.float16
    built = load_train_config(RECIPE, "quick", ["max_steps=6", "corpus.per_family=2", "sheet_every=0"])
    points, cond = module.corpus_and_conditions(built, tmp_path / "c.npz", tmp_path / "e.npz", log=lambda m: None)

    def refuse(*args, **kwargs):
        raise AssertionError("a packed corpus needs neither the shapes nor the encoder")

    monkeypatch.setattr(module, "load_or_build", refuse)
    monkeypatch.setattr(module, "embed_prompts", refuse)
    packed_points, packed_cond = module.load_packed(packed)
    np.testing.assert_array_equal(packed_cond, cond)
    nearest = np.linalg.norm(packed_points.astype(np.float32)[:, :4, None] - points[:, None], axis=-1).min(2)
    assert nearest.max() < 2e-3  # each packed point is one of its shape's points, in float16
    cfg = load_train_config(RECIPE, "quick", ["max_steps=6", "sheet_every=0", "log_every=3", f"corpus.file={packed}"])
    train_prior(cfg, tmp_path / "run", log=lambda m: None)
    assert len((tmp_path / "run" / "train.log.jsonl").read_text().splitlines()) == 2


def test_pack_refuses_bad_files_and_point_counts(tmp_path, run_cli):
    proc = run_cli("train-prior", "--recipe", RECIPE, "--profile", "quick", "--pack", tmp_path / "c.npz",
                   "--pack-points", "100000")
    assert proc.returncode == 2 and "exceeds corpus.points" in proc.stderr
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    cfg = load_train_config(RECIPE, "quick", [f"corpus.file={tmp_path / 'junk.npz'}"])
    with pytest.raises(DiffusebotError, match="not a packed corpus"):
        train_prior(cfg, tmp_path / "run", log=lambda m: None)
