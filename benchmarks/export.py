"""Timings of `diffusebot export` stages (docs/BENCHMARKS.md, section Export).

Run: ``.venv/bin/python benchmarks/export.py [--lattice-sizes 20,30,40]``. Prints a Markdown table.
Robots are robotized primitives of the quick recipes; the lattice uses the paper's parameters
(2.5 mm spacing, 0.4 mm beams) with a 1 mm shell, on spheres of the given diameters.
"""

from __future__ import annotations

import argparse
import platform
import tempfile
import time
from pathlib import Path

import trimesh

from diffusebot_cli.export.lattice import voronoi_lattice
from diffusebot_cli.recipes import load_recipe
from diffusebot_cli.robotize.primitives import primitive_mesh
from diffusebot_cli.robotize.robot import robot_from_mesh
from diffusebot_cli.runs.design_file import write_robot
from diffusebot_cli.runs.export import ExportOptions, export_design


def _export_rows(folder: Path) -> list[str]:
    rows = []
    for task, primitive in (("crawling", "sphere"), ("crawling", "quadruped"), ("gripping", "box")):
        recipe = load_recipe(task)
        robot = robot_from_mesh(primitive_mesh(primitive, recipe.setup.workspace), recipe)
        src = write_robot(folder / f"{task}_{primitive}.h5", robot, recipe)
        for label, opts in (
            ("mesh", ExportOptions(meshes=[folder / "a.stl"])),
            ("mesh + regions + controller", ExportOptions(meshes=[folder / "b.stl"], actuators=folder / "r",
                                                          controller=folder / "c.csv")),
        ):
            start, cpu = time.perf_counter(), time.process_time()
            export_design(src, opts)
            rows.append(f"| {task} {primitive} ({len(robot.positions)} particles), 80 mm | {label} | "
                        f"{time.perf_counter() - start:.2f} s | {time.process_time() - cpu:.2f} s |")
    return rows


def _lattice_rows(sizes: list[float]) -> list[str]:
    rows = []
    for size in sizes:
        sphere = trimesh.creation.icosphere(subdivisions=4, radius=size / 2)
        start, cpu = time.perf_counter(), time.process_time()
        lat = voronoi_lattice(sphere, 2.5, 0.4, 1.0)
        rows.append(f"| sphere {size:g} mm | lattice 2.5 / 0.4 / 1.0 mm: {lat.beams} beams, "
                    f"{len(lat.mesh.faces)} triangles, relative density {lat.relative_density:.3f} | "
                    f"{time.perf_counter() - start:.1f} s | {time.process_time() - cpu:.1f} s |")
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--lattice-sizes", default="20,30,40", help="sphere diameters in mm, comma-separated")
    args = parser.parse_args()
    print(f"machine: {platform.processor() or platform.machine()}, python {platform.python_version()}\n")
    print("| input | what | wall time | CPU time (all threads) |\n|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for row in _export_rows(Path(tmp)):
            print(row, flush=True)
    for row in _lattice_rows([float(s) for s in args.lattice_sizes.split(",") if s]):
        print(row, flush=True)


if __name__ == "__main__":
    main()
