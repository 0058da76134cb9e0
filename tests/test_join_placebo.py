"""benchmarks/join_placebo.py: chunks of one run join into the run, and only those."""

import json
import math

import pytest

from .conftest import load_benchmark

join_placebo = load_benchmark("join_placebo")


def _chunk(seed, none, true, physics, **recipe):
    return {"task": "moving_box", "profile": "standard", "sets": ["prior.precision=fp32"], "table_folder": "",
            "embedding": "e.npy", **recipe, "seed": seed, "n": len(none),
            "scores": {"none": none, "true": true}, "wall_s": {"none": 1.0, "true": 10.0},
            "terms": {"none": {"physics_term": math.nan}, "true": {"physics_term": physics}}}


def test_chunks_join_into_one_run_of_all_their_seeds(tmp_path):
    a = _chunk(39, [0.1, 0.2, 0.3], [0.2, 0.3, 0.5], 1.0)
    b = _chunk(42, [0.4], [0.3], 5.0)
    joined = join_placebo.join([a, b], ["a", "b"])
    assert (joined["seed"], joined["n"]) == (39, 4)
    assert joined["scores"]["true"] == [0.2, 0.3, 0.5, 0.3]
    assert joined["wall_s"] == {"none": 2.0, "true": 20.0}
    assert joined["terms"]["true"]["physics_term"] == pytest.approx(2.0)  # (3 * 1 + 1 * 5) / 4
    assert math.isnan(joined["terms"]["none"]["physics_term"])
    pair = joined["pairs"]["true - none"]
    assert pair["n"] == 4 and pair["mean_diff"] == pytest.approx(0.075) and pair["wins"] == 3


def test_a_gap_another_recipe_or_other_modes_are_refused(tmp_path):
    a = _chunk(39, [0.1, 0.2], [0.2, 0.3], 1.0)
    with pytest.raises(SystemExit, match="starts at seed 42, not 41"):
        join_placebo.join([a, _chunk(42, [0.1], [0.2], 1.0)], ["a", "b"])
    with pytest.raises(SystemExit, match="embedding differ"):
        join_placebo.join([a, _chunk(41, [0.1], [0.2], 1.0, embedding="other.npy")], ["a", "b"])
    other_modes = _chunk(41, [0.1], [0.2], 1.0)
    other_modes["scores"] = {"none": [0.1]}
    with pytest.raises(SystemExit, match="modes differ"):
        join_placebo.join([a, other_modes], ["a", "b"])


def test_the_joined_file_is_written_and_never_over_a_chunk(tmp_path, capsys):
    files = []
    for i, (seed, none, true) in enumerate(((0, [0.1, 0.2], [0.3, 0.4]), (2, [0.1], [0.2]))):
        files.append(tmp_path / f"c{i}.json")
        files[-1].write_text(json.dumps(_chunk(seed, none, true, 1.0)))
    with pytest.raises(SystemExit, match="is one of the files joined"):
        join_placebo.main([str(f) for f in files] + ["-o", str(files[0])])
    out = tmp_path / "joined.json"
    join_placebo.main([str(f) for f in files] + ["-o", str(out)])
    assert json.loads(out.read_text())["n"] == 3
    assert capsys.readouterr().out.startswith("true - none: ")
