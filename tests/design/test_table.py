"""`table` on a stand-in setting: Markdown/CSV structure, bold best, resume from the cell cache, row selection."""

import csv
import io

import pytest

from diffusebot_cli.design.paper_tables import select_rows
from diffusebot_cli.design.table import TableSpec, write_table
from diffusebot_cli.errors import DiffusebotError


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
    assert all(float(r["wall_s"]) >= 0.0 for r in rows)
    assert md[-1].startswith("Wall time of the cells: ") and md[-1].endswith("over 4 of 4 cells.")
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


def test_cells_cached_without_a_time_are_counted_as_such(tmp_path):
    import json

    write_table(spec([]), tmp_path)
    old = tmp_path / "cells" / "table_1" / "none" / "crawling.json"
    data = json.loads(old.read_text())
    assert data["wall_s"] >= 0.0
    del data["wall_s"]  # a cell written before cells were timed
    old.write_text(json.dumps(data))
    out = write_table(spec([]), tmp_path)
    assert out["md"].read_text().rstrip().endswith("over 3 of 4 cells; 1 cached without a time.")
    rows = csv.DictReader(io.StringIO(out["csv"].read_text()))  # read before the next write replaces it
    none_crawling = next(r for r in rows if r["method"] == "none" and r["task"] == "crawling")
    assert none_crawling["wall_s"] == "" and none_crawling["mean"] == "0.16"
    for cell in (tmp_path / "cells").rglob("*.json"):
        data = json.loads(cell.read_text())
        data.pop("wall_s", None)
        cell.write_text(json.dumps(data))
    untimed = write_table(spec([]), tmp_path)["md"].read_text().rstrip()
    assert untimed.endswith("not recorded (all 4 were cached before cells were timed).")


def test_a_single_value_cell_shows_no_spread(tmp_path):
    one = TableSpec("Table 2", "best of", (("particle", lambda task: [0.25]),), ("crawling",))
    md = write_table(one, tmp_path)["md"].read_text().splitlines()
    assert md[4] == "| particle | 0.250 (1) |"


def test_select_rows_keeps_the_named_methods_only(tmp_path):
    calls = []
    only_eo = select_rows(spec(calls), ("eo",))
    assert [label for label, _ in only_eo.rows] == ["EO"]
    out = write_table(only_eo, tmp_path)
    assert {offset for offset, _ in calls} == {1.0}
    assert "| none |" not in out["md"].read_text()
    assert len(select_rows(spec(calls), ()).rows) == 2  # no rows given: all kept
    with pytest.raises(DiffusebotError, match="its rows: none, EO"):
        select_rows(spec(calls), ("EO+CD",))


def test_codesign_scores_are_computed_once_per_task(tmp_path, monkeypatch):
    from types import SimpleNamespace

    from diffusebot_cli.design import paper_tables

    calls = []

    def fake_codesign(recipe, out, *, cond, n, seed, workers, ray_address):
        calls.append((recipe.task, n, seed))
        return None, [SimpleNamespace(score=0.1 * (seed + i)) for i in range(n)]

    monkeypatch.setattr(paper_tables, "codesign_for_task", fake_codesign)
    monkeypatch.setattr(paper_tables.TableRun, "optimised", lambda self, task: None)
    run = paper_tables.TableRun(tmp_path, n=3, seed=2)
    first = run.codesign_scores("crawling")
    assert run.codesign_scores("crawling") == first == pytest.approx([0.2, 0.3, 0.4])
    assert calls == [("crawling", 3, 2)]
    paper_tables.TableRun(tmp_path, n=4, seed=2).codesign_scores("crawling")  # another n: run again
    assert calls[-1] == ("crawling", 4, 2)
