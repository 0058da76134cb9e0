"""Side-by-side wall time of the evaluation backends on the real task evaluator (robotize + simulate).

Usage: python benchmarks/evaluate.py [--task crawling] [--n 6] [--workers 2]
Samples come from the shipped prior with the task's shipped embedding; each backend scores the
same samples, and the script checks that the scores are identical.
"""

import argparse
import time

import numpy as np
import torch

from diffusebot_cli.design.evaluate import evaluate_all
from diffusebot_cli.design.objective import evaluator_factory
from diffusebot_cli.prior.generate import task_embedding_path
from diffusebot_cli.prior.sampler import sample
from diffusebot_cli.prior.weights import load_prior
from diffusebot_cli.recipes import load_recipe


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--task", default="crawling")
    parser.add_argument("--n", type=int, default=6)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()

    recipe = load_recipe(args.task, "quick")
    model, _ = load_prior()
    cond = torch.from_numpy(np.load(task_embedding_path(args.task)))
    points = list(sample(model, cond, n=args.n, steps=recipe.prior.steps, generator=torch.Generator().manual_seed(0)).x0.numpy())
    factory = evaluator_factory(recipe)
    evaluate_all(factory, points[:1])  # compile/load the kernels once, outside the timing
    timings, scores = {}, {}
    for name, workers in (("in-process", 0), (f"{args.workers} workers", args.workers)):
        start = time.perf_counter()
        results = evaluate_all(factory, points, workers=workers)
        timings[name] = time.perf_counter() - start
        scores[name] = [r.score for r in results]
    base, par = timings["in-process"], timings[f"{args.workers} workers"]
    print(f"{args.task}, {args.n} samples: in-process {base:.1f} s, {args.workers} workers {par:.1f} s, "
          f"speedup {base / par:.2f}x, identical scores: {scores['in-process'] == scores[f'{args.workers} workers']}")


# Guarded: the worker processes (spawn) re-import this module.
if __name__ == "__main__":
    main()
