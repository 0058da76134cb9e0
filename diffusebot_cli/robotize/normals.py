"""Oriented normals of a surface point cloud: PCA over k nearest neighbours, orientation
propagated along a minimum spanning tree (Hoppe et al. 1992), outward at the extreme point."""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import breadth_first_order, connected_components, minimum_spanning_tree
from scipy.spatial import cKDTree


def neighbourhood(points: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Each point's k nearest neighbours (itself first) and smooth weights ``(1 - (d / R)^2)^2``,
    ``R`` the distance to its k-th neighbour: a neighbour leaves the set at weight 0, so weighted
    means over it move continuously with the points (plain kNN means jumped when one neighbour
    swapped for another, and moved a crawling robot's surface 50 times as far as 1e-4 of noise).

    Returns
    -------
    neighbours : (P, k) int64.
    weights : (P, k) float64, rows summing to 1.
    """
    k = min(k, len(points))
    dist, nbr = cKDTree(points).query(points, k=k)
    radius = np.maximum(dist[:, -1:], 1e-300)
    w = (1.0 - (dist / radius) ** 2) ** 2
    return nbr, w / w.sum(axis=1, keepdims=True)


def weighted_covariance(points: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eigen-decomposition of each point's weighted k-neighbourhood covariance (:func:`neighbourhood`).

    Returns
    -------
    values : (P, 3) ascending eigenvalues.
    vectors : (P, 3, 3) matching unit eigenvectors as columns.
    neighbours : (P, 2k) int64 indices of each point's neighbours (itself first).
    """
    points = np.asarray(points, dtype=np.float64)
    # the weights fade towards the k-th neighbour: twice the neighbours cover about the k of plain PCA
    nbr, w = neighbourhood(points, 2 * k)
    local = points[nbr] - np.einsum("pk,pki->pi", w, points[nbr])[:, None, :]
    values, vectors = np.linalg.eigh(np.einsum("pk,pki,pkj->pij", w, local, local))
    return values, vectors, nbr


def pca_normals(points: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Unoriented unit normals: the least-variance direction of each point's weighted
    k-neighbourhood (:func:`weighted_covariance`).

    Returns
    -------
    normals : (P, 3) float64.
    neighbours : (P, k) int64 indices of each point's neighbours (itself first).
    """
    _, vectors, nbr = weighted_covariance(points, k)
    return vectors[:, :, 0], nbr[:, :k]


def orient_normals(points: np.ndarray, normals: np.ndarray, neighbours: np.ndarray) -> np.ndarray:
    """Flip normals so neighbours agree, walking a minimum spanning tree of the kNN graph.

    Edge cost ``1 - |n_i . n_j|`` makes the walk cross flat regions before creases. Each
    connected component starts from its largest-x point, whose normal must point along +x
    (outward: nothing of the shape lies beyond it).
    """
    points = np.asarray(points, dtype=np.float64)
    normals = np.array(normals, dtype=np.float64, copy=True)
    n = len(points)
    rows = np.repeat(np.arange(n), neighbours.shape[1] - 1)
    cols = neighbours[:, 1:].ravel()
    cost = 1.0 - np.abs(np.einsum("ij,ij->i", normals[rows], normals[cols])) + 1e-6
    graph = coo_matrix((cost, (rows, cols)), shape=(n, n)).tocsr()
    graph = graph.maximum(graph.T)
    tree = minimum_spanning_tree(graph)
    tree = tree.maximum(tree.T)
    n_comp, comp = connected_components(tree, directed=False)
    for c in range(n_comp):
        members = np.nonzero(comp == c)[0]
        root = members[np.argmax(points[members, 0])]
        if normals[root, 0] < 0:
            normals[root] = -normals[root]
        order, pred = breadth_first_order(tree, root, directed=False, return_predecessors=True)
        for node in order[1:]:
            if normals[node] @ normals[pred[node]] < 0:
                normals[node] = -normals[node]
    return normals


def signed_pca_normals(points: np.ndarray, k: int = 16) -> np.ndarray:
    """Each point's :func:`centroid_normals` vector ``v`` projected onto its neighbourhood's
    least-variance directions, ``(lambda_min^2 C^-2) v`` with ``C`` the weighted covariance
    (:func:`weighted_covariance`), scaled to unit mean length: the PCA normal's orientation taken
    from the centroid vector instead of a spanning-tree walk.

    Where a thin leg's two faces share neighbourhoods the walk can flip a patch inward and leave
    the field open; the centroid vector of a thin part still points out of it. On a flat patch the
    projection is ``n n^T v``; on a leg thinner than the neighbourhood, whose two least variances
    are alike, it keeps v's part across the leg. It is a smooth function of ``C`` and ``v``, so it
    moves continuously with the points (the bare least-variance direction swaps between the two
    under 1e-4 of noise there). On 12 samples of the shipped crawling embedding the walk left 6
    open and the centroid fallback's solid lay within 2 spacings of about half of their points
    (docs/RESULTS.md).
    """
    values, vectors, _ = weighted_covariance(points, k)
    outward = centroid_normals(points, 2 * k)
    # both floored: a flat neighbourhood's rounding-negative least variance must weigh 1, not overflow
    floored = np.maximum(values, 1e-300)
    weights = (floored[:, :1] / floored) ** 2
    along = np.einsum("pij,pi->pj", vectors, outward) * weights
    projected = np.einsum("pij,pj->pi", vectors, along)
    return projected / max(np.linalg.norm(projected, axis=1).mean(), 1e-300)


def locally_signed_pca_normals(points: np.ndarray, k: int = 16) -> np.ndarray:
    """Unit PCA normals (:func:`pca_normals`), each signed to agree with its own
    :func:`signed_pca_normals` vector instead of by a spanning-tree walk.

    The walk decides each sign from its parent's, so one near-tie on the tree flips a whole
    subtree: under a condition step that moved a crawling sample by 0.07% of its size, it flipped
    24 of 512 normals and halved the robot (docs/RESULTS.md). Here each sign is decided at its
    point, so a near-tie flips one normal; the normals keep PCA's unit length, which
    :func:`signed_pca_normals` gives up (its solids are thinner).
    """
    normals, _ = pca_normals(points, k)
    sign = np.sign(np.einsum("ij,ij->i", normals, signed_pca_normals(points, k)))
    return normals * np.where(sign == 0, 1.0, sign)[:, None]


def stray_mask(points: np.ndarray, k: int, z_max: float) -> np.ndarray:
    """Points far from the rest: the mean distance to their k nearest neighbours has a robust
    z-score (median and MAD over the cloud) above ``z_max``. Diffusion samples carry such strays
    far outside the shape; left in, they set the bounding box and wrap around DPSR's periodic grid.

    Returns
    -------
    (P,) bool, True for strays (all False when ``z_max <= 0``).
    """
    points = np.asarray(points, dtype=np.float64)
    if z_max <= 0 or len(points) <= k:
        return np.zeros(len(points), dtype=bool)
    dist, _ = cKDTree(points).query(points, k=k + 1)
    mean = dist[:, 1:].mean(axis=1)
    med = np.median(mean)
    mad = 1.4826 * np.median(np.abs(mean - med))
    return (mean - med) > z_max * max(mad, 1e-12 * max(med, 1e-300))


def centroid_normals(points: np.ndarray, k: int) -> np.ndarray:
    """Outward vectors ``p - weighted mean(k nearest neighbours of p)`` (:func:`neighbourhood`),
    scaled to unit mean length.

    For a blurred, volume-filling cloud (an early x0_hat) PCA normals have no consistent
    orientation; these do: boundary points get long outward vectors, interior points almost none,
    so DPSR of them is the indicator of the blob. On thin surfaces they point along the mean
    curvature and are weaker than :func:`estimate_normals`, hence only the fallback.
    """
    points = np.asarray(points, dtype=np.float64)
    nbr, w = neighbourhood(points, 2 * k)  # as in pca_normals: about k neighbours' worth of weight
    vec = points - np.einsum("pk,pki->pi", w, points[nbr])
    return vec / max(np.linalg.norm(vec, axis=1).mean(), 1e-300)


def estimate_normals(points: np.ndarray, k: int = 16) -> np.ndarray:
    """Consistently oriented, outward unit normals of a surface point cloud.

    Parameters
    ----------
    points : (P, 3) surface points.
    k : neighbourhood size of the PCA fit.

    Returns
    -------
    (P, 3) float64 unit normals.
    """
    normals, nbr = pca_normals(points, k)
    return orient_normals(points, normals, nbr)
