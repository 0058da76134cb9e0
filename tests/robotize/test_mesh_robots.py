"""Robots from meshes and primitives: solid volume, lattice, k-means actuators, the CLI's errors."""

import subprocess
import sys

import numpy as np
import pytest
import trimesh

from diffusebot_cli.artifacts import read_artifact
from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.lattice import particle_lattice
from diffusebot_cli.recipes import load_recipe
from diffusebot_cli.robotize.actuators import assign_actuators
from diffusebot_cli.robotize.primitives import primitive_mesh
from diffusebot_cli.robotize.robot import particle_spacing, robot_from_mesh
from diffusebot_cli.robotize.solidify import solidify
from diffusebot_cli.runs.design_file import write_robot


@pytest.mark.parametrize(
    "mesh, tol",
    [
        (trimesh.creation.icosphere(4, radius=0.04), 0.01),
        (trimesh.creation.box((0.08, 0.06, 0.04)), 1e-9),
        (trimesh.creation.torus(0.03, 0.01), 0.02),
    ],
)
def test_solid_volume_matches_mesh(mesh, tol):
    spacing = 0.002
    solid = solidify(mesh, spacing)
    assert abs(len(solid) * spacing**3 / mesh.volume - 1) < tol


def test_solid_particles_lie_on_the_global_lattice():
    mesh = trimesh.creation.icosphere(3, radius=0.03)
    mesh.apply_translation((0.0123, -0.004, 0.007))
    solid = solidify(mesh, 0.004)
    frac = solid / 0.004 - 0.5
    assert np.abs(frac - np.rint(frac)).max() < 1e-4
    assert np.all(np.linalg.norm(solid - mesh.centroid, axis=1) < 0.03)


def test_torus_hole_is_empty():
    solid = solidify(trimesh.creation.torus(0.03, 0.01), 0.002)
    radial = np.linalg.norm(solid[:, :2], axis=1)
    assert radial.min() > 0.019 and radial.max() < 0.041


def test_tiny_mesh_has_no_interior():
    with pytest.raises(DiffusebotError, match="no usable interior"):
        solidify(trimesh.creation.icosphere(2, radius=0.001), 0.004, where="tiny.stl")


def test_crawling_quadruped_gets_one_actuator_per_leg():
    recipe = load_recipe("crawling")
    robot = robot_from_mesh(primitive_mesh("quadruped", recipe.setup.workspace), recipe)
    w = np.asarray(recipe.setup.workspace)
    assert np.all(robot.positions.min(0) >= -w / 2 - 1e-6) and np.all(robot.positions.max(0) <= w / 2 + 1e-6)
    assert np.array_equal(np.unique(robot.actuator), [0, 1, 2, 3])
    legs = robot.positions[:, 1] < robot.positions[:, 1].min() + 0.3 * w[1]
    # every leg particle of a corner belongs to that corner's group; canonical order is by angle
    expected_sign = {0: (-1, -1), 1: (1, -1), 2: (1, 1), 3: (-1, 1)}
    for group, (sx, sz) in expected_sign.items():
        corner = legs & (np.sign(robot.positions[:, 0]) == sx) & (np.sign(robot.positions[:, 2]) == sz)
        assert corner.sum() > 0 and np.all(robot.actuator[corner] == group)
    assert np.allclose(robot.fibre, [0, 1, 0])
    assert np.allclose(robot.stiffness, recipe.sim.youngs_modulus)


def test_moving_box_groups_split_by_height_with_fibres_along_x():
    recipe = load_recipe("moving_box")
    robot = robot_from_mesh(primitive_mesh("box", recipe.setup.workspace), recipe)
    y = robot.positions[:, 1]
    assert y[robot.actuator == 0].max() < y[robot.actuator == 1].min()
    assert np.allclose(robot.fibre, [1, 0, 0])
    w = np.asarray(recipe.setup.workspace)
    assert len(robot.positions) == len(particle_lattice(-w / 2, w / 2, particle_spacing(recipe)))


def test_passive_tasks_label_everything_minus_one():
    recipe = load_recipe("balancing")
    robot = robot_from_mesh(primitive_mesh("sphere", recipe.setup.workspace), recipe)
    assert np.all(robot.actuator == -1)


def test_kmeans_is_deterministic_and_stable_under_small_moves():
    rng = np.random.default_rng(3)
    pts = rng.uniform(-0.04, 0.04, size=(2000, 3))
    a, _ = assign_actuators(pts, 4, "xz", [0, 1, 0])
    b, _ = assign_actuators(pts, 4, "xz", [0, 1, 0])
    c, _ = assign_actuators(pts + rng.normal(0, 1e-4, pts.shape), 4, "xz", [0, 1, 0])
    assert np.array_equal(a, b)
    assert np.mean(a == c) > 0.98


