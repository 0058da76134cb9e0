"""Differentiable Poisson surface reconstruction, spectral on a periodic grid (Peng et al. 2021,
"Shape As Points", Sec. 3.1), as used by DiffuseBot's robotizing (paper Sec. 2.3).

The indicator chi solves  Laplacian(chi) = div(v)  where v is the oriented point cloud's normal
field splatted onto the grid. On the periodic unit cube this is diagonal in Fourier space:
chi_hat(k) = g(k) * (i 2 pi k . v_hat(k)) / (-|2 pi k|^2), g a Gaussian low-pass. The field is then
shifted to be 0 (on average) at the points and scaled to -0.5 at the domain corner, so the
surface is its 0 level set with the inside positive.
"""

from __future__ import annotations

import math

import torch

# The 8 corners of a grid cell, as offsets from its lowest node.
_OFFSETS = torch.tensor([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)])


def _corners(points: torch.Tensor, res: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Flat indices (P, 8) and trilinear weights (P, 8) of the periodic grid nodes around points.

    Grid node (i, j, k) sits at (i, j, k) / res in the unit cube; weights carry the gradient
    with respect to the point positions.
    """
    g = points * res
    base = torch.floor(g.detach())
    frac = (g - base)[:, None, :]  # (P, 1, 3)
    node = torch.remainder(base.long()[:, None, :] + _OFFSETS, res)  # (P, 8, 3)
    idx = (node[..., 0] * res + node[..., 1]) * res + node[..., 2]
    wts = torch.where(_OFFSETS.bool(), frac, 1 - frac).prod(dim=2)
    return idx, wts


def splat(points: torch.Tensor, values: torch.Tensor, res: int) -> torch.Tensor:
    """Trilinear splat of per-point values (P, C) onto a periodic grid (C, res, res, res)."""
    idx, wts = _corners(points, res)
    c = values.shape[1]
    contrib = (wts[None, :, :] * values.T[:, :, None]).reshape(c, -1)  # (C, P * 8)
    grid = torch.zeros(c, res**3, dtype=values.dtype, device=values.device)
    grid = grid.index_add(1, idx.reshape(-1), contrib)
    return grid.reshape(c, res, res, res)


def interpolate(field: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
    """Trilinear interpolation of a periodic grid (res, res, res) at points (P, 3) -> (P,)."""
    res = field.shape[0]
    idx, wts = _corners(points, res)
    return (field.reshape(-1)[idx] * wts).sum(dim=1)


class DPSR:
    """Spectral DPSR on a ``res``^3 periodic grid over the unit cube.

    Parameters
    ----------
    res : grid resolution per axis (64 for the quick profile, 128 for the paper's).
    sigma : Gaussian smoothing width in grid cells (SAP's ``sig``); the filter is
        ``exp(-0.5 * (2 sigma |k| / res)^2)`` on the integer frequency k.
    """

    def __init__(self, res: int, sigma: float = 2.0, dtype: torch.dtype = torch.float32):
        self.res = res
        k = torch.fft.fftfreq(res, d=1.0 / res, dtype=torch.float64)
        kz = torch.fft.rfftfreq(res, d=1.0 / res, dtype=torch.float64)
        kk = torch.stack(torch.meshgrid(k, k, kz, indexing="ij"), dim=0)  # (3, r, r, r//2+1)
        omega = 2 * math.pi * kk
        gauss = torch.exp(-0.5 * (2 * sigma * torch.sqrt((kk**2).sum(dim=0)) / res) ** 2)
        lap = -(omega**2).sum(dim=0)
        lap[0, 0, 0] = 1.0  # k = 0: omega is 0 there, so chi's mean stays 0 (the shift below fixes it)
        # One complex kernel per axis: chi_hat = sum_axis K_axis * v_hat_axis with
        # K = g(k) * i omega / (-|omega|^2), the smoothed divergence divided by the Laplacian.
        self.kernel = (1j * omega * gauss / lap).to(torch.complex64 if dtype == torch.float32 else torch.complex128)

    def __call__(self, points: torch.Tensor, normals: torch.Tensor) -> torch.Tensor:
        """Indicator field (res, res, res): 0 at the points, inside positive, corner -0.5.

        Parameters
        ----------
        points : (P, 3) in [0, 1), kept away from the faces of the cube (the grid is periodic).
        normals : (P, 3) outward normals (their length weights each point).
        """
        res = self.res
        v = splat(points, normals, res)  # (3, r, r, r)
        v_hat = torch.fft.rfftn(v, dim=(1, 2, 3))
        chi_hat = (self.kernel * v_hat).sum(dim=0)
        chi = torch.fft.irfftn(chi_hat, s=(res, res, res), dim=(0, 1, 2))
        # Shift so the points sit on the 0 level set, then scale so the corner (outside) is -0.5.
        chi = chi - interpolate(chi, points).mean()
        return -0.5 * chi / chi[0, 0, 0].abs()
