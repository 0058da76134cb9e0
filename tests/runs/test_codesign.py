"""``codesign_for_task`` end to end on tiny settings: an active and a passive task write a design."""

import numpy as np
import pytest

from diffusebot_cli.artifacts import read_artifact
from diffusebot_cli.recipes import load_recipe
from diffusebot_cli.runs.codesign import codesign_conditions, codesign_for_task

TINY = ["prior.steps=8", "sim.frames=4", "codesign.t_max=300", "codesign.delta_t=200", "codesign.mcmc_steps=1"]


@pytest.mark.parametrize("task", ["crawling", "landing"])
def test_codesign_writes_a_design_for_active_and_passive_tasks(tmp_path, task):
    # landing has no controller: its co-design history has no controller change to record (a NaN
    # column there used to make the design file unwritable)
    recipe = load_recipe(task, "quick", TINY)
    cond, extra, parents = codesign_conditions(recipe, None)
    best, outcomes = codesign_for_task(recipe, tmp_path / "d.h5", cond=cond, extra=extra, n=1, seed=0, parents=parents)
    design = read_artifact(tmp_path / "d.h5", "design")
    assert design.attrs["score"] == pytest.approx(best.score)
    assert len(outcomes) == 1 and not outcomes[0].failed
    history = {k: v for k, v in design.data.items() if k.startswith("history/")}
    assert "history/t" in history and all(np.isfinite(v).all() for v in history.values())
    assert ("history/control_change" in history) == (task == "crawling")
