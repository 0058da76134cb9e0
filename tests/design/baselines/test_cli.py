"""``diffusebot baseline`` refuses bad input with one line and exit code 2, writing nothing."""

from __future__ import annotations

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
