"""The CLI end to end in a subprocess: info, inspect, recipe, and bad input (exit 2, one line)."""

from __future__ import annotations

import numpy as np

from diffusebot_cli.artifacts import write_artifact, write_ply

from .conftest import assert_one_line_error
from .test_artifacts import example_data


def test_version_and_info(run_cli):
    proc = run_cli("--version")
    assert proc.returncode == 0 and proc.stdout.startswith("diffusebot ")
    proc = run_cli("info")
    assert proc.returncode == 0, proc.stderr
    for label in ("torch", "taichi", "taichi archs", "torch device", "shipped prior"):
        assert label in proc.stdout
    assert "[Taichi]" not in proc.stdout


def test_inspect_valid_files(run_cli, tmp_path):
    path = write_artifact(tmp_path / "robot.h5", "robot", example_data("robot"), config={"task": "crawling"}, seed=3)
    proc = run_cli("inspect", path)
    assert proc.returncode == 0, proc.stderr
    assert "kind: robot" in proc.stdout and "positions" in proc.stdout and "verdict: valid" in proc.stdout
    ply = write_ply(tmp_path / "c.ply", np.random.default_rng(0).random((30, 3)), labels=np.zeros(30, np.int32))
    proc = run_cli("inspect", ply)
    assert proc.returncode == 0 and "points: 30" in proc.stdout


def test_inspect_truncated_file(run_cli, tmp_path):
    path = write_artifact(tmp_path / "robot.h5", "robot", example_data("robot"))
    cut = tmp_path / "cut.h5"
    cut.write_bytes(path.read_bytes()[:500])
    assert_one_line_error(run_cli("inspect", cut), "cut.h5", "not a readable HDF5 file")


def test_inspect_nan(run_cli, tmp_path):
    import h5py

    path = write_artifact(tmp_path / "robot.h5", "robot", example_data("robot"))
    with h5py.File(path, "a") as fh:
        fh["stiffness"][3] = np.nan
    assert_one_line_error(run_cli("inspect", path), "robot.h5", "'stiffness' contains NaN or Inf")


def test_inspect_empty_point_cloud(run_cli, tmp_path):
    path = tmp_path / "empty.ply"
    path.write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 0\nproperty float x\n"
                     b"property float y\nproperty float z\nend_header\n")
    assert_one_line_error(run_cli("inspect", path), "empty.ply", "point cloud is empty")


def test_inspect_missing_and_unknown(run_cli, tmp_path):
    assert_one_line_error(run_cli("inspect", tmp_path / "nope.h5"), "nope.h5", "no such file")
    other = tmp_path / "x.csv"
    other.write_text("1,2")
    assert_one_line_error(run_cli("inspect", other), "unknown file type")


def test_wrong_kind_is_refused_by_a_stage_reader(tmp_path):
    """A stage asking for a robot gets one clear line when handed samples (the CLI stages use read_artifact)."""
    import pytest

    from diffusebot_cli.artifacts import read_artifact
    from diffusebot_cli.errors import ArtifactError

    path = write_artifact(tmp_path / "samples.h5", "samples", example_data("samples"))
    with pytest.raises(ArtifactError, match="samples.h5: is a samples artifact, expected robot"):
        read_artifact(path, "robot")


def test_debug_shows_traceback(run_cli, tmp_path):
    proc = run_cli("--debug", "inspect", tmp_path / "nope.h5")
    assert proc.returncode != 0 and "Traceback" in proc.stderr


def test_recipe_command_and_bad_override(run_cli):
    proc = run_cli("recipe", "crawling", "--profile", "paper")
    assert proc.returncode == 0 and "mcmc_steps: 5" in proc.stdout and "frequency_hz: 30.0" in proc.stdout
    assert_one_line_error(run_cli("recipe", "crawling", "--set", "codesign.bogus=1"), "codesign.bogus")
    assert_one_line_error(run_cli("recipe", "flying"), "unknown task 'flying'")


def test_usage_errors_are_one_line_with_exit_2_and_help_stays_rich(run_cli, tmp_path):
    for args, fragment in (
        (("--seed", "abc", "info"), "Invalid value for '--seed'"),
        (("frobnicate",), "No such command 'frobnicate'"),
        (("robotize",), "Missing option '--task'"),
        (("simulate", "r.h5", "--bogus", "1"), "No such option: --bogus"),
    ):
        assert_one_line_error(run_cli(*args, cwd=tmp_path), fragment)
    proc = run_cli("--help", cwd=tmp_path)
    assert proc.returncode == 0 and "Usage:" in proc.stdout and "robotize" in proc.stdout
