"""The robot changes continuously with its sample (the loops issue): part-filled surface particles,
smoothly weighted normal neighbourhoods, and a placement that ignores a particle joining at fill 0."""

import functools

import numpy as np
import pytest
import trimesh

from diffusebot_cli.design.objective import robot_spec
from diffusebot_cli.recipes import load_recipe
from diffusebot_cli.robotize.normals import centroid_normals
from diffusebot_cli.robotize.points import RunRobotizer, carry_labels
from diffusebot_cli.robotize.solidify import soft_solidify, solidify
from diffusebot_cli.sim.simulate import evaluate
from diffusebot_cli.sim.tasks import RobotSpec
from diffusebot_cli.sim.tasks.base import solid_bounds
from tests.robotize.draw_continuity_samples import provenance, samples_path
from tests.sim import robots

H = 0.005


def _box_depth(half):
    """Exact signed depth below the surface of an origin-centred box (inside positive)."""

    def depth(p):
        q = np.abs(p) - half
        outside = np.linalg.norm(np.maximum(q, 0), axis=1)
        return -(outside + np.minimum(q.max(axis=1), 0))

    return depth


def test_soft_fill_holds_the_volume_and_moves_continuously_with_the_surface():
    half = np.array([0.0302, 0.0201, 0.0227])
    box = trimesh.creation.box(2 * half)
    steps = np.linspace(0, H, 41)
    volumes, counts = [], []
    for shift in steps:
        mesh = box.copy().apply_translation([shift, 0, 0])
        pos, fill = soft_solidify(mesh, H, lambda p, s=shift: _box_depth(half)(p - [s, 0, 0]))
        volumes.append(fill.sum() * H**3)
        counts.append(len(solidify(mesh, H)))
    volumes = np.array(volumes)
    # whole faces of full particles come and go as the box slides across the lattice ...
    assert np.abs(np.diff(counts)).max() >= 20
    # ... while the filled volume stays the box's (to the corner and edge terms) and moves smoothly
    assert np.abs(volumes / np.prod(2 * half) - 1).max() < 0.03
    assert np.abs(np.diff(volumes)).max() < 0.01 * volumes.mean()


def test_a_swapped_kth_neighbour_does_not_move_a_centroid_normal():
    rng = np.random.default_rng(0)
    cloud = rng.normal(size=(200, 3))
    d = np.linalg.norm(cloud - cloud[0], axis=1)
    order = np.argsort(d)
    k = 8
    # put two points at (almost) the same distance as point 0's last neighbour and swap them
    a, b = order[2 * k - 1], order[2 * k]
    before = cloud.copy()
    before[b] = cloud[0] + (cloud[b] - cloud[0]) * (d[a] * (1 + 1e-9)) / d[b]
    after = before.copy()
    after[b] = cloud[0] + (cloud[b] - cloud[0]) * (d[a] * (1 - 1e-9)) / d[b]
    n0, n1 = centroid_normals(before, k)[0], centroid_normals(after, k)[0]
    assert np.linalg.norm(n1 - n0) < 1e-6


def test_a_particle_joining_at_zero_fill_changes_neither_placement_nor_score():
    q = robots.quadruped(H)
    # one more particle under a foot, at a fill of almost nothing
    foot = q.positions[np.argmin(q.positions[:, 1])]
    extra = foot - [0, H, 0]
    joined = RobotSpec(np.vstack([q.positions, extra]), np.append(q.actuator, q.actuator[0]),
                       np.vstack([q.fibre, q.fibre[:1]]), np.append(q.stiffness, q.stiffness[0]),
                       np.append(q.fill, 1e-7))
    lo0, hi0 = solid_bounds(q, H)
    lo1, hi1 = solid_bounds(joined, H)
    assert np.allclose(lo0, lo1, atol=1e-9) and np.allclose(hi0, hi1, atol=1e-9)
    recipe = load_recipe("crawling", "quick")
    s0, s1 = evaluate(q, recipe, arch="cpu").metric, evaluate(joined, recipe, arch="cpu").metric
    assert s1 == pytest.approx(s0, rel=1e-4)


# A relative score change is read only where the robot moves: near a score of 0 it is the
# simulator's own jitter (hurdling seed 0 scores -0.0019, and 0.1% noise on its fills alone moves
# that by 0.6%; 1e-4 of noise on its sample, which adds one particle at fill 0.0104 and changes no
# label, by 11%, i.e. 2.2e-4).
MOVING = 0.005


