"""What ``diffusebot robotize`` does, callable without the CLI: inputs -> robot artifacts."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from diffusebot_cli import console
from diffusebot_cli.artifacts import all_or_none, read_artifact, read_ply
from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.recipes import Recipe
from diffusebot_cli.robotize.points import robotize_points
from diffusebot_cli.robotize.primitives import load_mesh, primitive_mesh
from diffusebot_cli.robotize.robot import Robot, robot_from_mesh
from diffusebot_cli.runs.design_file import write_robot
from diffusebot_cli.runs.picture import save_robot_png


def load_clouds(source: Path, index: int | None) -> list[tuple[str, np.ndarray]]:
    """The point clouds of a ``samples.h5`` (all, or sample ``index``) or of a ``.ply``.

    Returns
    -------
    (label for messages, (P, 3) points) pairs.
    """
    if source.suffix.lower() == ".ply":
        if index not in (None, 0):
            raise DiffusebotError(f"`index` {index}: {source} holds a single point cloud")
        return [(str(source), read_ply(source)["points"])]
    points = read_artifact(source, "samples").data["points"]
    if index is None:
        return [(f"{source} sample {i}", points[i]) for i in range(len(points))]
    if not 0 <= index < len(points):
        raise DiffusebotError(f"`index` {index}: {source} has samples 0..{len(points) - 1}")
    return [(f"{source} sample {index}", points[index])]


def _numbered(path: Path, i: int, many: bool) -> Path:
    return path.with_name(f"{path.stem}_{i}{path.suffix}") if many else path


def robotize_to_files(
    recipe: Recipe,
    output: Path,
    *,
    source: Path | None = None,
    index: int | None = None,
    mesh: Path | None = None,
    primitive: str | None = None,
    png: Path | None = None,
    seed: int | None = None,
) -> list[tuple[Path, Robot]]:
    """Build robots from exactly one input and write them (and optional pictures).

    Every robot is built before anything is written, so a bad sample leaves no files behind.

    Parameters
    ----------
    recipe : the task's resolved recipe.
    output : the robot artifact path; with several samples, ``robot_<i>.h5`` beside it.
    source : ``samples.h5`` or a ``.ply`` point cloud, robotized through DPSR and Shape-As-Points.
    index : robotize only this sample of ``source``.
    mesh : a watertight STL/OBJ/PLY mesh, centred and scaled into the workspace.
    primitive : ``box``, ``sphere`` or ``quadruped``, sized to the workspace.
    png : optional picture of each robot coloured by actuator.

    Returns
    -------
    (path written, robot) pairs.
    """
    given = [x is not None for x in (source, mesh, primitive)]
    if sum(given) != 1:
        raise DiffusebotError("robotize: give exactly one of SOURCE (samples.h5 or .ply), `mesh` FILE or `primitive` NAME")
    robots: list[Robot] = []
    parents: tuple = ()
    if source is not None:
        clouds = load_clouds(source, index)
        parents = (source,)
        total = len(clouds) * recipe.robotize.sap_iterations
        with console.progress("robotizing", total) as bar:
            for label, points in clouds:
                robots.append(robotize_points(points, recipe, where=label, progress=bar.advance))
    elif mesh is not None:
        robots.append(robot_from_mesh(load_mesh(str(mesh)), recipe, where=str(mesh)))
        parents = (mesh,)
    else:
        robots.append(
            robot_from_mesh(primitive_mesh(primitive, recipe.setup.workspace), recipe, where=f"`primitive` {primitive}")
        )
    many = len(robots) > 1
    written = []
    with all_or_none() as stage:  # every robot and picture, or none when one fails
        for i, robot in enumerate(robots):
            path = _numbered(output, i, many)
            write_robot(stage(path), robot, recipe, parents=parents, seed=seed)
            if png is not None:
                title = f"{recipe.task}: {len(robot.positions)} particles"
                save_robot_png(stage(_numbered(png, i, many)), robot.positions, robot.actuator, title=title)
            written.append((path, robot))
    return written
