"""``diffusebot simulate`` end to end on a small robot, its video, and its failure handling."""

import numpy as np
import pytest
from typer.testing import CliRunner

from diffusebot_cli.artifacts import read_artifact, write_artifact
from diffusebot_cli.cli import app
from diffusebot_cli.recipes import load_recipe, recipe_to_dict
from tests.conftest import assert_one_line_error
from tests.sim import robots

runner = CliRunner()


def robot_file(path, robot, task="crawling"):
    data = {"positions": robot.positions.astype(np.float32), "actuator": robot.actuator,
            "fibre": robot.fibre.astype(np.float32), "stiffness": robot.stiffness.astype(np.float32)}
    return write_artifact(path, "robot", data, config=recipe_to_dict(load_recipe(task)), attrs={"task": task})


@pytest.fixture(scope="module")
def crawl(tmp_path_factory):
    d = tmp_path_factory.mktemp("sim")
    robot = robot_file(d / "robot.h5", robots.quadruped(0.005))
    res = runner.invoke(app, ["-q", "simulate", str(robot), "--frames", "12", "-o", str(d / "rollout.h5"),
                              "--video", str(d / "crawl.gif"), "--png", str(d / "last.png")])
    return d, res


def test_simulate_writes_a_rollout_with_positions_actuation_and_metric(crawl):
    d, res = crawl
    assert res.exit_code == 0, res.output
    art = read_artifact(d / "rollout.h5", "rollout")
    pos, act = art.data["positions"], art.data["actuation"]
    assert pos.shape[0] == act.shape[0] == 13 and act.shape[1] == 4
    assert art.attrs["task"] == "crawling" and not art.attrs["failed"]
    assert float(res.output.strip().splitlines()[-1]) == pytest.approx(art.attrs["metric"], abs=1e-6)
    assert np.abs(pos[-1] - pos[0]).max() > 1e-4  # the gait moved the particles


def test_simulate_renders_a_gif_and_a_png_that_show_the_robot(crawl):
    from PIL import Image

    d, _ = crawl
    gif = Image.open(d / "crawl.gif")
    assert gif.n_frames == 13 and gif.size == (640, 400)
    png = np.asarray(Image.open(d / "last.png").convert("RGB")).astype(int)
    # the robot's colours (saturated) cover a visible part of the picture
    saturation = png.max(-1) - png.min(-1)
    assert (saturation > 80).mean() > 0.02


def test_simulate_reports_a_blow_up_as_a_failed_rollout(tmp_path):
    robot = robot_file(tmp_path / "robot.h5", robots.quadruped(0.005))
    # a 100x larger time step violates the CFL condition: the state goes non-finite or leaves the grid
    res = runner.invoke(app, ["-q", "simulate", str(robot), "--frames", "20", "--set", "sim.dt=2e-2",
                              "-o", str(tmp_path / "r.h5")])
    assert res.exit_code == 0, res.output
    art = read_artifact(tmp_path / "r.h5", "rollout")
    assert art.attrs["failed"] and art.attrs["failure"]
    assert res.output.strip().splitlines()[-1] == "nan"


def test_simulate_refuses_bad_input_with_exit_code_2(run_cli, tmp_path):
    robot = robot_file(tmp_path / "robot.h5", robots.quadruped(0.005))
    assert_one_line_error(run_cli("simulate", robot, "--video", tmp_path / "x.avi"), "x.avi", ".mp4 or .gif")
    proc = run_cli("simulate", robot, "--set", "sim.particles_per_cell=3", "-o", tmp_path / "r.h5")
    assert_one_line_error(proc, "robot.h5", "particle spacing")
    assert not (tmp_path / "r.h5").exists()
    assert_one_line_error(run_cli("simulate", robot, "--task", "swimming"), "swimming")
    assert_one_line_error(run_cli("simulate", robot, "--arch", "tpu"), "--arch", "tpu")


def test_render_design_video_uses_the_stored_controller(tmp_path):
    import json

    from PIL import Image

    from diffusebot_cli.runs.simulate import render_design_video
    from diffusebot_cli.sim.controllers import SequenceController

    robot = robots.quadruped(0.005)
    ctrl = SequenceController(np.full((100, 4), 0.5))
    data = {"positions": robot.positions.astype(np.float32), "actuator": robot.actuator,
            "fibre": robot.fibre.astype(np.float32), "stiffness": robot.stiffness.astype(np.float32)}
    data.update({f"controller/{k}": v for k, v in ctrl.arrays().items()})
    design = write_artifact(tmp_path / "design.h5", "design", data, config=recipe_to_dict(load_recipe("crawling")),
                            attrs={"task": "crawling", "score": 0.0, "controller_kind": "sequence",
                                   "controller_config": json.dumps(ctrl.config())})
    out = render_design_video(design, tmp_path / "d.gif", frames=4)
    assert Image.open(out).n_frames == 5
