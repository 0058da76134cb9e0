"""benchmarks/shipped_embeddings.py --from-folder: a table folder's checkpoint is taken only when it
is finished and its content key is the recipe's (the shipped landing, gripping and moving-box
embeddings came from one)."""

import json
import os
import subprocess
import sys

import numpy as np

from diffusebot_cli.design.buffer import Buffer
from diffusebot_cli.design.cache_key import weights_hash
from diffusebot_cli.design.embed_opt import HISTORY_COLUMNS, EmbedOptState
from diffusebot_cli.recipes import load_recipe
from diffusebot_cli.runs.embed_opt import checkpoint_parts, save_state

from .conftest import REPO


def _checkpoint(folder, epochs_done):
    """A landing checkpoint of the quick recipe, run seed 0, keyed as embed-opt keys its own."""
    recipe = load_recipe("landing", "quick")
    rng = np.random.default_rng(0)
    state = EmbedOptState(
        embedding=rng.standard_normal(384).astype(np.float32),
        buffer=Buffer(rng.random((2, 512, 3), dtype=np.float32), np.array([0.9, 0.8], np.float32), np.array([0, 1])),
        epochs_done=epochs_done,
        history={c: [0.5] * epochs_done for c in HISTORY_COLUMNS},
    )
    path = folder / "embed-opt" / "landing-embedding" / "embedding.h5"
    path.parent.mkdir(parents=True, exist_ok=True)
    parts = checkpoint_parts(recipe, seed=0, weights_sha256=weights_hash(None), prompt_embedding=None)
    save_state(path, state, recipe, seed=0, mode="embedding", prompt="", parts=parts)
    return state.embedding


def _run(tmp_path, *extra):
    args = [sys.executable, str(REPO / "benchmarks" / "shipped_embeddings.py"), "--tasks", "landing", "--profile",
            "quick", "--from-folder", str(tmp_path / "table"), "-o", str(tmp_path / "out.json"), *extra]
    return subprocess.run(args, capture_output=True, text=True, timeout=120, env=dict(os.environ, PYTHONPATH=str(REPO)))


def test_a_finished_checkpoint_of_the_recipe_gives_its_c_and_history(tmp_path):
    c = _checkpoint(tmp_path / "table", epochs_done=load_recipe("landing", "quick").embed_opt.epochs)
    proc = _run(tmp_path)
    assert proc.returncode == 0, proc.stderr[-1500:]
    run = json.loads((tmp_path / "out.json").read_text())["tasks"]["landing"]
    np.testing.assert_array_equal(np.array(run["embedding"], np.float32), c)
    assert run["history"]["mean_score"] == [0.5] * len(run["history"]["mean_score"])


def test_a_checkpoint_of_other_content_or_unfinished_is_refused(tmp_path):
    epochs = load_recipe("landing", "quick").embed_opt.epochs
    _checkpoint(tmp_path / "table", epochs_done=epochs)
    other_seed = _run(tmp_path, "--seed", "1")
    assert other_seed.returncode != 0 and "seed 0 -> 1" in other_seed.stderr
    _checkpoint(tmp_path / "table", epochs_done=epochs - 1)
    unfinished = _run(tmp_path)
    assert unfinished.returncode != 0 and "unfinished" in unfinished.stderr
    assert not (tmp_path / "out.json").exists()
