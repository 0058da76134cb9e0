"""Measure the prior: 1-NNA / COV / MMD-CD on the held-out corpus, prompt fidelity, sampler speed,
the loss curve and a sample sheet.  Writes ``OUT/prior_eval.json`` and PNGs.

    python benchmarks/prior.py --out docs/prior [--weights W] [--n-gen 1024] [--method ddpm] [--steps 128]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch

from diffusebot_cli.prior.evaluate import fidelity, generate_for, set_metrics, subsample, time_sampler
from diffusebot_cli.prior.text import embed_prompts
from diffusebot_cli.prior.weights import load_prior
from diffusebot_cli.runs.sheet import plot_loss, save_sheet
from diffusebot_cli.shapes import FAMILY_PROMPTS, load_or_build

SHEET_PROMPTS = ["a four-legged animal", "a six-legged insect", "an eight-legged spider", "a two-legged creature",
                 "a horned animal", "a creature with a pair of wings", "a snake", "a ball", "a star", "a table",
                 "a spring", "an arch"]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--weights", default=None)
    ap.add_argument("--out", default="docs/prior")
    ap.add_argument("--cache", default="runs/prior")
    ap.add_argument("--n-gen", type=int, default=1024)
    ap.add_argument("--fid-per-family", type=int, default=8)
    ap.add_argument("--method", default="ddpm", choices=["ddpm", "ddim"], help="sampler of the quality parts")
    ap.add_argument("--steps", type=int, default=128)
    ap.add_argument("--precision", default="fp32", choices=["fp32", "bf16"], help="network precision of the quality parts")
    ap.add_argument("--guidance", type=float, default=3.0)
    ap.add_argument("--points", type=int, default=256, help="points per cloud for generation and metrics")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--speed-threads", type=int, default=2, help="threads for the timing runs")
    ap.add_argument("--skip", default="", help="comma list of parts to skip: sets,fidelity,speed,sheet")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    skip = set(filter(None, args.skip.split(",")))
    model, meta = load_prior(args.weights)
    res_path = out / "prior_eval.json"
    res = json.loads(res_path.read_text()) if res_path.exists() else {}
    res["model"] = {k: meta.get(k) for k in ("name", "step", "train_minutes", "model", "encoder")}

    def save():
        res_path.write_text(json.dumps(res, indent=2))

    test = load_or_build(Path(args.cache) / "corpus_test.npz", 400, 1024, "test")
    names = [str(n) for n in test["names"]]
    ref_all = subsample(test["points"], args.points, seed=1)
    log = lambda m: print(time.strftime("%H:%M:%S"), m, flush=True)  # noqa: E731

    if "sheet" not in skip:
        pts = generate_for(model, SHEET_PROMPTS, steps=args.steps, method=args.method, precision=args.precision,
                           guidance=args.guidance, n_points=args.points, seed=0, batch=12)
        save_sheet(out / "sample_sheet.png", pts, SHEET_PROMPTS, cols=6)
        if (Path(args.cache) / "train.log.jsonl").exists():
            plot_loss(Path(args.cache) / "train.log.jsonl", out / "loss_curve.png")
        log("sheet and loss curve written")

    if "speed" not in skip:
        torch.set_num_threads(args.speed_threads)
        cond = torch.from_numpy(embed_prompts(["a four-legged animal"])[0])
        sp = {"threads": torch.get_num_threads(), "points": args.points}
        d = time_sampler(model, cond, 8, 128, "ddpm", args.points)
        sp["ddpm128_n8"] = d  # the default sampler of generate and the recipes
        for pts in (512, args.points):  # generate's default: 512 points, bf16
            sp[f"ddpm128_n8_{pts}pts_bf16"] = time_sampler(model, cond, 8, 128, "ddpm", pts, precision="bf16")
        sp["ddpm128_n8_512pts"] = time_sampler(model, cond, 8, 128, "ddpm", 512)
        sp["ddim64_n8"] = time_sampler(model, cond, 8, 64, "ddim", args.points)
        # the full 1024-step chain costs 8x the 128-step one (the same network call per step)
        sp["ddpm1024_n8_extrapolated"] = {k: v * 8 for k, v in d.items()}
        res["speed"] = sp
        save()
        log(f"speed {sp}")
        torch.set_num_threads(args.threads)

    if "fidelity" not in skip:
        fams = list(FAMILY_PROMPTS)
        prompts = [FAMILY_PROMPTS[f] for f in fams for _ in range(args.fid_per_family)]
        fam_idx = np.array([names.index(f) for f in fams for _ in range(args.fid_per_family)])
        gen = generate_for(model, prompts, steps=args.steps, method=args.method, precision=args.precision,
                           guidance=args.guidance, n_points=args.points, seed=100)
        f = fidelity(torch.from_numpy(gen), fam_idx, ref_all, test["family"])
        res["fidelity"] = {"overall": f["overall"], "n": len(prompts), "families": [names[k] for k in fam_idx],
                           "hits": (f["nearest"] == fam_idx).astype(int).tolist(),
                           "per_family": {names[k]: v for k, v in f["per_family"].items()}}
        save()
        log(f"fidelity {f['overall']:.3f}")

    if "sets" not in skip:
        rng = np.random.default_rng(0)
        pick = np.sort(rng.permutation(len(ref_all))[: args.n_gen])
        prompts = [str(c) for c in test["captions"][pick]]
        part = out / "gen_partial.npy"

        def keep(arr):
            np.save(part, arr)
            log(f"generated {len(arr)}/{len(prompts)}")

        gen = generate_for(model, prompts, steps=args.steps, method=args.method, precision=args.precision,
                           guidance=args.guidance, n_points=args.points, seed=1000, on_batch=keep)
        part.unlink(missing_ok=True)  # only kept while generating, to look at a run in progress
        m = set_metrics(torch.from_numpy(gen), ref_all[pick])
        res["sets"] = {"one_nna_pct": m.one_nna, "cov_pct": m.cov, "mmd_cd": m.mmd, "n_gen": m.n_gen,
                       "n_ref": m.n_ref, "points": args.points, "method": args.method, "precision": args.precision,
                       "steps": args.steps,
                       "guidance": args.guidance}
        save()
        log(f"sets {res['sets']}")


if __name__ == "__main__":
    main()
