"""Hand-made robots as numpy arrays (workspace frame: bounding box centred at the origin)."""

import numpy as np

from diffusebot_cli.lattice import particle_lattice
from diffusebot_cli.sim.tasks import RobotSpec


def _centre(x):
    return x - (x.min(0) + x.max(0)) / 2


def box(size, spacing, E=1e5):
    """A passive box of particles."""
    half = np.asarray(size) / 2
    x = _centre(particle_lattice(-half, half, spacing))
    n = len(x)
    return RobotSpec(x, np.full(n, -1), np.tile([0.0, 1.0, 0.0], (n, 1)), np.full(n, E))


def split(robot, axis, fibre=(0.0, 1.0, 0.0)):
    """Two actuator groups: below / above the middle along ``axis`` (0 = lower side)."""
    x = robot.positions
    ids = (x[:, axis] > 0).astype(np.int32)
    return RobotSpec(x, ids, np.tile(fibre, (len(x), 1)), robot.stiffness)


def quadruped(spacing, E=1e5):
    """A 0.08 x 0.04 x 0.06 body slab on four 0.02-wide, 0.03-high legs; one actuator per leg
    quadrant in x-z (group 2 * (x > 0) + (z > 0)), fibres along gravity."""
    body = particle_lattice([-0.04, 0.0, -0.03], [0.04, 0.01, 0.03], spacing)
    legs = [particle_lattice([sx, -0.03, sz], [sx + 0.02, 0.0, sz + 0.02], spacing)
            for sx in (-0.04, 0.02) for sz in (-0.03, 0.01)]
    x = np.unique(np.round(np.concatenate([body] + legs) / spacing * 2).astype(np.int64), axis=0) * spacing / 2
    x = _centre(x)
    ids = (2 * (x[:, 0] > 0) + (x[:, 2] > 0)).astype(np.int32)
    n = len(x)
    return RobotSpec(x, ids, np.tile([0.0, 1.0, 0.0], (n, 1)), np.full(n, E))
