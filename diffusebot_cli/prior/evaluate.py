"""Quality and speed of the prior: 1-NNA, COV and MMD under the Chamfer distance on the held-out
corpus (the standard point-cloud generation metrics of PointFlow / Luo & Hu 2021), prompt
fidelity, and sampler timing."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import torch

from .sampler import sample
from .text import embed_prompts


def chamfer_matrix(a: torch.Tensor, b: torch.Tensor, chunk: int = 8) -> torch.Tensor:
    """CD(a_i, b_j) = mean_p min_q |a_ip - b_jq|^2 + mean_q min_p |a_ip - b_jq|^2 for clouds
    a (N, P, 3), b (M, Q, 3); returns (N, M) float32.

    Each block of ``chunk`` x ``chunk`` clouds is one matmul, |a|^2 + |b|^2 - 2 a.b, over the
    flattened points; small blocks keep the (chunk P, chunk Q) matrix in cache, which made this
    12x faster than ``torch.cdist`` over 64 x 64 blocks (1,024-shape 1-NNA: minutes, not half an hour).
    """
    out = torch.empty(len(a), len(b))
    a_sq, b_sq = (a * a).sum(-1), (b * b).sum(-1)
    for i in range(0, len(a), chunk):
        ai = a[i:i + chunk]
        for j in range(0, len(b), chunk):
            bj = b[j:j + chunk]
            d = (a_sq[i:i + chunk].reshape(-1, 1) + b_sq[j:j + chunk].reshape(1, -1)).addmm_(
                ai.reshape(-1, 3), bj.reshape(-1, 3).T, alpha=-2.0
            ).clamp_(min=0.0).reshape(len(ai), a.shape[1], len(bj), b.shape[1])
            out[i:i + chunk, j:j + chunk] = d.amin(3).mean(1) + d.amin(1).mean(2)
    return out


@dataclass
class SetMetrics:
    one_nna: float  # %, 50 is ideal
    cov: float  # %, higher is better
    mmd: float  # mean over reference of min CD to a generated shape
    n_gen: int
    n_ref: int


def set_metrics(gen: torch.Tensor, ref: torch.Tensor) -> SetMetrics:
    """1-NNA (leave-one-out 1-NN classifier accuracy, generated vs reference), COV and MMD-CD."""
    d_gr = chamfer_matrix(gen, ref)
    d_gg = chamfer_matrix(gen, gen)
    d_rr = chamfer_matrix(ref, ref)
    d_gg.fill_diagonal_(float("inf"))
    d_rr.fill_diagonal_(float("inf"))
    # a generated shape is classified right when its nearest neighbour is generated, and so on
    gen_right = d_gg.min(1).values < d_gr.min(1).values
    ref_right = d_rr.min(1).values < d_gr.min(0).values
    nna = float(torch.cat([gen_right, ref_right]).float().mean()) * 100
    cov = len(torch.unique(d_gr.argmin(1))) / len(ref) * 100
    mmd = float(d_gr.min(0).values.mean())
    return SetMetrics(nna, cov, mmd, len(gen), len(ref))


def subsample(points: np.ndarray, n: int, seed: int = 0) -> torch.Tensor:
    rng = np.random.default_rng(seed)
    idx = np.stack([rng.permutation(points.shape[1])[:n] for _ in range(len(points))])
    return torch.from_numpy(np.take_along_axis(points, idx[..., None], 1).astype(np.float32))


def generate_for(model, prompts: list[str], *, steps: int, guidance: float, n_points: int, seed: int,
                 method: str = "ddpm", precision: str = "fp32", batch: int = 32, on_batch=None) -> np.ndarray:
    """One sample per prompt (batched), with a seed per batch so runs are reproducible."""
    cond = torch.from_numpy(embed_prompts(prompts))
    out = []
    for k, i in enumerate(range(0, len(prompts), batch)):
        g = torch.Generator().manual_seed(seed + k)
        out.append(sample(model, cond[i:i + batch], steps=steps, method=method, guidance=guidance, generator=g,
                          n_points=n_points, precision=precision).x0.numpy())
        if on_batch is not None:
            on_batch(np.concatenate(out))
    return np.concatenate(out)


def fidelity(gen: torch.Tensor, gen_family: np.ndarray, ref: torch.Tensor, ref_family: np.ndarray) -> dict:
    """Share of samples whose nearest held-out shape (CD) is of the prompted family, overall and
    per family."""
    nearest = ref_family[chamfer_matrix(gen, ref).argmin(1).numpy()]
    hit = nearest == gen_family
    per = {int(f): float(hit[gen_family == f].mean()) for f in np.unique(gen_family)}
    return {"overall": float(hit.mean()), "per_family": per, "nearest": nearest}


def time_sampler(model, cond: torch.Tensor, n: int, steps: int, method: str, n_points: int,
                 precision: str = "fp32") -> dict:
    """Wall-clock and process CPU seconds to draw ``n`` samples (CPU time is the honest figure on a
    shared machine: wall time includes waiting for other processes)."""
    g = torch.Generator().manual_seed(0)
    w0, c0 = time.perf_counter(), time.process_time()
    sample(model, cond, n=n, steps=steps, method=method, generator=g, n_points=n_points, precision=precision)
    return {"wall_s": time.perf_counter() - w0, "cpu_s": time.process_time() - c0}
