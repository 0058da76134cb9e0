"""The particle lattice every solid is sampled on, so robots from meshes and from point clouds
put particles at the same places relative to the MPM grid."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike


def particle_lattice(lower: ArrayLike, upper: ArrayLike, spacing: float) -> np.ndarray:
    """Points of the global lattice ``(i + 1/2) * spacing`` (integer ``i`` per axis) inside a box.

    The lattice is anchored at the origin, not at ``lower``, so two shapes that overlap share
    particle sites and a shape moved by a multiple of ``spacing`` gets the same particles.

    Parameters
    ----------
    lower, upper : (3,) corners of the box; points with ``lower <= p <= upper`` are returned.
    spacing : distance between neighbouring particles (the recipe's particle spacing).

    Returns
    -------
    (M, 3) float64 array, ordered x-major (x slowest, z fastest); M may be 0.
    """
    lower = np.asarray(lower, dtype=np.float64).reshape(3)
    upper = np.asarray(upper, dtype=np.float64).reshape(3)
    if not spacing > 0:
        raise ValueError(f"particle spacing must be positive, got {spacing}")
    axes = []
    for lo, hi in zip(lower, upper):
        first = int(np.ceil(lo / spacing - 0.5))
        last = int(np.floor(hi / spacing - 0.5))
        axes.append((np.arange(first, last + 1, dtype=np.float64) + 0.5) * spacing)
    grid = np.meshgrid(*axes, indexing="ij")
    return np.stack([g.ravel() for g in grid], axis=1)
