"""Robotizing: shapes -> simulatable soft robots (paper Sec. 2.3).

Meshes and primitives go straight to :func:`robot_from_mesh`; point clouds (diffusion samples)
go through normals, DPSR and Shape-As-Points first (:func:`robotize_points`), and
:func:`solid_from_sample` carries d loss / d solid particle back to d loss / d x0_hat.
"""

from diffusebot_cli.robotize.gradmap import GaussianKernelMap, solid_from_sample
from diffusebot_cli.robotize.points import robotize_points
from diffusebot_cli.robotize.primitives import PRIMITIVES, load_mesh, primitive_mesh
from diffusebot_cli.robotize.robot import Robot, build_robot, robot_from_mesh

__all__ = [
    "PRIMITIVES",
    "GaussianKernelMap",
    "Robot",
    "build_robot",
    "load_mesh",
    "primitive_mesh",
    "robot_from_mesh",
    "robotize_points",
    "solid_from_sample",
]
