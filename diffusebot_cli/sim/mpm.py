"""Differentiable 3D MLS-MPM (Taichi) with per-frame checkpoints, exposed to PyTorch.

Units follow the paper's appendix ("units without direct real-world physical correspondence"):
lengths in units, time in seconds, y is up (gravity along -y), x is the length (left/right) axis.
A rollout is ``frames`` frames of ``substeps`` substeps each (100 x 17 in the paper).

Gradients: the state (x, v, C, F of every particle) is kept once per frame; the backward pass of a
frame reloads that state, recomputes the frame's substeps forward into a one-frame buffer and then
runs the reverse kernels, so memory grows with frames, not with substeps. Each frame is one
``torch.autograd.Function`` call, so controllers (open or closed loop) and losses are plain torch
code around it.

Taichi is initialised once per process (``init_taichi``); fields are allocated at a capacity
(particles, grid cells) and reused for every robot that fits, because Taichi leaks memory and caps
field trees when fields are re-created.
"""

from __future__ import annotations

import math

import numpy as np
import torch

from diffusebot_cli.sim.constants import MAX_BOXES, MAX_GROUPS, STATE_DIM
from diffusebot_cli.sim.runtime import DTYPES, SimulationError, current_dtype, init_taichi, runtime
from diffusebot_cli.sim.scene import Particles, Scene

_SOLVERS: dict = {}


def _bucket(n: int, minimum: int) -> int:
    """Round a capacity up to a power of two, so a few compiled kernel sets serve every size."""
    return max(minimum, 1 << max(0, math.ceil(math.log2(max(n, 1)))))


class _Solver:
    """Fixed-capacity Taichi fields plus a record of which simulation they currently hold."""

    def __init__(self, n_cap: int, g_cap: int, substeps: int, serial: bool | None = None):
        from diffusebot_cli.sim._kernels import Kernels

        self.k = Kernels(n_cap, g_cap, substeps, serial)
        self.n_cap, self.g_cap, self.substeps = n_cap, g_cap, substeps
        self.owner: object | None = None


def _solver_for(n: int, n_cells: int, substeps: int) -> _Solver:
    """A solver whose capacity fits; reuse the smallest existing one, else allocate a bucket."""
    runtime()
    fits = [s for s in _SOLVERS.values() if s.substeps == substeps and s.n_cap >= n and s.g_cap >= n_cells]
    if fits:
        return min(fits, key=lambda s: (s.n_cap, s.g_cap))
    key = (_bucket(n, 1 << 15), _bucket(n_cells, 1 << 17), substeps)
    _SOLVERS[key] = _Solver(*key)
    return _SOLVERS[key]


