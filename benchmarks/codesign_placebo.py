"""Does co-design's simulator gradient carry information? The same seeds with the true gradient,
the sign-flipped gradient and a random direction of the same norm (issue: "a placebo").

Usage: python benchmarks/codesign_placebo.py --task crawling [--n 20] [--seed 0] [--workers 2]
           [--profile quick] [--set key=value ...] [--table-folder results/standard] [-o placebo_crawling.json]
Each mode runs ``codesign_for_task`` from the task's shipped embedding on seeds seed..seed+n-1
(the same x_T per seed in every mode); mode ``none`` scores those seeds' samples as drawn, without
co-design (Table 1's EO row when the condition is an optimised embedding), on the same machine and
recipe overrides, so co-design's own gain pairs with them; mode ``null`` scores the same seeds'
samples of the null condition (Table 1's "none" row: no embedding, no co-design), so the three
rows of Table 1 can be drawn on one machine. Reports each mode's mean score and, for every pair of
modes, the paired mean difference with a 95% t interval, the paired t-test's and the Wilcoxon
signed-rank test's p-values, and the mean RMS of Eq. 6's two terms and Eq. 7's relative controller
change per co-design step. The JSON keeps the per-seed scores.

With ``--embedding`` the condition is that file's (an embed-opt artifact ``.h5`` or a ``.npy``), e.g. a
``diffusebot table`` run's own EO embedding, ``<folder>/embed-opt/<task>-embedding/embedding.h5``.
With ``--table-folder`` the condition is that ``diffusebot table`` run's own EO embedding and the
true mode's scores are its EO + CD samples (Table 1's row, read from the folder's keyed cache, or
computed there when missing or made from other content), so the other modes pair with the table's
row itself (the true mode's step terms are then not recorded).
"""

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
from pair_placebo_arms import mode_pairs

from diffusebot_cli.artifacts import read_artifact
from diffusebot_cli.design.codesign import GRADIENTS
from diffusebot_cli.design.stats import describe
from diffusebot_cli.prior.generate import task_embedding_path
from diffusebot_cli.recipes import load_recipe
from diffusebot_cli.runs.cells import TableRun
from diffusebot_cli.runs.codesign import codesign_for_task
from diffusebot_cli.runs.paper_tables import OverriddenRun, task_sets


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--task", default="crawling")
    parser.add_argument("--n", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--profile", default="quick")
    parser.add_argument("--set", dest="sets", action="append", default=[])
    parser.add_argument("--modes", default=",".join(GRADIENTS),
                        help="modes to run: gradient modes of true,flipped,random; none (no co-design); null (the null condition)")
    parser.add_argument("--table-folder", type=Path,
                        help="a `diffusebot table` run folder: its EO embedding, and its EO + CD scores as the true mode")
    parser.add_argument("--embedding", type=Path,
                        help="the condition: an embed-opt artifact (.h5) or a .npy, instead of the shipped embedding")
    parser.add_argument("-o", "--output", type=Path)
    args = parser.parse_args()
    if args.embedding and args.table_folder:
        parser.error("--embedding and --table-folder each name the condition: give one")
    # this process samples batch-of-one while workers simulate: a second torch thread only spins
    # (18 CPU s per sample on two threads against 2.9 s on one, cli._fan_out)
    torch.set_num_threads(1)

    recipe = load_recipe(args.task, args.profile, task_sets(args.sets, args.task))
    table = None
    if args.table_folder:
        table = TableRun(args.table_folder, profile=args.profile, n=args.n, seed=args.seed, workers=args.workers)
        cond = table.optimised(args.task)
    elif args.embedding and args.embedding.suffix == ".h5":
        cond = read_artifact(args.embedding, "embedding").data["embedding"]
    else:
        cond = np.load(args.embedding or task_embedding_path(args.task))
    scores, wall, terms = {}, {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        for mode in args.modes.split(","):
            start = time.perf_counter()
            if mode in ("none", "null"):
                run = OverriddenRun(Path(tmp), profile=args.profile, n=args.n, seed=args.seed, workers=args.workers,
                                    sets=tuple(args.sets))
                scores[mode] = run.sample_scores(args.task, cond if mode == "none" else None)
                steps = []
            elif table is not None and mode == "true":
                scores[mode] = table.codesign_scores(args.task, overrides=tuple(task_sets(args.sets, args.task)))
                steps = []  # the table's cache keeps the scores, not the steps' terms
            else:
                _, outcomes = codesign_for_task(recipe, Path(tmp) / f"{mode}.h5", cond=cond, n=args.n,
                                                seed=args.seed, workers=args.workers, gradient=mode)
                scores[mode] = [float(o.score) for o in outcomes]
                steps = [h for o in outcomes for h in o.history]
            wall[mode] = time.perf_counter() - start
            terms[mode] = {name: float(np.nanmean([getattr(h, name) for h in steps])) if steps else float("nan")
                           for name in ("score_term", "physics_term", "control_change")}
            print(f"{mode}: mean {np.mean(scores[mode]):.5f} ± {np.std(scores[mode], ddof=1):.5f} ({wall[mode]:.0f} s); "
                  f"RMS score term {terms[mode]['score_term']:.3g}, physics term {terms[mode]['physics_term']:.3g}, "
                  f"controller change per co-design step {terms[mode]['control_change']:.3g}", flush=True)
            pairs = mode_pairs(scores)
            result = {"task": args.task, "profile": args.profile, "sets": args.sets, "seed": args.seed, "n": args.n,
                      "table_folder": str(args.table_folder or ""),
                      "embedding": str(args.embedding or ""), "scores": scores, "wall_s": wall, "terms": terms,
                      "pairs": pairs}
            if args.output:  # after every mode, so a run stopped part-way keeps what it measured
                args.output.write_text(json.dumps(result, indent=1))
    for name, r in pairs.items():
        print(f"{name}: {describe(r)}")


if __name__ == "__main__":
    main()
