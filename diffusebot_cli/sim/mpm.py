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

import contextlib
import io
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.sim.constants import MAX_BOXES, MAX_GROUPS, STATE_DIM, WALL_NODES

_DTYPES = {"f32": (np.float32, torch.float32), "f64": (np.float64, torch.float64)}
_RUNTIME: dict = {}
_SOLVERS: dict = {}


class SimulationError(DiffusebotError):
    """The simulator cannot run with the given settings (arch, dtype, capacity)."""


def taichi_cache_dir() -> Path:
    """Per-user folder for Taichi's offline kernel cache (``TI_OFFLINE_CACHE_FILE_PATH`` wins)."""
    env = os.environ.get("TI_OFFLINE_CACHE_FILE_PATH")
    if env:
        return Path(env)
    base = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache"))
    return base / "diffusebot" / "taichi"


def init_taichi(arch: str = "auto", dtype: str = "f32") -> dict:
    """Initialise Taichi once for this process and return ``{"arch", "dtype"}``.

    Default ``ti.init`` optimisation flags are kept on purpose: ``advanced_optimization=False``
    produced wrong reverse-mode gradients in a probe on this code base's Taichi version.
    A second call with a different arch or dtype raises, since Taichi cannot be re-initialised
    without invalidating every field already handed out.
    """
    if dtype not in _DTYPES:
        raise SimulationError(f"sim.dtype: expected f32 or f64, got {dtype!r}")
    if arch not in ("auto", "cpu", "cuda"):
        raise SimulationError(f"`arch`: expected auto, cpu or cuda, got {arch!r}")
    if _RUNTIME:
        if dtype != _RUNTIME["dtype"] or (arch != "auto" and arch != _RUNTIME["arch"]):
            raise SimulationError(
                f"Taichi already runs as {_RUNTIME['arch']}/{_RUNTIME['dtype']} in this process; "
                f"cannot switch to {arch}/{dtype}"
            )
        return dict(_RUNTIME)
    os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "0")
    import taichi as ti

    cache = taichi_cache_dir()
    cache.mkdir(parents=True, exist_ok=True)
    kwargs = dict(
        default_fp=ti.f32 if dtype == "f32" else ti.f64,
        offline_cache=True,
        offline_cache_file_path=str(cache),
    )
    if "TI_LOG_LEVEL" not in os.environ:  # Taichi warns when an argument overrides the variable
        kwargs["log_level"] = ti.ERROR  # reverse-mode compiles print hundreds of harmless warnings
    if arch == "cpu":
        ti_arch = ti.cpu
    elif arch == "cuda":
        ti_arch = ti.cuda
    else:
        ti_arch = ti.gpu if _cuda_available() else ti.cpu
    with contextlib.redirect_stdout(io.StringIO()):
        ti.init(arch=ti_arch, **kwargs)
    got = ti.lang.impl.current_cfg().arch
    name = "cuda" if got == ti.cuda else "cpu"
    if arch == "cuda" and name != "cuda":
        raise SimulationError("`arch` cuda: Taichi found no CUDA device; use `arch` cpu or auto")
    _RUNTIME.update(arch=name, dtype=dtype)
    return dict(_RUNTIME)


def check_arch(arch: str) -> str:
    """``arch`` if this machine can run it, refused in one line otherwise (before any work: the
    design commands initialise Taichi only in their worker processes)."""
    if arch not in ("auto", "cpu", "cuda"):
        raise SimulationError(f"sim.arch: expected auto, cpu or cuda, got {arch!r}")
    if arch == "cuda" and not _cuda_available():
        raise SimulationError("sim.arch cuda: no CUDA device on this machine; use cpu or auto")
    return arch


def _cuda_available() -> bool:
    return torch.cuda.is_available() or Path("/dev/nvidiactl").exists()


def runtime() -> dict:
    """The arch/dtype Taichi runs with, initialising it with defaults on first use."""
    return dict(_RUNTIME) if _RUNTIME else init_taichi()


