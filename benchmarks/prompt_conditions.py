"""Does the prior have variation for a task to exploit? Seeded samples from a dozen hand-written
prompts, the null condition and the task's shipped embedding, scored on the same seeds (the loops
issue's "the best prompt against the null condition").

Usage: python benchmarks/prompt_conditions.py [--task crawling] [--n 20] [--seed 0] [--workers 2]
           [--profile quick] [--weights W] [--prompts "a;b"] [--random K --norm R [--random-space captions]]
           [-o results/prompts_crawling.json]
Every condition draws sample i from the same x_T (``TableRun.sample_scores``, the sampler and
scoring of Table 1's rows). Prints each condition's mean score and its paired difference from the
null condition (95% t interval, paired t-test and Wilcoxon p-values); the JSON keeps the per-seed scores.
``--random K --norm R`` adds K conditions in random directions of norm R (seeded, Gaussian in all
384 coordinates, or with ``--random-space captions`` in the span of the caption basis of
``embed_opt.space: captions``): does a step of an embedding optimiser's size, in a direction it
does not know, lower the score?
"""

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from diffusebot_cli.design.stats import describe, paired
from diffusebot_cli.prior.caption_space import load_basis
from diffusebot_cli.prior.generate import task_embedding_path
from diffusebot_cli.prior.text import embed_prompts
from diffusebot_cli.runs.cells import TableRun
from diffusebot_cli.runs.paper_tables import MANUAL_TEXT

PROMPTS = (
    "a quadruped with four short thick legs",
    "a quadruped with four long thin legs",
    "an insect with six short thick legs",
    "an eight-legged creature",
    "a shelled animal with four stubby legs",
    "a snake",
    "a rectangular block",
    "a flat disk",
    "a wedge",
    "a comb with short teeth",
    "a table with four legs",
    MANUAL_TEXT,
)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--task", default="crawling")
    parser.add_argument("--n", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--profile", default="quick")
    parser.add_argument("--weights", type=Path, help="prior weights file; default: the recipe's (the shipped prior)")
    parser.add_argument("--prompts", help="';'-separated prompts instead of the dozen above")
    parser.add_argument("--no-shipped", action="store_true", help="leave out the task's shipped embedding")
    parser.add_argument("--random", type=int, default=0, help="conditions in random directions, instead of the prompts")
    parser.add_argument("--norm", type=float, default=5.0, help="their norm")
    parser.add_argument("--random-space", choices=("full", "captions"), default="full")
    parser.add_argument("--rank", type=int, default=16, help="the caption basis's rank for --random-space captions")
    parser.add_argument("-o", "--output", type=Path)
    args = parser.parse_args()
    # this process samples batch-of-one while workers simulate: a second torch thread only spins
    # (18 CPU s per sample on two threads against 2.9 s on one, cli._fan_out)
    torch.set_num_threads(1)

    prompts = args.prompts.split(";") if args.prompts else list(PROMPTS)
    conditions = {"null": None}
    if not args.no_shipped:
        conditions["shipped embedding"] = np.load(task_embedding_path(args.task))
    conditions.update(zip(prompts, embed_prompts(prompts)) if not args.random else [])
    basis = load_basis(args.rank).astype(np.float64)
    for j in range(args.random):
        rng = np.random.default_rng([args.seed, j])
        v = rng.normal(size=args.rank) @ basis if args.random_space == "captions" else rng.normal(size=basis.shape[1])
        name = f"random {args.random_space} {j} (|c| = {args.norm:g})"
        conditions[name] = (v / np.linalg.norm(v) * args.norm).astype(np.float32)
    scores: dict[str, list[float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        run = TableRun(Path(tmp), profile=args.profile, n=args.n, seed=args.seed, workers=args.workers)
        dim = len(embed_prompts(prompts[:1])[0])
        for name, cond in conditions.items():
            start = time.perf_counter()
            scores[name] = run.sample_scores(args.task, np.zeros(dim, np.float32) if cond is None else cond, args.weights)
            print(f"{name}: mean {np.mean(scores[name]):.5f} ± {np.std(scores[name], ddof=1):.5f} "
                  f"({time.perf_counter() - start:.0f} s)", flush=True)
    vs_null = {name: paired(s, scores["null"]) for name, s in scores.items() if name != "null"}
    for name, r in sorted(vs_null.items(), key=lambda kv: -kv[1]["mean_diff"]):
        print(f"{name} - null: {describe(r)}")
    if args.output:
        args.output.write_text(json.dumps({"task": args.task, "profile": args.profile, "seed": args.seed, "n": args.n,
                                           "weights": str(args.weights or ""),
                                           "scores": scores, "vs_null": vs_null}, indent=1))


if __name__ == "__main__":
    main()
