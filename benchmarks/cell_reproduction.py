"""Does a committed Table 1 "none" cell reproduce on this machine, and what does sampling cost here?

Usage: python benchmarks/cell_reproduction.py [--folder results/standard] [--profile standard]
           [--task crawling] [--seeds 0,1,2] [--precisions bf16,fp32] [-o reproduction.json]
Re-draws the cell's seeded samples from the null condition (batch of one, torch on one thread, as
a table row draws them) at each ``prior.precision``, scores each as the cell did, and reports per
precision the sampling time and the score beside the cell's. The cell is read only if it was made
from this recipe, prior and code (its content key), so a difference here is the machine's: its
CPU's float arithmetic (bfloat16 is native with AMX or AVX512-BF16 and emulated elsewhere;
``diffusebot info`` says which), not stale content.
"""

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np
import torch

from diffusebot_cli.artifacts import atomic_path
from diffusebot_cli.design.cache_key import key_mismatch
from diffusebot_cli.design.objective import evaluator_factory
from diffusebot_cli.info import cpu_bf16
from diffusebot_cli.prior.sampler import sample
from diffusebot_cli.prior.weights import load_prior
from diffusebot_cli.runs.cells import TableRun
from diffusebot_cli.runs.evaluate import evaluate_all


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--folder", type=Path, default=Path("results/standard"))
    parser.add_argument("--profile", default="standard")
    parser.add_argument("--task", default="crawling")
    parser.add_argument("--seeds", default="0,1,2")
    parser.add_argument("--precisions", default="bf16,fp32")
    parser.add_argument("-o", "--output", type=Path)
    args = parser.parse_args()
    torch.set_num_threads(1)
    cell = json.loads((args.folder / "cells" / "table_1" / "none" / f"{args.task}.json").read_text())
    table = TableRun(args.folder, profile=args.profile, n=len(cell["scores"]), seed=cell["parts"]["seed"])
    model, _ = load_prior(None)
    null = np.zeros(model.config.cond_dim, np.float32)
    stale = key_mismatch(cell, table.key_parts(args.task, null))
    if stale:
        raise SystemExit(f"the {args.task} none cell was made from other content ({stale})")
    recipe = table.recipe(args.task)
    seeds = [int(s) for s in args.seeds.split(",")]
    result = {"task": args.task, "profile": args.profile, "cpu": platform.processor() or platform.machine(),
              "cpu_bf16": cpu_bf16(), "torch_capability": torch.backends.cpu.get_cpu_capability(),
              "cell_scores": [cell["scores"][s - table.seed] for s in seeds], "seeds": seeds, "precisions": {}}
    for precision in args.precisions.split(","):
        times, points = [], []
        for s in seeds:
            start = time.perf_counter()
            x0 = sample(model, torch.from_numpy(null), n=1, steps=recipe.prior.steps, method=recipe.prior.sampler,
                        guidance=recipe.prior.guidance_scale, generator=torch.Generator().manual_seed(s),
                        precision=precision).x0[0].numpy()
            times.append(time.perf_counter() - start)
            points.append(x0)
        scores = [float(r.score) for r in evaluate_all(evaluator_factory(recipe), points, workers=0)]
        result["precisions"][precision] = {"sample_s": times, "scores": scores}
        same = sum(a == b for a, b in zip(scores, result["cell_scores"]))
        print(f"{precision}: {np.median(times):.1f} s a sample (median of {len(seeds)}); scores "
              f"{', '.join(f'{v:.6f}' for v in scores)}; the cell's {', '.join(f'{v:.6f}' for v in result['cell_scores'])}; "
              f"{same} of {len(seeds)} equal", flush=True)
    if args.output:
        with atomic_path(args.output) as tmp:
            tmp.write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
