"""Printable meshes: watertight, manifold, outward, in mm, with the robot's volume and --size-mm."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.export.mesh import ExportFrame, load_solid, make_printable, mesh_particles, surface_of
from diffusebot_cli.recipes import load_recipe
from diffusebot_cli.runs.export import ExportOptions, export_design, manifest_path
from tests.export.helpers import write_designed, write_robotized


def _check_printable(mesh: trimesh.Trimesh) -> None:
    assert mesh.is_watertight
    assert mesh.is_winding_consistent
    assert mesh.volume > 0  # outward normals


@pytest.mark.parametrize("maker, kind", [(write_robotized, "robot"), (write_designed, "design")])
def test_export_is_printable_with_robot_volume_and_size(tmp_path, maker, kind):
    src = tmp_path / f"{kind}.h5"
    robot = maker(src)
    out = tmp_path / "part.stl"
    export_design(src, ExportOptions(meshes=[out, tmp_path / "part.obj", tmp_path / "part.ply"], size_mm=80.0))
    for path in (out, tmp_path / "part.obj", tmp_path / "part.ply"):
        mesh = trimesh.load_mesh(path, force="mesh")
        _check_printable(mesh)
        extent = np.ptp(mesh.vertices, axis=0)
        assert extent.max() == pytest.approx(80.0, abs=1e-3)
        scale = 80.0 / np.ptp(robot.mesh.vertices, axis=0).max()
        assert mesh.volume == pytest.approx(robot.mesh.volume * scale**3, rel=0.02)
        assert np.allclose(mesh.bounds[0], 0.0, atol=1e-3)  # the bounding box starts at the origin
    assert manifest_path(out).exists()


def test_export_frame_is_z_up_and_a_rotation(tmp_path):
    box = trimesh.creation.box(extents=[0.02, 0.04, 0.01])  # tallest along the workspace's y (up)
    frame = ExportFrame.fit(box, 80.0)
    mm = frame.mesh(box)
    assert np.ptp(mm.vertices, axis=0) == pytest.approx([40.0, 20.0, 80.0])
    assert mm.volume == pytest.approx(box.volume * frame.scale**3)  # no reflection: still outward
    top = frame.points([[0.0, 0.02, 0.0]])[0]
    assert top[2] == pytest.approx(80.0)


def test_particle_mesh_encloses_the_particle_volume(tmp_path):
    src = tmp_path / "robot.h5"
    robot = write_robotized(src)
    art = load_solid(src)
    mesh = surface_of(art, from_particles=True)
    _check_printable(mesh)
    sim = load_recipe("crawling").sim
    spacing = sim.dx / sim.particles_per_cell
    assert mesh.volume == pytest.approx(len(robot.positions) * spacing**3, rel=0.005)
    # and within 2% of the analytic sphere (radius half the 0.08 workspace)
    assert mesh.volume == pytest.approx(4 / 3 * np.pi * 0.04**3, rel=0.02)


def test_particle_mesh_of_a_lattice_cube_has_its_volume():
    spacing = 0.01
    ijk = np.stack(np.meshgrid(*[np.arange(6)] * 3, indexing="ij"), -1).reshape(-1, 3)
    mesh = mesh_particles((ijk + 0.5) * spacing)
    _check_printable(mesh)
    assert mesh.volume == pytest.approx(0.06**3, rel=0.005)


def test_repair_fills_a_small_hole_and_keeps_the_largest_part():
    sphere = trimesh.creation.icosphere(subdivisions=3)
    holed = trimesh.Trimesh(sphere.vertices, sphere.faces[1:])
    speck = trimesh.creation.box(extents=[0.01] * 3, transform=trimesh.transformations.translation_matrix([5, 0, 0]))
    flipped = trimesh.util.concatenate([holed, speck])
    flipped.invert()  # inward winding must be fixed too
    fixed = make_printable(flipped, "test")
    _check_printable(fixed)
    assert fixed.volume == pytest.approx(sphere.volume, rel=1e-6)


def test_repair_refuses_a_mesh_with_a_large_hole():
    sphere = trimesh.creation.icosphere(subdivisions=3)
    keep = sphere.triangles_center[:, 2] < 0.5  # cut off a cap
    with pytest.raises(DiffusebotError, match="cannot be made watertight"):
        make_printable(trimesh.Trimesh(sphere.vertices, sphere.faces[keep]), "capless.h5")


def test_scale_sets_mm_per_unit(tmp_path):
    src = tmp_path / "robot.h5"
    robot = write_robotized(src)
    export_design(src, ExportOptions(meshes=[tmp_path / "part.stl"], scale=1000.0))
    mesh = trimesh.load_mesh(tmp_path / "part.stl")
    assert np.ptp(mesh.vertices, axis=0).max() == pytest.approx(1000.0 * np.ptp(robot.mesh.vertices, axis=0).max(), rel=1e-6)
    assert mesh.volume == pytest.approx(robot.mesh.volume * 1000.0**3, rel=1e-4)