class Simulation:
    """A scene plus particles bound to a solver; steps frames forward and backward.

    Parameters
    ----------
    scene, particles : the rollout's static description.
    arch, dtype : forwarded to ``init_taichi`` (only the first simulation of a process chooses).
    """

    def __init__(self, scene: Scene, particles: Particles, arch: str = "auto", dtype: str | None = None):
        if dtype is None:
            dtype = current_dtype()
        init_taichi(arch, dtype)
        if particles.n == 0:
            raise SimulationError("the robot has no particles")
        if particles.n_actuators > MAX_GROUPS:
            raise SimulationError(f"at most {MAX_GROUPS} actuator groups are supported, got {particles.n_actuators}")
        if len(scene.colliders) > MAX_BOXES:
            raise SimulationError(f"at most {MAX_BOXES} box colliders per scene, got {len(scene.colliders)}")
        self.scene, self.particles = scene, particles
        self.np_dtype, self.torch_dtype = DTYPES[runtime()["dtype"]]
        self.solver = _solver_for(particles.n, scene.n_cells, scene.substeps)
        self.n = particles.n
        self._act_w: np.ndarray | None = None  # (N, A) designed actuation weights; None: one-hot of actuator

    # ------------------------------------------------------------------ binding
    def _bind(self) -> None:
        """Load this simulation's scene and materials into the shared fields if needed."""
        s = self.solver
        if s.owner is self:
            return
        k, sc, p = s.k, self.scene, self.particles
        f = self.np_dtype
        k.origin[None] = np.asarray(sc.lower, dtype=f)
        k.dims[None] = np.asarray(sc.dims, dtype=np.int32)
        k.gravity[None] = np.asarray(sc.gravity, dtype=f)
        k.dx[None], k.dt[None], k.p_vol[None] = sc.dx, sc.dt, sc.spacing**3
        k.friction[None], k.strength[None] = sc.friction, sc.actuation_strength
        k.ground_j[None] = int(round((sc.ground_y - sc.lower[1]) / sc.dx))
        k.ground_y[None], k.half_spacing[None] = sc.ground_y, 0.5 * sc.spacing
        k.m_eps[None] = 1e-6 * float(p.mass.min())
        k.n_box[None] = len(sc.colliders)
        for b, box in enumerate(sc.colliders):
            k.box_c[b] = np.asarray(box.center, dtype=f)
            k.box_h[b] = np.asarray(box.half, dtype=f)
        # the kernels' stress is V tau with one V = spacing**3: a part-filled particle's moduli and
        # muscle are scaled by its fill instead
        k.load_materials(
            self.n,
            p.mass.astype(f),
            (p.mu * p.fill).astype(f),
            (p.lam * p.fill).astype(f),
            (self.actuation_weights() * p.fill[:, None]).astype(f),
            p.glued.astype(np.int32),
            np.ascontiguousarray(p.fibre.astype(f)),
        )
        s.owner = self

    def actuation_weights(self) -> np.ndarray:
        """(N, MAX_GROUPS) weight of each actuator group in each particle's muscle."""
        w = np.zeros((self.n, MAX_GROUPS))
        if self._act_w is not None:
            w[:, : self._act_w.shape[1]] = self._act_w
        else:
            on = self.particles.actuator >= 0
            w[np.flatnonzero(on), self.particles.actuator[on]] = 1.0
        return w

    def set_material(self, material: np.ndarray) -> None:
        """Replace the per-particle material by ``material`` (N, 3 + A): mass, mu, lambda and the
        weight of each of A actuator groups (a designed robot's soft, per-particle membership)."""
        material = np.asarray(material, dtype=np.float64)
        if material.ndim != 2 or material.shape[0] != self.n or not 3 <= material.shape[1] <= 3 + MAX_GROUPS:
            raise SimulationError(f"material must be (N={self.n}, 3 + A <= {3 + MAX_GROUPS}), got {material.shape}")
        p = self.particles
        p.mass, p.mu, p.lam = material[:, 0].copy(), material[:, 1].copy(), material[:, 2].copy()
        self._act_w = material[:, 3:].copy()
        self.solver.owner = None  # rebind on the next frame

    def _set_act(self, act: np.ndarray) -> None:
        a = np.zeros(MAX_GROUPS, dtype=self.np_dtype)
        a[: len(act)] = act
        self.solver.k.act.from_numpy(a)

    # ------------------------------------------------------------------ state
    def initial_state(self, x: np.ndarray | None = None, v: np.ndarray | None = None) -> np.ndarray:
        """Packed (N, 24) state at rest: positions, velocities, C = 0, F = I."""
        st = np.zeros((self.n, STATE_DIM), dtype=self.np_dtype)
        st[:, 0:3] = self.particles.x if x is None else x
        st[:, 3:6] = self.particles.v if v is None else v
        st[:, 15:24] = np.eye(3).ravel()
        return st

    def check(self, st: np.ndarray) -> str:
        """Empty string if the state is sane, else why the rollout failed."""
        x = st[:, 0:3]
        if not np.isfinite(st).all():
            return "the simulation blew up (NaN/Inf in the particle state)"
        X = (x - self.scene.lower) / self.scene.dx
        if (X < 1.0).any() or (X > np.asarray(self.scene.dims) - 2.5).any():
            return "particles left the simulation grid"
        return ""

    # ------------------------------------------------------------------ one frame
    def _substeps_forward(self) -> None:
        k, n, nc = self.solver.k, self.n, self.scene.n_cells
        for s in range(self.scene.substeps):
            k.substep(s, n, nc)

    def forward_frame(self, state: np.ndarray, act: np.ndarray) -> np.ndarray:
        """Advance a packed state by one frame (``substeps`` substeps) under actuation ``act``."""
        self._bind()
        k = self.solver.k
        self._set_act(np.asarray(act, dtype=self.np_dtype))
        k.load_state(0, self.n, np.ascontiguousarray(state, dtype=self.np_dtype))
        self._substeps_forward()
        out = np.empty((self.n, STATE_DIM), dtype=self.np_dtype)
        k.store_state(self.scene.substeps, self.n, out)
        return out

    def backward_frame(
        self, state: np.ndarray, act: np.ndarray, grad_out: np.ndarray, n_material: int = 0
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """Vector-Jacobian product of ``forward_frame``: returns (d/d state, d/d act, d/d material).

        ``n_material`` > 0 also returns the (N, n_material) gradient of the material columns of
        :meth:`set_material` (mass, mu, lambda, group weights), else None.
        """
        self._bind()
        k, n, nc, S = self.solver.k, self.n, self.scene.n_cells, self.scene.substeps
        act = np.asarray(act, dtype=self.np_dtype)
        self._set_act(act)
        k.load_state(0, n, np.ascontiguousarray(state, dtype=self.np_dtype))
        self._substeps_forward()  # recompute the frame's substeps from its checkpoint
        k.clear_grads(n, nc)
        k.load_state_grad(S, n, np.ascontiguousarray(grad_out, dtype=self.np_dtype))
        k.g2p_adjoint(S - 1, n)
        for s in reversed(range(S)):
            k.grid_op.grad(s, nc)
            k.particle_adjoint(s, n)  # and substep s - 1's g2p adjoint
        k.reduce_act_grad(n)
        g_state = np.empty((n, STATE_DIM), dtype=self.np_dtype)
        k.store_state_grad(0, n, g_state)
        g_act = k.act.grad.to_numpy()[: len(act)].astype(self.np_dtype)
        g_mat = None
        if n_material:
            full = np.empty((n, 3 + MAX_GROUPS), dtype=self.np_dtype)
            k.store_material_grad(n, full)
            full[:, 1:] *= self.particles.fill[:, None]  # the kernels hold fill * (mu, lambda, weights)
            g_mat = full[:, :n_material]
        return g_state, g_act, g_mat


class _FrameFn(torch.autograd.Function):
    """One frame of simulation as a differentiable torch op: (state, act[, material]) -> next state.

    ``material`` is only a gradient target: its values must be the ones ``sim.set_material`` bound.
    """

    @staticmethod
    def forward(ctx, state: torch.Tensor, act: torch.Tensor, material: torch.Tensor | None, sim: Simulation) -> torch.Tensor:
        s_np = state.detach().cpu().numpy()
        a_np = act.detach().cpu().numpy()
        ctx.sim = sim
        ctx.n_material = 0 if material is None else material.shape[1]
        ctx.save_for_backward(state, act)
        return torch.from_numpy(sim.forward_frame(s_np, a_np)).to(state.device)

    @staticmethod
    def backward(ctx, grad: torch.Tensor):
        state, act = ctx.saved_tensors
        g_s, g_a, g_m = ctx.sim.backward_frame(
            state.detach().cpu().numpy(), act.detach().cpu().numpy(), grad.detach().cpu().numpy(), ctx.n_material
        )
        g_m = None if g_m is None else torch.from_numpy(g_m).to(state.device)
        return torch.from_numpy(g_s).to(state.device), torch.from_numpy(g_a).to(act.device), g_m, None


def frame_step(sim: Simulation, state: torch.Tensor, act: torch.Tensor, material: torch.Tensor | None = None) -> torch.Tensor:
    """Differentiable frame step; ``state`` (N, 24) and ``act`` (A,) in the simulation's dtype.

    ``material`` (N, 3 + A), the tensor last given to ``sim.set_material``, receives its gradient.
    """
    return _FrameFn.apply(state, act, material, sim)
