"""Outputs checked before any work: the input as -o, a user's file, a folder, a path under a file,
a wrong suffix; and the same cases through the CLI, where nothing may be written or changed."""

from __future__ import annotations

import numpy as np
import pytest

from diffusebot_cli.artifacts import write_artifact
from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.outputs import check_output

from .conftest import assert_one_line_error
from .test_artifacts import example_data


def test_an_artifact_of_the_same_kind_is_replaced_and_anything_else_refused(tmp_path):
    robot = write_artifact(tmp_path / "robot.h5", "robot", example_data("robot"))
    assert check_output(robot, "-o", kind="robot") == robot  # a make pipeline reruns a stage
    with pytest.raises(DiffusebotError, match="is a robot artifact; refusing to overwrite it with a rollout"):
        check_output(robot, "-o", kind="rollout")
    notes = tmp_path / "notes.h5"
    notes.write_text("my notes")
    with pytest.raises(DiffusebotError, match="not a diffusebot artifact"):
        check_output(notes, "-o", kind="robot")


def test_the_input_as_output_a_folder_a_path_under_a_file_and_a_suffix_are_refused(tmp_path):
    samples = write_artifact(tmp_path / "s.h5", "samples", example_data("samples"))
    with pytest.raises(DiffusebotError, match="is this command's input"):
        check_output(samples, "-o", kind="samples", inputs=[samples])
    with pytest.raises(DiffusebotError, match="is this command's input"):
        check_output(tmp_path / "." / "s.h5", "-o", kind="robot", inputs=[samples])
    with pytest.raises(DiffusebotError, match="is a folder"):
        check_output(tmp_path, "-o", kind="robot")
    with pytest.raises(DiffusebotError, match="is a file, not a folder"):
        check_output(samples / "robot.h5", "-o", kind="robot")
    with pytest.raises(DiffusebotError, match="expected a .mp4 or .gif file name"):
        check_output(tmp_path / "v.avi", "--video", suffixes=(".mp4", ".gif"))
    with pytest.raises(DiffusebotError, match="is a file, not a folder"):
        check_output(samples, "--ply", folder=True)
    assert check_output(tmp_path / "new" / "deeper" / "robot.h5", "-o", kind="robot") is not None
    assert check_output(None, "--png") is None


def _snapshot(folder):
    return {p: p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def test_cli_refuses_before_any_work_and_touches_nothing(run_cli, tmp_path):
    samples = write_artifact(tmp_path / "s.h5", "samples", example_data("samples"))
    (tmp_path / "config.yaml").write_text("mine: true\n")
    (tmp_path / "notes.h5").write_text("my notes")
    ckpt = tmp_path / "eo" / "embedding.h5"
    write_artifact(ckpt, "embedding", {"embedding": np.zeros(8, np.float32)})
    before = _snapshot(tmp_path)
    cases = [
        (("robotize", samples, "--index", "0", "--task", "crawling", "-o", samples), "is this command's input"),
        (("robotize", samples, "--task", "crawling", "-o", tmp_path / "notes.h5"), "not a diffusebot artifact"),
        (("simulate", samples, "--task", "crawling", "-o", tmp_path / "r.h5", "--video", tmp_path / "v.avi"),
         "expected a .mp4 or .gif"),
        (("codesign", "--task", "crawling", "-o", tmp_path / "d.h5", "--video", tmp_path / "cv.avi"),
         "expected a .mp4 or .gif"),
        (("generate", "--n", "1", "-o", tmp_path / "g.h5", "--ply", samples), "is a file, not a folder"),
        (("embed-opt", "--task", "crawling", "-o", tmp_path / "config.yaml" / "e.h5"), "is a file, not a folder"),
        (("embed-opt", "--task", "crawling", "-o", tmp_path / "embedding.h5", "--mode", "banana"), "--mode must be"),
        (("embed-opt", "--task", "crawling", "-o", ckpt), "pass --resume to continue it or --force"),
        (("baseline", "--method", "voxel", "--task", "crawling", "-o", tmp_path), "is a folder"),
        (("export", samples, "--stl", tmp_path / "m.obj"), "expected a .stl file name"),
        (("table", "-o", samples, "--tables", "1"), "is a file, not a folder"),
    ]
    for args, fragment in cases:
        assert_one_line_error(run_cli(*args, cwd=tmp_path, timeout=120), fragment)
    assert _snapshot(tmp_path) == before


def test_a_second_writer_fails_instead_of_replacing_the_first_ones_result(tmp_path):
    out = tmp_path / "robot.h5"
    check_output(out, "-o", kind="robot")
    write_artifact(out, "robot", example_data("robot"))  # this command's own write
    write_artifact(out, "robot", example_data("robot"))  # and its next one (a checkpoint each epoch)
    theirs = tmp_path / "theirs.h5"
    write_artifact(theirs, "robot", example_data("robot"))
    theirs.replace(out)  # another process finished first
    with pytest.raises(DiffusebotError, match="another process wrote it while this command ran"):
        write_artifact(out, "robot", example_data("robot"))
    assert not list(tmp_path.glob(".robot.h5.*"))  # no temporary file left behind
