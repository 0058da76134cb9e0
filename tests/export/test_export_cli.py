"""`diffusebot export` end to end, `inspect` of what it writes, and bad inputs (exit 2, one line, nothing written)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import trimesh

from diffusebot_cli.artifacts import write_artifact
from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.runs.export import ExportOptions, export_design
from tests.conftest import assert_one_line_error
from tests.export.helpers import write_designed, write_mesh_robot, write_robotized


def test_gripper_export_writes_printable_files(tmp_path, run_cli):
    src = tmp_path / "design.h5"
    write_designed(src, primitive="box", task="gripping")
    out = tmp_path / "out"
    proc = run_cli("export", src, "--stl", out / "finger.stl", "--size-mm", "24", "--assembly",
                   "--actuators", out / "regions", "--controller", out / "ctrl.csv",
                   "--lattice", "--spacing-mm", "4", "--beam-mm", "0.6")
    assert proc.returncode == 0, proc.stderr
    names = sorted(p.name for p in out.iterdir())
    assert names == ["ctrl.csv", "finger.export.json", "finger.stl", "finger_base.stl", "finger_mirror.stl", "regions"]
    assert sorted(p.name for p in (out / "regions").iterdir()) == [
        "actuator_0.stl", "actuator_1.stl", "regions.json", "regions.ply"]
    finger, mirror, base = (trimesh.load_mesh(out / n) for n in ("finger.stl", "finger_mirror.stl", "finger_base.stl"))
    for mesh in (finger, mirror, base):
        assert mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0
    assert np.ptp(finger.vertices, axis=0).max() == pytest.approx(24.0, abs=1e-3)
    # the mirror copy sits across the plane beyond the finger's inner side, with the same shape
    assert mirror.bounds[0, 0] > finger.bounds[1, 0]
    assert abs(mirror.volume - trimesh.load_mesh(out / "regions" / "actuator_0.stl").volume
               - trimesh.load_mesh(out / "regions" / "actuator_1.stl").volume) / mirror.volume < 0.05
    # the base spans both fingers above them (z is up)
    assert base.bounds[0, 0] <= finger.bounds[0, 0] + 1e-6 and base.bounds[1, 0] >= mirror.bounds[1, 0] - 1e-6
    assert base.bounds[0, 2] == pytest.approx(finger.bounds[1, 2], abs=1e-3)  # resting on the finger's top
    report = json.loads(run_cli("inspect", out / "finger.stl", "--json").stdout)
    assert report["watertight"] is True and report["manifold"] is True
    manifest = json.loads((out / "finger.export.json").read_text())
    assert report["relative density"] == manifest["lattice"]["relative_density"] < 1.0
    assert report["bounding box (mm)"] == str(np.round(np.ptp(finger.vertices, axis=0), 3).tolist())


def test_samples_file_is_refused(tmp_path, run_cli):
    samples = write_artifact(tmp_path / "samples.h5", "samples", {"points": np.zeros((1, 8, 3), np.float32)})
    proc = run_cli("export", samples, "--stl", tmp_path / "out.stl")
    assert_one_line_error(proc, "samples.h5", "holds no solid robot")
    assert not (tmp_path / "out.stl").exists()


def test_unrepairable_mesh_is_refused_and_nothing_is_written(tmp_path, run_cli):
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.03)
    capless = trimesh.Trimesh(sphere.vertices, sphere.faces[sphere.triangles_center[:, 1] < 0.02])
    src = tmp_path / "open.h5"
    write_mesh_robot(src, capless)
    out = tmp_path / "out"
    proc = run_cli("export", src, "--stl", out / "part.stl", "--actuators", out / "regions", "--controller", out / "c.csv")
    assert_one_line_error(proc, "open.h5", "cannot be made watertight", "--from-particles")
    assert not out.exists() or not any(out.rglob("*"))
    # the advertised way out works: mesh the particles instead
    export_design(src, ExportOptions(meshes=[out / "part.stl"], from_particles=True))
    assert trimesh.load_mesh(out / "part.stl").is_watertight


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"meshes": [Path("a.xyz")]}, "unknown mesh format"),
        ({"controller": Path("c.txt")}, "--controller must end in .csv or .json"),
        ({}, "nothing to write"),
        ({"meshes": [Path("a.stl")], "assembly": True}, "only the gripping task"),
        ({"meshes": [Path("a.stl")], "size_mm": -3.0}, "--size-mm must be positive"),
        ({"lattice": True, "actuators": Path("r")}, "--lattice shape the mesh output"),
        ({"meshes": [Path("a.stl")], "lattice": True, "spacing_mm": 0.5}, "--spacing-mm"),
        ({"png": Path("p.jpg")}, "--png must end in .png"),
        ({"meshes": [Path("a.stl")], "rollout": Path("run.h5")}, "--rollout is the source of --controller"),
    ],
)
def test_bad_flags_are_refused_before_anything_is_written(tmp_path, kwargs, message):
    # the CLI maps DiffusebotError to one line and exit 2 (checked above); here every flag check, in process
    src = tmp_path / "robot.h5"
    write_robotized(src)
    opts = ExportOptions(**{k: ([tmp_path / p for p in v] if k == "meshes" else tmp_path / v if isinstance(v, Path) else v)
                            for k, v in kwargs.items()})
    with pytest.raises(DiffusebotError) as err:
        export_design(src, opts)
    assert message in err.value.for_cli()  # the library names the setting, the CLI its flag
    assert sorted(p.name for p in tmp_path.iterdir()) == ["robot.h5"]
