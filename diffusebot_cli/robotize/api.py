"""What ``diffusebot robotize`` does, callable without the CLI: inputs -> robot artifacts."""

from __future__ import annotations

from pathlib import Path

from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.recipes import Recipe
from diffusebot_cli.robotize.picture import save_robot_png
from diffusebot_cli.robotize.primitives import load_mesh, primitive_mesh
from diffusebot_cli.robotize.robot import Robot, robot_from_mesh, write_robot


def robotize_to_files(
    recipe: Recipe,
    output: Path,
    *,
    mesh: Path | None = None,
    primitive: str | None = None,
    png: Path | None = None,
    seed: int | None = None,
) -> list[tuple[Path, Robot]]:
    """Build robots from exactly one input and write them (and optional pictures).

    Parameters
    ----------
    recipe : the task's resolved recipe.
    output : the robot artifact path.
    mesh : a watertight STL/OBJ/PLY mesh, centred and scaled into the workspace.
    primitive : ``box``, ``sphere`` or ``quadruped``, sized to the workspace.
    png : optional picture of the robot coloured by actuator.

    Returns
    -------
    (path written, robot) pairs.
    """
    if (mesh is None) == (primitive is None):
        raise DiffusebotError("robotize: give exactly one of --mesh FILE or --primitive NAME")
    if mesh is not None:
        robot = robot_from_mesh(load_mesh(str(mesh)), recipe, where=str(mesh))
        parents: tuple = (mesh,)
    else:
        robot = robot_from_mesh(primitive_mesh(primitive, recipe.setup.workspace), recipe, where=f"--primitive {primitive}")
        parents = ()
    path = write_robot(output, robot, recipe, parents=parents, seed=seed)
    if png is not None:
        save_robot_png(png, robot.positions, robot.actuator, title=f"{recipe.task}: {len(robot.positions)} particles")
    return [(path, robot)]
