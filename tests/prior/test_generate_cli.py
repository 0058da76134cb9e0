"""``diffusebot generate`` end to end in a subprocess: outputs, reproducibility, bad input."""


import numpy as np
import pytest

from diffusebot_cli.artifacts import read_artifact, read_ply, write_artifact
from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.info import resolve_precision
from diffusebot_cli.prior.generate import generate_samples

from ..conftest import assert_one_line_error


def test_generate_writes_samples_ply_and_png(run_cli, tmp_path):
    args = ["generate", "--prompt", "a four-legged animal", "--n", "2", "--steps", "3", "--points", "64"]
    proc = run_cli(*args, "-o", tmp_path / "s.h5", "--ply", tmp_path / "ply", "--png", tmp_path / "s.png",
                   "--seed", "7")
    assert proc.returncode == 0, proc.stderr
    art = read_artifact(tmp_path / "s.h5", "samples")
    assert art.data["points"].shape == (2, 64, 3) and art.data["embedding"].shape == (384,)
    assert art.attrs["prompt"] == "a four-legged animal" and "diffusebot-prior" in art.attrs["model"]
    assert art.seed == 7
    # the default precision is auto, recorded as what it resolved to on this CPU
    assert art.attrs["precision"] == resolve_precision("auto", "cpu") and f"at {art.attrs['precision']}" in proc.stderr
    assert read_ply(tmp_path / "ply" / "sample_001.ply")["points"].shape == (64, 3)
    assert (tmp_path / "s.png").read_bytes()[:4] == b"\x89PNG"
    # the same seed gives the same samples; feedback composes a second condition and changes them
    again = run_cli(*args, "-o", tmp_path / "t.h5", "--seed", "7")
    assert again.returncode == 0, again.stderr
    np.testing.assert_array_equal(read_artifact(tmp_path / "t.h5").data["points"], art.data["points"])
    fb = run_cli(*args, "-o", tmp_path / "f.h5", "--seed", "7", "--feedback", "a ball", "--feedback-scale", "2")
    assert fb.returncode == 0, fb.stderr
    assert not np.allclose(read_artifact(tmp_path / "f.h5").data["points"], art.data["points"])


def test_generate_from_embedding_artifact(run_cli, tmp_path):
    vec = np.random.default_rng(0).normal(size=384).astype(np.float32)
    emb = write_artifact(tmp_path / "e.h5", "embedding", {"embedding": vec})
    proc = run_cli("generate", "--embedding", emb, "--n", "1", "--steps", "2", "--points", "32", "-o", tmp_path / "s.h5")
    assert proc.returncode == 0, proc.stderr
    np.testing.assert_array_equal(read_artifact(tmp_path / "s.h5").data["embedding"], vec)


def test_generate_from_the_null_condition_is_the_zero_embedding(run_cli, tmp_path):
    np.save(tmp_path / "zeros.npy", np.zeros(384, np.float32))
    args = ["--n", "1", "--steps", "2", "--points", "32", "--seed", "3"]
    for name, condition in (("null", "null"), ("zeros", tmp_path / "zeros.npy")):
        proc = run_cli("generate", "--embedding", condition, *args, "-o", tmp_path / f"{name}.h5")
        assert proc.returncode == 0, proc.stderr
    null, zeros = (read_artifact(tmp_path / f"{name}.h5").data for name in ("null", "zeros"))
    assert not null["embedding"].any()
    np.testing.assert_array_equal(null["points"], zeros["points"])


def test_bad_input_exits_2(run_cli, tmp_path):
    assert_one_line_error(run_cli("generate", "--prompt", "  ", "-o", tmp_path / "s.h5"), "--prompt is empty")
    np.save(tmp_path / "short.npy", np.zeros(10, np.float32))
    assert_one_line_error(run_cli("generate", "--embedding", tmp_path / "short.npy"), "short.npy", "(384,)")
    assert not (tmp_path / "s.h5").exists()


def test_bad_input_messages(tmp_path):
    (tmp_path / "junk.h5").write_bytes(b"junk")
    cases = [
        (dict(), "exactly one of --prompt"),
        (dict(prompt="a ball", task="crawling"), "got --prompt, --task"),
        (dict(embedding=tmp_path / "junk.h5"), "junk.h5"),
        (dict(embedding=tmp_path / "none.h5"), "none.h5: no such embedding file"),
        (dict(task="swimming"), "--task swimming: no shipped embedding"),
        (dict(prompt="a ball", steps=0), "--steps must be in 1..1024"),
        (dict(prompt="a ball", n=0), "--n must be in 1..10000"),
        (dict(prompt="a ball", feedback=""), "--feedback is empty"),
        (dict(prompt="a ball", weights=tmp_path / "junk.h5"), "junk.h5"),
    ]
    for kwargs, fragment in cases:
        with pytest.raises(DiffusebotError) as err:
            generate_samples(**kwargs)
        assert fragment in err.value.for_cli(), (fragment, err.value.for_cli())


def test_every_task_has_a_shipped_embedding():
    from diffusebot_cli.recipes import TASKS

    for task in TASKS:
        out = generate_samples(task=task, n=1, steps=2)
        assert out.points.shape[0] == 1 and np.all(np.isfinite(out.points))
