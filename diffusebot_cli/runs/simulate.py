"""``diffusebot simulate``'s files: the rollout artifact, its video and its last frame, and the
video of a design (simulated with its stored recipe and controller)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
from PIL import Image

from diffusebot_cli.artifacts import all_or_none, read_artifact, write_artifact
from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.recipes import Recipe, recipe_to_dict
from diffusebot_cli.sim.render import RolloutRenderer
from diffusebot_cli.sim.simulate import SimResult, frames_and_actuation, simulate_artifact, simulate_file


def write_rollout(path: str | Path, res: SimResult, recipe: Recipe, parents: tuple = (), seed: int | None = None) -> Path:
    """Write the rollout artifact: per-frame positions and actuation, body ids, score."""
    pos, act = frames_and_actuation(res)
    attrs = {
        "task": recipe.task,
        "metric": res.metric,
        "loss": res.loss,
        "failed": bool(res.failed),
        "failure": res.trajectory.failure,
        "frame_dt": res.episode.sim.scene.frame_dt,
        "n_robot": res.episode.n_robot,
        "glued": np.flatnonzero(res.episode.sim.particles.glued).astype(np.int64),
    }
    data = {"positions": pos, "actuation": act, "body": res.episode.sim.particles.body.astype(np.int32)}
    return write_artifact(path, "rollout", data, config=recipe_to_dict(recipe), seed=seed, parents=parents, attrs=attrs)


def renderer_for(res: SimResult, size: tuple[int, int] = (640, 400)):
    """A ``RolloutRenderer`` for a simulation result."""
    pos, act = frames_and_actuation(res)
    p = res.episode.sim.particles
    return RolloutRenderer(pos, p.body, p.actuator, p.glued, act, res.episode.sim.scene.colliders,
                           res.episode.sim.scene.spacing, res.episode.sim.scene.frame_dt,
                           title=res.episode.task, size=size)


def render_design_video(design: str | Path, video: str | Path, arch: str | None = None, frames: int | None = None) -> Path:
    """Simulate a design (or robot) artifact with its stored recipe and controller and write a video
    (``frames`` defaults to the recipe's)."""
    return write_video(video, renderer_for(simulate_artifact(design, arch=arch, frames=frames)).frames())


def write_png(path: str | Path, image: np.ndarray) -> Path:
    path = Path(path)
    Image.fromarray(image).save(path)
    return path


def write_video(path: str | Path, frames: Iterator[np.ndarray], fps: int = 30) -> Path:
    """Write frames as ``.mp4`` (H.264 through imageio-ffmpeg) or ``.gif`` (Pillow)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise DiffusebotError(f"`video` {path}: expected a .mp4 or .gif file name")
    tmp = path.with_name(path.name + ".part" + suffix)
    try:
        if suffix == ".gif":
            images = [Image.fromarray(f).quantize(colors=128) for f in frames]
            images[0].save(tmp, save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0)
        else:
            import imageio.v2 as imageio

            with imageio.get_writer(tmp, format="FFMPEG", fps=fps, codec="libx264", quality=7,
                                    pixelformat="yuv420p", macro_block_size=16, ffmpeg_log_level="error") as writer:
                for f in frames:
                    writer.append_data(f)
        tmp.replace(path)
    finally:  # interrupted or failed: no half-written video left behind
        tmp.unlink(missing_ok=True)
    return path


def task_of(robot: str | Path) -> str:
    """The task a robot or design artifact was made for (its ``task`` attribute)."""
    task = str(read_artifact(robot, ("robot", "design")).attrs.get("task", ""))
    if not task:
        raise DiffusebotError(f"{robot}: no task attribute; pass `task`")
    return task


def simulate_to_files(
    robot: Path,
    recipe: Recipe,
    output: Path,
    *,
    controller: Path | None = None,
    frames: int | None = None,
    arch: str | None = None,
    video: Path | None = None,
    png: Path | None = None,
    seed: int = 0,
    on_frame=None,
) -> SimResult:
    """Simulate ``robot`` (a robot or design artifact) and write the rollout artifact, with a video
    and the last frame as a PNG when asked: all of them or, on an error, none."""
    res = simulate_file(robot, recipe, controller, frames=frames, arch=arch, on_frame=on_frame)
    parents = [robot] + ([controller] if controller else [])
    with all_or_none() as stage:
        write_rollout(stage(output), res, recipe, parents=parents, seed=seed)
        if video is not None or png is not None:
            renderer = renderer_for(res)
            if video is not None:
                write_video(stage(video), renderer.frames())
            if png is not None:
                write_png(stage(png), renderer.frame(len(renderer.positions) - 1))
    return res
