"""How sharp is the prior's x0_hat where co-design steers it? Chamfer distance of x0_hat at
t = 400, 200, 100 to the sample the run ends with.

Usage: python benchmarks/prior_x0hat.py [--weights W ...] [--seeds 0,1] [-o x0hat.json]
       python benchmarks/prior_x0hat.py --compare FIRST.json SECOND.json   (second - first, paired)

Each family's prompt (27) is sampled with the design loops' sampler (the crawling recipe's quick
profile: DDPM 128 respaced steps, guidance 3, bf16, 512 points) on each seed; the sampler's hook
records x0_hat at the respaced steps nearest each t. With two weight files the runs pair by
(prompt, seed): the same x_T and step noise, so ``second - first`` is a paired comparison.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch

from diffusebot_cli.design.stats import paired
from diffusebot_cli.prior.evaluate import chamfer_matrix
from diffusebot_cli.prior.sampler import sample
from diffusebot_cli.prior.text import embed_prompts
from diffusebot_cli.prior.weights import load_prior, weights_file
from diffusebot_cli.recipes import load_recipe
from diffusebot_cli.shapes import FAMILY_PROMPTS

TIMES = (400, 200, 100)


def x0hat_distances(model, prompts: list[str], seed: int, recipe) -> dict[int, np.ndarray]:
    """Chamfer(x0_hat(t), final sample) per prompt, for each t in TIMES, at one seed."""
    cond = torch.from_numpy(embed_prompts(prompts))
    kept: dict[int, torch.Tensor] = {}

    def hook(t, x_t, x0_hat):
        for want in TIMES:
            # the first respaced step at or below the wanted t (128 steps: every 8)
            if want not in kept and t <= want:
                kept[want] = x0_hat[..., :3].detach().clone()

    final = sample(model, cond, steps=recipe.prior.steps, method=recipe.prior.sampler,
                   guidance=recipe.prior.guidance_scale, generator=torch.Generator().manual_seed(seed),
                   precision=recipe.prior.precision, hook=hook).x0
    return {t: np.array([float(chamfer_matrix(kept[t][i:i + 1], final[i:i + 1])[0, 0]) for i in range(len(final))])
            for t in TIMES}


def report_pairs(first: dict, second: dict) -> dict:
    """second - first per t (the same prompts and seeds), printed and returned."""
    out = {}
    for t in TIMES:
        p = out[str(t)] = paired(second["chamfer"][str(t)], first["chamfer"][str(t)])
        ratio = second["mean"][str(t)] / first["mean"][str(t)]
        print(f"t={t}: second - first {p['mean_diff']:+.4f} [{p['ci95'][0]:+.4f}, {p['ci95'][1]:+.4f}], "
              f"p {p['p_t']:.2g} (Wilcoxon {p['p_wilcoxon']:.2g}), n {p['n']}; ratio of means {ratio:.2f}", flush=True)
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--weights", nargs="+", default=[""], help="weight files ('' the shipped prior); two pair")
    ap.add_argument("--seeds", default="0,1")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--compare", nargs=2, type=Path, metavar=("FIRST", "SECOND"), help="pair two runs' files")
    ap.add_argument("-o", "--output", type=Path)
    args = ap.parse_args()
    if args.compare:
        first, second = (json.loads(p.read_text()) for p in args.compare)
        if (first["prompts"], first["seeds"]) != (second["prompts"], second["seeds"]):
            raise SystemExit("the two files sampled different prompts or seeds: they do not pair")
        report_pairs(first["runs"][0], second["runs"][0])
        return
    torch.set_num_threads(args.threads)
    recipe = load_recipe("crawling", "quick")
    prompts = list(FAMILY_PROMPTS.values())
    seeds = [int(s) for s in args.seeds.split(",")]
    result = {"prompts": prompts, "seeds": seeds, "times": list(TIMES), "runs": []}
    for w in args.weights:
        model, meta = load_prior(w or None)
        t0 = time.perf_counter()
        by_seed = [x0hat_distances(model, prompts, s, recipe) for s in seeds]
        per_t = {t: np.concatenate([d[t] for d in by_seed]) for t in TIMES}
        run = {"weights": str(weights_file(w or None)), "step": meta.get("step"),
               "chamfer": {str(t): per_t[t].tolist() for t in TIMES},
               "mean": {str(t): float(per_t[t].mean()) for t in TIMES}, "wall_s": time.perf_counter() - t0}
        result["runs"].append(run)
        print(f"{run['weights']} (step {run['step']}): " + ", ".join(
            f"t={t} {per_t[t].mean():.4f} ± {per_t[t].std(ddof=1):.4f}" for t in TIMES), flush=True)
    if len(result["runs"]) == 2:
        result["paired"] = report_pairs(*result["runs"])
    if args.output:
        args.output.write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
