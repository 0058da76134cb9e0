"""`table` on a stand-in setting: Markdown/CSV structure, bold best, and resume from the cell cache."""

import csv
import io

from diffusebot_cli.design.table import TableSpec, write_table


def spec(calls):
    def row(offset):
        def fn(task):
            calls.append((offset, task))
            return [offset + len(task) * 0.01, offset + len(task) * 0.03]
        return fn

    return TableSpec("Table 1", "stand-in", (("none", row(0.0)), ("EO", row(1.0))), ("crawling", "landing"))


def test_markdown_csv_png_structure(tmp_path):
    calls = []
    out = write_table(spec(calls), tmp_path)
    md = out["md"].read_text().splitlines()
    assert md[2] == "| method | crawling | landing |"
    assert md[4].startswith("| none | 0.160 ± 0.080 (2) | 0.140 ± 0.070 (2)")
    assert "**1.160 ± 0.080 (2)**" in md[5]
    rows = list(csv.DictReader(io.StringIO(out["csv"].read_text())))
    assert len(rows) == 4 and rows[0]["method"] == "none" and rows[0]["n"] == "2"
    assert out["png"].read_bytes()[:4] == b"\x89PNG"
    assert len(calls) == 4


def test_resume_uses_cached_cells(tmp_path):
    calls = []
    write_table(spec(calls), tmp_path)
    (tmp_path / "cells" / "table_1" / "eo" / "landing.json").unlink()  # as if killed before this cell
    again = []
    out = write_table(spec(again), tmp_path)
    assert again == [(1.0, "landing")]
    assert "1.140 ± 0.070 (2)" in out["md"].read_text()
