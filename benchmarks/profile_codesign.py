"""Where one co-design sample's CPU time goes (the performance issue's "profile one co-design step").

Usage: python benchmarks/profile_codesign.py [--task crawling] [--profile quick] [--seed 0] [--top 25]
       [--time-only] [--set key=value ...]
Runs ``codesign_for_task`` for one sample in this process (no workers) under cProfile and prints
the functions with the largest cumulative time, and the number of Taichi kernel launches. cProfile
inflates the cost of every Python call, the kernel launches' Python side most of all: read the
shares, not the absolute times. ``--time-only`` runs without the profiler and prints one JSON line:
wall and CPU seconds of the sample, its score and its simulations, and a fingerprint of the
design (sum of the robot's particle positions) to check that two builds give the same robot.
``--set`` overrides the recipe (e.g. ``prior.precision=fp32``), as the CLI's ``--set`` does.
"""

import argparse
import cProfile
import json
import pstats
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from diffusebot_cli.prior.generate import task_embedding_path
from diffusebot_cli.recipes import load_recipe
from diffusebot_cli.runs.codesign import codesign_for_task


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--task", default="crawling")
    parser.add_argument("--profile", default="quick")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--top", type=int, default=25)
    parser.add_argument("--time-only", action="store_true", help="no profiler: one JSON line of times and results")
    parser.add_argument("--set", dest="sets", action="append", default=[], help="a recipe override, key=value")
    args = parser.parse_args()
    torch.set_num_threads(1)
    recipe = load_recipe(args.task, args.profile, args.sets)
    cond = np.load(task_embedding_path(args.task))
    if args.time_only:
        with tempfile.TemporaryDirectory() as tmp:
            t0, c0 = time.perf_counter(), time.process_time()
            best, _ = codesign_for_task(recipe, Path(tmp) / "design.h5", cond=cond, n=1, seed=args.seed, workers=0)
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        fingerprint = None if best.robot is None else float(np.asarray(best.robot.positions, np.float64).sum())
        print(json.dumps(dict(task=args.task, profile=args.profile, sets=args.sets, seed=args.seed, wall_s=round(wall, 2),
                              cpu_s=round(cpu, 2), score=best.score, simulations=best.simulations,
                              positions_sum=fingerprint)))
        return
    profiler = cProfile.Profile()
    with tempfile.TemporaryDirectory() as tmp:
        profiler.enable()
        codesign_for_task(recipe, Path(tmp) / "design.h5", cond=cond, n=1, seed=args.seed, workers=0)
        profiler.disable()
    stats = pstats.Stats(profiler)
    launches = sum(v[1] for k, v in stats.stats.items() if k[2] == "launch_kernel" and "taichi" in k[0])
    print(f"Taichi kernel launches: {launches}")
    stats.sort_stats("cumulative").print_stats(args.top)


if __name__ == "__main__":
    main()
