"""The artifacts of a stage's product: the ``robot`` artifact robotizing writes and the ``design``
artifact every design loop writes (a robot, its controller, its score, its history)."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from diffusebot_cli.artifacts import write_artifact
from diffusebot_cli.recipes import Recipe, recipe_to_dict
from diffusebot_cli.robotize.robot import Robot
from diffusebot_cli.sim.controllers import Controller


def write_design(
    path: Path,
    robot: Robot,
    controller: Controller | None,
    score: float,
    recipe: Recipe,
    *,
    method: str,
    seed: int,
    history: dict[str, np.ndarray] | None = None,
    parents: Sequence[Path] = (),
    attrs: dict | None = None,
) -> Path:
    """Write a design artifact (atomically): the robot's datasets, ``controller/*``, ``history/*``.

    Parameters
    ----------
    method : what produced it (``diffusebot``, ``particle``, ``implicit``, ...).
    history : optional ``t``, ``score``, ``loss`` (H,) and ``x0_hat`` (H, P, 3) arrays.
    """
    data = robot.artifact_data()
    root = {**robot.artifact_attrs(), "score": float(score), "method": method, **(attrs or {})}
    if controller is not None:
        for name, arr in controller.arrays().items():
            data[f"controller/{name}"] = arr
        root["controller_kind"] = controller.kind
        root["controller_config"] = json.dumps(controller.config())
    for name, arr in (history or {}).items():
        data[f"history/{name}"] = np.asarray(arr, dtype=np.int32 if name == "t" else np.float32)
    return write_artifact(path, "design", data, config=recipe_to_dict(recipe), seed=seed, parents=parents, attrs=root)


def write_robot(path: str | Path, robot: Robot, recipe: Recipe, *, parents: tuple = (), seed: int | None = None) -> Path:
    """Write a robot artifact (atomically; validated against the schema)."""
    return write_artifact(
        path,
        "robot",
        robot.artifact_data(),
        config=recipe_to_dict(recipe),
        seed=seed,
        parents=parents,
        attrs=robot.artifact_attrs(),
    )
