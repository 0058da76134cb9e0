"""Gripping: a 0.03 cube rests on the ground below a two-finger gripper; metric: the cube's
vertical lift y_H - y_0 (appendix; signed, so a dropped or pushed-down cube scores below zero).

The designed robot is one finger (0.06 x 0.08 x 0.12 workspace) placed left of the cube; the other
finger is its mirror copy through the cube's centre plane. Both hang from a glued base slab (and
their top layer of particles is glued to it). "0.08 underneath the robot" is read as: the glued
top of the fingers is 0.08 above the cube's centre. Each finger's 2 k-means groups along x become
channel 0 (outer) and channel 1 (inner), shared by both fingers, matching the prescription's
(outer, inner) actuation pairs."""

from __future__ import annotations

import numpy as np
import torch

from diffusebot_cli.sim.mpm import Particles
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


class Gripping(Task):
    name = "gripping"

    def build(self, robot: RobotSpec, recipe, arch: str = "auto", frames: int | None = None) -> Episode:
        frames = recipe.sim.frames if frames is None else frames
        st = recipe.setup
        h = spacing_of(recipe)
        size = np.asarray(st.object_size, float)
        cube_c = np.array([0.0, size[1] / 2 + 0.5 * h, 0.0])
        # left finger: its outer group has the smaller x, so order ascending -> 0 outer, 1 inner
        robot = order_groups_by(robot, 0, descending=False)
        p = robot.positions
        lo, hi = p.min(0), p.max(0)
        top = cube_c[1] + st.object_below
        gap = h
        offset = np.array([cube_c[0] - size[0] / 2 - gap - hi[0], top - hi[1], cube_c[2] - (lo[2] + hi[2]) / 2])
        left = robot_particles(robot, recipe, offset)
        # the topmost layer of the finger is clamped to the base
        left.glued = left.x[:, 1] > top - 1.5 * h
        parts = [left]
        if st.mirror_finger:
            right = robot_particles(robot, recipe, offset)
            right.x = right.x.copy()
            right.x[:, 0] = 2 * cube_c[0] - right.x[:, 0]
            right.fibre = right.fibre * np.array([-1.0, 1.0, 1.0])
            right.glued = left.glued.copy()
            parts.append(right)
        fingers = Particles.concat(parts)
        flo, fhi = fingers.x.min(0), fingers.x.max(0)
        if st.glued_base:
            base_c = np.array([(flo[0] + fhi[0]) / 2, top + 1.5 * h, (flo[2] + fhi[2]) / 2])
            base_size = np.array([fhi[0] - flo[0], 2 * h, fhi[2] - flo[2]])
            base = cube_particles(base_c, base_size, recipe, body=0, glued=True)
            parts.append(base)
        cube = cube_particles(cube_c, size, recipe, body=1)
        allp = Particles.concat(parts + [cube])
        plo, phi = allp.x.min(0), allp.x.max(0)
        scene = make_scene(recipe, plo - [0.02, 0, 0.02], phi + [0.02, 0.02, 0.02])
        return Episode(self.name, sim_for(recipe, scene, allp, arch), frames,
                       default_controller(robot, recipe, frames), len(p), offset)

    def lift(self, traj, ep: Episode) -> torch.Tensor:
        mask = ep.sim.particles.body == 1
        return com(frame_positions(traj, -1), mask)[1] - com(frame_positions(traj, 0), mask)[1]

    def metric(self, traj, ep: Episode) -> float:
        return float(self.lift(traj, ep).detach())

    def loss(self, traj, ep: Episode) -> torch.Tensor:
        return -self.lift(traj, ep)
