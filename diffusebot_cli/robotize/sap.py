"""Shape-As-Points optimisation with DiffuseBot's modified Chamfer loss (paper Sec. 2.3, the
L_recon equation of "Solid Geometry"; Peng et al. 2021 for the differentiable marching cubes).

Control points and normals are optimised with Adam so that the marching-cubes mesh of their DPSR
field matches the target x0_hat. Marching cubes itself is not differentiable; its gradient uses
the surface-normal relation of SAP: a vertex on the 0 level set moves by dv = n dphi / |grad phi|
when the field at it rises by dphi (n the outward normal, inside positive), so
dL/dphi = (dL/dv . n), splatted back to the grid with the vertex's trilinear weights
(|grad phi| is dropped, as in SAP: it only rescales the step).
"""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np
import torch
import trimesh
from scipy.spatial import cKDTree
from skimage.measure import marching_cubes

from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.robotize.dpsr import DPSR, interpolate, splat


class ReconstructionError(DiffusebotError):
    """The oriented points define no closed surface (no sign change, or inside reaching the grid's faces)."""


@contextmanager
def single_thread():
    """Run torch on one thread: at 64^3 the FFTs and splats take ~1 ms, and a second thread on a
    loaded 2-core machine made a DPSR call 25x slower (measured: 4.6 ms vs 116 ms)."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(before)


def extract_mesh(phi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Marching cubes of the 0 level set of a unit-cube grid field (inside positive).

    Returns
    -------
    vertices : (V, 3) in unit-cube coordinates.
    faces : (F, 3) int, counter-clockwise seen from outside.
    normals : (V, 3) unit outward normals (skimage's descent direction: out of the positive side).
    """
    res = phi.shape[0]
    if not (phi.max() > 0 > phi.min()):
        raise ReconstructionError("the reconstructed field has no surface (the point cloud encloses no volume)")
    border = np.concatenate([phi[[0, -1]].ravel(), phi[:, [0, -1]].ravel(), phi[:, :, [0, -1]].ravel()])
    if border.max() > 0:
        # An inside region reaching the periodic grid's faces has no closed boundary: an open
        # sheet or a cloud whose normals disagree, not a solid.
        raise ReconstructionError("the reconstructed surface is open (the point cloud does not enclose a volume)")
    verts, faces, normals, _ = marching_cubes(phi, level=0.0)
    return verts / res, faces[:, ::-1].copy(), normals


def chamfer_terms(
    verts: torch.Tensor,
    target: torch.Tensor,
    target_tree: cKDTree,
    target_inside: np.ndarray,
    lambda_mesh: float,
    lambda_target: float,
    w_inside: float,
) -> torch.Tensor:
    """The modified Chamfer loss L_recon (paper Sec. 2.3): mesh-to-target plus weighted target-to-mesh.

    Distances are unsquared Euclidean; nearest neighbours are found with KD-trees (the target's
    is built once per fit) and the distances recomputed in torch so the gradient reaches the vertices.
    """
    v_np = verts.detach().numpy()
    t_np = target.detach().numpy()
    _, nn_t = target_tree.query(v_np)  # for every vertex: its nearest target point
    _, nn_v = cKDTree(v_np).query(t_np)  # for every target point: its nearest vertex
    d_mesh = (verts - target[nn_t]).norm(dim=1)
    d_target = (target - verts[nn_v]).norm(dim=1)
    w = torch.where(torch.from_numpy(target_inside), w_inside, 1.0).to(verts.dtype)
    return lambda_mesh * d_mesh.mean() + lambda_target * (w * d_target).mean()


@dataclass
class SAPResult:
    """The outcome of a Shape-As-Points fit, all in unit-cube coordinates."""

    mesh: trimesh.Trimesh
    points: np.ndarray  # optimised control points (P, 3)
    normals: np.ndarray  # optimised control normals (P, 3)
    phi: np.ndarray  # final indicator field (res, res, res)
    loss: list[float] = field(default_factory=list)  # L_recon per iteration


def largest_component(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """The connected component enclosing the largest volume (drops specks and inner shells)."""
    parts = mesh.split(only_watertight=False)
    if len(parts) <= 1:
        return mesh
    with np.errstate(invalid="ignore", divide="ignore"):  # a zero-volume speck's centre of mass is 0/0
        return max(parts, key=lambda m: abs(m.volume))


def shape_as_points(
    target: np.ndarray,
    normals: np.ndarray,
    *,
    res: int = 64,
    sigma: float = 2.0,
    iterations: int = 30,
    lr: float = 2e-3,
    lambda_mesh: float = 1.0,
    lambda_target: float = 10.0,
    inside_weight: float = 0.1,
    init_points: np.ndarray | None = None,
    progress=None,
) -> SAPResult:
    """Fit a watertight mesh to a noisy surface point cloud by Shape-As-Points.

    Parameters
    ----------
    target : (P, 3) the point cloud x0_hat in unit-cube coordinates (inside [0.05, 0.95]).
    normals : (P, 3) initial oriented normals of the control points.
    res, sigma : DPSR grid and smoothing.
    iterations : Adam steps; 0 gives plain DPSR of the initial points.
    lr : Adam learning rate on points and normals (unit-cube units).
    lambda_mesh, lambda_target, inside_weight : L_recon's weights (paper: 1, 10, 0.1).
    init_points : (P, 3) initial control points; default: the target itself.
    progress : optional callable advanced once per iteration.
    """
    with single_thread():
        dpsr = DPSR(res, sigma)
        tgt = torch.tensor(target, dtype=torch.float32)
        tree = cKDTree(target)
        ctrl = tgt if init_points is None else torch.tensor(init_points, dtype=torch.float32)
        init = torch.tensor(normals, dtype=torch.float32)
        with torch.no_grad():
            # The scaled field is -0.5 at the (outside) corner for outward normals and +0.5 for
            # inward ones: one global flip fixes a consistently but wrongly oriented cloud.
            if dpsr(ctrl, init)[0, 0, 0] > 0:
                init = -init
        pts = ctrl.clone().requires_grad_(True)
        nrm = init.clone().requires_grad_(True)
        opt = torch.optim.Adam([pts, nrm], lr=lr)
        losses: list[float] = []
        for _ in range(iterations):
            opt.zero_grad()
            phi = dpsr(pts, nrm)
            verts_np, _, vnormals = extract_mesh(phi.detach().numpy())
            verts = torch.tensor(verts_np, dtype=torch.float32, requires_grad=True)
            # w(v) = 0.1 for target points inside the current mesh (the field is positive inside).
            inside = (interpolate(phi.detach(), tgt) > 0).numpy()
            loss = chamfer_terms(verts, tgt, tree, inside, lambda_mesh, lambda_target, inside_weight)
            loss.backward()
            dl_dphi_v = (verts.grad * torch.tensor(vnormals.copy(), dtype=torch.float32)).sum(dim=1, keepdim=True)
            grad_phi = splat(verts.detach(), dl_dphi_v, res)[0]
            phi.backward(grad_phi)
            opt.step()
            with torch.no_grad():
                pts.clamp_(0.02, 0.98)
            losses.append(float(loss.detach()))
            if progress is not None:
                progress()
        with torch.no_grad():
            phi = dpsr(pts, nrm).numpy()
        verts, faces, _ = extract_mesh(phi)
        mesh = largest_component(trimesh.Trimesh(verts, faces, process=True))
        return SAPResult(mesh=mesh, points=pts.detach().numpy(), normals=nrm.detach().numpy(), phi=phi, loss=losses)
