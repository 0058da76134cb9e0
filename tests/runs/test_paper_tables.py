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
