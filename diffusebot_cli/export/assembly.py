"""The gripper assembly: the designed finger, its mirror copy and the base, placed as simulated.

Paper appendix: the design is one finger, "the other is its mirror copy", and the base is glued
to the upper boundary; the physical gripper added "a rigid base ... above the gripper itself".
The placement follows the gripping scene (``diffusebot_cli/sim/tasks/gripping.py``): the finger
ends one particle spacing h short of the cube's side, the mirror plane is the cube's centre plane
``x = max_x(finger) + object_size_x / 2 + h``, and the base is a slab two spacings thick (the
simulator's glued base layer) resting on the finger's top surface, spanning both fingers in x and z.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.recipes import Recipe


@dataclass
class Assembly:
    """The two extra parts in workspace units (same frame as the designed finger)."""

    mirror: trimesh.Trimesh
    base: trimesh.Trimesh
    mirror_plane_x: float


def gripper_assembly(finger: trimesh.Trimesh, positions: np.ndarray, recipe: Recipe) -> Assembly:
    """The mirrored finger and the base of the gripping task.

    Parameters
    ----------
    finger : the designed finger's printable surface (workspace units).
    positions : its solid particles (workspace units), which fix the placement as the simulator does.
    recipe : the gripping recipe (object size, particle spacing).
    """
    if recipe.task != "gripping":
        raise DiffusebotError(f"`assembly`: only the gripping task has an assembly (this design is for '{recipe.task}')")
    h = recipe.sim.dx / recipe.sim.particles_per_cell
    lo, hi = positions.min(axis=0), positions.max(axis=0)
    plane = float(hi[0] + recipe.setup.object_size[0] / 2 + h)
    reflect = np.eye(4)
    reflect[0, 0], reflect[0, 3] = -1.0, 2 * plane  # x -> 2 * plane - x; trimesh re-winds a reflection
    mirror = finger.copy()
    mirror.apply_transform(reflect)
    x0, x1 = min(finger.bounds[0, 0], lo[0]), 2 * plane - min(finger.bounds[0, 0], lo[0])
    z0, z1 = min(finger.bounds[0, 2], lo[2] - h / 2), max(finger.bounds[1, 2], hi[2] + h / 2)
    y0 = float(finger.bounds[1, 1])  # on the finger's top, so the two can be glued
    extents = np.array([x1 - x0, 2 * h, z1 - z0])
    centre = np.array([(x0 + x1) / 2, y0 + h, (z0 + z1) / 2])
    base = trimesh.creation.box(extents=extents, transform=trimesh.transformations.translation_matrix(centre))
    return Assembly(mirror=mirror, base=base, mirror_plane_x=plane)
