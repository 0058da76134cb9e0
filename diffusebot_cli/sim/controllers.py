"""Controllers: the appendix's prescribed open-loop ones (sines, per-frame sequences) and a
closed-loop MLP, all ``torch.nn.Module`` so diffusion as co-design can train them (Eq. 7).

A controller maps ``(frame, time, state)`` to the actuation of every actuator group for that frame;
``state`` is the simulator's packed (N, 24) particle state. Controllers are stored as JSON files
(``to_json``/``from_json``) and as flat arrays for HDF5 design artifacts (``arrays``/``from_arrays``).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from diffusebot_cli.errors import DiffusebotError


class Controller(nn.Module):
    """Base class: ``n_act`` actuator groups; subclasses define ``forward`` and ``kind``."""

    kind = "base"

    def __init__(self, n_act: int):
        super().__init__()
        self.n_act = int(n_act)

    def bind(self, actuator: np.ndarray, body: np.ndarray) -> None:
        """Called by the rollout with the particles' actuator ids and body ids (closed loop uses them)."""

    def config(self) -> dict[str, Any]:
        """Non-array settings that rebuild the controller with ``from_arrays``."""
        return {"n_act": self.n_act}

    def arrays(self) -> dict[str, np.ndarray]:
        """Parameters as float32 arrays (``controller/<name>`` datasets in a design artifact)."""
        return {k: v.detach().cpu().numpy().astype(np.float32) for k, v in self.state_dict().items()}

    def document(self) -> dict[str, Any]:
        """The controller as the JSON document :func:`load_controller` reads."""
        return {"kind": self.kind, "config": self.config(), "params": {k: v.tolist() for k, v in self.arrays().items()}}


class SineController(Controller):
    """Sum of sines per actuator: a_j(t) = sum_k A_kj sin(2 pi f_kj t + phi_kj) (crawling prescription)."""

    kind = "sine"

    def __init__(self, frequency: np.ndarray, amplitude: np.ndarray, phase: np.ndarray):
        amplitude = np.atleast_2d(np.asarray(amplitude, dtype=np.float64))  # (K, A)
        super().__init__(amplitude.shape[1])
        shape = amplitude.shape
        self.frequency = nn.Parameter(torch.tensor(np.broadcast_to(frequency, shape).copy()))
        self.amplitude = nn.Parameter(torch.tensor(amplitude))
        self.phase = nn.Parameter(torch.tensor(np.broadcast_to(phase, shape).copy()))

    def forward(self, frame: int, t: float, state: torch.Tensor | None = None) -> torch.Tensor:
        return (self.amplitude * torch.sin(2 * math.pi * self.frequency * t + self.phase)).sum(0)


class SequenceController(Controller):
    """Open-loop per-frame actuation table (hurdling, gripping, box moving prescriptions)."""

    kind = "sequence"

    def __init__(self, values: np.ndarray):
        values = np.asarray(values, dtype=np.float64)
        if values.ndim != 2:
            raise DiffusebotError(f"sequence controller: values must be (frames, actuators), got shape {values.shape}")
        super().__init__(values.shape[1])
        self.values = nn.Parameter(torch.tensor(values))

    def forward(self, frame: int, t: float, state: torch.Tensor | None = None) -> torch.Tensor:
        # frames past the table's end hold the last value
        return self.values[min(frame, self.values.shape[0] - 1)]

    @staticmethod
    def from_segments(segments: list, n_act: int, frames: int) -> SequenceController:
        """Linear ramps ``start_values -> end_values`` over ``[start_frame, end_frame)``, zero elsewhere."""
        table = np.zeros((frames, n_act))
        for seg in segments:
            span = max(seg.end_frame - seg.start_frame, 1)
            for f in range(seg.start_frame, min(seg.end_frame, frames)):
                u = (f - seg.start_frame) / span
                table[f] = (1 - u) * np.asarray(seg.start_values) + u * np.asarray(seg.end_values)
        return SequenceController(table)


