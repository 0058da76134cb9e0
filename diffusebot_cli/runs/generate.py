"""``diffusebot generate``'s files: the samples artifact, one PLY per sample, a PNG sheet."""

from __future__ import annotations

from pathlib import Path

from diffusebot_cli.artifacts import all_or_none, write_artifact, write_ply
from diffusebot_cli.prior.generate import Generated
from diffusebot_cli.runs.sheet import save_sheet


def write_generated(g: Generated, output: Path, *, seed: int, ply_dir: Path | None = None,
                    png: Path | None = None) -> Path:
    """Write the samples artifact and, if asked, one PLY per sample and a PNG sheet: all of them or,
    when one fails, none."""
    config = {k: v for k, v in g.attrs.items()}
    with all_or_none() as stage:
        write_artifact(stage(output), "samples", {"points": g.points, "embedding": g.embedding},
                       config=config, seed=seed, parents=g.parents, attrs=g.attrs)
        if ply_dir is not None:
            for i, p in enumerate(g.points):
                write_ply(stage(Path(ply_dir) / f"sample_{i:03d}.ply"), p)
        if png is not None:
            label = g.attrs["prompt"] or g.attrs["task"] or "embedding"
            save_sheet(stage(png), g.points, [f"{label} #{i}" for i in range(len(g.points))])
    return Path(output)
