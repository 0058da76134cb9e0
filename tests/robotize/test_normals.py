"""Normal estimators: the centroid-signed PCA normals used where the spanning-tree walk leaks."""

import numpy as np

from diffusebot_cli.robotize.normals import locally_signed_pca_normals, signed_pca_normals


def _thin_leg(n=600, radius=0.01, length=0.5, seed=0):
    """Points on a cylinder much thinner than a 16-neighbourhood, and their outward radial directions."""
    rng = np.random.default_rng(seed)
    angle, z = rng.uniform(0, 2 * np.pi, n), rng.uniform(0, length, n)
    radial = np.c_[np.cos(angle), np.sin(angle), np.zeros(n)]
    return radial * radius + np.c_[np.zeros((n, 2)), z], radial


def test_signed_pca_normals_point_out_of_a_thin_leg():
    points, radial = _thin_leg()
    normals = signed_pca_normals(points, 16)
    inner = np.einsum("ij,ij->i", normals / np.linalg.norm(normals, axis=1, keepdims=True), radial)
    assert np.mean(inner > 0) > 0.97 and np.median(inner) > 0.9


def test_signed_pca_normals_move_in_proportion_to_the_points():
    """A smooth function of the neighbourhood: noise of 1e-4 of the leg's radius moves each normal
    by about 0.1 of it, noise ten times as large about ten times as far (a sign taken from the
    centroid vector would flip whole normals: test_continuity's crawling seed 2 catches that)."""
    points, _ = _thin_leg()
    base = signed_pca_normals(points, 16)
    moved = [np.linalg.norm(signed_pca_normals(points + np.random.default_rng(1).normal(0, eps, points.shape), 16) - base,
                            axis=1).max() for eps in (1e-6, 1e-5)]
    assert moved[0] < 5e-3 and 5 < moved[1] / moved[0] < 20


def test_coincident_points_give_finite_signed_normals_without_overflow():
    # 40 points at one place: their neighbourhood covariances are 0 up to rounding, some
    # eigenvalues slightly negative; the least-variance weight must come out 1, not overflow
    import warnings

    rng = np.random.default_rng(0)
    points = np.concatenate([np.repeat(rng.normal(size=(1, 3)), 40, 0), rng.normal(size=(60, 3))]).astype(np.float32)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        normals = signed_pca_normals(points)
    assert np.isfinite(normals).all()


def test_locally_signed_pca_normals_are_unit_and_point_out_of_a_sphere_and_a_thin_leg():
    rng = np.random.default_rng(0)
    sphere = rng.normal(size=(800, 3))
    sphere /= np.linalg.norm(sphere, axis=1, keepdims=True)
    normals = locally_signed_pca_normals(sphere, 16)
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-9)
    assert np.einsum("ij,ij->i", normals, sphere).min() > 0.9
    points, radial = _thin_leg()
    assert np.mean(np.einsum("ij,ij->i", locally_signed_pca_normals(points, 16), radial) > 0) > 0.97
