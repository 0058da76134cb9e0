"""Robot and design artifacts for the export tests, built from primitives (no diffusion, no simulation)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

from diffusebot_cli.recipes import load_recipe
from diffusebot_cli.robotize.primitives import primitive_mesh
from diffusebot_cli.robotize.robot import Robot, robot_from_mesh
from diffusebot_cli.runs.design_file import write_design, write_robot
from diffusebot_cli.sim.controllers import prescribed_controller


def robotized(primitive: str, task: str) -> tuple[Robot, object]:
    recipe = load_recipe(task)
    return robot_from_mesh(primitive_mesh(primitive, recipe.setup.workspace), recipe), recipe


def write_robotized(path: Path, primitive: str = "sphere", task: str = "crawling") -> Robot:
    """A robot artifact, as ``diffusebot robotize --primitive P --task T`` writes it."""
    robot, recipe = robotized(primitive, task)
    write_robot(path, robot, recipe)
    return robot


def write_designed(path: Path, primitive: str = "quadruped", task: str = "crawling", score: float = 0.01) -> Robot:
    """A design artifact with the task's prescribed controller stored as ``controller/*``."""
    robot, recipe = robotized(primitive, task)
    n_act = int(robot.actuator.max()) + 1
    write_design(path, robot, prescribed_controller(recipe.setup, n_act, recipe.sim.frames), score, recipe,
                 method="test", seed=0)
    return robot


def write_mesh_robot(path: Path, mesh: trimesh.Trimesh, task: str = "crawling") -> Robot:
    """A robot artifact whose stored surface is ``mesh`` (particles from a sphere)."""
    robot, recipe = robotized("sphere", task)
    robot.mesh = trimesh.Trimesh(np.asarray(mesh.vertices), np.asarray(mesh.faces), process=False)
    write_robot(path, robot, recipe)
    return robot
