"""Hurdling: a 0.01 x 0.03 x 0.12 obstacle 0.07 in front (+x) of the robot; metric: distance
travelled along +x by the centre of mass (appendix). Actuators: 2 groups along x; channel 0 is
the group nearer the obstacle, as the prescribed ramp (0,0) -> (1.0, 0.3) expects."""

from __future__ import annotations

import numpy as np
import torch

from diffusebot_cli.sim.scene import Box
from diffusebot_cli.sim.tasks.base import (
    Episode,
    RobotSpec,
    Task,
    com,
    default_controller,
    frame_positions,
    make_scene,
    order_groups_by,
    robot_particles,
    sim_for,
)


class Hurdling(Task):
    name = "hurdling"

    def build(self, robot: RobotSpec, recipe, arch: str = "auto", frames: int | None = None) -> Episode:
        frames = recipe.sim.frames if frames is None else frames
        st = recipe.setup
        robot = order_groups_by(robot, 0, descending=True)  # first value: the group nearer the obstacle
        offset = self.placement(robot, recipe)
        parts = robot_particles(robot, recipe, offset)
        lo, hi = parts.x.min(0), parts.x.max(0)
        size = np.asarray(st.obstacle_size, float)
        center = np.array([hi[0] + st.obstacle_distance + size[0] / 2, size[1] / 2, (lo[2] + hi[2]) / 2])
        obstacle = Box(tuple(center), tuple(size / 2))
        upper = np.maximum(hi + [0.0, 0.06, 0.01], center + size / 2 + [0.15, 0.0, 0.01])
        lower = np.minimum(lo - [0.05, 0, 0.01], center - size / 2 - [0, 0, 0.01])
        scene = make_scene(recipe, lower, upper, colliders=(obstacle,))
        return Episode(self.name, sim_for(recipe, scene, parts, arch), frames,
                       default_controller(robot, recipe, frames), len(robot.positions), offset,
                       info={"obstacle": obstacle})

    def displacement(self, traj, ep: Episode) -> torch.Tensor:
        mask = ep.sim.particles.body == 0
        return com(frame_positions(traj, -1), ep, mask)[0] - com(frame_positions(traj, 0), ep, mask)[0]

    def metric(self, traj, ep: Episode) -> float:
        return float(self.displacement(traj, ep).detach())

    def loss(self, traj, ep: Episode) -> torch.Tensor:
        return -self.displacement(traj, ep)
