"""Moving a box: a 0.03 cube rests on the robot's right end (half a body length right of the
robot's centre); the robot should move it. Metric as the appendix writes it: the box's x distance
from its start, |x_H - x_0| of its centre of mass (every value in the paper's Table 2 is positive,
so the absolute value is what was reported). Actuators: 2 groups along y (channel 0 the lower one,
as the prescribed ramp (0, 0) -> (1, 0) expects), fibres along x."""

from __future__ import annotations

import numpy as np
import torch

from diffusebot_cli.sim.scene import Particles
from diffusebot_cli.sim.tasks.base import (
    Episode,
    RobotSpec,
    Task,
    com,
    cube_particles,
    default_controller,
    frame_positions,
    make_scene,
    order_groups_by,
    robot_particles,
    sim_for,
    spacing_of,
)


class MovingBox(Task):
    name = "moving_box"

    def build(self, robot: RobotSpec, recipe, arch: str = "auto", frames: int | None = None) -> Episode:
        frames = recipe.sim.frames if frames is None else frames
        st = recipe.setup
        robot = order_groups_by(robot, 1, descending=False)  # channel 0: the lower group
        offset = self.placement(robot, recipe)
        body = robot_particles(robot, recipe, offset)
        lo, hi = body.x.min(0), body.x.max(0)
        size = np.asarray(st.object_size, float)
        bx = (lo[0] + hi[0]) / 2 + st.object_offset_body_lengths * (hi[0] - lo[0])
        under = np.abs(body.x[:, 0] - bx) <= size[0] / 2
        top = body.x[under, 1].max() if under.any() else lo[1]
        h = spacing_of(recipe)
        center = np.array([bx, top + h + size[1] / 2, (lo[2] + hi[2]) / 2])
        box = cube_particles(center, size, recipe, body=1)
        parts = Particles.concat([body, box])
        plo, phi = parts.x.min(0), parts.x.max(0)
        scene = make_scene(recipe, plo - [0.12, 0, 0.01], phi + [0.06, 0.03, 0.01])
        return Episode(self.name, sim_for(recipe, scene, parts, arch), frames,
                       default_controller(robot, recipe, frames), len(robot.positions), offset)

    def displacement(self, traj, ep: Episode) -> torch.Tensor:
        mask = ep.sim.particles.body == 1
        return com(frame_positions(traj, -1), ep, mask)[0] - com(frame_positions(traj, 0), ep, mask)[0]

    def metric(self, traj, ep: Episode) -> float:
        return float(self.displacement(traj, ep).detach().abs())

    def loss(self, traj, ep: Episode) -> torch.Tensor:
        return -self.displacement(traj, ep).abs()
