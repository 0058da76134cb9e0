"""What a rollout simulates: the scene (grid box, time step, boundaries, box colliders) and the
particles (positions, material, actuators, fibres, fill), as plain numpy."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from diffusebot_cli.sim.constants import WALL_NODES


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
