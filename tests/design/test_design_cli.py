"""The design commands refuse bad settings with one line naming the field, before any work."""

import pytest

from diffusebot_cli.cli import precision_overrides
from diffusebot_cli.info import resolve_precision
from diffusebot_cli.recipes import load_recipe

from ..conftest import assert_one_line_error


@pytest.mark.parametrize("override, fragment", [
    ("codesign.mcmc_steps=-1", "codesign.mcmc_steps (K) must not be negative"),
    ("codesign.t_min=500", "codesign.t_min must not exceed codesign.t_max"),
    ("codesign.delta_t=0", "codesign.delta_t must be positive"),
])
def test_codesign_bad_recipe(run_cli, override, fragment):
    assert_one_line_error(run_cli("codesign", "--task", "crawling", "--set", override), fragment)


def test_embed_opt_bad_recipe_and_mode(run_cli, tmp_path):
    assert_one_line_error(run_cli("embed-opt", "--task", "crawling", "--set", "embed_opt.top_k=999"), "embed_opt.top_k")
    assert_one_line_error(run_cli("embed-opt", "--task", "crawling", "--mode", "text", "-o", tmp_path / "e.h5"),
                          "--mode text needs a non-empty --prompt")
    assert_one_line_error(run_cli("embed-opt", "--task", "crawling", "--resume", "-o", tmp_path / "none.h5"),
                          "no checkpoint to resume")


@pytest.mark.skipif(__import__("diffusebot_cli.sim.runtime", fromlist=["_cuda_available"])._cuda_available(),
                    reason="this machine has CUDA: sim.arch=cuda would run")
@pytest.mark.parametrize("command", [
    ("codesign", "--task", "crawling"),
    ("embed-opt", "--task", "crawling"),
    ("baseline", "--method", "particle", "--task", "crawling"),
])
def test_the_recipes_sim_arch_reaches_every_design_command(run_cli, tmp_path, command):
    # sim.arch used to stop at simulate: codesign and embed-opt ran on the CPU whatever it said
    result = run_cli(*command, "--set", "sim.arch=cuda", "-o", tmp_path / "out.h5")
    assert_one_line_error(result, "sim.arch cuda: no CUDA device")
    assert not list(tmp_path.iterdir())


def test_precision_option_overrides_the_recipes_and_none_keeps_it():
    assert precision_overrides(["codesign.kappa=0"], None) == ["codesign.kappa=0"]
    assert load_recipe("crawling", "quick", precision_overrides(None, None)).prior.precision == "bf16"  # the shipped recipe's
    assert load_recipe("crawling", "quick", precision_overrides(None, "fp32")).prior.precision == "fp32"
    # after the --set overrides, so the option wins; auto resolves on this CPU, where the loops sample
    sets = precision_overrides(["prior.precision=fp32"], "auto")
    assert load_recipe("crawling", "quick", sets).prior.precision == resolve_precision("auto", "cpu")