class MLPController(Controller):
    """Closed loop: sine clocks, robot centre-of-mass velocity and actuator-group centroids
    relative to the centre of mass -> tanh MLP -> actuation in [-1, 1] (not in the paper)."""

    kind = "mlp"

    def __init__(self, n_act: int, hidden: int = 32, clock_hz: tuple[float, ...] = (30.0,), seed: int = 0):
        super().__init__(n_act)
        self.hidden = hidden
        self.clock_hz = tuple(float(f) for f in clock_hz)
        n_in = 2 * len(self.clock_hz) + 3 + 3 * n_act
        gen = torch.Generator().manual_seed(seed)
        self.l1 = nn.Linear(n_in, hidden).double()
        self.l2 = nn.Linear(hidden, n_act).double()
        with torch.no_grad():
            for layer in (self.l1, self.l2):
                init = torch.randn(layer.weight.shape, generator=gen, dtype=torch.float64)
                layer.weight.copy_(init / math.sqrt(layer.in_features))
                layer.bias.zero_()
        self._groups: torch.Tensor | None = None
        self._robot: torch.Tensor | None = None

    def config(self) -> dict[str, Any]:
        return {"n_act": self.n_act, "hidden": self.hidden, "clock_hz": list(self.clock_hz)}

    def bind(self, actuator: np.ndarray, body: np.ndarray) -> None:
        robot = torch.from_numpy(np.asarray(body) == 0)
        ids = torch.from_numpy(np.asarray(actuator, dtype=np.int64))
        onehot = torch.stack([(ids == j) & robot for j in range(self.n_act)]).double()  # (A, N)
        self._groups = onehot / onehot.sum(1, keepdim=True).clamp_min(1.0)
        self._robot = robot.double() / robot.double().sum().clamp_min(1.0)

    def forward(self, frame: int, t: float, state: torch.Tensor) -> torch.Tensor:
        if self._groups is None:
            raise DiffusebotError("mlp controller used before bind(): run it through sim.rollout.rollout")
        st = state.double()
        com = self._robot @ st[:, 0:3]
        vel = self._robot @ st[:, 3:6]
        cents = (self._groups @ st[:, 0:3] - com).reshape(-1)
        clocks = [fn(2 * math.pi * f * t) for f in self.clock_hz for fn in (math.sin, math.cos)]
        # centroids are a few hundredths of a unit: scale features to O(1) for the tanh layer
        feats = torch.cat([torch.tensor(clocks, dtype=torch.float64), vel, cents * 25.0])
        return torch.tanh(self.l2(torch.tanh(self.l1(feats))))


KINDS = {"sine": SineController, "sequence": SequenceController, "mlp": MLPController}


def from_arrays(kind: str, config: dict[str, Any], arrays: dict[str, np.ndarray]) -> Controller:
    """Rebuild a controller from ``config()`` and ``arrays()`` output."""
    if kind == "sine":
        ctrl: Controller = SineController(arrays["frequency"], arrays["amplitude"], arrays["phase"])
    elif kind == "sequence":
        ctrl = SequenceController(arrays["values"])
    elif kind == "mlp":
        ctrl = MLPController(int(config["n_act"]), int(config.get("hidden", 32)), tuple(config.get("clock_hz", (30.0,))))
        ctrl.load_state_dict({k: torch.tensor(np.asarray(v, dtype=np.float64)) for k, v in arrays.items()})
    else:
        raise DiffusebotError(f"unknown controller kind {kind!r} (expected sine, sequence or mlp)")
    return ctrl


def load_controller(path: str | Path) -> Controller:
    """Read a controller JSON file holding a ``Controller.document()``."""
    path = Path(path)
    try:
        doc = json.loads(path.read_text())
        params = {k: np.asarray(v, dtype=np.float64) for k, v in doc["params"].items()}
        return from_arrays(doc["kind"], doc.get("config", {}), params)
    except FileNotFoundError:
        raise DiffusebotError(f"{path}: no such controller file") from None
    except (json.JSONDecodeError, KeyError, TypeError, ValueError, RuntimeError) as exc:
        raise DiffusebotError(f"{path}: not a valid controller file ({exc.__class__.__name__}: {exc})") from None


def prescribed_controller(setup: Any, n_act: int, frames: int) -> Controller | None:
    """The task's prescribed controller from the recipe's ``setup.controller`` (None if passive)."""
    c = setup.controller
    if c.kind == "none" or n_act == 0:
        return None
    if c.kind == "sine":
        phases = np.asarray(c.phases[:n_act], dtype=np.float64)
        if len(phases) < n_act:
            raise DiffusebotError(f"setup.controller.phases: {len(c.phases)} phases for {n_act} actuators")
        return SineController(np.full(n_act, c.frequency_hz), np.full(n_act, c.amplitude), phases)
    if c.kind == "sequence":
        for i, seg in enumerate(c.segments):
            if len(seg.start_values) != n_act or len(seg.end_values) != n_act:
                raise DiffusebotError(f"setup.controller.segments[{i}]: values must have {n_act} entries")
        return SequenceController.from_segments(c.segments, n_act, frames)
    raise DiffusebotError(f"setup.controller.kind: unknown kind {c.kind!r}")


def controller_from_artifact(art: Any) -> Controller | None:
    """The controller a design artifact stores (``controller/*`` datasets, ``controller_kind`` and
    ``controller_config`` attributes), or None when it stores none."""
    kind = art.attrs.get("controller_kind")
    if kind is None:
        return None
    arrays = {k.split("/", 1)[1]: v for k, v in art.data.items() if k.startswith("controller/")}
    try:
        config = json.loads(art.attrs.get("controller_config", "{}"))
    except json.JSONDecodeError:
        raise DiffusebotError(f"{art.path}: malformed controller_config attribute") from None
    return from_arrays(str(kind), config, arrays)
