"""A still picture of a robot: particles coloured by actuator group (grey for passive)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from diffusebot_cli.artifacts import atomic_path


def save_robot_png(path: str | Path, positions: np.ndarray, actuator: np.ndarray, title: str = "") -> Path:
    """Render an oblique view of the particles to a PNG (headless, matplotlib Agg).

    Axes follow the workspace frame with y (height) drawn upward.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = plt.get_cmap("tab10")(np.clip(actuator, 0, None) % 10)
    colours[actuator < 0] = (0.6, 0.6, 0.6, 1.0)
    fig = plt.figure(figsize=(5, 5), dpi=120)
    ax = fig.add_subplot(projection="3d")
    # matplotlib's vertical axis is its z: draw (x, z, y) so the robot stands on the ground.
    ax.scatter(positions[:, 0], positions[:, 2], positions[:, 1], c=colours, s=4, depthshade=True, linewidths=0)
    span = (positions.max(axis=0) - positions.min(axis=0)).max() / 2
    mid = (positions.max(axis=0) + positions.min(axis=0)) / 2
    ax.set_xlim(mid[0] - span, mid[0] + span)
    ax.set_ylim(mid[2] - span, mid[2] + span)
    ax.set_zlim(mid[1] - span, mid[1] + span)
    ax.set_xlabel("x")
    ax.set_ylabel("z")
    ax.set_zlabel("y")
    ax.view_init(elev=25, azim=-60)
    ax.set_title(title)
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)
    return path
