"""benchmarks/table_power.py: the paired t-test's power and the pairs an ordering needs."""

import json

import pytest

from .conftest import load_benchmark

table_power = load_benchmark("table_power")


def test_power_is_alpha_without_an_effect_and_the_textbook_n_with_one():
    assert table_power.t_power(0.0, 1.0, 20) == pytest.approx(0.05, abs=1e-9)
    # a paired t-test at alpha 0.05 two-sided reaches 80% at n = 34 for an effect of half a
    # standard deviation and at n = 15 for 0.8 (Cohen's tables; G*Power's dz 0.5 and 0.8)
    assert table_power.pairs_needed(0.5, 1.0) == 34
    assert table_power.pairs_needed(0.08, 0.1) == 15
    assert table_power.t_power(0.5, 1.0, 34) >= 0.8 > table_power.t_power(0.5, 1.0, 33)
    assert table_power.pairs_needed(-0.1, 1.0) is None and table_power.pairs_needed(1e-4, 1.0) is None


def _cell(folder, row, task, scores):
    path = folder / "cells" / "table_1" / row / f"{task}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"scores": scores}))


def test_rows_read_both_orderings_of_each_task(tmp_path):
    none = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]
    eo = [s + d for s, d in zip(none, (0.05, 0.15, 0.05, 0.15, 0.05, 0.15))]  # +0.1, sd 0.0548
    _cell(tmp_path, "none", "crawling", none)
    _cell(tmp_path, "eo", "crawling", eo)
    _cell(tmp_path, "eo_cd", "crawling", [s - 0.01 for s in eo])  # behind EO on every seed
    _cell(tmp_path, "none", "landing", none)  # no EO cell: no row
    rows = table_power.power_rows(tmp_path)
    assert [(r["task"], r["ordering"]) for r in rows] == [("crawling", "EO - none"), ("crawling", "EO + CD - EO")]
    first, second = rows
    assert first["n"] == 6 and first["mean"] == pytest.approx(0.1) and first["sd"] == pytest.approx(0.0547723)
    assert first["power"] == pytest.approx(table_power.t_power(0.1, 0.0547723, 6), rel=1e-5)
    assert first["needed"] == table_power.pairs_needed(0.1, 0.0547723)
    assert second["power"] is None and second["needed"] is None
    assert first["ci95"][0] < 0.1 < first["ci95"][1] and 0 < first["p_t"] < 0.01
    text = table_power.markdown(rows)
    assert "| crawling | EO + CD - EO | 6 | -0.0100 [-0.0100, -0.0100], p " in text and "| no gain | no gain |" in text


def test_a_pool_adds_only_the_seeds_the_cells_do_not_hold(tmp_path):
    none, eo = [0.1, 0.2, 0.3, 0.4], [0.2, 0.25, 0.45, 0.5]
    _cell(tmp_path, "none", "landing", none)
    _cell(tmp_path, "eo", "landing", eo)
    # seeds 3-6: seed 3 is the cells' (its difference 0.1 there), so only seeds 4-6 are added
    more = tmp_path / "more.json"
    more.write_text(json.dumps({"task": "landing", "seed": 3, "n": 4,
                                "scores": {"none": [0.0, 0.5, 0.5, 0.5], "null": [9.0, 0.4, 0.3, 0.2]}}))
    (row,) = table_power.power_rows(tmp_path, [f"landing:EO - none={more}:none-null"])
    assert row["n"] == 7
    assert row["mean"] == pytest.approx((0.1 + 0.05 + 0.15 + 0.1 + 0.1 + 0.2 + 0.3) / 7)
    with pytest.raises(SystemExit, match="holds no landing scores"):
        table_power.power_rows(tmp_path, [f"landing:EO - none={more}:true-none"])


def test_power_far_past_the_threshold_is_one_not_nan():
    # landing's DiffuseBot - particle in the committed cells: noncentrality 15.6, where scipy's
    # lower tail of the noncentral t is nan
    assert table_power.t_power(0.0617, 0.0177, 20) == pytest.approx(1.0)
    assert table_power.pairs_needed(0.0617, 0.0177) == 3


def _table2_cell(folder, row, task, scores):
    path = folder / "cells" / "table_2" / row / f"{task}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"scores": scores}))


def test_table2_says_where_more_seeds_cannot_make_diffusebot_best(tmp_path):
    ours = [0.5, 0.6, 0.7, 0.8]
    for b in table_power.BASELINES:
        _table2_cell(tmp_path, b, "landing", [s - d for s, d in zip(ours, (0.1, 0.2, 0.1, 0.2))])  # +0.15 each
        _table2_cell(tmp_path, b, "crawling", [s - d for s, d in zip(ours, (0.1, 0.3, 0.1, 0.3))])
    _table2_cell(tmp_path, "voxel", "crawling", [s + 0.01 for s in ours])  # ahead of DiffuseBot on every seed
    _table2_cell(tmp_path, "diffusebot", "landing", ours)
    _table2_cell(tmp_path, "diffusebot", "crawling", ours)
    rows = table_power.power_rows(tmp_path, orderings=table_power.TABLE2)
    assert len(rows) == 10 and {r["ordering"] for r in rows} == {f"DiffuseBot - {b}" for b in table_power.BASELINES}
    crawl_voxel = next(r for r in rows if r["task"] == "crawling" and r["ordering"] == "DiffuseBot - voxel")
    assert crawl_voxel["mean"] == pytest.approx(-0.01) and crawl_voxel["needed"] is None
    summary = table_power.best_summary(rows)
    assert "| crawling | voxel | no: a baseline is ahead by mean |" in summary
    # landing: each ordering +0.15 with sd 0.0577 needs the same n, the largest of the five
    needed = table_power.pairs_needed(0.15, 0.0577350)
    assert f"| landing | none | yes, at no fewer than {needed} pairs (the cells hold 4) |" in summary
