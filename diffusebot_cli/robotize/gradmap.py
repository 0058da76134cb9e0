"""d Psi_geo / d x0_hat: how the robot's solid changes with the diffusion sample (paper Sec. 2.3).

Two maps, chosen by ``codesign.gradient_map``:

* ``kernel``, the paper's Gaussian-kernel map (the du/dv equation after L_recon): each solid point
  u is linearly controlled by the surface points v near it,

      du/dv = exp(-alpha |u - v|^2) / sum_v' exp(-alpha |u - v'|^2),   alpha = 20,

  so a loss gradient on the solid particles' positions becomes a gradient on x0_hat;
* ``fill``, the derivative of the robot robotizing actually builds: its particles sit on a fixed
  lattice and only their fill (the share of the cell inside the surface) changes with x0_hat, so
  dL/dx0_hat = sum_i dL/dfill_i dfill_i/dx0_hat, through the normalisation, DPSR and the depth
  read from its field, with the normals (and SAP's correction of the points) held fixed.
"""

from __future__ import annotations

import functools

import numpy as np
import torch

from diffusebot_cli.robotize.dpsr import DPSR


class GaussianKernelMap(torch.autograd.Function):
    """Identity on the solid points forward; the paper's kernel backward.

    ``forward(x0_hat, solid, alpha, length)`` returns ``solid`` (N, 3) unchanged, attached to the
    graph of ``x0_hat`` (P, 3); both are in the same (source) frame. Backward returns
    ``d loss / d x0_hat[v] = sum_u W[u, v] d loss / d solid[u]`` with ``W`` the kernel above on
    distances divided by ``length`` (alpha is defined in workspace-normalised units).
    """

    @staticmethod
    def forward(ctx, x0_hat: torch.Tensor, solid: torch.Tensor, alpha: float, length: float) -> torch.Tensor:
        ctx.save_for_backward(x0_hat.detach(), solid.detach())
        ctx.alpha, ctx.length = alpha, length
        return solid.detach().clone()

    @staticmethod
    def backward(ctx, grad_solid: torch.Tensor):
        x0_hat, solid = ctx.saved_tensors
        d2 = torch.cdist(solid / ctx.length, x0_hat / ctx.length) ** 2  # (N, P)
        weights = torch.softmax(-ctx.alpha * d2, dim=1)  # normalised over v in x0_hat
        return weights.T @ grad_solid, None, None, None


def kernel_length(workspace, scale: float) -> float:
    """Source-frame length of one workspace-normalised unit (the workspace's longest side)."""
    return float(max(workspace)) / float(scale)


def solid_from_sample(x0_hat: torch.Tensor, robot, alpha: float = 20.0) -> torch.Tensor:
    """The robot's solid particles in the workspace frame, differentiable w.r.t. ``x0_hat``.

    Parameters
    ----------
    x0_hat : (P, 3) the sample the robot was made from, in its own (source) frame.
    robot : a :class:`~diffusebot_cli.robotize.robot.Robot` from :func:`robotize_points`.
    alpha : kernel parameter (paper: 20).

    Returns
    -------
    (N, 3) tensor equal to ``robot.positions``; its backward is the Gaussian-kernel map followed
    by the normalisation ``(x - center) * scale`` into the workspace, with ``center`` and ``scale``
    differentiated as the functions of x0_hat they are (the bounding box of the points it was fitted
    to, ``robot.core_mask``): treated as constants, 16-28% of |g|^2 on balancing was a translation
    that re-centring cancels. Robots without a mask (meshes) keep them constant.
    """
    scale0 = float(robot.normalisation_scale)
    center0 = torch.as_tensor(robot.normalisation_center, dtype=x0_hat.dtype)
    solid_src = torch.as_tensor(robot.positions, dtype=x0_hat.dtype) / scale0 + center0
    length = kernel_length(robot.workspace, scale0)
    mapped = GaussianKernelMap.apply(x0_hat, solid_src, alpha, length)
    center, scale = center0, torch.tensor(scale0, dtype=x0_hat.dtype)
    if robot.core_mask is not None:
        fit_center, fit_scale = _fitted_normalisation(x0_hat, robot)
        # values as robotizing computed them (float64), gradients of the refit
        center = center0 + (fit_center - fit_center.detach())
        scale = scale + (fit_scale - fit_scale.detach())
    return (mapped - center) * scale


@functools.lru_cache(maxsize=4)
def _dpsr(res: int, sigma: float) -> DPSR:
    return DPSR(res, sigma)


def _fitted_normalisation(x0_hat: torch.Tensor, robot) -> tuple[torch.Tensor, torch.Tensor]:
    """Centre and scale of the bounding box of the core points (as ``fit_to_workspace``), in torch.

    amin/amax share the gradient among tied extremes: the sampler clips x0 to [-1, 1], so a final
    sample often has several points on one face, and moving only one of them inward moves no face."""
    core = x0_hat[torch.from_numpy(np.asarray(robot.core_mask, bool))]
    lo, hi = core.amin(0), core.amax(0)
    workspace = torch.as_tensor(np.asarray(robot.workspace, np.float64), dtype=x0_hat.dtype)
    return (lo + hi) / 2, (workspace / (hi - lo)).min()


def fill_from_sample(x0_hat: torch.Tensor, robot) -> torch.Tensor:
    """The robot's particle fill (N,), equal to ``robot.fill``, differentiable w.r.t. ``x0_hat``.

    Parameters
    ----------
    x0_hat : (P, 3) the sample the robot was made from (source frame).
    robot : a :class:`~diffusebot_cli.robotize.robot.Robot` from ``robotize_points`` (it records the
        DPSR fit, ``robot.surface``).

    The fill is ``clip(1/2 + depth / spacing, 0, 1)`` with ``depth`` read from DPSR's field of the
    normalised core points; the value returned is robotizing's own (float64 rounding aside, the
    recomputed fill agrees to ~1e-6: ``tests/robotize/test_gradmap.py``), the gradient the recomputation's.
    """
    fill = recomputed_fill(x0_hat, robot)
    value = torch.as_tensor(robot.fill, dtype=torch.float64)
    return value + (fill - fill.detach())


def recomputed_fill(x0_hat: torch.Tensor, robot) -> torch.Tensor:
    """The fill robotizing computes, recomputed in torch from ``x0_hat`` and ``robot.surface``."""
    from diffusebot_cli.robotize.points import indicator_depth

    fit = robot.surface
    if fit is None or robot.core_mask is None:
        raise ValueError("the fill map needs a robot made by robotize_points (it records the DPSR fit)")
    x = x0_hat.to(torch.float64)
    center, scale = _fitted_normalisation(x, robot)
    core = x[torch.from_numpy(np.asarray(robot.core_mask, bool))]
    target = (core - center) * scale / fit.length + 0.5  # workspace frame -> DPSR's unit cube
    points = target.to(torch.float32) + torch.from_numpy(fit.offset)
    phi = _dpsr(fit.res, float(fit.sigma))(points, torch.from_numpy(fit.normals))
    depth = indicator_depth(phi.to(torch.float64), torch.as_tensor(robot.positions, dtype=torch.float64), fit.length)
    return (0.5 + depth / fit.spacing).clamp(0.0, 1.0)
