"""Actuator placement by k-means over the solid's local coordinates (paper Sec. 2.3, "Actuators
and Stiffness"; appendix "Details in task setup" gives groups, axes and fibre direction per task).

The clustering is deterministic (seeded from the body's layout, :func:`layout_seeds`, so labels
move continuously with the geometry) and its groups are numbered in a canonical order so
that a prescribed controller's i-th channel always drives the same part of the body:
one clustering axis -> ascending coordinate along it; two axes -> ascending angle
``atan2(second, first)`` of the group centroid about the centre (for crawling on x, z: the
quadrants (x-, z-), (x+, z-), (x+, z+), (x-, z+)).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

AXES = {"x": 0, "y": 1, "z": 2}


def _mean(x: np.ndarray, w: np.ndarray) -> np.ndarray:
    return (x * w[:, None]).sum(axis=0) / w.sum()


def layout_seeds(x: np.ndarray, k: int, w: np.ndarray | None = None) -> np.ndarray:
    """Initial centroids that move continuously with the points: the means of k equal-count slices
    along the axis (one clustering axis) or of k equal angular sectors about the centre, the first
    starting at angle -pi (two axes: crawling's quadrants).

    Random k-means++ seeding picks particle indices, so a change of a few particles re-seeds the
    whole clustering: a 1e-4 perturbation of a crawling sample relabelled 21% of its particles.
    Means are weighted by ``w`` (the particles' fill; ones when None).
    """
    w = np.ones(len(x)) if w is None else np.asarray(w, np.float64)
    if x.shape[1] == 1:
        order = np.argsort(x[:, 0], kind="stable")
        return np.array([_mean(x[part], w[part]) for part in np.array_split(order, k)])
    angle = np.arctan2(x[:, 1], x[:, 0])
    sector = np.minimum(((angle + np.pi) / (2 * np.pi) * k).astype(int), k - 1)
    # an empty sector (a thin body) takes the slice of the sorted angles instead
    if len(np.unique(sector)) < k:
        order = np.argsort(angle, kind="stable")
        return np.array([_mean(x[part], w[part]) for part in np.array_split(order, k)])
    return np.array([_mean(x[sector == j], w[sector == j]) for j in range(k)])


def kmeans(x: np.ndarray, k: int, *, iters: int = 100, weights: np.ndarray | None = None) -> np.ndarray:
    """Lloyd's k-means from :func:`layout_seeds` (deterministic, no restarts).

    Parameters
    ----------
    x : (N, d) float64 features, d = 1 or 2 (the clustering axes).
    k : number of clusters (1 <= k <= N).
    weights : (N,) positive point weights (the particles' fill, so a particle joining at fill 0
        moves no centroid); ones when None.

    Returns
    -------
    (k, d) float64 centroids.
    """
    w = np.ones(len(x)) if weights is None else np.asarray(weights, np.float64)
    cent = layout_seeds(x, k, w)
    for _ in range(iters):
        lab = np.argmin(((x[:, None, :] - cent[None]) ** 2).sum(-1), axis=1)
        new = np.array([_mean(x[lab == j], w[lab == j]) if np.any(lab == j) else cent[j] for j in range(k)])
        if np.allclose(new, cent, rtol=0, atol=1e-12):
            break
        cent = new
    return cent


def _canonical_order(cent: np.ndarray) -> np.ndarray:
    if cent.shape[1] == 1:
        return np.argsort(cent[:, 0], kind="stable")
    return np.argsort(np.arctan2(cent[:, 1], cent[:, 0]), kind="stable")


def assign_actuators(
    positions: np.ndarray, n_groups: int, axes: str, fibre: ArrayLike, weights: np.ndarray | None = None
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
    weights : (N,) the particles' fill, weighting the mean and the centroids; ones when None.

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
    w = np.ones(len(pos)) if weights is None else np.asarray(weights, np.float64)
    local = pos[:, cols] - _mean(pos[:, cols], w)
    cent = kmeans(local, n_groups, weights=w)
    order = _canonical_order(cent)
    cent = cent[order]
    labels = np.argmin(((local[:, None, :] - cent[None]) ** 2).sum(-1), axis=1)
    return labels.astype(np.int32), fibres
