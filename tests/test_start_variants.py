"""benchmarks/start_variants.py: its variants change the one property they name."""

import numpy as np
import pytest

from diffusebot_cli.lattice import particle_lattice
from diffusebot_cli.recipes import load_recipe
from diffusebot_cli.robotize.actuators import assign_actuators
from diffusebot_cli.sim.tasks import RobotSpec
from diffusebot_cli.sim.tasks.balancing import Balancing

from .conftest import load_benchmark

start_variants = load_benchmark("start_variants")


def _l_shape(spacing: float) -> RobotSpec:
    """A slab with a post at one end: its centre of mass is far from its bounding box's centre."""
    slab = particle_lattice(np.array([-0.03, 0.0, -0.01]), np.array([0.03, 0.01, 0.01]), spacing)
    post = particle_lattice(np.array([0.02, 0.01, -0.01]), np.array([0.03, 0.05, 0.01]), spacing)
    x = np.concatenate([slab, post])
    n = len(x)
    return RobotSpec(x, np.full(n, -1), np.tile([0.0, 1.0, 0.0], (n, 1)), np.full(n, 3e4))


def test_centred_by_mass_puts_the_centre_of_mass_over_the_stick_and_keeps_the_height():
    recipe = load_recipe("balancing", "quick")
    robot = _l_shape(start_variants.spacing_of(recipe))
    com = robot.positions.mean(0)
    by_box = Balancing().placement(robot, recipe)
    by_mass = start_variants.CentredByMass().placement(robot, recipe)
    assert np.allclose((com + by_mass)[[0, 2]], 0.0, atol=1e-9)
    assert abs((com + by_box)[0]) > 0.005  # the task's own placement leaves it off the axis
    assert by_mass[1] == by_box[1]


def test_a_block_fills_its_box_with_the_robotizers_actuator_layout():
    recipe = load_recipe("gripping", "quick")
    ws = np.asarray(recipe.setup.workspace, float)
    robot = start_variants.block(-ws / 2, ws / 2, recipe)
    sites = particle_lattice(-ws / 2, ws / 2, start_variants.spacing_of(recipe))
    assert np.array_equal(robot.positions, sites)
    st = recipe.setup
    actuator, _ = assign_actuators(sites, int(st.actuator_groups), st.actuator_axes, st.fibre_direction)
    assert np.array_equal(robot.actuator, actuator) and set(np.unique(actuator)) == {0, 1}
    assert np.all(robot.stiffness == recipe.sim.youngs_modulus)


def test_the_variants_that_keep_the_design_keep_it():
    recipe = load_recipe("balancing", "quick")
    robot = _l_shape(start_variants.spacing_of(recipe))
    robot.stiffness[:10] = 1e3
    same, _ = start_variants.variant(robot, "uniform stiffness", recipe)
    assert np.array_equal(same.positions, robot.positions) and np.all(same.stiffness == recipe.sim.youngs_modulus)
    moved, task = start_variants.variant(robot, "centred by mass", recipe)
    assert moved is robot and isinstance(task, start_variants.CentredByMass)
    box, _ = start_variants.variant(robot, "bounding block", recipe)
    assert len(box.positions) > len(robot.positions)


def test_the_prior_family_is_table_1s_none_row(monkeypatch):
    """Sample 0 as is scores what Table 1's none row scores for seed 0 (the same x_T, sampler, robot).
    Both at fp32: the identity holds at any precision, and bf16 is emulated (5x slower) on CPUs
    without its instructions."""
    import tempfile
    from pathlib import Path

    from diffusebot_cli.runs.cells import TableRun

    fp32 = ["prior.precision=fp32"]
    monkeypatch.setattr(TableRun, "recipe", lambda self, task, overrides=(): load_recipe(task, self.profile, [*overrides, *fp32]))
    recipe = load_recipe("balancing", "quick", fp32)
    design = start_variants.prior_samples(recipe, 0, 1)[0]
    score = start_variants.VariantScore(start_variants.recipe_to_dict(recipe))((design, "as is")).score
    with tempfile.TemporaryDirectory() as tmp:
        row = TableRun(Path(tmp), profile="quick", n=1).sample_scores("balancing", np.zeros(384, np.float32))
    assert score == pytest.approx(row[0], abs=1e-9)
