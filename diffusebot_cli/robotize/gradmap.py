"""The Gaussian-kernel gradient map d Psi_geo / d x0_hat (paper Sec. 2.3, the du/dv equation
after L_recon): each solid point u is linearly controlled by the surface points v near it,

    du/dv = exp(-alpha |u - v|^2) / sum_v' exp(-alpha |u - v'|^2),   alpha = 20,

so a loss gradient on the solid particles becomes a gradient on the diffusion sample x0_hat.
"""

from __future__ import annotations

import numpy as np
import torch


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
        core = x0_hat[torch.from_numpy(np.asarray(robot.core_mask, bool))]
        lo, hi = core.min(0).values, core.max(0).values
        workspace = torch.as_tensor(np.asarray(robot.workspace, np.float64), dtype=x0_hat.dtype)
        fit_center, fit_scale = (lo + hi) / 2, (workspace / (hi - lo)).min()
        # values as robotizing computed them (float64), gradients of the refit
        center = center0 + (fit_center - fit_center.detach())
        scale = scale + (fit_scale - fit_scale.detach())
    return (mapped - center) * scale
