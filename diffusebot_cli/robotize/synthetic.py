"""Synthetic stand-ins for intermediate diffusion samples, and the mesh distance used to score
reconstructions of them (tests and ``benchmarks/robotize.py``)."""

from __future__ import annotations

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from diffusebot_cli.robotize.solidify import solidify


def noisy_sample(mesh: trimesh.Trimesh, n: int = 1024, noise: float = 0.01, inside: float = 0.1, seed: int = 0) -> np.ndarray:
    """A surface point cloud as a partly denoised x0_hat looks: jittered surface plus interior strays.

    Parameters
    ----------
    mesh : watertight ground-truth shape.
    n : total number of points.
    noise : Gaussian jitter of the surface points, as a fraction of the largest extent.
    inside : fraction of the points scattered uniformly inside the shape.
    seed : random seed.

    Returns
    -------
    (n, 3) float64 points in the mesh's frame.
    """
    rng = np.random.default_rng(seed)
    size = float(mesh.extents.max())
    n_in = int(round(inside * n))
    surf, _ = trimesh.sample.sample_surface(mesh, n - n_in, seed=seed)
    surf = surf + rng.normal(0.0, noise * size, surf.shape)
    solid = solidify(mesh, size / 60)
    inner = solid[rng.choice(len(solid), n_in, replace=False)] + rng.uniform(-size / 120, size / 120, (n_in, 3))
    return np.concatenate([surf, inner])


def chamfer(a: trimesh.Trimesh, b: trimesh.Trimesh, n: int = 20000, seed: int = 1) -> float:
    """Symmetric Chamfer distance between two meshes: the mean of both directions' mean nearest
    distance between ``n`` area-uniform surface samples of each."""
    pa = trimesh.sample.sample_surface(a, n, seed=seed)[0]
    pb = trimesh.sample.sample_surface(b, n, seed=seed)[0]
    return 0.5 * float(cKDTree(pb).query(pa)[0].mean() + cKDTree(pa).query(pb)[0].mean())
