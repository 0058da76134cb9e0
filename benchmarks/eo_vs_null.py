"""Does embedding optimisation beat the null condition? Independent Algorithm 1 runs (``--seeds``),
each scored against the null condition on the same n samples (the loops issue's replicates).

Usage: python benchmarks/eo_vs_null.py [--tasks crawling,landing] [--seeds 0,1,2] [--n 20]
           [--workers 2] [--profile quick] [--set key=value ...] [-o results/eo_vs_null.json]
For each task: the null condition's n seeded samples (seeds 0..n-1, Table 1's "none" row), then for
each run seed an ``embed_opt_for_task`` run from scratch and the same n samples from its final c.
Prints each run's paired difference from null (95% t interval, paired t-test and Wilcoxon
p-values) and the run's cost; the JSON keeps the per-seed scores and each run's history.

``python benchmarks/eo_vs_null.py --compare A.json B.json`` runs nothing: for every task and run
seed in both files it prints B - A, paired over the same n samples (two settings of Algorithm 1
compared run seed by run seed).

``python benchmarks/eo_vs_null.py --placebo R.json E.json`` runs nothing: R is a
``prompt_conditions.py --random`` file of the same task and seeds; it prints the random
directions' per-seed mean against null, and each of E's runs against that mean (is the direction
the optimiser chose better than a random one of its size?). ``--placebo-prefix P`` averages R's
conditions whose names start with P instead (a prompt's name: E against that prompt).

``python benchmarks/eo_vs_null.py --pool A.json B.json ...`` runs nothing: for every task, all
runs of the files (whose null rows must be equal) pooled, two ways: the runs' EO - null means
against zero (runs as the units, on these n samples), and per sample the runs' mean score - null
(samples as the units, generalising over seeds).
"""

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from diffusebot_cli.artifacts import read_artifact
from diffusebot_cli.design.stats import describe, paired
from diffusebot_cli.prior.weights import load_prior
from diffusebot_cli.recipes import load_recipe
from diffusebot_cli.runs.cells import TableRun
from diffusebot_cli.runs.embed_opt import embed_opt_for_task


def compare(a_path: Path, b_path: Path) -> None:
    a, b = (json.loads(p.read_text())["tasks"] for p in (a_path, b_path))
    for task in sorted(set(a) & set(b)):
        if a[task]["null"] != b[task]["null"]:
            print(f"{task}: the two files' null rows differ, so their samples are not paired")
            continue
        for seed in sorted(set(a[task]["runs"]) & set(b[task]["runs"]), key=int):
            r = paired(b[task]["runs"][seed]["scores"], a[task]["runs"][seed]["scores"])
            print(f"{task} run seed {seed}: B - A {describe(r)}")


def placebo(random_path: Path, eo_path: Path, prefix: str = "random") -> None:
    rand = json.loads(random_path.read_text())
    eo = json.loads(eo_path.read_text())["tasks"][rand["task"]]
    if eo["null"] != rand["scores"]["null"]:
        print("the two files' null rows differ, so their samples are not paired")
        return
    mean = np.mean([v for k, v in rand["scores"].items() if k.startswith(prefix)], axis=0)
    print(f"{rand['task']}: mean of '{prefix}*' - null {describe(paired(mean, eo['null']))}")
    for seed in sorted(eo["runs"], key=int):
        print(f"run seed {seed} - mean of '{prefix}*' {describe(paired(eo['runs'][seed]['scores'], mean))}")


def pool(paths: list[Path]) -> None:
    files = [json.loads(p.read_text())["tasks"] for p in paths]
    for task in sorted(set.intersection(*(set(f) for f in files))):
        if any(f[task]["null"] != files[0][task]["null"] for f in files):
            print(f"{task}: the files' null rows differ, so their samples are not paired")
            continue
        runs = [run for f in files for run in f[task]["runs"].values()]
        means = [run["vs_null"]["mean_diff"] for run in runs]
        print(f"{task}, {len(runs)} runs: run means against 0 {describe(paired(means, np.zeros(len(means))))}")
        per_sample = np.mean([run["scores"] for run in runs], axis=0)
        print(f"{task}: per sample, the runs' mean - null {describe(paired(per_sample, files[0][task]['null']))}")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--tasks", default="crawling,landing")
    parser.add_argument("--seeds", default="0,1,2")
    parser.add_argument("--n", type=int, default=20)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--profile", default="quick")
    parser.add_argument("--set", dest="sets", action="append", default=[])
    parser.add_argument("-o", "--output", type=Path)
    parser.add_argument("--compare", nargs=2, type=Path, metavar=("A", "B"), help="print B - A per task and run seed")
    parser.add_argument("--placebo", nargs=2, type=Path, metavar=("RANDOM", "EO"),
                        help="print each EO run - the per-seed mean of prompt_conditions.py --random's directions")
    parser.add_argument("--placebo-prefix", default="random", help="--placebo averages the conditions named so")
    parser.add_argument("--pool", nargs="+", type=Path, metavar="EO", help="pool the runs of files with one null row")
    args = parser.parse_args()
    if args.pool:
        pool(args.pool)
        return
    if args.compare:
        compare(*args.compare)
        return
    if args.placebo:
        placebo(*args.placebo, args.placebo_prefix)
        return
    # this process samples batch-of-one while workers simulate: a second torch thread only spins
    # (18 CPU s per sample on two threads against 2.9 s on one, cli._fan_out)
    torch.set_num_threads(1)

    result = {"profile": args.profile, "sets": args.sets, "n": args.n, "tasks": {}}
    dim = load_prior(None)[0].config.cond_dim
    with tempfile.TemporaryDirectory() as tmp:
        run = TableRun(Path(tmp), profile=args.profile, n=args.n, seed=0, workers=args.workers)
        run.recipe = lambda task: load_recipe(task, args.profile, args.sets)
        for task in args.tasks.split(","):
            start = time.perf_counter()
            null = run.sample_scores(task, np.zeros(dim, np.float32))
            print(f"{task} null: mean {np.mean(null):.5f} ± {np.std(null, ddof=1):.5f} ({time.perf_counter() - start:.0f} s)",
                  flush=True)
            runs = {}
            for seed in (int(s) for s in args.seeds.split(",")):
                start = time.perf_counter()
                out = Path(tmp) / f"{task}-{seed}" / "embedding.h5"
                state = embed_opt_for_task(run.recipe(task), out, seed=seed, workers=args.workers)
                eo_wall = time.perf_counter() - start
                c = read_artifact(out, "embedding").data["embedding"]
                scores = run.sample_scores(task, c)
                r = paired(scores, null)
                runs[seed] = {"scores": scores, "vs_null": r, "eo_wall_s": eo_wall, "history": state.history,
                              "embedding": [float(v) for v in c],
                              "norm": float(np.linalg.norm(c))}
                print(f"{task} EO seed {seed}: mean {np.mean(scores):.5f}; EO - null {describe(r)} "
                      f"(EO run {eo_wall:.0f} s)", flush=True)
                result["tasks"][task] = {"null": null, "runs": runs}
                if args.output:  # after every run, so a stopped benchmark keeps its finished runs
                    args.output.write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
