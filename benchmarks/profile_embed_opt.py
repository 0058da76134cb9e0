"""Where one embedding-optimisation evaluation's CPU time goes (the performance issue's "profile one
embed-opt evaluation end to end").

Usage: python benchmarks/profile_embed_opt.py [--task crawling] [--profile standard] [--n 12] [--top 20]
       [--one-at-a-time]
One epoch's work in this process: the prior samples ``--n`` shapes of the null condition in one
batch (the recipe's sampler, steps, guidance and precision), with torch on one thread (as the
design loops' main process did when evaluations fanned out) and on all cores, then each sample is
robotized and simulated by the task's evaluator. Prints the CPU seconds per sample of the stages:
sampling (both thread counts, and whether their samples are the same bits), robotizing
(``robotize_points``) and the rollout (``sim.simulate.evaluate``), the last two by cProfile's
cumulative times over the n evaluations after one warm-up evaluation (kernel compile and load),
then the top functions.
cProfile inflates Python-heavy code: read shares, not absolute times.
"""

import argparse
import cProfile
import os
import pstats
import time

import numpy as np
import torch

from diffusebot_cli.design.objective import evaluator_factory
from diffusebot_cli.prior.sampler import sample
from diffusebot_cli.prior.weights import load_prior
from diffusebot_cli.recipes import load_recipe

STAGES = {"robotize": ("points.py", "robotize_points"), "rollout": ("simulate.py", "evaluate")}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--task", default="crawling")
    p.add_argument("--profile", default="standard")
    p.add_argument("--n", type=int, default=12)
    p.add_argument("--top", type=int, default=20)
    p.add_argument("--one-at-a-time", action="store_true",
                   help="sample n batches of one (seeds 0..n-1), as a table row does, instead of one batch of n")
    a = p.parse_args()
    recipe = load_recipe(a.task, a.profile)
    model, _ = load_prior()
    null = torch.zeros(model.config.cond_dim)
    batches = {}
    for threads in sorted({1, os.cpu_count() or 1}):
        torch.set_num_threads(threads)
        t0, c0 = time.perf_counter(), time.process_time()
        x0 = np.concatenate([
            sample(model, null, n=size, steps=recipe.prior.steps, method=recipe.prior.sampler,
                   guidance=recipe.prior.guidance_scale, generator=torch.Generator().manual_seed(i),
                   precision=recipe.prior.precision).x0.numpy().astype(np.float32)
            for i, size in enumerate([1] * a.n if a.one_at_a_time else [a.n])])
        batches[threads] = (time.perf_counter() - t0, time.process_time() - c0, x0)
    torch.set_num_threads(1)  # as the design loops' main process when evaluations fan out
    x0 = batches[1][2]
    evaluator = evaluator_factory(recipe)()
    evaluator(x0[0])  # compile / load the kernels
    profiler = cProfile.Profile()
    c1 = time.process_time()
    profiler.enable()
    scores = [evaluator(x).score for x in x0]
    profiler.disable()
    eval_cpu = time.process_time() - c1
    stats = pstats.Stats(profiler)
    cum = {name: sum(v[3] for k, v in stats.stats.items() if k[0].endswith(f) and k[2] == fn)
           for name, (f, fn) in STAGES.items()}
    print(f"{a.task}, {a.profile}: {a.n} samples of the null condition, mean score {np.mean(scores):.4f}")
    for threads, (wall, cpu, points) in batches.items():
        same = np.array_equal(points, x0)
        print(f"  sampling, {threads} torch thread(s): {cpu / a.n:.2f} CPU s per sample, {wall:.1f} s wall in all; "
              f"samples identical to one thread's: {same}")
    for name, seconds in cum.items():
        print(f"  {name}: {seconds / a.n:.2f} s per sample (cProfile cumulative)")
    print(f"  evaluation total: {eval_cpu / a.n:.2f} CPU s per sample (under cProfile)")
    stats.sort_stats("cumulative").print_stats(a.top)


if __name__ == "__main__":
    main()
