"""Landing: thrown toward a 0.02 x 0.05 x 0.02 target block from 0.08 beside and 0.045 above its
top; metric exp(-|p_target - p_robot|) at the last frame (appendix), with p_robot the robot's
centre of mass and p_target the centre of the target's top face.

The appendix places the robot to the right of the target and says the velocity points right,
while the main text says the initial force is toward the target; the velocity's x component is
therefore pointed at the target (magnitude from ``setup.initial_velocity``)."""

from __future__ import annotations

import numpy as np
import torch

from diffusebot_cli.sim.scene import Box
from diffusebot_cli.sim.tasks.base import (
    Episode,
    RobotSpec,
    Task,
    com,
    frame_positions,
    make_scene,
    robot_particles,
    sim_for,
    solid_bounds,
    spacing_of,
)


class Landing(Task):
    name = "landing"

    def placement(self, robot: RobotSpec, recipe) -> np.ndarray:
        """The solid's centre at the target's top plus ``robot_offset``, lifted until it clears the
        target by half a spacing."""
        height = float(recipe.setup.target_size[1])
        lo, hi = solid_bounds(robot, spacing_of(recipe))
        offset = np.array([0.0, height, 0.0]) + np.asarray(recipe.setup.robot_offset, float) - (lo + hi) / 2
        offset[1] = max(offset[1], height + 0.5 * spacing_of(recipe) - lo[1])
        return offset

    def build(self, robot: RobotSpec, recipe, arch: str = "auto", frames: int | None = None) -> Episode:
        frames = recipe.sim.frames if frames is None else frames
        st = recipe.setup
        size = np.asarray(st.target_size, float)
        target_top = np.array([0.0, size[1], 0.0])
        target = Box((0.0, size[1] / 2, 0.0), tuple(size / 2))
        want = target_top + np.asarray(st.robot_offset, float)
        offset = self.placement(robot, recipe)
        parts = robot_particles(robot, recipe, offset)
        v = np.asarray(st.initial_velocity, float).copy()
        v[0] = abs(v[0]) * np.sign(target_top[0] - want[0]) if want[0] != target_top[0] else v[0]
        parts.v = np.tile(v, (parts.n, 1))
        lo, hi = parts.x.min(0), parts.x.max(0)
        lower = np.minimum(lo, target_top - size / 2) - [0.08, 0, 0.02]
        upper = np.maximum(hi, target_top + size / 2) + [0.08, 0.02, 0.02]
        scene = make_scene(recipe, lower, upper, colliders=(target,))
        return Episode(self.name, sim_for(recipe, scene, parts, arch), frames, None, len(robot.positions), offset,
                       info={"target": target, "target_point": target_top})

    def distance(self, traj, ep: Episode) -> torch.Tensor:
        target = torch.tensor(ep.info["target_point"], dtype=traj.states[0].dtype)
        return torch.linalg.vector_norm(com(frame_positions(traj, -1), ep, ep.sim.particles.body == 0) - target)

    def metric(self, traj, ep: Episode) -> float:
        return float(torch.exp(-self.distance(traj, ep).detach()))

    def loss(self, traj, ep: Episode) -> torch.Tensor:
        return self.distance(traj, ep)
