"""Actuator placement by k-means over the solid's local coordinates (paper Sec. 2.3, "Actuators
and Stiffness"; appendix "Details in task setup" gives groups, axes and fibre direction per task).

The clustering is deterministic (fixed seed) and its groups are numbered in a canonical order so
that a prescribed controller's i-th channel always drives the same part of the body:
one clustering axis -> ascending coordinate along it; two axes -> ascending angle
``atan2(second, first)`` of the group centroid about the centre (for crawling on x, z: the
quadrants (x-, z-), (x+, z-), (x+, z+), (x-, z+)).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

AXES = {"x": 0, "y": 1, "z": 2}


def kmeans(x: np.ndarray, k: int, *, seed: int = 0, iters: int = 100, restarts: int = 4) -> np.ndarray:
    """Lloyd's k-means with k-means++ seeding from a fixed seed; best of a few restarts.

    Parameters
    ----------
    x : (N, d) float64 features.
    k : number of clusters (1 <= k <= N).

    Returns
    -------
    (k, d) float64 centroids.
    """
    rng = np.random.default_rng(seed)
    best, best_inertia = None, np.inf
    for _ in range(restarts):
        cent = [x[rng.integers(len(x))]]
        for _ in range(1, k):
            d2 = np.min(((x[:, None, :] - np.asarray(cent)[None]) ** 2).sum(-1), axis=1)
            prob = d2 / d2.sum() if d2.sum() > 0 else np.full(len(x), 1.0 / len(x))
            cent.append(x[rng.choice(len(x), p=prob)])
        cent = np.asarray(cent)
        for _ in range(iters):
            lab = np.argmin(((x[:, None, :] - cent[None]) ** 2).sum(-1), axis=1)
            new = np.array([x[lab == j].mean(axis=0) if np.any(lab == j) else cent[j] for j in range(k)])
            if np.allclose(new, cent, rtol=0, atol=1e-12):
                break
            cent = new
        inertia = float(np.min(((x[:, None, :] - cent[None]) ** 2).sum(-1), axis=1).sum())
        if best is None or inertia < best_inertia * (1 - 1e-9):
            best, best_inertia = cent, inertia
    return best


def _canonical_order(cent: np.ndarray) -> np.ndarray:
    if cent.shape[1] == 1:
        return np.argsort(cent[:, 0], kind="stable")
    return np.argsort(np.arctan2(cent[:, 1], cent[:, 0]), kind="stable")


def assign_actuators(
    positions: np.ndarray, n_groups: int, axes: str, fibre: ArrayLike, *, seed: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """Actuator group and fibre direction of every solid particle.

    Parameters
    ----------
    positions : (N, 3) solid particles.
    n_groups : number of actuators; 0 makes the robot passive (every label -1).
    axes : clustering axes as letters, e.g. ``"xz"`` (crawling), ``"x"`` (hurdling, gripping),
        ``"y"`` (moving a box); coordinates are taken about the solid's mean (the paper's
        "local coordinates of the robot centered at its average position").
    fibre : (3,) fibre direction ((0, 1, 0): parallel to gravity; (1, 0, 0): along the ground);
        normalised here.
    seed : k-means seed.

    Returns
    -------
    actuator : (N,) int32 labels in ``0..n_groups-1`` (or -1).
    fibre : (N, 3) float32 unit fibre directions.
    """
    pos = np.asarray(positions, dtype=np.float64)
    direction = np.asarray(fibre, dtype=np.float64).reshape(3)
    if not np.linalg.norm(direction) > 0:
        raise ValueError("the fibre direction must be a non-zero vector")
    direction = (direction / np.linalg.norm(direction)).astype(np.float32)
    fibres = np.broadcast_to(direction, pos.shape).copy()
    if n_groups <= 0:
        return np.full(len(pos), -1, dtype=np.int32), fibres
    if n_groups > len(pos):
        raise ValueError(f"cannot split {len(pos)} particles into {n_groups} actuator groups")
    cols = [AXES[a] for a in axes]
    local = pos[:, cols] - pos[:, cols].mean(axis=0)
    cent = kmeans(local, n_groups, seed=seed)
    order = _canonical_order(cent)
    cent = cent[order]
    labels = np.argmin(((local[:, None, :] - cent[None]) ** 2).sum(-1), axis=1)
    return labels.astype(np.int32), fibres
