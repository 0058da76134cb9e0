"""Balancing: start atop a 0.02 x 0.05 x 0.02 stick with an upward velocity, fall back and stay;
metric: IoU of the robot's occupancy at the first and the last frame (appendix).

Occupancy is measured on a voxel grid of edge ``max(setup.iou_voxel, 2 * spacing)``: with a
voxel smaller than two particle spacings a solid's occupancy has holes between lattice sites and
the IoU measures aliasing rather than motion. The loss uses a soft occupancy (trilinear splat of
particles, ``1 - exp(-count / expected)``) and the soft IoU ``sum(a b) / sum(a + b - a b)``."""

from __future__ import annotations

import numpy as np
import torch

from diffusebot_cli.sim.scene import Box
from diffusebot_cli.sim.tasks.base import (
    Episode,
    RobotSpec,
    Task,
    frame_positions,
    make_scene,
    robot_particles,
    sim_for,
    solid_bounds,
    spacing_of,
)


def voxel_iou(a: np.ndarray, b: np.ndarray, voxel: float) -> float:
    """IoU of the voxel sets two point clouds occupy."""
    va = {tuple(v) for v in np.floor(a / voxel).astype(np.int64)}
    vb = {tuple(v) for v in np.floor(b / voxel).astype(np.int64)}
    union = len(va | vb)
    return len(va & vb) / union if union else 0.0


def soft_occupancy(x: torch.Tensor, lo: np.ndarray, shape: tuple[int, int, int], voxel: float, expected: float) -> torch.Tensor:
    """Differentiable occupancy in [0, 1) per voxel: trilinear particle counts through 1 - exp(-c / expected)."""
    g = (x - torch.tensor(lo, dtype=x.dtype)) / voxel - 0.5  # voxel centres at integer coordinates
    i0 = torch.floor(g.detach())
    f = g - i0
    i0 = i0.long()
    dims = torch.tensor(shape)
    count = torch.zeros(int(np.prod(shape)), dtype=x.dtype)
    for corner in range(8):
        off = torch.tensor([(corner >> 2) & 1, (corner >> 1) & 1, corner & 1])
        idx = i0 + off
        w = torch.prod(torch.where(off.bool(), f, 1 - f), dim=1)
        ok = ((idx >= 0) & (idx < dims)).all(1)
        flat = (idx[:, 0] * shape[1] + idx[:, 1]) * shape[2] + idx[:, 2]
        count = count.index_add(0, flat[ok], w[ok])
    return 1 - torch.exp(-count / expected)


class Balancing(Task):
    name = "balancing"

    def placement(self, robot: RobotSpec, recipe) -> np.ndarray:
        """Centred over the stick, resting on its top."""
        lo, hi = solid_bounds(robot, spacing_of(recipe))
        mid = (lo + hi) / 2
        return np.array([-mid[0], float(recipe.setup.platform_size[1]) - lo[1], -mid[2]])

    def build(self, robot: RobotSpec, recipe, arch: str = "auto", frames: int | None = None) -> Episode:
        frames = recipe.sim.frames if frames is None else frames
        st = recipe.setup
        size = np.asarray(st.platform_size, float)
        stick = Box((0.0, size[1] / 2, 0.0), tuple(size / 2))
        offset = self.placement(robot, recipe)
        parts = robot_particles(robot, recipe, offset)
        parts.v = np.tile(np.asarray(st.initial_velocity, float), (parts.n, 1))
        lo, hi = parts.x.min(0), parts.x.max(0)
        rise = float(np.asarray(st.initial_velocity)[1]) ** 2 / (2 * abs(recipe.sim.gravity) or 1.0)
        lower = lo - [0.06, 0, 0.06]
        upper = hi + [0.06, rise + 0.02, 0.06]
        scene = make_scene(recipe, lower, upper, colliders=(stick,))
        voxel = max(st.iou_voxel, 2 * spacing_of(recipe))
        return Episode(self.name, sim_for(recipe, scene, parts, arch), frames, None, len(robot.positions), offset,
                       info={"stick": stick, "voxel": voxel})

    def metric(self, traj, ep: Episode) -> float:
        mask = ep.sim.particles.body == 0
        a = frame_positions(traj, 0).detach().numpy()[mask]
        b = frame_positions(traj, -1).detach().numpy()[mask]
        return voxel_iou(a, b, ep.info["voxel"])

    def loss(self, traj, ep: Episode) -> torch.Tensor:
        idx = torch.from_numpy(np.flatnonzero(ep.sim.particles.body == 0))
        a = frame_positions(traj, 0).index_select(0, idx)
        b = frame_positions(traj, -1).index_select(0, idx)
        voxel = ep.info["voxel"]
        both = torch.cat([a, b]).detach().numpy()
        lo = both.min(0) - voxel
        shape = tuple(int(s) for s in np.ceil((both.max(0) + voxel - lo) / voxel).astype(int) + 1)
        expected = 0.5 * (voxel / ep.sim.scene.spacing) ** 3
        oa = soft_occupancy(a, lo, shape, voxel, expected)
        ob = soft_occupancy(b, lo, shape, voxel, expected)
        return -(oa * ob).sum() / (oa + ob - oa * ob).sum().clamp_min(1e-12)
