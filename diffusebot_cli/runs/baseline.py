"""``diffusebot baseline``'s file: the reported design of a baseline run as a ``design`` artifact."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from diffusebot_cli.design.baselines.run import BaselineResult
from diffusebot_cli.recipes import Recipe
from diffusebot_cli.runs.design_file import write_design


def write_baseline(path: Path, result: BaselineResult, recipe: Recipe, *, seed: int) -> Path:
    """The reported design as a ``design`` artifact (attrs ``method``, ``score``, ``controller_kind``,
    ``init_scores``, ``init_steps``, ``failure``)."""
    attrs = {"inits": len(result.init_scores), "init_scores": np.asarray(result.init_scores, dtype=np.float64),
             "init_steps": np.asarray(result.init_steps, dtype=np.int64), "steps": result.steps,
             "failure": result.failure, "threshold": recipe.baseline.threshold}
    return write_design(path, result.robot, result.controller, result.score, recipe, method=result.method, seed=seed,
                        history=result.history, attrs=attrs)
