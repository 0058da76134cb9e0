"""Robotize benchmark (issue 4 targets): time of one quick-profile robotize, the SAP iteration
count where quality stops improving, the interior mask's effect, and SAP against plain DPSR and
a classical screened Poisson reconstruction (Open3D, from a separate environment).

Inputs are the test set: sphere, box, capsule, torus (trimesh.creation) and the quadruped
primitive, 1,024 points with 1% Gaussian surface noise and 10% of the points scattered inside.

Usage::

    nice .venv/bin/python benchmarks/robotize.py [--seeds 2] [--o3d-python /tmp/o3dvenv/bin/python]

Open3D is never a dependency of the package; make its environment with
``python -m venv /tmp/o3dvenv && /tmp/o3dvenv/bin/pip install open3d-cpu numpy`` (it needs the
system's libusb-1.0). Without ``--o3d-python`` that column is skipped.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
import trimesh

from diffusebot_cli.recipes import load_recipe
from diffusebot_cli.robotize.normals import estimate_normals
from diffusebot_cli.robotize.points import robotize_points
from diffusebot_cli.robotize.primitives import fit_to_workspace, primitive_mesh
from diffusebot_cli.robotize.synthetic import chamfer, noisy_sample

SHAPES = {
    "sphere": lambda: trimesh.creation.icosphere(4, radius=1.0),
    "box": lambda: trimesh.creation.box((1.6, 1.2, 1.0)),
    "capsule": lambda: trimesh.creation.capsule(1.0, 0.5),
    "torus": lambda: trimesh.creation.torus(1.0, 0.4),
    "quadruped": lambda: primitive_mesh("quadruped", [1.0, 1.0, 1.0]),
}

O3D_SCRIPT = """
import sys, time, numpy as np, open3d as o3d
data = np.load(sys.argv[1]); out = {}
for key in [k for k in data.files if k.startswith('p_')]:
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(data[key]))
    pcd.normals = o3d.utility.Vector3dVector(data['n_' + key[2:]])
    t0 = time.perf_counter()
    mesh, _ = o3d.geometry.TriangleMesh.create_from_point_cloud_poisson(pcd, depth=int(sys.argv[3]))
    out['t_' + key[2:]] = time.perf_counter() - t0
    out['v_' + key[2:]] = np.asarray(mesh.vertices); out['f_' + key[2:]] = np.asarray(mesh.triangles)
