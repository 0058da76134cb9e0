"""A rollout: ``frames`` differentiable frames of a simulation under a controller, and the
trajectory (per-frame states and actions) it leaves."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import torch

from diffusebot_cli.sim.mpm import Simulation, frame_step


@dataclass
class Trajectory:
    """A rollout's per-frame packed states (torch, differentiable) and actuations."""

    states: list[torch.Tensor]  # frames + 1 entries of (N, 24)
    actions: list[torch.Tensor]  # frames entries of (A,)
    failed: bool = False
    failure: str = ""
    frame_dt: float = 0.0
    body: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int32))

    def positions(self) -> torch.Tensor:
        """(T+1, N, 3) particle positions."""
        return torch.stack([s[:, 0:3] for s in self.states])

    def velocities(self) -> torch.Tensor:
        return torch.stack([s[:, 3:6] for s in self.states])

    def actuation(self) -> torch.Tensor:
        if not self.actions:
            return torch.zeros((0, 0))
        return torch.stack(self.actions)


# controller(frame, time, state (N,24) tensor) -> actuation (A,) tensor
ControllerFn = Callable[[int, float, torch.Tensor], torch.Tensor]


def rollout(
    sim: Simulation,
    controller: ControllerFn | None,
    frames: int,
    x0: torch.Tensor | None = None,
    v0: torch.Tensor | None = None,
    on_frame: Callable[[int], None] | None = None,
    material: torch.Tensor | None = None,
) -> Trajectory:
    """Simulate ``frames`` frames; differentiable in ``x0``, ``v0`` and the controller's tensors.

    ``material`` (N, 3 + A): per-particle mass, mu, lambda and actuator-group weights that replace
    the particles' own (see ``Simulation.set_material``); the rollout is differentiable in it too.

    A blow-up (NaN, particles leaving the grid) stops the rollout and marks it failed; the
    trajectory then holds the frames up to the failure.
    """
    if material is not None:
        material = material.to(sim.torch_dtype)
        sim.set_material(material.detach().cpu().numpy())
    base = torch.from_numpy(sim.initial_state())
    parts = [base[:, 0:3] if x0 is None else x0.to(sim.torch_dtype), base[:, 3:6] if v0 is None else v0.to(sim.torch_dtype)]
    state = torch.cat(parts + [base[:, 6:]], dim=1)
    n_act = max(sim.particles.n_actuators, 1)
    traj = Trajectory(states=[state], actions=[], frame_dt=sim.scene.frame_dt, body=sim.particles.body)
    why = sim.check(state.detach().numpy())
    if why:
        traj.failed, traj.failure = True, f"initial state: {why}"
        return traj
    for f in range(frames):
        if controller is None:
            act = torch.zeros(n_act, dtype=sim.torch_dtype)
        else:
            act = controller(f, f * sim.scene.frame_dt, state).to(sim.torch_dtype).reshape(-1)
        state = frame_step(sim, state, act, material)
        traj.states.append(state)
        traj.actions.append(act)
        why = sim.check(state.detach().numpy())
        if on_frame is not None:
            on_frame(f)
        if why:
            traj.failed, traj.failure = True, f"frame {f + 1}: {why}"
            break
    return traj
