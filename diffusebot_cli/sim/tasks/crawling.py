"""Crawling: start at rest on the ground, actuate, travel; metric |x_H - x_0| of the robot's
centre of mass (appendix). Actuators: 4 k-means groups over x-z, fibres along gravity, sines."""

from __future__ import annotations

import torch

from diffusebot_cli.sim.tasks.base import (
    Episode,
    RobotSpec,
    Task,
    com,
    default_controller,
    frame_positions,
    make_scene,
    robot_particles,
    sim_for,
)

TRAVEL = 0.15  # grid room on each side of the start for the robot to crawl into


class Crawling(Task):
    name = "crawling"

    def build(self, robot: RobotSpec, recipe, arch: str = "auto", frames: int | None = None) -> Episode:
        frames = recipe.sim.frames if frames is None else frames
        offset = self.placement(robot, recipe)
        parts = robot_particles(robot, recipe, offset)
        lo, hi = parts.x.min(0), parts.x.max(0)
        scene = make_scene(recipe, lo - [TRAVEL, 0, 0.01], hi + [TRAVEL, 0.03, 0.01])
        return Episode(self.name, sim_for(recipe, scene, parts, arch), frames,
                       default_controller(robot, recipe, frames), len(robot.positions), offset)

    def displacement(self, traj, ep: Episode) -> torch.Tensor:
        mask = ep.sim.particles.body == 0
        return com(frame_positions(traj, -1), ep, mask)[0] - com(frame_positions(traj, 0), ep, mask)[0]

    def metric(self, traj, ep: Episode) -> float:
        return float(abs(self.displacement(traj, ep).detach()))

    def loss(self, traj, ep: Episode) -> torch.Tensor:
        return -self.displacement(traj, ep).abs()
