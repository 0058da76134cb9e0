"""``diffusebot baseline`` refuses bad input with one line and exit code 2, writing nothing."""

from __future__ import annotations

import json

import pytest

from diffusebot_cli.artifacts import read_artifact
from diffusebot_cli.design.baselines.simulate import has_material_gradients
from diffusebot_cli.recipes import load_recipe
from diffusebot_cli.sim.controllers import from_arrays
from diffusebot_cli.sim.simulate import evaluate
from diffusebot_cli.sim.tasks import RobotSpec
from tests.conftest import assert_one_line_error


def test_bad_method_exits_2(run_cli, tmp_path):
    out = tmp_path / "design.h5"
    proc = run_cli("baseline", "--method", "mesh", "--task", "crawling", "-o", out)
    assert_one_line_error(proc, "--method", "mesh", "particle, voxel, implicit, cppn, diffaqua")
    assert not out.exists()


def test_bad_inits_exit_2(run_cli, tmp_path):
    out = tmp_path / "design.h5"
    assert_one_line_error(run_cli("baseline", "--method", "voxel", "--task", "crawling", "--inits", "0", "-o", out), "--inits")
    assert not out.exists()


@pytest.mark.slow
@pytest.mark.skipif(not has_material_gradients(), reason="simulator without material gradients")
def test_tiny_run_writes_a_design_inspect_and_export_accept(run_cli, tmp_path):
    out = tmp_path / "design.h5"
    proc = run_cli("--quiet", "baseline", "--method", "voxel", "--task", "crawling", "--inits", "1", "--arch", "cpu",
                   "--set", "sim.frames=3", "--set", "baseline.steps=1", "-o", out, timeout=1800)
    assert proc.returncode == 0, proc.stderr
    art = read_artifact(out, "design")
    assert art.attrs["method"] == "voxel" and art.attrs["controller_kind"] == "sine" and art.attrs["inits"] == 1
    assert art.data["history/score"].shape == (2,)
    assert run_cli("inspect", out).returncode == 0
    assert run_cli("export", out, "--stl", tmp_path / "design.stl").returncode == 0
    # the stored score is what the written design does with its stored controller
    recipe = load_recipe("crawling", overrides=["sim.frames=3", "baseline.steps=1"])
    arrays = {k.split("/", 1)[1]: v for k, v in art.data.items() if k.startswith("controller/")}
    controller = from_arrays(art.attrs["controller_kind"], json.loads(art.attrs["controller_config"]), arrays)
    again = evaluate(RobotSpec.from_data(art.data), recipe, controller, arch="cpu")
    assert again.metric == pytest.approx(art.attrs["score"], rel=1e-4)
