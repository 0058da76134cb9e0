"""benchmarks/pair_placebo_arms.py: arms pair only over the same seeds, a minus b."""

import json
import sys

import pytest

from .conftest import load_benchmark

pair_placebo_arms = load_benchmark("pair_placebo_arms")


def _run(tmp_path, monkeypatch, capsys, a, b):
    for name, record in (("a", a), ("b", b)):
        (tmp_path / f"{name}.json").write_text(json.dumps(record))
    monkeypatch.setattr(sys, "argv", ["pair_placebo_arms.py", f"{tmp_path / 'a.json'}:true", f"{tmp_path / 'b.json'}:random"])
    pair_placebo_arms.main()
    return capsys.readouterr().out.splitlines()[-1]


def test_a_minus_b_over_the_same_seeds_and_other_seeds_refused(tmp_path, monkeypatch, capsys):
    base = {"task": "landing", "profile": "standard", "seed": 0, "n": 4, "table_folder": ""}
    a = {**base, "sets": ["codesign.sigma_scale=1.0"], "scores": {"true": [1.0, 2.0, 3.0, 4.5]}}
    b = {**base, "sets": [], "scores": {"random": [0.5, 1.5, 2.5, 4.0]}}
    assert _run(tmp_path, monkeypatch, capsys, a, b).startswith("+0.50000 [+0.50000, +0.50000]")
    with pytest.raises(SystemExit, match="not the same seeds: seed 0 vs 1"):
        _run(tmp_path, monkeypatch, capsys, a, {**b, "seed": 1})
