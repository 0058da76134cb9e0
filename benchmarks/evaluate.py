"""Side-by-side wall time of the evaluation backends on the real task evaluator (robotize + simulate).

Usage: python benchmarks/evaluate.py [--task crawling] [--n 6] [--workers 2] [--ray]
Samples come from the shipped prior with the task's shipped embedding; each backend scores the
same samples (``--ray`` adds a local Ray cluster of ``--workers`` actors, which needs the
``[cluster]`` extra), and the script checks that the scores are identical.
"""

import argparse
import time

import numpy as np
import torch

from diffusebot_cli.design.objective import evaluator_factory
from diffusebot_cli.prior.generate import task_embedding_path
from diffusebot_cli.prior.sampler import sample
from diffusebot_cli.prior.weights import load_prior
from diffusebot_cli.recipes import load_recipe
from diffusebot_cli.runs.evaluate import evaluate_all


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--task", default="crawling")
    parser.add_argument("--n", type=int, default=6)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--ray", action="store_true", help="also a local Ray cluster")
    args = parser.parse_args()

    recipe = load_recipe(args.task, "quick")
    model, _ = load_prior()
    cond = torch.from_numpy(np.load(task_embedding_path(args.task)))
    points = list(sample(model, cond, n=args.n, steps=recipe.prior.steps, generator=torch.Generator().manual_seed(0)).x0.numpy())
    factory = evaluator_factory(recipe)
    evaluate_all(factory, points[:1])  # compile/load the kernels once, outside the timing
    timings, scores = {}, {}
    backends = [("in-process", 0, None), (f"{args.workers} workers", args.workers, None)]
    if args.ray:
        backends.append((f"Ray, {args.workers} actors", args.workers, "local"))
    for name, workers, ray_address in backends:
        start = time.perf_counter()
        results = evaluate_all(factory, points, workers=workers, ray_address=ray_address)
        timings[name] = time.perf_counter() - start
        scores[name] = [r.score for r in results]
    base = timings["in-process"]
    print(f"{args.task}, {args.n} samples:")
    for name, _, _ in backends:
        print(f"  {name}: {timings[name]:.1f} s, speedup {base / timings[name]:.2f}x, "
              f"scores identical to in-process: {scores[name] == scores['in-process']}")
    print("  scores:", " ".join(f"{s:.5f}" for s in scores["in-process"]))


# Guarded: the worker processes (spawn) re-import this module.
if __name__ == "__main__":
    main()
