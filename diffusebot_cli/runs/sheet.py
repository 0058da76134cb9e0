"""PNG sheets of point clouds (matplotlib, Agg backend: no display needed)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np


def save_sheet(path: Path, points: np.ndarray, titles: Sequence[str] = (), cols: int | None = None,
               size: float = 2.4, elev: float = 20.0, azim: float = -60.0, extent: float = 1.1) -> Path:
    """Scatter each (P, 3) cloud of ``points`` (S, P, 3) in its own 3D panel, y drawn upward, all
    panels on the same cube [-extent, extent]^3."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = len(points)
    cols = cols or min(s, 6)
    rows = int(np.ceil(s / cols))
    fig = plt.figure(figsize=(size * cols, size * rows))
    for i, p in enumerate(np.asarray(points)):
        ax = fig.add_subplot(rows, cols, i + 1, projection="3d")
        ax.scatter(p[:, 0], p[:, 2], p[:, 1], s=1.5, c=p[:, 1], cmap="viridis", vmin=-extent, vmax=extent)
        for lim in (ax.set_xlim, ax.set_ylim, ax.set_zlim):
            lim(-extent, extent)
        ax.set_box_aspect((1, 1, 1))
        ax.view_init(elev, azim)
        ax.set_axis_off()
        if i < len(titles):
            ax.set_title(str(titles[i]), fontsize=7)
    fig.tight_layout(pad=0.2)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.stem + ".tmp.png")
    fig.savefig(tmp, dpi=80)
    plt.close(fig)
    tmp.replace(path)
    return path


def plot_loss(log_path: Path, out: Path) -> Path:
    import json

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [json.loads(line) for line in Path(log_path).read_text().splitlines() if line.strip()]
    steps = np.array([r["step"] for r in rows])
    loss = np.array([r["loss"] for r in rows])
    fig, ax = plt.subplots(figsize=(6, 3.2))
    ax.plot(steps, loss, lw=0.8, alpha=0.5, label="loss (mean of 25 steps)")
    k = min(20, len(loss))
    if k > 1:
        ax.plot(steps[k - 1:], np.convolve(loss, np.ones(k) / k, "valid"), lw=1.5, label=f"running mean ({k})")
    ax.set_xlabel("step (batch 32)")
    ax.set_ylabel("epsilon MSE (Eq. 2)")
    ax.set_yscale("log")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out