def test_robot_artifact_round_trip(tmp_path):
    recipe = load_recipe("hurdling")
    robot = robot_from_mesh(trimesh.creation.torus(1.0, 0.3), recipe)
    path = write_robot(tmp_path / "robot.h5", robot, recipe)
    art = read_artifact(path, "robot")
    assert np.array_equal(art.data["actuator"], robot.actuator)
    assert art.attrs["task"] == "hurdling"
    # the scale maps the source torus (outer diameter 2.6) onto the 0.08 workspace
    assert art.attrs["normalisation_scale"] == pytest.approx(0.08 / 2.6)


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "diffusebot_cli", *args], cwd=cwd, capture_output=True, text=True)


def test_cli_primitive_writes_robot_and_png(tmp_path):
    res = _cli("robotize", "--primitive", "quadruped", "--task", "crawling", "-o", "r.h5", "--png", "r.png", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert read_artifact(tmp_path / "r.h5", "robot").data["positions"].shape[0] > 100
    assert (tmp_path / "r.png").read_bytes()[:4] == b"\x89PNG"
    # the status line reaches a redirected stderr (a logged run keeps what it wrote), unless --quiet
    assert "wrote r.h5: " in res.stderr and " particles, " in res.stderr
    quiet = _cli("--quiet", "robotize", "--primitive", "quadruped", "--task", "crawling", "-o", "q.h5", cwd=tmp_path)
    assert quiet.returncode == 0 and "wrote" not in quiet.stderr


def test_cli_open_mesh_exits_2_and_writes_nothing(tmp_path):
    mesh = trimesh.creation.icosphere()
    mesh.faces = mesh.faces[:-3]
    mesh.export(tmp_path / "open.stl")
    res = _cli("robotize", "--mesh", "open.stl", "--task", "crawling", "-o", "r.h5", cwd=tmp_path)
    assert res.returncode == 2
    assert "open.stl" in res.stderr and "watertight" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "r.h5").exists()


def test_ray_parity_inside_test_matches_the_analytic_torus():
    from diffusebot_cli.robotize.solidify import inside_lattice_points

    mesh = trimesh.creation.torus(0.03, 0.012, major_sections=128, minor_sections=64)
    lattice = particle_lattice(mesh.bounds[0] - 0.004, mesh.bounds[1] + 0.004, 0.001)
    inside = inside_lattice_points(mesh, lattice, 0.001)
    # distance to the torus core circle (radius 0.03 in the xy plane)
    core = np.hypot(np.hypot(lattice[:, 0], lattice[:, 1]) - 0.03, lattice[:, 2])
    truth = core < 0.012
    wrong = inside != truth
    assert wrong.mean() < 0.002
    assert np.all(np.abs(core[wrong] - 0.012) < 0.0005)  # only points within facet error of the surface


def test_kmeans_labels_do_not_flip_on_a_body_with_two_equally_good_splits():
    # a 2:1 slab in x-z: four quadrants and four slices along x have the same k-means inertia, so
    # randomly seeded restarts picked one or the other under tiny moves; seeds from the layout keep
    # one (a crawler whose quadrant labels flip between co-design steps gets a new gait each step)
    rng = np.random.default_rng(5)
    pts = particle_lattice([-0.04, 0.0, -0.02], [0.04, 0.01, 0.02], 0.0025)
    a, _ = assign_actuators(pts, 4, "xz", [0, 1, 0])
    for trial in range(5):
        moved = pts + rng.normal(0, 1e-4 * 0.08, pts.shape)
        keep = rng.random(len(pts)) > 0.01  # and a few particles gone, as a re-meshed sample loses them
        b, _ = assign_actuators(moved[keep], 4, "xz", [0, 1, 0])
        assert np.mean(a[keep] == b) > 0.98, trial


def test_overlapping_shells_in_one_file_are_filled_as_their_union(tmp_path):
    from diffusebot_cli.robotize.primitives import load_mesh

    a = trimesh.creation.box([0.04, 0.02, 0.02])
    b = trimesh.creation.box([0.02, 0.04, 0.02])  # crosses a: the centre 0.02 x 0.02 x 0.02 is in both
    both = trimesh.util.concatenate([a, b])
    both.export(tmp_path / "cross.stl")
    mesh = load_mesh(str(tmp_path / "cross.stl"))
    spacing = 0.002
    volume = len(solidify(mesh, spacing)) * spacing**3
    union = 2 * 0.04 * 0.02 * 0.02 - 0.02**3
    assert abs(volume / union - 1) < 0.05  # ray parity on the raw file leaves the overlap hollow
