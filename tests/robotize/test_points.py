"""Robotizing noisy point clouds (issue 4's test set): volume, Chamfer, watertightness, topology,
the interior mask, and the CLI on PLY and samples.h5 inputs."""

import subprocess
import sys

import numpy as np
import pytest
import trimesh

from diffusebot_cli.artifacts import read_artifact, write_artifact, write_ply
from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.recipes import load_recipe
from diffusebot_cli.robotize.points import robotize_points
from diffusebot_cli.robotize.primitives import primitive_mesh
from diffusebot_cli.robotize.robot import particle_spacing
from diffusebot_cli.robotize.sap import ReconstructionError
from diffusebot_cli.robotize.synthetic import chamfer, noisy_sample
from diffusebot_cli.runs.robotize import robotize_to_files

SHAPES = {
    "sphere": trimesh.creation.icosphere(4, radius=1.0),
    "box": trimesh.creation.box((1.6, 1.2, 1.0)),
    "capsule": trimesh.creation.capsule(1.0, 0.5),
    "torus": trimesh.creation.torus(1.0, 0.4),
}
# A fine lattice (spacing 0.002 in the 0.08 workspace) so the solid's particle count measures
# the reconstruction, not the lattice's staircase.
FINE = ["sim.dx=0.004"]


def _truth_in_workspace(mesh, robot):
    truth = mesh.copy()
    truth.vertices = (truth.vertices - robot.normalisation_center) * robot.normalisation_scale
    return truth


def _robotize(name, overrides=()):
    recipe = load_recipe("crawling", overrides=FINE + list(overrides))
    robot = robotize_points(noisy_sample(SHAPES[name], seed=0), recipe)
    return robot, _truth_in_workspace(SHAPES[name], robot), recipe


@pytest.mark.parametrize("name", list(SHAPES))
def test_noisy_cloud_becomes_the_right_solid(name):
    robot, truth, recipe = _robotize(name)
    volume = robot.fill.sum() * particle_spacing(recipe) ** 3  # each particle holds its fill of a cell
    tol = 0.10 if name == "torus" else 0.05
    assert abs(volume / truth.volume - 1) < tol
    assert chamfer(robot.mesh, truth) < 0.02 * np.linalg.norm(truth.extents)
    assert robot.mesh.is_watertight
    assert robot.mesh.euler_number == truth.euler_number  # the torus keeps its hole (genus 1)
    if name == "torus":
        radial = np.linalg.norm(robot.positions[:, :2], axis=1)
        assert radial.min() > 0.5 * 0.6 * robot.normalisation_scale


def test_interior_mask_matters():
    """With w = 1 the stray interior points drag the surface in: Chamfer grows on every shape."""
    worse = 0
    for name in ("capsule", "torus"):
        masked, truth, _ = _robotize(name, ["robotize.sap_iterations=20"])  # the quick profile has no SAP steps
        unmasked, _, _ = _robotize(name, ["robotize.sap_iterations=20", "robotize.inside_weight=1.0"])
        worse += chamfer(unmasked.mesh, truth) > 1.1 * chamfer(masked.mesh, truth)
    assert worse == 2


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "diffusebot_cli", *args], cwd=cwd, capture_output=True, text=True)


