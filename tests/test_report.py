"""``diffusebot report``: the page from real artifacts, checked in headless Chromium with the
network off (the page reports its own status), its size, and bad input."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from diffusebot_cli.artifacts import write_artifact
from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.recipes import load_recipe
from diffusebot_cli.report import build_report, write_report
from diffusebot_cli.robotize.primitives import primitive_mesh
from diffusebot_cli.robotize.robot import robot_from_mesh
from diffusebot_cli.runs.design_file import write_robot
from diffusebot_cli.runs.simulate import write_rollout
from diffusebot_cli.sim.simulate import simulate_file

from .conftest import assert_one_line_error

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory):
    """A robot, its rollout (30 frames), a co-design-like design and an embed-opt history."""
    folder = tmp_path_factory.mktemp("run")
    recipe = load_recipe("crawling")
    robot = robot_from_mesh(primitive_mesh("quadruped", recipe.setup.workspace), recipe)
    write_robot(folder / "robot.h5", robot, recipe)
    res = simulate_file(folder / "robot.h5", recipe, frames=30)
    write_rollout(folder / "rollout.h5", res, recipe, parents=[folder / "robot.h5"])
    rng = np.random.default_rng(0)
    data = robot.artifact_data()
    data.update({"history/t": np.array([400, 300, 200, 100, 0], np.int32),
                 "history/score": np.array([0.01, 0.012, 0.02, 0.018, 0.025], np.float32),
                 "history/x0_hat": rng.normal(size=(5, 64, 3)).astype(np.float32)})
    write_artifact(folder / "design.h5", "design", data, attrs={"task": "crawling", "score": 0.025})
    write_artifact(folder / "embedding.h5", "embedding", {
        "embedding": rng.normal(size=384).astype(np.float32),
        "history/mean_score": np.array([0.01, 0.02, 0.015], np.float32),
        "history/topk_mean_score": np.array([0.02, 0.03, 0.035], np.float32),
    })
    (folder / "table1.md").write_text("**Table 1**: stand-in\n\n| method | crawling |\n|---|---|\n| none | **0.1** |\n")
    return folder


def test_the_page_holds_every_section_inline_and_asks_for_nothing(run_folder, tmp_path):
    out = write_report([run_folder], tmp_path / "report.html")
    page = out.read_text()
    for heading in ("robot: robot.h5", "rollout: rollout.h5", "design: design.h5", "embedding: embedding.h5",
                    "table1", "resolved recipe", "x0_hat across diffusion time"):
        assert heading in page, heading
    assert page.count("class='canvas'") == 3 and "type='range'" in page  # robot, design, rollout (+ slider)
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", page)  # nothing fetched from a network
    assert out.stat().st_size < 5e6


def test_bad_input_is_one_line(run_cli, tmp_path):
    (tmp_path / "notes.txt").write_text("hi")
    (tmp_path / "empty").mkdir()
    with pytest.raises(DiffusebotError, match="nothing to report"):
        build_report([tmp_path / "empty"])
    assert_one_line_error(run_cli("report", tmp_path / "notes.txt", "-o", tmp_path / "r.html"), "notes.txt")
    assert_one_line_error(run_cli("report", tmp_path / "empty", "-o", tmp_path / "r.html"), "nothing to report")
    assert_one_line_error(run_cli("report", tmp_path / "notes.txt", "-o", tmp_path / "empty"), "is a folder")
    assert_one_line_error(run_cli("report", tmp_path / "notes.txt", "-o", tmp_path / "r.pdf"), "expected a .html")
    assert not (tmp_path / "r.html").exists()


@pytest.mark.skipif(CHROMIUM is None, reason="needs Debian's chromium (apt-get install chromium; .ci/run installs it)")
def test_the_page_renders_in_a_browser_with_the_network_off(run_folder, tmp_path):
    from PIL import Image

    # DIFFUSEBOT_REPORT_PAGE checks another page (the demo's: how the README's screenshot is made)
    out = Path(os.environ.get("DIFFUSEBOT_REPORT_PAGE") or write_report([run_folder], tmp_path / "report.html")).resolve()
    flags = [CHROMIUM, "--headless=new", "--no-sandbox", "--disable-gpu", "--use-angle=swiftshader",
             "--enable-unsafe-swiftshader", "--host-resolver-rules=MAP * ~NOTFOUND", "--virtual-time-budget=10000"]
    dom = subprocess.run(flags + ["--dump-dom", out.as_uri()], capture_output=True, text=True, timeout=120).stdout
    status = re.search(r'<body[^>]*data-status="([^"]*)"', dom)
    assert status and status.group(1) == "ready", status and status.group(1)
    shot = tmp_path / "shot.png"
    subprocess.run(flags + ["--window-size=1100,1400", f"--screenshot={shot}", out.as_uri()], capture_output=True,
                   timeout=120)
    image = np.asarray(Image.open(shot).convert("L"), np.float64)
    view = image[180:590, 25:660]  # the first 3D view (640 x 420 at the top of the page)
    assert view.std() > 5, "the 3D view is blank"
    if os.environ.get("DIFFUSEBOT_REPORT_SCREENSHOT"):  # how the README's picture is made
        shutil.copy(shot, os.environ["DIFFUSEBOT_REPORT_SCREENSHOT"])
