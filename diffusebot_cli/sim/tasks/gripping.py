"""Gripping: a 0.03 cube rests on the ground between the two fingers of a parallel gripper;
metric: the cube's vertical lift y_H - y_0 (appendix; signed, so a pushed-down cube scores below
zero), read at H = ``setup.lift_frame``: 50, where the closing ramp ends and the fingers hold the
cube. The prescribed second ramp opens them and the cube falls back within 5 frames, so the last
frame reads where a dropped cube rests (docs/simulator.md, "Gripping").

The designed robot is one finger; the other is its mirror copy through the cube's centre plane
(x = 0). Both hang from a glued base slab (their top layer of particles is glued to it). The
appendix's finger workspace 0.06 x 0.08 x 0.12 has its base "glued to the upper boundary in z",
so its 0.12 side is the vertical one: in this frame (y up) the workspace is 0.06 (x, towards the
cube) x 0.12 (y) x 0.08 (z). "0.08 underneath the robot" cannot hold for every sample once the
sample's own proportions fix the finger's height (uniform scaling), so the finger is placed by
its reach instead: its lowest particle ``fingertip_height`` above the ground, and its inner side,
where it faces the cube, ``finger_gap`` from the cube's face. Every finger then reaches the cube
(docs/simulator.md, "Gripping"). Each finger's 2 k-means groups along x become channel 0 (outer)
and channel 1 (inner), shared by both fingers, matching the prescription's (outer, inner) pairs."""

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
    solid_bounds,
    spacing_of,
)


def finger_offset(robot: RobotSpec, setup, spacing: float) -> np.ndarray:
    """Workspace -> scene translation of the left finger: tip ``fingertip_height`` above the
    ground, inner side ``finger_gap`` left of the cube (centred at x = 0, resting on the ground),
    and the whole finger left of the mirror plane x = 0 by at least half the gap."""
    size = np.asarray(setup.object_size, float)
    positions = robot.positions
    lo, hi = solid_bounds(robot, spacing)
    dy = setup.fingertip_height + 0.5 * spacing - lo[1]
    cube_top = size[1] + 0.5 * spacing
    facing = positions[:, 1] + dy <= cube_top + setup.finger_gap  # the part beside the cube
    inner = positions[facing, 0].max()
    dx = min(-size[0] / 2 - setup.finger_gap - inner, -setup.finger_gap / 2 - hi[0] + 0.5 * spacing)
    return np.array([dx, dy, -(lo[2] + hi[2]) / 2])


class Gripping(Task):
    name = "gripping"

    def placement(self, robot: RobotSpec, recipe) -> np.ndarray:
        return finger_offset(robot, recipe.setup, spacing_of(recipe))

    def build(self, robot: RobotSpec, recipe, arch: str = "auto", frames: int | None = None) -> Episode:
        frames = recipe.sim.frames if frames is None else frames
        st = recipe.setup
        h = spacing_of(recipe)
        size = np.asarray(st.object_size, float)
        cube_c = np.array([0.0, size[1] / 2 + 0.5 * h, 0.0])
        # left finger: its outer group has the smaller x, so order ascending -> 0 outer, 1 inner
        robot = order_groups_by(robot, 0, descending=False)
        offset = self.placement(robot, recipe)
        left = robot_particles(robot, recipe, offset)
        top = left.x[:, 1].max()
        left.glued = left.x[:, 1] > top - 1.5 * h  # the topmost layer of the finger is clamped to the base
        parts = [left]
        mirror_x = None
        if st.mirror_finger:
            mirror_x = float(cube_c[0])
            right = robot_particles(robot, recipe, offset)
            right.x = right.x.copy()
            right.x[:, 0] = 2 * mirror_x - right.x[:, 0]
            right.fibre = right.fibre * np.array([-1.0, 1.0, 1.0])
            right.glued = left.glued.copy()
            parts.append(right)
        fingers = Particles.concat(parts)
        flo, fhi = fingers.x.min(0), fingers.x.max(0)
        if st.glued_base:
            base_c = np.array([(flo[0] + fhi[0]) / 2, top + 1.5 * h, (flo[2] + fhi[2]) / 2])
            base_size = np.array([fhi[0] - flo[0], 2 * h, fhi[2] - flo[2]])
            parts.append(cube_particles(base_c, base_size, recipe, body=0, glued=True))
        cube = cube_particles(cube_c, size, recipe, body=1)
        allp = Particles.concat(parts + [cube])
        plo, phi = allp.x.min(0), allp.x.max(0)
        scene = make_scene(recipe, plo - [0.02, 0, 0.02], phi + [0.02, 0.02, 0.02])
        lift_frame = frames if st.lift_frame == -1 else min(st.lift_frame, frames)
        return Episode(self.name, sim_for(recipe, scene, allp, arch), frames,
                       default_controller(robot, recipe, frames), len(robot.positions), offset,
                       info={"lift_frame": lift_frame}, mirror_x=mirror_x)

    def lift(self, traj, ep: Episode) -> torch.Tensor:
        mask = ep.sim.particles.body == 1
        held = frame_positions(traj, ep.info["lift_frame"])
        return com(held, ep, mask)[1] - com(frame_positions(traj, 0), ep, mask)[1]

    def metric(self, traj, ep: Episode) -> float:
        return float(self.lift(traj, ep).detach())

    def loss(self, traj, ep: Episode) -> torch.Tensor:
        return -self.lift(traj, ep)
