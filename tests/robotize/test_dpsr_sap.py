"""DPSR against finite differences and an analytic sphere; SAP's marching-cubes gradient sign;
normals' orientation."""

import numpy as np
import pytest
import torch
import trimesh

from diffusebot_cli.robotize.dpsr import DPSR, interpolate, splat
from diffusebot_cli.robotize.normals import estimate_normals
from diffusebot_cli.robotize.sap import ReconstructionError, extract_mesh, shape_as_points


def _sphere(n, radius=0.3, seed=0):
    rng = np.random.default_rng(seed)
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return 0.5 + radius * d, d


def test_dpsr_gradients_match_finite_differences():
    res = 12
    pts, nrm = _sphere(30)
    dpsr = DPSR(res, sigma=1.0, dtype=torch.float64)
    weights = torch.tensor(np.random.default_rng(1).normal(size=(res, res, res)))
    p = torch.tensor(pts, requires_grad=True)
    n = torch.tensor(nrm, requires_grad=True)
    loss = (dpsr(p, n) * weights).sum()
    gp, gn = torch.autograd.grad(loss, (p, n))
    rng = np.random.default_rng(2)
    eps = 1e-6
    for grad, which in ((gp, 0), (gn, 1)):
        for _ in range(6):
            i, j = rng.integers(30), rng.integers(3)
            plus, minus = [torch.tensor(pts), torch.tensor(nrm)], [torch.tensor(pts), torch.tensor(nrm)]
            plus[which][i, j] += eps
            minus[which][i, j] -= eps
            fd = ((dpsr(*plus) * weights).sum() - (dpsr(*minus) * weights).sum()) / (2 * eps)
            assert abs(fd.item() - grad[i, j].item()) <= 1e-5 * max(1.0, abs(fd.item()))


def test_dpsr_of_a_sphere_recovers_its_volume_and_sign():
    pts, nrm = _sphere(4000)
    phi = DPSR(64, sigma=2.0)(torch.tensor(pts, dtype=torch.float32), torch.tensor(nrm, dtype=torch.float32))
    assert phi[0, 0, 0].item() == -0.5  # outside corner
    assert phi[32, 32, 32].item() > 0  # centre is inside
    assert abs(interpolate(phi, torch.tensor(pts, dtype=torch.float32)).mean().item()) < 1e-5
    verts, faces, _ = extract_mesh(phi.numpy())
    volume = trimesh.Trimesh(verts, faces).volume
    assert abs(volume / (4 / 3 * np.pi * 0.3**3) - 1) < 0.03


def test_splat_and_interpolate_are_adjoint():
    rng = np.random.default_rng(0)
    p = torch.tensor(rng.uniform(0, 1, (50, 3)))
    vals = torch.tensor(rng.normal(size=(50, 1)))
    field = torch.tensor(rng.normal(size=(8, 8, 8)))
    lhs = (splat(p, vals, 8)[0] * field).sum()
    rhs = (interpolate(field, p) * vals[:, 0]).sum()
    assert torch.allclose(lhs, rhs)


def test_sap_grows_a_shrunken_start_toward_the_target():
    target, nrm = _sphere(1024, radius=0.3)
    start = 0.5 + (target - 0.5) * 0.8
    fit = shape_as_points(target, nrm, res=48, iterations=40, lr=2e-3, init_points=start)
    radius = np.linalg.norm(fit.mesh.vertices - 0.5, axis=1).mean()
    plain = shape_as_points(target, nrm, res=48, iterations=0, init_points=start)
    r0 = np.linalg.norm(plain.mesh.vertices - 0.5, axis=1).mean()
    assert r0 < 0.25 and abs(radius - 0.3) < 0.5 * abs(r0 - 0.3)
    assert fit.loss[-1] < 0.5 * fit.loss[0]


def test_normals_point_outward_on_a_torus():
    mesh = trimesh.creation.torus(1.0, 0.35)
    pts, face = trimesh.sample.sample_surface(mesh, 1500, seed=0)
    normals = estimate_normals(pts, 16)
    agree = np.einsum("ij,ij->i", normals, mesh.face_normals[face])
    assert np.mean(agree > 0.5) > 0.97


def test_fields_without_a_closed_surface_are_refused():
    g = np.arange(16) / 16
    half_space = np.broadcast_to(0.5 - g, (16, 16, 16)).copy()  # inside reaches the grid's faces
    with pytest.raises(ReconstructionError, match="open"):
        extract_mesh(half_space)
    with pytest.raises(ReconstructionError, match="no surface"):
        extract_mesh(np.full((16, 16, 16), -0.5))
