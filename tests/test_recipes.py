"""Recipes hold the paper's numbers, merge overrides, and refuse bad keys and types."""

from __future__ import annotations

import math

import pytest

from diffusebot_cli.errors import RecipeError
from diffusebot_cli.recipes import TASKS, describe, load_recipe, recipe_from_dict, recipe_to_dict


@pytest.mark.parametrize("task", TASKS)
@pytest.mark.parametrize("profile", ["quick", "standard", "paper"])
def test_every_recipe_loads_and_round_trips(task, profile):
    recipe = load_recipe(task, profile)
    assert recipe.task == task and recipe.sim.frames == 100 and recipe.sim.substeps == 17
    assert recipe_from_dict(recipe_to_dict(recipe)) == recipe
    assert "# " in describe(recipe)


def test_appendix_task_setup_numbers():
    bal = load_recipe("balancing").setup
    assert bal.platform_size == [0.02, 0.05, 0.02] and bal.initial_velocity == [0.0, 0.5, 0.0]
    assert bal.workspace == [0.08, 0.08, 0.08] and bal.actuator_groups == 0
    land = load_recipe("landing").setup
    assert land.robot_offset == [0.08, 0.045, 0.0] and land.initial_velocity == [0.5, 0.0, 0.0]
    crawl = load_recipe("crawling").setup
    assert crawl.actuator_groups == 4 and crawl.actuator_axes == "xz" and crawl.fibre_direction == [0, 1, 0]
    assert crawl.controller.frequency_hz == 30.0 and crawl.controller.amplitude == 0.3
    assert crawl.controller.phases == pytest.approx([0.5 * math.pi, 1.5 * math.pi, 0.0, math.pi])
    hurdle = load_recipe("hurdling").setup
    assert hurdle.obstacle_size == [0.01, 0.03, 0.12] and hurdle.obstacle_distance == 0.07
    seg = hurdle.controller.segments[0]
    assert (seg.start_frame, seg.end_frame, seg.end_values) == (0, 30, [1.0, 0.3])
    grip = load_recipe("gripping").setup
    # the appendix's 0.06 x 0.08 x 0.12 with its base on "the upper boundary in z": 0.12 is the height
    assert grip.workspace == [0.06, 0.12, 0.08] and grip.mirror_finger and grip.object_size == [0.03, 0.03, 0.03]
    assert [s.end_values for s in grip.controller.segments] == [[0.0, 1.0], [0.0, 0.0]]
    box = load_recipe("moving_box").setup
    assert box.workspace == [0.16, 0.06, 0.06] and box.actuator_axes == "y" and box.fibre_direction == [1, 0, 0]


def test_tables_3_and_4_in_paper_profile():
    # Table 3: buffer size / top-k per task; Table 4: t_max, delta_t, K, gamma.
    expected = {
        "balancing": (600, 12, 400, 50, 3), "landing": (600, 12, 150, 25, 3), "crawling": (60, 6, 400, 50, 5),
        "hurdling": (600, 6, 400, 50, 5), "gripping": (60, 6, 400, 50, 5), "moving_box": (60, 6, 400, 50, 5),
    }
    for task, (buffer, top_k, t_max, delta_t, k) in expected.items():
        r = load_recipe(task, "paper")
        assert (r.embed_opt.buffer_size, r.embed_opt.top_k) == (buffer, top_k)
        assert r.embed_opt.min_buffer_size == r.embed_opt.samples_per_epoch == 60 and r.embed_opt.batch_size == 6
        assert (r.codesign.t_max, r.codesign.delta_t, r.codesign.mcmc_steps) == (t_max, delta_t, k)
        assert r.codesign.kappa == 1e4 and r.codesign.renorm_scale == 10
        # Table 4's sigma 1e-4 beta would leave x_t still under a physics term capped at 10 eps:
        # the measured choice, stated in the recipes and docs/RESULTS.md
        assert r.codesign.sigma_scale == 0.1
    assert load_recipe("crawling", "paper").codesign.gamma == 0.01
    assert load_recipe("gripping", "paper").codesign.gamma == 0.001


def test_overrides_apply_with_types():
    r = load_recipe("crawling", overrides=["codesign.mcmc_steps=3", "sim.dt=1e-4", "setup.controller.amplitude=0.5"])
    assert r.codesign.mcmc_steps == 3 and r.sim.dt == 1e-4 and r.setup.controller.amplitude == 0.5


@pytest.mark.parametrize(
    "override, message",
    [
        ("codesign.foo=1", "unknown recipe key 'codesign.foo'"),
        ("codesign.mcmc_steps=three", "'codesign.mcmc_steps' must be an integer"),
        ("codesign.mcmc_steps=-1", "codesign.mcmc_steps (K) must not be negative"),
        ("codesign.t_min=500", "codesign.t_min must not exceed codesign.t_max"),
        ("sim.dtype=float16", "sim.dtype must be float32 or float64"),
        ("codesign.gradient_map=voxels", "codesign.gradient_map must be kernel, fill or both"),
        ("embed_opt.baseline=mean", "embed_opt.baseline must be none or fresh"),
        ("robotize.normals=jet", "robotize.normals must be pca, signed_pca, centroid or local_pca"),
        ("embed_opt.train_on=best", "embed_opt.train_on must be topk, epoch, weighted or advantage"),
        ("setup.workspace=3", "'setup.workspace' must be a list"),
        ("nosuchsection.x=1", "unknown recipe key 'nosuchsection'"),
        ("novalue", "must look like key.path=value"),
    ],
)
def test_bad_overrides_name_the_key(override, message):
    with pytest.raises(RecipeError) as info:
        load_recipe("crawling", overrides=[override])
    assert message in str(info.value)


def test_a_gripping_lift_frame_before_the_first_is_refused():
    with pytest.raises(RecipeError, match="setup.lift_frame must be -1 .the last frame. or a frame from 1 on"):
        load_recipe("gripping", overrides=["setup.lift_frame=0"])


def test_bad_recipe_files(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("task: crawling\nprofiles: {quick: {sim: {frames: 10, wings: 2}}}\n")
    with pytest.raises(RecipeError, match="unknown recipe key 'sim.wings'"):
        load_recipe(bad)
    with pytest.raises(RecipeError, match="no profile 'paper'"):
        load_recipe(bad, "paper")
    with pytest.raises(RecipeError, match="unknown task 'swimming'"):
        load_recipe("swimming")


def test_the_fresh_baseline_is_refused_with_advantage_weights():
    with pytest.raises(RecipeError, match="does not apply to train_on advantage"):
        load_recipe("crawling", overrides=["embed_opt.train_on=advantage", "embed_opt.baseline=fresh"])