@functools.cache
def _shipped_sample_and_noisy(task: str, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Seed ``seed``'s sample of the task's shipped embedding (drawn once by
    ``python -m tests.robotize.draw_continuity_samples``: a sample's bits are the CPU's; refused once
    the weights, the condition or the prior settings differ from the file's), and the
    same sample under 1e-4 of its size in Gaussian noise."""
    with np.load(samples_path(task)) as data:
        changed = [name for name, value in provenance(task).items() if str(data[name]) != value]
        assert not changed, f"{', '.join(changed)} changed: redraw with python -m tests.robotize.draw_continuity_samples"
        x = data["samples"][seed]
    noisy = x + np.random.default_rng(seed).normal(0, 1e-4 * np.ptp(x, axis=0).max(), x.shape)
    return x, noisy.astype(np.float32)


def _label_agreement(first, second) -> float:
    return float(np.mean(carry_labels(first.positions, first.actuator, second.positions) == second.actuator))


@pytest.mark.parametrize("task", ["crawling", "hurdling"])
def test_noise_of_1e4_barely_changes_labels_and_score(task):
    """The loops issue's done-when: 1e-4 of the body's size in Gaussian noise on a sample changes
    < 2% of the actuator labels and the score by < 5%, on four seeds of the shipped embedding
    (the first four, from seed 0, whose robot moves: |score| >= MOVING); on every seed tried,
    the labels and the filled volume (< 1%) barely change. With the default normals."""
    recipe = load_recipe(task, "quick")
    scored = []
    for seed in range(8):
        x, noisy = _shipped_sample_and_noisy(task, seed)
        run = RunRobotizer(recipe)
        first, second = run(x), run(noisy)
        assert _label_agreement(first, second) > 0.98, seed
        assert abs(second.fill.sum() / first.fill.sum() - 1) < 0.01, (seed, first.fill.sum(), second.fill.sum())
        s0 = evaluate(robot_spec(first), recipe, arch="cpu").metric
        if abs(s0) < MOVING:
            continue
        s1 = evaluate(robot_spec(second), recipe, arch="cpu").metric
        assert abs(s1 - s0) < 0.05 * abs(s0), (seed, s0, s1)
        scored.append(seed)
        if len(scored) == 4:
            break
    assert len(scored) == 4, scored


@pytest.mark.parametrize("task", ["crawling", "hurdling"])
def test_noise_of_1e4_keeps_the_labels_with_locally_signed_normals(task):
    """With ``robotize.normals: local_pca`` the labels hold too (seeds 0-3), but not the volume
    or the score: each normal's sign is a hard choice at its point, so a near-tie flips it under
    1e-4 of noise (4 of 512 normals on hurdling's seed 4, drawn at an emulated bf16: 1.55% of the
    volume), and on 24 samples drawn at fp32 the volume moved by up to 4.7% and a score by 23%
    (docs/results_log.md). No recipe uses it."""
    recipe = load_recipe(task, "quick", ["robotize.normals=local_pca"])
    for seed in range(4):
        x, noisy = _shipped_sample_and_noisy(task, seed)
        run = RunRobotizer(recipe)
        first, second = run(x), run(noisy)
        assert first.normal_estimator == "local_pca"
        assert _label_agreement(first, second) > 0.98, seed


def test_a_plate_with_few_sites_inside_still_fills_with_part_filled_particles():
    """Embedding optimisation on landing drove samples to plates this thin: 2 to 5 lattice sites
    inside, so a count of full particles refused 9 of 20 of them."""
    from diffusebot_cli.errors import DiffusebotError

    half = np.array([0.006, 0.3 * H, 0.006])  # 2 x 2 sites inside, 0.6 spacings thick
    plate = trimesh.creation.box(2 * half).apply_translation([0, 0.5 * H, 0])
    with pytest.raises(DiffusebotError, match="no usable interior"):
        solidify(plate, H)
    pos, fill = soft_solidify(plate, H, lambda p: _box_depth(half)(p - [0, 0.5 * H, 0]))
    # the linear rule fills a plate thinner than a spacing by 1/2 + t / 2h (0.8 here, for 0.6): 48% over
    assert len(pos) >= 8 and abs(fill.sum() * H**3 / np.prod(2 * half) - 1) < 0.5


def test_a_plate_between_two_lattice_planes_fills_the_sites_on_both_sides():
    """At 24 samples per epoch, landing's embedding optimisation drew plates with no lattice site
    inside them: 9 of 20 final samples were refused. A plate 0.6 spacings thick between the planes
    y = H/2 and y = 3H/2 leaves both planes 0.2 spacings outside, so each fills 0.3 of its cells:
    together exactly the plate's volume."""
    half = np.array([0.01, 0.3 * H, 0.01])
    plate = trimesh.creation.box(2 * half).apply_translation([0, H, 0])
    pos, fill = soft_solidify(plate, H, lambda p: _box_depth(half)(p - [0, H, 0]))
    assert set(np.round(pos[:, 1] / H, 6)) == {0.5, 1.5}
    assert abs(fill.sum() * H**3 / np.prod(2 * half) - 1) < 0.05
