"""Hostile and careless input, tried as a new user would: every case exits 2 with exactly one
line on stderr naming the file or flag, no traceback, and leaves the folder as it found it.

Each case runs the CLI in a subprocess in its own copy of a folder of fixture files; two cases run
at a time (the machine's two cores), so the module costs about half its cases' time.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import h5py
import numpy as np
import pytest

from diffusebot_cli.artifacts import write_artifact, write_ply

from .conftest import REPO
from .test_artifacts import example_data


def _robot_data(scale: float = 1.0) -> dict[str, np.ndarray]:
    data = example_data("robot", required_only=True)
    data["positions"] = (data["positions"] * 0.01 * scale).astype(np.float32)
    return data


def _fixtures(folder: Path) -> None:
    write_artifact(folder / "s.h5", "samples", example_data("samples"))
    write_artifact(folder / "r.h5", "robot", _robot_data())
    write_artifact(folder / "big.h5", "robot", _robot_data(1000.0))
    write_artifact(folder / "e" / "embedding.h5", "embedding", {"embedding": np.zeros(8, np.float32)})
    for name, attr, value in (("seed", "seed", "abc"), ("config", "config", 5), ("parents", "parents", 7)):
        shutil.copy(folder / "r.h5", folder / f"r_{name}.h5")
        with h5py.File(folder / f"r_{name}.h5", "a") as f:
            f.attrs[attr] = value
    for name, dataset, value in (("neg", "stiffness", -5.0), ("nan", "positions", np.nan)):
        shutil.copy(folder / "r.h5", folder / f"r_{name}.h5")
        with h5py.File(folder / f"r_{name}.h5", "a") as f:
            f[dataset][0] = value
    shutil.copy(folder / "r.h5", folder / "r_fill.h5")
    with h5py.File(folder / "r_fill.h5", "a") as f:
        f["fill"] = np.full(len(f["positions"]), 1.5, np.float32)
    (folder / "cut.h5").write_bytes((folder / "r.h5").read_bytes()[:400])
    (folder / "empty.h5").write_bytes(b"")
    (folder / "noise.h5").write_bytes(os.urandom(512))
    (folder / "garbage.stl").write_bytes(os.urandom(300))
    (folder / "notes.h5").write_text("my notes\n")
    (folder / "config.yaml").write_text("mine: true\n")
    (folder / "bad_count.ply").write_text("ply\nformat ascii 1.0\nelement vertex abc\nproperty float x\nend_header\n")
    (folder / "bad_format.ply").write_text("ply\nformat\nelement vertex 1\nproperty float x\nend_header\n1\n")
    write_ply(folder / "few.ply", np.random.default_rng(0).random((10, 3)).astype(np.float32))
    np.save(folder / "wrong_shape.npy", np.zeros((3, 3), np.float32))
    recipes = {
        "profiles_list.yaml": "task: crawling\nprofiles: [quick]\n",
        "profiles_int.yaml": "task: crawling\nprofiles: {quick: 5}\n",
        "setup_int.yaml": "task: crawling\nsetup: 3\nprofiles: {quick: {}}\n",
        "task_list.yaml": "task: [crawling]\nprofiles: {quick: {}}\n",
        "bad_field.yaml": "task: crawling\nprofiles:\n  quick:\n    sim: {bogus: 1}\n",
        "bad_yaml.yaml": "task: crawling\nprofiles: {quick: [\n",
        "other_task.yaml": "task: landing\nprofiles: {quick: {}}\n",
        "rec.txt": "task: crawling\n",
    }
    for name, text in recipes.items():
        (folder / name).write_text(text)
    (folder / "latin1.yaml").write_bytes(b"task: crawling\n# \xff\xfe\n")
    (folder / "recipes_dir.yaml").mkdir()
    (folder / "afile").write_text("x")
    from diffusebot_cli.recipes import load_recipe
    from diffusebot_cli.robotize.primitives import primitive_mesh
    from diffusebot_cli.robotize.robot import robot_from_mesh
    from diffusebot_cli.runs.design_file import write_robot

    crawling = load_recipe("crawling")
    write_robot(folder / "crawler.h5", robot_from_mesh(primitive_mesh("box", [1.0, 0.5, 1.0]), crawling), crawling)
    shutil.copy(folder / "crawler.h5", folder / "act99.h5")
    with h5py.File(folder / "act99.h5", "a") as f:
        f["actuator"][0] = 99


CASES: list[tuple[tuple[str, ...], str]] = [
    # inspect: unreadable, malformed and hand-edited files
    (("inspect", "missing.h5"), "missing.h5"),
    (("inspect", "empty.h5"), "empty.h5"),
    (("inspect", "cut.h5"), "cut.h5"),
    (("inspect", "noise.h5"), "noise.h5"),
    (("inspect", "bad_count.ply"), "element vertex abc"),
    (("inspect", "bad_format.ply"), "malformed PLY header"),
    (("inspect", "r_seed.h5"), "r_seed.h5"),
    (("inspect", "r_config.h5"), "'config'"),
    (("inspect", "r_parents.h5"), "'parents'"),
    (("inspect", "r_neg.h5"), "'stiffness'"),
    (("inspect", "r_nan.h5"), "NaN"),
    (("inspect", "r_fill.h5"), "'fill'"),
    (("inspect", "garbage.stl"), "garbage.stl"),
    # recipes and --set
    (("recipe", "crawling", "--recipe", "profiles_list.yaml"), "profiles_list.yaml"),
    (("recipe", "crawling", "--recipe", "profiles_int.yaml"), "profiles.quick"),
    (("recipe", "crawling", "--recipe", "setup_int.yaml"), "'setup' must be a mapping"),
    (("recipe", "crawling", "--recipe", "task_list.yaml"), "'task' must be one of"),
    (("recipe", "crawling", "--recipe", "bad_field.yaml"), "bad_field.yaml: unknown recipe key 'sim.bogus'"),
    (("recipe", "crawling", "--recipe", "bad_yaml.yaml"), "not valid YAML"),
    (("recipe", "crawling", "--recipe", "latin1.yaml"), "not UTF-8"),
    (("recipe", "crawling", "--recipe", "recipes_dir.yaml"), "is a folder"),
    (("recipe", "crawling", "--recipe", "rec.txt"), "must end in .yaml"),
    (("recipe", "crawling", "--recipe", "missing.yaml"), "no such recipe file"),
    (("recipe", "crawling", "--recipe", "other_task.yaml"), "not 'crawling'"),
    (("recipe", "banana"), "unknown task 'banana'"),
    (("recipe", "crawling", "--profile", "banana"), "no profile 'banana'"),
    (("recipe", "crawling", "--set", "sim=3"), "is a section"),
    (("recipe", "crawling", "--set", "nonsense"), "key.path=value"),
    (("recipe", "crawling", "--set", "sim.dx=abc"), "sim.dx"),
    (("recipe", "crawling", "--set", "sim.particles_per_cell=0"), "sim.particles_per_cell"),
    (("recipe", "crawling", "--set", "setup.fibre_direction=[0,0]"), "setup.fibre_direction"),
    (("recipe", "crawling", "--set", "setup.actuator_groups=-3"), "setup.actuator_groups"),
    (("recipe", "crawling", "--set", "sim.youngs_modulus=-5"), "sim.youngs_modulus"),
    # generate
    (("generate", "--n", "1"), "exactly one of --prompt"),
    (("generate", "--prompt", "a dog", "--task", "crawling"), "exactly one of --prompt"),
    (("generate", "--prompt", "a dog", "--n", "0"), "--n"),
    (("generate", "--prompt", "a dog", "--n", "99999999999"), "--n"),
    (("generate", "--prompt", "a dog", "--points", "-5"), "--points"),
    (("generate", "--prompt", "a dog", "--points", "0"), "--points"),
    (("generate", "--prompt", "a dog", "--guidance", "nan"), "--guidance"),
    (("generate", "--prompt", "a dog", "--steps", "0"), "--steps"),
    (("generate", "--prompt", "a dog", "--sampler", "euler"), "--sampler"),
    (("generate", "--prompt", "a dog", "--precision", "fp8"), "--precision"),
    (("codesign", "--task", "crawling", "--precision", "fp8"), "--precision must be auto, bf16 or fp32"),
    (("embed-opt", "--task", "crawling", "--precision", "half"), "--precision must be auto, bf16 or fp32"),
    (("generate", "--prompt", "   "), "--prompt is empty"),
    (("generate", "--prompt", "a \udcff dog"), "--prompt is not valid UTF-8"),
    (("embed-opt", "--task", "crawling", "-o", "eo.h5", "--mode", "text", "--prompt", "\udcff"), "not valid UTF-8"),
    (("generate", "--embedding", "missing.npy"), "missing.npy"),
    (("generate", "--embedding", "wrong_shape.npy"), "wrong_shape.npy"),
    (("generate", "--prompt", "a dog", "-o", "."), "is a folder"),
    (("generate", "--prompt", "a dog", "--ply", "afile"), "is a file, not a folder"),
    (("generate", "--prompt", "a dog", "--png", "sheet.jpg"), "--png"),
    (("generate", "--prompt", "a dog", "-o", "notes.h5"), "not a diffusebot artifact"),
    (("--seed", "99999999999999999999999", "generate", "--prompt", "a dog"), "--seed"),
    (("--seed", "-1", "generate", "--prompt", "a dog"), "--seed"),
    # robotize
    (("robotize", "s.h5", "--index", "0", "--task", "crawling", "-o", "s.h5"), "is this command's input"),
    (("robotize", "--primitive", "box", "--task", "crawling", "-o", "notes.h5"), "not a diffusebot artifact"),
    (("robotize", "--primitive", "banana", "--task", "crawling", "-o", "x.h5"), "banana"),
    (("robotize", "--mesh", "garbage.stl", "--task", "crawling", "-o", "x.h5"), "garbage.stl"),
    (("robotize", "few.ply", "--task", "crawling", "-o", "x.h5"), "few.ply"),
    (("robotize", "s.h5", "--index", "99", "--task", "crawling", "-o", "x.h5"), "--index"),
    (("robotize", "--primitive", "box", "--task", "crawling", "-o", "afile/x.h5"), "is a file, not a folder"),
    # simulate
    (("simulate", "missing.h5", "-o", "x.h5"), "missing.h5"),
    (("simulate", "big.h5", "-o", "x.h5"), "big.h5"),
    (("simulate", "s.h5", "--task", "crawling", "-o", "x.h5"), "s.h5"),
    (("simulate", "r.h5", "--task", "crawling", "--video", "v.avi"), "--video"),
    (("simulate", "r.h5", "--task", "crawling", "--frames", "0"), "--frames"),
    (("simulate", "r.h5", "--task", "crawling", "-o", "r.h5"), "is this command's input"),
    (("simulate", "crawler.h5", "--task", "gripping", "-o", "x.h5"), "robotize it with --task gripping"),
    (("simulate", "act99.h5", "-o", "x.h5"), "act99.h5: actuator ids"),
    (("simulate", "r_neg.h5", "--task", "crawling", "-o", "x.h5"), "'stiffness'"),
    # embed-opt
    (("embed-opt", "--task", "crawling", "-o", "eo.h5", "--mode", "banana"), "--mode"),
    (("embed-opt", "--task", "crawling", "-o", "e/embedding.h5"), "--resume"),
    (("embed-opt", "--task", "crawling", "-o", "none.h5", "--resume"), "no checkpoint to resume"),
    (("embed-opt", "--task", "crawling", "-o", "eo.h5", "--mode", "text"), "--prompt"),
    (("embed-opt", "--task", "crawling", "-o", "e/embedding.h5", "--resume", "--force"), "--force"),
    (("embed-opt", "--task", "crawling", "-o", "config.yaml/e.h5"), "is a file, not a folder"),
    # codesign, baseline
    (("codesign", "--task", "crawling", "-o", "d.h5", "--video", "cv.avi"), "--video"),
    (("codesign", "--task", "crawling", "-o", "notes.h5"), "not a diffusebot artifact"),
    (("codesign", "--task", "crawling", "--embedding", "missing.npy", "-o", "d.h5"), "missing.npy"),
    (("baseline", "--method", "banana", "--task", "crawling"), "banana"),
    (("baseline", "--method", "voxel", "--task", "crawling", "--inits", "0"), "--inits"),
    (("baseline", "--method", "voxel", "--task", "crawling", "-o", "."), "is a folder"),
    # export, table
    (("export", "r.h5"), "nothing to write"),
    (("export", "r.h5", "--stl", "m.obj"), "--stl"),
    (("export", "r.h5", "--controller", "c.txt"), "--controller"),
    (("export", "missing.h5", "--stl", "m.stl"), "missing.h5"),
    (("table", "-o", "afile"), "is a file, not a folder"),
    (("table", "--tasks", "banana", "-o", "t"), "banana"),
    (("table", "--set", "codesign.banana=1", "-o", "t"), "banana"),
    (("table", "--set", "swimming:codesign.t_max=200", "-o", "t"), "'swimming' is not a task"),
    # a task's own set is checked even when the run leaves that task out
    (("table", "--tasks", "crawling", "--set", "balancing:prior.guidance_scale=x", "-o", "t"), "prior.guidance_scale"),
    (("table", "--precision", "fp16", "-o", "t"), "--precision"),
    # usage errors
    (("--seed", "abc", "info"), "--seed"),
    (("frobnicate",), "frobnicate"),
    (("simulate", "r.h5", "--bogus", "1"), "--bogus"),
    (("robotize",), "--task"),
]


def _snapshot(folder: Path) -> dict[str, tuple[int, bytes]]:
    return {str(p.relative_to(folder)): (p.stat().st_mode, p.read_bytes() if p.is_file() else b"")
            for p in folder.rglob("*")}


def _run(case: tuple[tuple[str, ...], str], template: Path, root: Path) -> tuple[str, str | None]:
    args, fragment = case
    folder = root / f"case_{CASES.index(case)}"
    shutil.copytree(template, folder)
    before = _snapshot(folder)
    proc = subprocess.run([sys.executable, "-m", "diffusebot_cli", *args], capture_output=True, text=True,
                          cwd=folder, env=dict(os.environ, PYTHONPATH=str(REPO)), timeout=300)
    lines = proc.stderr.strip().splitlines()
    problem = None
    if proc.returncode != 2:
        problem = f"exit {proc.returncode}"
    elif len(lines) != 1 or not lines[0].startswith("error: ") or "Traceback" in proc.stderr:
        problem = f"stderr is not one error line: {proc.stderr[-400:]!r}"
    elif fragment not in lines[0]:
        problem = f"'{fragment}' not in {lines[0]!r}"
    elif _snapshot(folder) != before:
        problem = "the folder changed"
    return " ".join(args), problem


def test_every_bad_input_gets_one_line_exit_2_and_touches_nothing(tmp_path):
    assert len(CASES) >= 50
    template = tmp_path / "template"
    template.mkdir()
    _fixtures(template)
    with ThreadPoolExecutor(max_workers=2) as pool:
        results = list(pool.map(lambda case: _run(case, template, tmp_path), CASES))
    failures = [f"{args}: {problem}" for args, problem in results if problem]
    assert not failures, "\n".join(failures)


@pytest.mark.parametrize("args", [("recipe", "crawling"), ("recipe", "crawling", "--set", "sim.dx=0.02")])
def test_good_inputs_still_pass(run_cli, args):
    assert run_cli(*args).returncode == 0
