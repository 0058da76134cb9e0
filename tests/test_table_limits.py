"""benchmarks/table_limits.py: the best prompt is chosen on the first seeds and tested on fresh ones."""

import json

import numpy as np
import pytest

from .conftest import load_benchmark

table_limits = load_benchmark("table_limits")


def _write_cell(folder, row, task, scores, table="table_1"):
    path = folder / "cells" / table / row / f"{task}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"scores": list(scores)}))


def _probe(path, scores):
    from diffusebot_cli.design.stats import paired

    path.write_text(json.dumps({"scores": scores, "vs_null": {k: paired(v, scores["null"])
                                                              for k, v in scores.items() if k != "null"}}))


def test_the_chosen_prompt_is_tested_on_the_fresh_seeds(tmp_path):
    rng = np.random.default_rng(0)
    null = rng.normal(size=20)
    for row, shift in (("none", 0.0), ("eo", 1.0), ("eo_cd", 1.0)):
        _write_cell(tmp_path, row, "crawling", null + shift + 0.01 * rng.normal(size=20))
    probes = tmp_path / "prompts"
    probes.mkdir()
    # "lucky" wins the first seeds; on fresh seeds it is level with null, and "steady" (not chosen) is ahead
    _probe(probes / "crawling.json", {"null": list(null), "lucky": list(null + 2 + 0.1 * rng.normal(size=20)),
                                      "steady": list(null + 1 + 0.1 * rng.normal(size=20))})
    fresh = rng.normal(size=20)
    _probe(probes / "crawling_confirm.json", {"null": list(fresh), "lucky": list(fresh + 0.1 * rng.normal(size=20))})
    line = next(ln for ln in table_limits.limits_table(tmp_path, probes).splitlines() if ln.startswith("| crawling"))
    cols = [c.strip() for c in line.split("|")[1:-1]]
    assert cols[1].startswith("**+1.0") and not cols[2].startswith("**")  # EO ahead of none; CD level
    assert cols[3] == cols[4] == "not measured"  # no twice-t_max cell, no placebo file
    assert cols[5] == "no checkpoint"
    assert cols[6].startswith('"lucky" **+1.99') and cols[6].endswith("(best of 2)")
    assert not cols[7].startswith("**")  # the chosen prompt, on fresh seeds: not ahead
    assert table_limits.limits_table(tmp_path, tmp_path / "none").count("not measured") == 4


def _limits_line(folder, task):
    line = next(ln for ln in table_limits.limits_table(folder, folder / "prompts").splitlines()
                if ln.startswith(f"| {task}"))
    return [c.strip() for c in line.split("|")[1:-1]]


def test_the_co_design_step_is_tested_against_twice_its_budget_and_a_placebo_of_the_same_cell(tmp_path):
    rng = np.random.default_rng(2)
    none = rng.normal(size=20)
    cd = list(none + 1 + 0.01 * rng.normal(size=20))
    for row, scores in (("none", none), ("eo", none + 1 + 0.01 * rng.normal(size=20)), ("eo_cd", cd)):
        _write_cell(tmp_path, row, "hurdling", scores)
    _write_cell(tmp_path, "twice_t_max", "hurdling", np.asarray(cd) - 0.5 + 0.01 * rng.normal(size=20), "ablation")
    placebo = tmp_path / "placebo" / "hurdling.json"
    placebo.parent.mkdir()
    random = list(np.asarray(cd) - 0.3 + 0.01 * rng.normal(size=20))
    placebo.write_text(json.dumps({"sets": [], "scores": {"true": cd, "random": random}}))
    cols = _limits_line(tmp_path, "hurdling")
    assert float(cols[3].split()[0]) == pytest.approx(-0.5, abs=0.01)  # twice the budget: behind
    assert cols[4].startswith("**") and float(cols[4].strip("*").split()[0]) == pytest.approx(0.3, abs=0.01)
    placebo.write_text(json.dumps({"sets": [], "scores": {"true": random, "random": random}}))
    with pytest.raises(ValueError, match="not the EO \\+ CD cell"):
        _limits_line(tmp_path, "hurdling")


def test_a_confirmation_without_the_chosen_prompt_is_refused(tmp_path):
    _write_cell(tmp_path, "none", "crawling", [0.0, 1.0, 2.0])
    probes = tmp_path / "prompts"
    probes.mkdir()
    _probe(probes / "crawling.json", {"null": [0.0, 1.0, 2.0], "a snake": [1.0, 2.0, 3.5]})
    _probe(probes / "crawling_confirm.json", {"null": [0.0, 1.0, 2.0], "a wedge": [1.0, 2.0, 3.5]})
    with pytest.raises(ValueError, match="holds no scores of 'a snake'"):
        table_limits.limits_table(tmp_path, probes)