np.savez(sys.argv[2], **out)
"""


def score(mesh: trimesh.Trimesh, truth: trimesh.Trimesh) -> dict[str, float]:
    """Chamfer / bbox diagonal, |volume error| and topology of a reconstruction (workspace frame)."""
    diag = float(np.linalg.norm(truth.extents))
    watertight = bool(mesh.is_watertight)
    return {
        "chamfer": chamfer(mesh, truth) / diag,
        "vol_err": abs(mesh.volume / truth.volume - 1) if watertight else float("nan"),
        "watertight": watertight,
        "euler_ok": int(mesh.euler_number) == int(truth.euler_number),
    }


# (surface noise as a fraction of the size, fraction of points scattered inside)
INPUT_SETS = {"test": (0.01, 0.1), "hard": (0.02, 0.3)}


def cases(seeds: int, input_set: str):
    """(name, seed, points, ground truth in the workspace frame, centre, scale) of every input."""
    workspace = np.asarray(load_recipe("crawling").setup.workspace)
    noise, inside = INPUT_SETS[input_set]
    for name, make in SHAPES.items():
        truth = make()
        for seed in range(seeds):
            pts = noisy_sample(truth, noise=noise, inside=inside, seed=seed)
            center, scale = fit_to_workspace(pts, workspace)
            ws_truth = truth.copy()
            ws_truth.vertices = (ws_truth.vertices - center) * scale
            yield name, seed, pts, ws_truth, center, scale


def run_sap(seeds: int, iterations: list[int], inside_weight: float, input_set: str) -> list[dict]:
    rows = []
    for it in iterations:
        recipe = load_recipe("crawling", overrides=[f"robotize.sap_iterations={it}", f"robotize.inside_weight={inside_weight}"])
        for name, seed, pts, truth, _, _ in cases(seeds, input_set):
            t0, c0 = time.perf_counter(), time.process_time()
            robot = robotize_points(pts, recipe)
            rows.append(
                {
                    "set": input_set,
                    "method": "dpsr" if it == 0 else f"sap_{it}_w{inside_weight}",
                    "iterations": it,
                    "w": inside_weight,
                    "shape": name,
                    "seed": seed,
                    "time_s": time.perf_counter() - t0,
                    "cpu_s": time.process_time() - c0,
                    **score(robot.mesh, truth),
                }
            )
    return rows


def run_open3d(seeds: int, python: str, depth: int, input_set: str) -> list[dict]:
    """Screened Poisson (Kazhdan & Hoppe 2013) from Open3D on the same points and our normals."""
    recipe = load_recipe("crawling")
    inputs, truths = {}, {}
    for name, seed, pts, truth, center, scale in cases(seeds, input_set):
        local = (pts - center) * scale
        inputs[f"p_{name}_{seed}"] = local
        inputs[f"n_{name}_{seed}"] = estimate_normals(local, recipe.robotize.normal_neighbours)
        truths[f"{name}_{seed}"] = (name, seed, truth)
    with tempfile.TemporaryDirectory() as tmp:
        np.savez(Path(tmp) / "in.npz", **inputs)
        subprocess.run([python, "-c", O3D_SCRIPT, str(Path(tmp) / "in.npz"), str(Path(tmp) / "out.npz"), str(depth)], check=True)
        out = np.load(Path(tmp) / "out.npz")
        rows = []
        for key, (name, seed, truth) in truths.items():
            mesh = trimesh.Trimesh(out[f"v_{key}"], out[f"f_{key}"])
            rows.append(
                {
                    "set": input_set,
                    "method": f"open3d_poisson_depth{depth}",
                    "shape": name,
                    "seed": seed,
                    "time_s": float(out[f"t_{key}"]),
                    "cpu_s": float("nan"),
                    **score(mesh, truth),
                }
            )
    return rows


def time_quick(repeats: int) -> dict[str, float]:
    """Wall time of robotize_points on one 1,024-point quadruped sample at the quick profile."""
    recipe = load_recipe("crawling")
    pts = noisy_sample(SHAPES["quadruped"](), seed=0)
    robotize_points(pts, recipe)  # warm caches (imports, FFT plans)
    times, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        robot = robotize_points(pts, recipe)
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return {
        "median_s": float(np.median(times)),
        "min_s": float(np.min(times)),
        "cpu_median_s": float(np.median(cpu)),
        "load_average": os.getloadavg()[0],
        "particles": len(robot.positions),
        "sap_iterations": recipe.robotize.sap_iterations,
        "grid": recipe.robotize.grid_resolution,
    }


def summarise(rows: list[dict], key: str) -> list[str]:
    lines = [
        f"| {key} | Chamfer / diag (mean) | worst shape | volume error (mean) | topology right | watertight | wall s | CPU s |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for value in dict.fromkeys(r[key] for r in rows):
        sel = [r for r in rows if r[key] == value]
        worst = max(sel, key=lambda r: r["chamfer"])
        vol = [r["vol_err"] for r in sel if r["watertight"]]
        lines.append(
            f"| {value} | {np.mean([r['chamfer'] for r in sel]):.4f} | {worst['shape']} {worst['chamfer']:.4f} | "
            f"{np.mean(vol) if vol else float('nan'):.3f} | {sum(r['euler_ok'] for r in sel)}/{len(sel)} | "
            f"{sum(r['watertight'] for r in sel)}/{len(sel)} | {np.mean([r['time_s'] for r in sel]):.2f} | "
            f"{np.mean([r['cpu_s'] for r in sel]):.2f} |"
        )
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--iterations", default="0,5,10,20,40,80")
    parser.add_argument("--o3d-python", default=None)
    parser.add_argument("--o3d-depth", type=int, default=6, help="octree depth (6: a 64^3 grid, as quick)")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--json", default=None, help="also write all rows here")
    args = parser.parse_args()
    torch.set_num_threads(1)
    iterations = [int(x) for x in args.iterations.split(",")]

    timing = time_quick(args.repeats)
    chosen = load_recipe("crawling").robotize.sap_iterations
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, torch threads 1, Python {platform.python_version()}")
    print(
        f"quick robotize of one 1,024-point quadruped sample: median {timing['median_s']:.2f} s "
        f"(min {timing['min_s']:.2f} s, CPU time {timing['cpu_median_s']:.2f} s, load average "
        f"{timing['load_average']:.1f}, {timing['particles']} particles, grid {timing['grid']}, "
        f"{timing['sap_iterations']} SAP iterations)\n"
    )
    rows: dict = {"timing": timing}
    for input_set in INPUT_SETS:
        noise, inside = INPUT_SETS[input_set]
        its = iterations if input_set == "test" else [0, chosen, 2 * chosen]
        sap = run_sap(args.seeds, its, 0.1, input_set)
        no_mask = run_sap(args.seeds, [chosen], 1.0, input_set)
        o3d = run_open3d(args.seeds, args.o3d_python, args.o3d_depth, input_set) if args.o3d_python else []
        print(f"input set '{input_set}': {noise:.0%} surface noise, {inside:.0%} of the points inside")
        print("SAP iterations (w = 0.1; 0 is plain DPSR of the PCA-oriented points):")
        print("\n".join(summarise(sap, "iterations")) + "\n")
        print(f"methods (SAP at {chosen} iterations with and without the interior mask, plain DPSR, Open3D):")
        same = [r for r in sap if r["iterations"] in (0, chosen)]
        print("\n".join(summarise(same + no_mask + o3d, "method")) + "\n")
        rows[input_set] = sap + no_mask + o3d
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