def lame(E: np.ndarray | float, nu: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
    """Lame parameters (mu, lambda) from Young's modulus and Poisson ratio."""
    E = np.asarray(E, dtype=np.float64)
    nu = np.asarray(nu, dtype=np.float64)
    return E / (2 * (1 + nu)), E * nu / ((1 + nu) * (1 - 2 * nu))


@dataclass(frozen=True)
class Box:
    """A static axis-aligned box collider (the balancing stick, the landing target, the hurdle)."""

    center: tuple[float, float, float]
    half: tuple[float, float, float]


@dataclass
class Scene:
    """Everything about a rollout that is not a particle: grid box, time step, boundaries.

    ``lower`` is the grid origin and ``dims`` the node count per axis; the ground is the plane
    ``y = ground_y`` (it must lie on a grid node); nodes within ``WALL_NODES`` (3) of each face are walls.
    """

    lower: np.ndarray
    dims: tuple[int, int, int]
    dx: float
    dt: float
    substeps: int
    ground_y: float
    friction: float
    actuation_strength: float
    spacing: float
    gravity: tuple[float, float, float] = (0.0, -9.8, 0.0)
    colliders: tuple[Box, ...] = ()

    @property
    def upper(self) -> np.ndarray:
        return np.asarray(self.lower, dtype=np.float64) + (np.asarray(self.dims) - 1) * self.dx

    @property
    def n_cells(self) -> int:
        return int(np.prod(self.dims))

    @property
    def frame_dt(self) -> float:
        return self.dt * self.substeps

    @staticmethod
    def around(
        lower: Sequence[float],
        upper: Sequence[float],
        dx: float,
        ground_y: float = 0.0,
        pad: int = WALL_NODES,
        **kw,
    ) -> Scene:
        """A grid box covering ``[lower, upper]`` plus ``pad`` wall cells, ground on a node."""
        lower = np.asarray(lower, dtype=np.float64)
        upper = np.asarray(upper, dtype=np.float64)
        origin = np.floor(lower / dx) * dx - pad * dx
        origin[1] = ground_y - pad * dx  # the ground sits on node ``pad``
        dims = tuple(int(d) for d in np.ceil((upper - origin) / dx).astype(int) + pad + 1)
        return Scene(lower=origin, dims=dims, dx=dx, ground_y=ground_y, **kw)


@dataclass
class Particles:
    """Per-particle initial state and material; ``body`` 0 is the robot, 1.. are objects."""

    x: np.ndarray  # (N, 3)
    mass: np.ndarray  # (N,)
    mu: np.ndarray  # (N,)
    lam: np.ndarray  # (N,)
    actuator: np.ndarray  # (N,) int32, -1 passive
    fibre: np.ndarray  # (N, 3) unit
    glued: np.ndarray  # (N,) bool
    body: np.ndarray  # (N,) int32
    v: np.ndarray | None = None  # (N, 3), zero when None
    # share of its lattice cell the particle fills (1 inside a solid, falling to 0 at its surface):
    # its volume is fill * spacing**3, so its stress and muscle scale by it (its mass is ``mass``)
    fill: np.ndarray | None = None  # (N,), one when None

    def __post_init__(self):
        n = len(self.x)
        self.x = np.asarray(self.x, dtype=np.float64).reshape(n, 3)
        self.v = np.zeros((n, 3)) if self.v is None else np.asarray(self.v, dtype=np.float64).reshape(n, 3)
        self.fill = np.ones(n) if self.fill is None else np.asarray(self.fill, dtype=np.float64).reshape(n)
        if n and not (self.fill.min() > 0 and self.fill.max() <= 1):
            raise ValueError("particle fill must lie in (0, 1]")
        for name in ("mass", "mu", "lam"):
            setattr(self, name, np.asarray(getattr(self, name), dtype=np.float64).reshape(n))
        self.actuator = np.asarray(self.actuator, dtype=np.int32).reshape(n)
        self.fibre = np.asarray(self.fibre, dtype=np.float64).reshape(n, 3)
        self.glued = np.asarray(self.glued, dtype=bool).reshape(n)
        self.body = np.asarray(self.body, dtype=np.int32).reshape(n)

    @property
    def n(self) -> int:
        return len(self.x)

    @property
    def n_actuators(self) -> int:
        return int(self.actuator.max()) + 1 if self.n and self.actuator.max() >= 0 else 0

    @staticmethod
    def concat(parts: Sequence[Particles]) -> Particles:
        return Particles(**{k: np.concatenate([getattr(p, k) for p in parts]) for k in _PARTICLE_FIELDS})

    @staticmethod
    def solid(
        x: np.ndarray,
        spacing: float,
        E: float | np.ndarray,
        nu: float,
        density: float,
        body: int = 0,
        actuator: np.ndarray | None = None,
        fibre: np.ndarray | None = None,
        glued: np.ndarray | None = None,
    ) -> Particles:
        """Particles of one body on a lattice of ``spacing`` (volume ``spacing**3`` each)."""
        n = len(x)
        mu, lam = lame(np.broadcast_to(E, (n,)), nu)
        return Particles(
            x=x,
            mass=np.full(n, density * spacing**3),
            mu=mu,
            lam=lam,
            actuator=np.full(n, -1) if actuator is None else actuator,
            fibre=np.tile([0.0, 1.0, 0.0], (n, 1)) if fibre is None else fibre,
            glued=np.zeros(n, bool) if glued is None else glued,
            body=np.full(n, body),
        )


_PARTICLE_FIELDS = ("x", "mass", "mu", "lam", "actuator", "fibre", "glued", "body", "v", "fill")


def _bucket(n: int, minimum: int) -> int:
    """Round a capacity up to a power of two, so a few compiled kernel sets serve every size."""
    return max(minimum, 1 << max(0, math.ceil(math.log2(max(n, 1)))))


class _Solver:
    """Fixed-capacity Taichi fields plus a record of which simulation they currently hold."""

    def __init__(self, n_cap: int, g_cap: int, substeps: int):
        from diffusebot_cli.sim._kernels import Kernels

        self.k = Kernels(n_cap, g_cap, substeps)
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
            dtype = _RUNTIME.get("dtype", "f32")
        init_taichi(arch, dtype)
        if particles.n == 0:
            raise SimulationError("the robot has no particles")
        if particles.n_actuators > MAX_GROUPS:
            raise SimulationError(f"at most {MAX_GROUPS} actuator groups are supported, got {particles.n_actuators}")
        if len(scene.colliders) > MAX_BOXES:
            raise SimulationError(f"at most {MAX_BOXES} box colliders per scene, got {len(scene.colliders)}")
        self.scene, self.particles = scene, particles
        self.np_dtype, self.torch_dtype = _DTYPES[_RUNTIME["dtype"]]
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
        k.clear_grid(nc)
        for s in range(self.scene.substeps):
            k.stress(s, n)
            k.p2g(s, n)
            k.grid_op(s, nc)
            k.g2p(s, n)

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
        for s in reversed(range(S)):
            k.g2p_adjoint(s, n)
            k.grid_op.grad(s, nc)
            k.p2g_adjoint(s, n)
            k.stress_adjoint(s, n)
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