def test_cli_robotizes_a_noisy_quadruped_ply_into_a_crawler(tmp_path):
    cloud = noisy_sample(primitive_mesh("quadruped", [1.0, 1.0, 1.0]), seed=1)
    write_ply(tmp_path / "quad.ply", cloud.astype(np.float32))
    res = _cli("robotize", "quad.ply", "--task", "crawling", "-o", "robot.h5", "--png", "robot.png", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    art = read_artifact(tmp_path / "robot.h5", "robot")
    assert np.array_equal(np.unique(art.data["actuator"]), [0, 1, 2, 3])
    assert art.data["source_points"].shape == (1024, 3)
    assert art.data["mesh/faces"].shape[0] > 100
    assert (tmp_path / "robot.png").stat().st_size > 1000


def test_cli_samples_file_writes_one_robot_per_sample(tmp_path):
    clouds = np.stack([noisy_sample(SHAPES["sphere"], seed=s) for s in range(2)]).astype(np.float32)
    write_artifact(tmp_path / "samples.h5", "samples", {"points": clouds}, attrs={"prompt": "a ball", "model": "test"})
    res = _cli("robotize", "samples.h5", "--task", "landing", "-o", "r.h5", "--set", "robotize.sap_iterations=2", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    first, second = read_artifact(tmp_path / "r_0.h5", "robot"), read_artifact(tmp_path / "r_1.h5", "robot")
    assert np.all(second.data["actuator"] == -1)  # landing is passive
    assert np.allclose(first.data["source_points"], clouds[0])
    assert first.parents[0]["path"].endswith("samples.h5")


def test_bad_index_is_refused_before_anything_is_written(tmp_path):
    clouds = noisy_sample(SHAPES["sphere"], seed=0)[None].astype(np.float32)
    write_artifact(tmp_path / "samples.h5", "samples", {"points": clouds}, attrs={"prompt": "a ball", "model": "test"})
    with pytest.raises(DiffusebotError, match="index 5"):
        robotize_to_files(load_recipe("landing"), tmp_path / "r.h5", source=tmp_path / "samples.h5", index=5)
    assert not (tmp_path / "r.h5").exists()


@pytest.mark.parametrize(
    "points, message",
    [
        (np.random.default_rng(0).uniform(size=(10, 3)), "too few"),
        (np.c_[np.random.default_rng(0).uniform(size=(200, 2)), np.zeros(200)], "flat or degenerate"),
    ],
)
def test_clouds_that_cannot_be_robots_are_refused(tmp_path, points, message):
    write_ply(tmp_path / "bad.ply", points.astype(np.float32))
    with pytest.raises(DiffusebotError, match=message) as err:
        robotize_to_files(load_recipe("crawling"), tmp_path / "r.h5", source=tmp_path / "bad.ply")
    assert "bad.ply" in str(err.value) and "\n" not in str(err.value)
    assert not (tmp_path / "r.h5").exists()


def test_blurred_blob_falls_back_to_centroid_normals(monkeypatch):
    """A volume-filling Gaussian cloud (an early x0_hat) with far strays: when its PCA normals leave
    the DPSR field open (forced here: with the weighted PCA of this blob they happen not to), the
    centroid-normal fallback closes it, and the strays set neither the scale nor the shape."""
    import diffusebot_cli.robotize.points as points_module

    used = []
    original = points_module.centroid_normals
    monkeypatch.setattr(points_module, "centroid_normals", lambda *a: used.append(1) or original(*a))
    fit = points_module.shape_as_points

    def leaky_pca(target, normals, **kw):
        if not used:
            raise ReconstructionError("the reconstructed surface is open")
        return fit(target, normals, **kw)

    monkeypatch.setattr(points_module, "shape_as_points", leaky_pca)
    rng = np.random.default_rng(2)
    blob = rng.normal(size=(1000, 3)) * [0.3, 0.15, 0.2]
    strays = rng.uniform(-3, 3, size=(24, 3))
    robot = robotize_points(np.concatenate([blob, strays]), load_recipe("crawling"))
    assert used and robot.normal_estimator == "centroid" and robot.mesh.is_watertight
    extent = robot.positions.max(0) - robot.positions.min(0)
    # the blob's own proportions (0.3 : 0.15 : 0.2) survive, not the strays' cube
    assert extent[0] > 1.5 * extent[1] and extent[2] > 1.1 * extent[1]
    assert robot.source_points.shape == (1024, 3)


def test_a_thin_sheet_becomes_a_thin_plate_inside_the_workspace():
    rng = np.random.default_rng(0)
    sheet = np.c_[rng.uniform(size=(300, 2)), 1e-3 * rng.normal(size=300)]
    robot = robotize_points(sheet, load_recipe("crawling"))
    extent = robot.positions.max(0) - robot.positions.min(0)
    assert extent[2] < 0.25 * extent[0]
    assert np.all(np.abs(robot.positions) <= 0.04 + 1e-6)


@pytest.mark.slow
def test_robot_from_a_noisy_quadruped_cloud_crawls():
    """Issue 4's done-when: a robotized noisy quadruped runs in the crawling simulation and moves."""
    import torch

    from diffusebot_cli.robotize.robot import robot_from_mesh
    from diffusebot_cli.sim.tasks import RobotSpec, get_task

    recipe = load_recipe("crawling")
    task = get_task("crawling")

    def travel(robot):
        episode = task.build(RobotSpec(robot.positions, robot.actuator, robot.fibre, robot.stiffness), recipe, arch="cpu")
        with torch.no_grad():
            traj = episode.run()
        assert not traj.failed
        return task.metric(traj, episode)

    noisy = travel(robotize_points(noisy_sample(primitive_mesh("quadruped", [1.0, 1.0, 1.0]), seed=1), recipe))
    clean = travel(robot_from_mesh(primitive_mesh("quadruped", recipe.setup.workspace), recipe))
    # the gait survives robotizing a noisy cloud: at least half the clean primitive's travel (with
    # ground contact only where a particle touches, the clean one travels 2.8 mm in the episode)
    assert clean > 0.001 and noisy > 0.5 * clean


def test_run_robotizer_carries_each_robots_labels_to_the_next():
    # within one co-design run a particle keeps the actuator group of the material it was: labels
    # come from the previous robot by nearest neighbour, not from a fresh k-means
    from diffusebot_cli.robotize.points import RunRobotizer, carry_labels

    recipe = load_recipe("crawling")
    cloud = noisy_sample(primitive_mesh("quadruped", [1.0, 1.0, 1.0]), seed=2)
    run = RunRobotizer(recipe)
    first = run(cloud)
    first.actuator = np.random.default_rng(0).integers(0, 4, len(first.actuator)).astype(np.int32)  # any labelling
    moved = cloud + np.random.default_rng(1).normal(0, 1e-4, cloud.shape).astype(np.float32)
    second = run(moved)
    np.testing.assert_array_equal(second.actuator, carry_labels(first.positions, first.actuator, second.positions))
    assert run.normals == second.normal_estimator == first.normal_estimator


@pytest.mark.parametrize("normals", ["pca", "signed_pca", "local_pca"])
def test_the_recipes_normal_estimator_is_tried_first(normals):
    # both close the box's field: the robot uses the recipe's, in a single robot and in a run
    from diffusebot_cli.robotize.points import RunRobotizer

    recipe = load_recipe("crawling", overrides=[f"robotize.normals={normals}"])
    cloud = noisy_sample(SHAPES["box"], seed=0)
    assert robotize_points(cloud, recipe).normal_estimator == normals
    assert RunRobotizer(recipe)(cloud).normal_estimator == normals


def test_run_robotizer_reclusters_when_a_carried_group_would_vanish():
    from diffusebot_cli.robotize.points import RunRobotizer

    recipe = load_recipe("crawling")
    cloud = noisy_sample(primitive_mesh("quadruped", [1.0, 1.0, 1.0]), seed=2)
    run = RunRobotizer(recipe)
    first = run(cloud)
    first.actuator = np.where(first.actuator == 1, 0, first.actuator).astype(np.int32)  # group 1 gone
    second = run(cloud)
    assert np.bincount(second.actuator, minlength=4).min() > 0  # its own k-means labels


def test_a_speck_of_its_sample_is_refused_after_every_normal_estimator(monkeypatch):
    """Embedding optimisation on landing drew noisy sticks whose rebuilt solids kept 0.04-0.13% of
    the workspace, 8-22 particles that outscored whole robots; robotizing refuses such a speck
    (here every fit is shrunk to one tenth of its size) with one line naming the share."""
    import diffusebot_cli.robotize.points as points_module

    fit, shapes = points_module.shape_as_points, []

    def speck(target, normals, **kw):
        result = fit(target, normals, **kw)
        centre = result.mesh.vertices.mean(axis=0)
        result.mesh.vertices = centre + 0.1 * (result.mesh.vertices - centre)
        shapes.append(1)
        return result

    monkeypatch.setattr(points_module, "shape_as_points", speck)
    rng = np.random.default_rng(0)
    cloud = rng.normal(size=(512, 3))
    with pytest.raises(DiffusebotError, match=r"fills 0\.\d+% of the workspace \(need 0\.2%\)") as err:
        robotize_points(cloud / np.linalg.norm(cloud, axis=1, keepdims=True), load_recipe("crawling"))
    assert len(shapes) == len(points_module.FALLBACKS) and "\n" not in str(err.value)
