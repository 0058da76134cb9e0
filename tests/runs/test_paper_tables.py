"""Table 5's manual text: its shipped embedding is the text's, and the cell's key is read from it."""

import numpy as np

from diffusebot_cli.design.cache_key import condition_hash
from diffusebot_cli.prior.text import embed_prompts
from diffusebot_cli.runs import cells, paper_tables
from diffusebot_cli.runs.cells import TableRun
from diffusebot_cli.runs.paper_tables import MANUAL_TEXT, MANUAL_TEXT_EMBEDDING


def test_the_shipped_manual_text_embedding_is_the_texts():
    # an edited MANUAL_TEXT fails here: rewrite the file with np.save(MANUAL_TEXT_EMBEDDING, embed_prompts([MANUAL_TEXT])[0])
    shipped = np.load(MANUAL_TEXT_EMBEDDING)
    assert shipped.dtype == np.float32 and shipped.shape == (384,)
    np.testing.assert_allclose(shipped, embed_prompts([MANUAL_TEXT])[0], atol=1e-5)


def test_the_manual_text_cell_is_keyed_by_the_shipped_file_not_the_encoder(tmp_path, monkeypatch):
    def refuse(prompts):
        raise AssertionError("the text encoder's bits are the CPU's: Table 5's key must not call it")

    monkeypatch.setattr(cells, "embed_prompts", refuse)
    table5 = paper_tables.table5(TableRun(tmp_path, profile="standard"))
    manual = next(r for r in table5.rows if r.label == "MT")
    assert manual.key("crawling")["condition"] == condition_hash(np.load(MANUAL_TEXT_EMBEDDING))


def test_an_overridden_run_takes_its_sets_before_a_rows_own_overrides(tmp_path):
    run = paper_tables.OverriddenRun(tmp_path, profile="standard", sets=("prior.precision=bf16", "codesign.t_max=300"))
    assert run.recipe("hurdling").prior.precision == "bf16"  # the shipped recipe says fp32
    assert run.recipe("hurdling").codesign.t_max == 300
    assert run.recipe("hurdling", ("codesign.t_max=200",)).codesign.t_max == 200  # an ablation's row wins


def test_a_tasks_own_set_reaches_that_task_alone(tmp_path):
    sets = ("codesign.t_max=300", "balancing:prior.guidance_scale=2.0", "prior.weights=C:/prior.safetensors")
    assert paper_tables.task_sets(sets, "balancing") == [
        "codesign.t_max=300", "prior.guidance_scale=2.0", "prior.weights=C:/prior.safetensors"]
    assert paper_tables.task_sets(sets, "crawling") == ["codesign.t_max=300", "prior.weights=C:/prior.safetensors"]
    run = paper_tables.OverriddenRun(tmp_path, profile="standard", sets=sets[:2])
    assert run.recipe("balancing").prior.guidance_scale == 2.0
    assert run.recipe("crawling").prior.guidance_scale == 3.0
    assert run.recipe("crawling").codesign.t_max == run.recipe("balancing").codesign.t_max == 300
    # the other tasks' cells keep the keys of a run without the task's set
    alone = paper_tables.OverriddenRun(tmp_path, profile="standard", sets=sets[:1])
    assert run.key_parts("crawling", None) == alone.key_parts("crawling", None)
    assert run.key_parts("balancing", None) != alone.key_parts("balancing", None)


def test_an_overridden_runs_cells_are_keyed_by_its_sets(tmp_path):
    plain = TableRun(tmp_path, profile="standard")
    same = paper_tables.OverriddenRun(tmp_path, profile="standard")
    bf16 = paper_tables.OverriddenRun(tmp_path, profile="standard", sets=("prior.precision=bf16",))
    keys = (lambda run: run.key_parts("landing", None), lambda run: run.optimised_parts("landing"),
            lambda run: run.codesign_parts("landing"))
    for key in keys:
        parts = [key(run) for run in (plain, same, bf16)]
        assert parts[0] == parts[1]  # no sets: the committed cells' keys
        assert parts[2]["recipe"] != parts[0]["recipe"]
    assert bf16.embed_opt_key("landing") != plain.embed_opt_key("landing")  # EO's embedding is run afresh
    # the recipe's own value (--precision auto where bfloat16 is emulated): the committed cells' keys
    fp32 = paper_tables.OverriddenRun(tmp_path, profile="standard", sets=("prior.precision=fp32",))
    assert fp32.key_parts("landing", None) == plain.key_parts("landing", None)