def test_table2_limits_measure_against_the_baseline_with_the_largest_mean(tmp_path):
    rng = np.random.default_rng(1)
    base = rng.normal(size=20)
    for i, name in enumerate(table_limits.BASELINES):
        _write_cell(tmp_path, name, "landing", base + i + 0.01 * rng.normal(size=20), "table_2")
    _write_cell(tmp_path, "diffusebot", "landing", base + 5 + 0.01 * rng.normal(size=20), "table_2")
    _write_cell(tmp_path, "none", "landing", base + 0.01 * rng.normal(size=20))
    _write_cell(tmp_path, "voxel", "crawling", base, "table_2")  # a task without every baseline: left out
    probes = tmp_path / "prompts"
    probes.mkdir()
    # the probe's best prompt is the one furthest ahead of null, here 2 behind the best baseline
    _probe(probes / "landing.json", {"null": list(base), "a disk": list(base + 1 + 0.01 * rng.normal(size=20)),
                                     "a block": list(base + 2 + 0.01 * rng.normal(size=20))})
    text = table_limits.table2_limits(tmp_path, probes)
    assert "| crawling" not in text
    cols = [c.strip() for c in next(ln for ln in text.splitlines() if ln.startswith("| landing")).split("|")[1:-1]]
    assert cols[1].startswith("diffaqua (")  # the last baseline has the largest mean
    assert cols[2].startswith(("**+1.00", "**+0.99"))  # DiffuseBot one ahead of it
    assert cols[3] == cols[4] == "not measured"  # no start file
    assert cols[5].startswith(("-2.00", "-1.99"))
    assert cols[6] == "not measured" and cols[8] == "not measured"  # no t_max ablation on this task
    assert cols[7].startswith(("**+5.00", "**+4.99"))

    # the best baseline's initial designs: 3 below its final ones, 1 above the prior's samples
    parts = {"recipe": "r", "seed": 0, "n": 20, "code": "c"}
    cell = tmp_path / "cells" / "table_2" / "diffaqua" / "landing.json"
    cell.write_text(json.dumps({**json.loads(cell.read_text()), "parts": {**parts, "baseline": "diffaqua"}}))
    starts = tmp_path / "baseline_start" / "landing.json"
    starts.parent.mkdir()
    starts.write_text(json.dumps({"parts": parts, "scores": {"diffaqua": list(base + 1 + 0.01 * rng.normal(size=20))}}))
    line = next(ln for ln in table_limits.table2_limits(tmp_path, probes).splitlines() if ln.startswith("| landing"))
    cols = [c.strip() for c in line.split("|")[1:-1]]
    assert cols[3].startswith(("**+3.00", "**+2.99")) and cols[4].startswith(("-1.00", "-0.99"))
    starts.write_text(json.dumps({"parts": {**parts, "code": "older"}, "scores": {"diffaqua": [0.0] * 20}}))
    with pytest.raises(ValueError, match="measured on other content"):
        table_limits.table2_limits(tmp_path, probes)


def test_co_design_at_other_settings_pairs_its_own_cache_with_the_table_cells(tmp_path):
    from diffusebot_cli.design.cache_key import key_record
    from diffusebot_cli.runs.cells import TableRun

    rng = np.random.default_rng(3)
    eo = rng.normal(size=20)
    table = TableRun(tmp_path, profile="standard")
    for row, scores, keyed in (("eo", eo, table.optimised_parts("hurdling")),
                               ("eo_cd", eo + 0.1 + 0.01 * rng.normal(size=20), table.codesign_parts("hurdling"))):
        path = tmp_path / "cells" / "table_1" / row / "hurdling.json"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps({**key_record(**keyed), "scores": list(scores)}))
    sets = ["codesign.t_max=200", "codesign.delta_t=50"]
    true = list(eo + 1 + 0.01 * rng.normal(size=20))
    parts = table.codesign_parts("hurdling", overrides=tuple(sets))
    cache = tmp_path / "codesign" / "hurdling_t_max200_delta_t50.json"
    cache.parent.mkdir()
    cache.write_text(json.dumps({**key_record(**parts), "scores": true}))
    placebo = tmp_path / "placebo.json"
    record = {"task": "hurdling", "profile": "standard", "n": 20, "seed": 0, "sets": sets,
              "scores": {"true": true, "random": list(eo + 0.5 + 0.01 * rng.normal(size=20))}}
    placebo.write_text(json.dumps(record))
    line = next(ln for ln in table_limits.window_table(tmp_path, [placebo]).splitlines() if ln.startswith("| hurdling"))
    cols = [c.strip() for c in line.split("|")[1:-1]]
    assert cols[1] == "t_max=200, delta_t=50"
    for col, gap in zip(cols[2:], (1.0, 0.9, 0.5)):  # against EO, EO + CD at the recipe's settings, random
        assert col.startswith("**") and float(col.strip("*").split()[0]) == pytest.approx(gap, abs=0.02)
    placebo.write_text(json.dumps({**record, "seed": 1}))  # its true arm is not this cache's content
    with pytest.raises(ValueError, match="not the current co-design cache"):
        table_limits.window_table(tmp_path, [placebo])
