"""Controller tables: physical time, the prescribed and stored controllers' values, CSV/JSON round trips."""

from __future__ import annotations

import json

import numpy as np
import pytest

from diffusebot_cli.artifacts import write_artifact
from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.export.controller import ACTUATION_UNIT, controller_table, read_controller_csv, write_controller
from diffusebot_cli.export.mesh import load_solid
from diffusebot_cli.recipes import load_recipe, recipe_to_dict
from tests.export.helpers import write_designed, write_robotized


def test_prescribed_sine_in_physical_time(tmp_path):
    src = tmp_path / "robot.h5"
    write_robotized(src)
    table = controller_table(load_solid(src))
    sim, ctrl = (r := load_recipe("crawling")).sim, r.setup.controller
    dt = sim.dt * sim.substeps
    assert table.frame_dt_s == pytest.approx(dt)
    assert table.actuation.shape == (sim.frames, 4)
    t = np.arange(sim.frames) * dt
    expected = ctrl.amplitude * np.sin(2 * np.pi * ctrl.frequency_hz * t[:, None] + np.asarray(ctrl.phases)[None])
    assert table.time_s == pytest.approx(t)
    assert table.actuation == pytest.approx(expected, abs=1e-12)


def test_gripping_sequence_ramps(tmp_path):
    src = tmp_path / "finger.h5"
    write_robotized(src, primitive="box", task="gripping")
    table = controller_table(load_solid(src))
    assert table.actuation[0] == pytest.approx([0.0, 0.0])
    assert table.actuation[25] == pytest.approx([0.0, 0.5])  # (0, 0) -> (0, 1) over frames 0-50
    assert table.actuation[75] == pytest.approx([0.5, 0.0])  # (1, 0) -> (0, 0) over frames 50-100


def test_design_controller_is_read_from_the_artifact(tmp_path):
    src = tmp_path / "design.h5"
    write_designed(src)
    table = controller_table(load_solid(src))
    assert table.source.startswith("design ")
    assert table.actuation.shape[1] == 4 and np.abs(table.actuation).max() == pytest.approx(0.3, abs=1e-3)


def test_rollout_actuation_is_used_verbatim(tmp_path):
    src = tmp_path / "robot.h5"
    write_robotized(src)
    recipe = load_recipe("crawling")
    act = np.random.default_rng(0).uniform(-1, 1, (7, 4)).astype(np.float32)
    run = tmp_path / "rollout.h5"
    write_artifact(run, "rollout", {"positions": np.zeros((7, 2, 3), np.float32), "actuation": act,
                                     "body": np.zeros(2, np.int32)}, config=recipe_to_dict(recipe))
    table = controller_table(load_solid(src), run)
    assert table.actuation == pytest.approx(act.astype(np.float64))
    assert table.time_s[-1] == pytest.approx(6 * recipe.sim.dt * recipe.sim.substeps)


def test_csv_and_json_round_trip(tmp_path):
    src = tmp_path / "robot.h5"
    write_robotized(src)
    table = controller_table(load_solid(src))
    write_controller(tmp_path / "c.csv", table)
    text = (tmp_path / "c.csv").read_text()
    assert "frame,time [s],actuator_0 [1]" in text and "units" in text and "frame_dt_s" in text
    back = read_controller_csv(tmp_path / "c.csv")
    assert np.array_equal(back.actuation, table.actuation) and np.array_equal(back.time_s, table.time_s)
    assert back.frame_dt_s == table.frame_dt_s and back.source == table.source
    write_controller(tmp_path / "c.json", table)
    doc = json.loads((tmp_path / "c.json").read_text())
    assert doc["units"] == {"time": "s", "actuation": ACTUATION_UNIT}
    assert np.array_equal(np.array([a["actuation"] for a in doc["actuators"]]).T, table.actuation)


def test_passive_robot_has_no_controller(tmp_path):
    src = tmp_path / "robot.h5"
    write_robotized(src, task="balancing")
    with pytest.raises(DiffusebotError, match="passive"):
        controller_table(load_solid(src))
