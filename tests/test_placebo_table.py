"""benchmarks/placebo_table.py: arms of placebo files pair within a task and only there."""

import json

import pytest

from .conftest import load_benchmark

placebo_table = load_benchmark("placebo_table")


def _file(path, task, scores, seed=0):
    path.write_text(json.dumps({"task": task, "profile": "standard", "seed": seed, "n": 8, "scores": scores}))
    return path


def test_rows_pair_seed_by_seed_within_a_task(tmp_path):
    null = [0.5, 0.1, 0.7, 0.3, 0.2, 0.8, 0.4, 0.6]
    eo = [s + d for s, d in zip(null, (0.01, 0.02, 0.03, 0.04, 0.05, 0.06, 0.07, 0.08))]  # ahead on every seed
    cd = [s + d for s, d in zip(eo, (0.3, -0.3, 0.2, -0.2, 0.1, -0.1, 0.05, -0.05))]  # level on average
    a = _file(tmp_path / "a.json", "crawling", {"null": null, "none": eo})
    b = _file(tmp_path / "b.json", "crawling", {"true": cd})
    arms = placebo_table.load_arms([f"crawling:none={a}:null", f"crawling:EO={a}:none", f"crawling:EO + CD={b}:true"])
    text = placebo_table.markdown(arms, [("EO", "none"), ("EO + CD", "EO")])
    lines = text.splitlines()
    assert lines[2] == "| none | 0.4500 ± 0.2449 (8) |"
    assert lines[-2].startswith("| EO - none | **+0.0450 [+0.0245, +0.0655] p 0.0013 / 0.0078, 8 of 8** |")
    last = lines[-1]
    assert last.startswith("| EO + CD - EO | ") and "0.0000 [-0.1687, +0.1687] p 1 / 0.98" in last  # level: not bold
    assert last.endswith(", 4 of 8 |")


def test_an_arm_of_other_seeds_or_another_task_is_refused(tmp_path):
    a = _file(tmp_path / "a.json", "crawling", {"null": [0.1, 0.2, 0.3, 0.4]})
    b = _file(tmp_path / "b.json", "crawling", {"none": [0.1, 0.2, 0.3, 0.4]}, seed=20)
    c = _file(tmp_path / "c.json", "landing", {"none": [0.1, 0.2, 0.3, 0.4]})
    with pytest.raises(SystemExit, match="seed"):
        placebo_table.load_arms([f"crawling:none={a}:null", f"crawling:EO={b}:none"])
    with pytest.raises(SystemExit, match="task"):
        placebo_table.load_arms([f"crawling:EO={c}:none"])
    with pytest.raises(SystemExit, match="no mode"):
        placebo_table.load_arms([f"crawling:EO={a}:true"])


def test_arguments_read_from_a_file_one_a_line(tmp_path, capsys):
    a = _file(tmp_path / "a.json", "crawling", {"null": [0.1] * 8, "none": [0.2] * 8})
    args = tmp_path / "t.args"
    args.write_text(f"--arm\ncrawling:no optimisation={a}:null\n--arm\ncrawling:EO={a}:none\n--pair\nEO - no optimisation\n")
    placebo_table.main([f"@{args}"])
    assert "| EO - no optimisation | **+0.1000 [" in capsys.readouterr().out


def _cell(path, task, scores, seed=0):
    path.write_text(json.dumps({"row": "EO", "task": task, "key": "k", "scores": scores,
                                "parts": {"recipe": "r", "seed": seed, "n": len(scores)}}))
    return path


def test_a_table_cell_pairs_with_placebo_arms_of_its_seeds(tmp_path):
    placebo = _file(tmp_path / "a.json", "crawling", {"none": [0.1] * 8})
    cell = _cell(tmp_path / "crawling.json", "crawling", [0.3] * 8)
    arms = placebo_table.load_arms([f"crawling:EO, shipped={placebo}:none", f"crawling:EO, table={cell}:cell"])
    assert arms["crawling"]["EO, table"] == [0.3] * 8
    other_seeds = _cell(tmp_path / "c20.json", "crawling", [0.3] * 8, seed=20)
    with pytest.raises(SystemExit, match="seed"):
        placebo_table.load_arms([f"crawling:EO, shipped={placebo}:none", f"crawling:EO, table={other_seeds}:cell"])
    with pytest.raises(SystemExit, match="is a table cell"):
        placebo_table.load_arms([f"crawling:EO={cell}:none"])
