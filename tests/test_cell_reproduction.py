"""benchmarks/cell_reproduction.py: a cell is re-drawn only if it was made from this content."""

import json
import sys

import pytest

from .conftest import load_benchmark

cell_reproduction = load_benchmark("cell_reproduction")


def test_a_cell_of_other_content_is_refused_before_any_sampling(tmp_path, monkeypatch):
    from diffusebot_cli.design.cache_key import key_record

    cell = tmp_path / "cells" / "table_1" / "none" / "crawling.json"
    cell.parent.mkdir(parents=True)
    parts = {"recipe": "another recipe", "seed": 0, "n": 2, "weights": "w", "condition": "null", "code": "c"}
    cell.write_text(json.dumps({**key_record(**parts), "scores": [0.1, 0.2]}))
    monkeypatch.setattr(cell_reproduction, "sample", lambda *a, **k: pytest.fail("sampled a stale cell"))
    monkeypatch.setattr(sys, "argv", ["cell_reproduction.py", "--folder", str(tmp_path), "--seeds", "0"])
    with pytest.raises(SystemExit, match="made from other content \\(code c -> "):
        cell_reproduction.main()
