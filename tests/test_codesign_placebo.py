"""benchmarks/codesign_placebo.py: the ``none`` mode's samples are drawn under the run's overrides."""

import importlib.util

from .conftest import REPO

_spec = importlib.util.spec_from_file_location("codesign_placebo", REPO / "benchmarks" / "codesign_placebo.py")
codesign_placebo = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(codesign_placebo)


def test_none_mode_recipe_takes_the_benchmark_overrides_and_a_rows_own(tmp_path):
    run = codesign_placebo._OverriddenRun(tmp_path, profile="standard", sets=("prior.precision=fp32",))
    recipe = run.recipe("hurdling", ("codesign.t_max=200",))
    assert recipe.prior.precision == "fp32"  # the shipped recipe says bf16
    assert recipe.codesign.t_max == 200
    assert run.recipe("hurdling").codesign.t_max == 400
