"""The open-loop controller as a fabrication-side file: per-frame actuation in physical time.

Paper appendix "Hardware design and fabrication": the method "outputs ... an open-loop
controller"; the physical gripper drove tendons along the actuator regions. The table gives the
actuation a_j(t) of every actuator group j at every frame, with t = frame * frame_dt and
frame_dt = sim.dt * sim.substeps of the recipe (the time the simulator evaluates the controller at,
``diffusebot_cli/sim/mpm.py``). Actuation is the dimensionless muscle activation; the simulated
muscle stress is ``sim.actuation_strength * a`` along the fibre (stated in the file header).

Sources, first match wins: a rollout's recorded ``actuation``; a design's ``controller/*``; the
recipe's prescribed controller (``setup.controller``).
"""

from __future__ import annotations

import csv
import io
import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from diffusebot_cli.artifacts import Artifact, atomic_path, read_artifact
from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.recipes import Recipe, recipe_from_dict

ACTUATION_UNIT = "1 (muscle activation a; stress = actuation_strength * a)"


@dataclass
class ControllerTable:
    """Per-frame actuation of every actuator group."""

    time_s: np.ndarray  # (T,) float64
    actuation: np.ndarray  # (T, A) float64
    source: str
    frame_dt_s: float
    meta: dict[str, object] = field(default_factory=dict)

    @property
    def frames(self) -> int:
        return len(self.time_s)


def _recipe_of(art: Artifact) -> Recipe:
    if not art.config:
        raise DiffusebotError(f"{art.path}: stores no recipe, so the frame time is unknown")
    return recipe_from_dict(art.config)


def _table_from_controller(controller, recipe: Recipe, source: str) -> ControllerTable:
    import torch

    frames = recipe.sim.frames
    frame_dt = recipe.sim.dt * recipe.sim.substeps
    if controller.kind == "mlp":
        raise DiffusebotError(
            f"{source}: the controller is closed-loop (mlp) and needs the simulated state; "
            "export its actuation from a rollout with `rollout` ROLLOUT.h5"
        )
    with torch.no_grad():
        # Same call as the rollout makes: controller(frame, frame * frame_dt, state); open loop ignores state.
        rows = [controller(f, f * frame_dt, None).detach().double().reshape(-1).numpy() for f in range(frames)]
    return _table(np.stack(rows), frame_dt, source, recipe)


def _table(actuation: np.ndarray, frame_dt: float, source: str, recipe: Recipe) -> ControllerTable:
    actuation = np.asarray(actuation, dtype=np.float64)
    return ControllerTable(
        time_s=np.arange(len(actuation), dtype=np.float64) * frame_dt,
        actuation=actuation,
        source=source,
        frame_dt_s=float(frame_dt),
        meta={"task": recipe.task, "actuation_strength": float(recipe.sim.actuation_strength)},
    )


def controller_table(solid: Artifact, rollout: str | os.PathLike | None = None) -> ControllerTable:
    """The per-frame actuation of a robot or design.

    Parameters
    ----------
    solid : the robot or design artifact being exported.
    rollout : optional rollout artifact whose recorded ``actuation`` is used instead.
    """
    from diffusebot_cli.sim.controllers import controller_from_artifact, prescribed_controller

    if rollout is not None:
        run = read_artifact(rollout, "rollout")
        recipe = _recipe_of(run)
        return _table(run.data["actuation"], recipe.sim.dt * recipe.sim.substeps, f"rollout {rollout}", recipe)
    recipe = _recipe_of(solid)
    if solid.kind == "design":
        controller = controller_from_artifact(solid)
        if controller is not None:
            return _table_from_controller(controller, recipe, f"design {solid.path}")
    n_act = int(solid.data["actuator"].max()) + 1
    controller = prescribed_controller(recipe.setup, n_act, recipe.sim.frames)
    if controller is None:
        raise DiffusebotError(f"{solid.path}: the robot is passive (no actuators or no prescribed controller); nothing to export")
    return _table_from_controller(controller, recipe, f"prescribed {recipe.task} controller")


def _columns(table: ControllerTable) -> list[str]:
    return ["frame", "time [s]"] + [f"actuator_{j} [1]" for j in range(table.actuation.shape[1])]


def write_controller(path: str | os.PathLike, table: ControllerTable) -> Path:
    """Write the table atomically as CSV (``#`` header lines with units) or JSON, by suffix."""
    path = Path(path)
    suffix = path.suffix.lower()
    header = {
        "source": table.source,
        "frames": table.frames,
        "frame_dt_s": table.frame_dt_s,
        "units": {"time": "s", "actuation": ACTUATION_UNIT},
        **table.meta,
    }
    if suffix == ".csv":
        buf = io.StringIO()
        for key, value in header.items():
            buf.write(f"# {key}: {json.dumps(value)}\n")
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(_columns(table))
        for f in range(table.frames):
            writer.writerow([f, repr(float(table.time_s[f]))] + [repr(float(a)) for a in table.actuation[f]])
        text = buf.getvalue()
    elif suffix == ".json":
        doc = {
            **header,
            "time_s": table.time_s.tolist(),
            "actuators": [{"id": j, "actuation": table.actuation[:, j].tolist()} for j in range(table.actuation.shape[1])],
        }
        text = json.dumps(doc, indent=1) + "\n"
    else:
        raise DiffusebotError(f"{path}: `controller` must end in .csv or .json")
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return path


def read_controller_csv(path: str | os.PathLike) -> ControllerTable:
    """Read a controller CSV written by :func:`write_controller`."""
    path = Path(path)
    try:
        lines = path.read_text().splitlines()
    except FileNotFoundError:
        raise DiffusebotError(f"{path}: no such file") from None
    meta = {}
    body = []
    for line in lines:
        if line.startswith("#"):
            key, _, value = line[1:].partition(":")
            meta[key.strip()] = json.loads(value)
        elif line.strip():
            body.append(line)
    rows = list(csv.reader(body))
    if not rows or rows[0][:2] != ["frame", "time [s]"]:
        raise DiffusebotError(f"{path}: not a diffusebot controller CSV (no 'frame,time [s],...' header)")
    try:
        values = np.array([[float(v) for v in row] for row in rows[1:]], dtype=np.float64)
    except ValueError:
        raise DiffusebotError(f"{path}: non-numeric value in the controller table") from None
    return ControllerTable(
        time_s=values[:, 1],
        actuation=values[:, 2:],
        source=str(meta.pop("source", "")),
        frame_dt_s=float(meta.pop("frame_dt_s", np.nan)),
        meta={k: v for k, v in meta.items() if k not in ("frames", "units")},
    )
