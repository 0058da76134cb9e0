"""Outputs checked before any work: the input as -o, a user's file, a folder, a path under a file,
a wrong suffix; and the same cases through the CLI, where nothing may be written or changed."""

from __future__ import annotations

import numpy as np
import pytest

from diffusebot_cli.artifacts import write_artifact
from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.outputs import check_output

from .conftest import REPO, assert_one_line_error
from .test_artifacts import example_data

REPO_RECIPE = REPO / "recipes" / "prior.yaml"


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


def test_outputs_of_one_command_are_written_all_or_none(tmp_path):
    from diffusebot_cli.artifacts import all_or_none

    with pytest.raises(RuntimeError):
        with all_or_none() as stage:
            stage(tmp_path / "a.h5").write_text("a")
            stage(tmp_path / "sub" / "b.png").write_text("b")
            raise RuntimeError("the second output failed")
    assert not (tmp_path / "a.h5").exists() and not (tmp_path / "sub" / "b.png").exists()
    assert not [p for p in tmp_path.rglob("*") if p.is_file()]  # no temporary left either
    with all_or_none() as stage:
        staged = stage(tmp_path / "a.h5")
        assert staged.suffix == ".h5"  # writers that pick a format by suffix still can
        staged.write_text("a")
    assert (tmp_path / "a.h5").read_text() == "a"


def test_an_interrupted_video_leaves_no_partial_file(tmp_path):
    from diffusebot_cli.runs.simulate import write_video

    def frames():
        yield np.zeros((32, 32, 3), np.uint8)
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        write_video(tmp_path / "v.gif", frames())
    assert list(tmp_path.iterdir()) == []


def test_a_folder_that_cannot_be_written_is_refused_before_work(tmp_path, monkeypatch):
    import os

    monkeypatch.setattr(os, "access", lambda path, mode: False)  # as a non-root user in a read-only folder
    with pytest.raises(DiffusebotError, match="cannot write in"):
        check_output(tmp_path / "d.h5", "-o", kind="design")
    with pytest.raises(DiffusebotError, match="cannot write in"):
        check_output(tmp_path, "--actuators", folder=True)


def test_training_refuses_to_overwrite_a_run_without_resume_or_force(tmp_path):
    from diffusebot_cli.prior.train import load_train_config
    from diffusebot_cli.runs.train_prior import train_prior

    (tmp_path / "checkpoint.pt").write_bytes(b"a run's checkpoint")
    cfg = load_train_config(REPO_RECIPE, "quick", ())
    with pytest.raises(DiffusebotError, match="pass resume to continue it or force"):
        train_prior(cfg, tmp_path, log=lambda m: None)
    with pytest.raises(DiffusebotError, match="not both"):
        train_prior(cfg, tmp_path, resume=True, force=True, log=lambda m: None)
    assert (tmp_path / "checkpoint.pt").read_bytes() == b"a run's checkpoint"


def test_ctrl_c_exits_130_saying_so_and_writes_nothing(tmp_path):
    import os
    import signal
    import subprocess
    import sys
    import time

    from .conftest import REPO

    proc = subprocess.Popen([sys.executable, "-m", "diffusebot_cli", "generate", "--prompt", "a ball", "--n", "500",
                             "-o", "g.h5", "--png", "g.png"], cwd=tmp_path, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ, PYTHONPATH=str(REPO)),
                            # a suite started in the background (`make test &`) inherits SIGINT ignored, and Python
                            # keeps an ignored SIGINT ignored; a user's terminal gives the default disposition
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    time.sleep(12)  # well into sampling (imports take a few seconds, more on a loaded machine)
    for _ in range(20):  # again every 5 s while it runs: under load the first may land mid-import
        proc.send_signal(signal.SIGINT)
        try:
            _, err = proc.communicate(timeout=5)
            break
        except subprocess.TimeoutExpired:
            continue
    else:
        proc.kill()
        pytest.fail("generate ignored Ctrl-C for 100 s")
    assert proc.returncode == 130, err
    assert err.strip().splitlines()[-1].startswith("error: interrupted")
    assert not [p for p in tmp_path.rglob("*") if p.is_file()]
