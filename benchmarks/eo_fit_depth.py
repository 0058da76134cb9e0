"""How hard must Eq. 5 fit c to the top-k before fresh samples follow it? One epoch of Algorithm 1
with the Adam step count varied.

Usage: python benchmarks/eo_fit_depth.py [--task crawling] [--profile standard] [--pool 48]
           [--steps 24,96,384] [--lr 0.05,0.01] [--targets top,random] [--baseline none] [--n 20] [--workers 2]
           [-o results/eo_fit_depth.json]
Draws ``--pool`` samples at the null condition (their own seeds, not the evaluation seeds), scores
them, keeps the recipe's top-k and fits c from the null condition with Eq. 5 (the recipe's batch
size) at each learning rate, snapshotting c after each count in ``--steps``. ``--targets random``
fits the same way to top-k samples of the pool drawn at random instead (seeded), the control
for the selection: a fit to the best samples that gains no more than a fit to any samples gains
nothing from their scores. For each snapshot: Eq. 5's loss on the top-k
and on the bottom-k (fixed t and noise, so the numbers compare; ``--baseline fresh``: less the
same loss on the pool, ``embed_opt.baseline``), and the scores of the n seeded
evaluation samples paired with the null condition's (95% t interval, paired t-test, Wilcoxon).
First (and with ``--steps ""`` only) it prints the cosine between Eq. 5's gradient in c at the null condition on the top-k and on
the bottom-k (each the mean of 64 batches): near 1, fitting the best samples pulls c the way
fitting the worst would.
"""

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch

from diffusebot_cli.design.buffer import Buffer
from diffusebot_cli.design.embed_opt import _train
from diffusebot_cli.design.objective import evaluator_factory
from diffusebot_cli.design.stats import describe, paired
from diffusebot_cli.prior.sampler import sample
from diffusebot_cli.prior.schedule import Schedule
from diffusebot_cli.prior.train import denoising_loss
from diffusebot_cli.prior.weights import load_prior
from diffusebot_cli.recipes import load_recipe
from diffusebot_cli.runs.cells import TableRun
from diffusebot_cli.runs.evaluate import evaluate_all

POOL_SEED = 10_000  # pool samples are seeded apart from the evaluation seeds 0..n-1


def fixed_loss(model, points: np.ndarray, c: torch.Tensor, schedule: Schedule, draws: int = 32) -> float:
    """Eq. 5's loss of ``points`` under c with t and noise fixed by seed (comparable across c)."""
    gen = torch.Generator().manual_seed(1)
    x0 = torch.from_numpy(points).repeat(draws, 1, 1)
    t = torch.randint(0, schedule.T, (len(x0),), generator=gen)
    noise = torch.randn(x0.shape, generator=gen)
    with torch.no_grad():
        return float(denoising_loss(model, x0, c.expand(len(x0), -1), t, noise, schedule))


def mean_gradient(model, points: np.ndarray, c: torch.Tensor, schedule: Schedule, batches: int = 64) -> torch.Tensor:
    """Eq. 5's gradient in c averaged over ``batches`` batches of ``points`` (each sample once per batch)."""
    gen = torch.Generator().manual_seed(2)
    total = torch.zeros_like(c)
    for _ in range(batches):
        cond = c.clone().requires_grad_(True)
        x0 = torch.from_numpy(points)
        t = torch.randint(0, schedule.T, (len(x0),), generator=gen)
        noise = torch.randn(x0.shape, generator=gen)
        denoising_loss(model, x0, cond.expand(len(x0), -1), t, noise, schedule).backward()
        total += cond.grad
    return total / batches


def target_indices(targets: str, scores: np.ndarray, k: int) -> np.ndarray:
    """Pool indices c is fitted to: the k best (``top``) or k drawn without replacement (``random``)."""
    if targets == "top":
        return np.argsort(-scores)[:k]
    if targets == "random":
        return np.random.default_rng(POOL_SEED).choice(len(scores), k, replace=False)
    raise SystemExit(f"--targets: expected top or random, got {targets!r}")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--task", default="crawling")
    parser.add_argument("--profile", default="standard")
    parser.add_argument("--pool", type=int, default=48)
    parser.add_argument("--steps", default="24,96,384")
    parser.add_argument("--lr", default="0.05,0.01")
    parser.add_argument("--targets", default="top", help="what c is fitted to: top (the pool's top-k), random (k at random)")
    parser.add_argument("--baseline", default="none", choices=("none", "fresh"))
    parser.add_argument("--n", type=int, default=20)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("-o", "--output", type=Path)
    args = parser.parse_args()
    torch.set_num_threads(1)
    recipe = load_recipe(args.task, args.profile)
    cfg = recipe.embed_opt
    model, _ = load_prior(recipe.prior.weights or None)
    dim = model.config.cond_dim
    null_c = torch.zeros(dim)
    schedule = Schedule.cosine()

    start = time.perf_counter()
    pool = [
        sample(
            model,
            null_c,
            n=1,
            steps=recipe.prior.steps,
            method=recipe.prior.sampler,
            guidance=recipe.prior.guidance_scale,
            generator=torch.Generator().manual_seed(POOL_SEED + i),
            precision=recipe.prior.precision,
        )
        .x0[0]
        .numpy()
        .astype(np.float32)
        for i in range(args.pool)
    ]
    scores = np.array(
        [r.score for r in evaluate_all(evaluator_factory(recipe), pool, workers=args.workers, description="pool: scoring")],
        np.float32,
    )
    buffer = Buffer.empty(model.config.n_ctx).add(np.stack(pool), scores)
    order = np.argsort(-scores)
    top, bottom = buffer.points[order[: cfg.top_k]], buffer.points[order[-cfg.top_k :]]
    print(
        f"pool of {args.pool}: mean {scores.mean():.5f}, top-{cfg.top_k} mean {scores[order[: cfg.top_k]].mean():.5f} "
        f"({time.perf_counter() - start:.0f} s)",
        flush=True,
    )

    for p in model.parameters():
        p.requires_grad_(False)
    g_top, g_bottom = mean_gradient(model, top, null_c, schedule), mean_gradient(model, bottom, null_c, schedule)
    gradient_cosine = float(g_top @ g_bottom / (g_top.norm() * g_bottom.norm()))
    print(f"Eq. 5's gradient at the null condition: cosine(top-k, bottom-k) {gradient_cosine:+.3f}", flush=True)
    if not args.steps:  # --steps "": the pool and the gradient cosine only
        if args.output:
            args.output.write_text(
                json.dumps(
                    {"task": args.task, "pool_scores": scores.tolist(), "gradient_cosine_top_bottom": gradient_cosine}, indent=1
                )
            )
        return

    run = TableRun(Path("/nonexistent"), profile=args.profile, n=args.n, seed=0, workers=args.workers)
    null = run.sample_scores(args.task, np.zeros(dim, np.float32))
    result = {
        "task": args.task,
        "profile": args.profile,
        "pool": args.pool,
        "baseline": args.baseline,
        "n": args.n,
        "pool_scores": scores.tolist(),
        "gradient_cosine_top_bottom": gradient_cosine,
        "null": null,
        "null_loss": {"top": fixed_loss(model, top, null_c, schedule), "bottom": fixed_loss(model, bottom, null_c, schedule)},
        "fits": {},
    }
    print(
        f"null: mean {np.mean(null):.5f}; loss top {result['null_loss']['top']:.4f} bottom {result['null_loss']['bottom']:.4f}",
        flush=True,
    )

    baseline = buffer.points if args.baseline == "fresh" else None
    for targets, lr in ((t, float(v)) for t in args.targets.split(",") for v in args.lr.split(",")):
        chosen = target_indices(targets, scores, cfg.top_k)
        weights = np.zeros(len(scores))
        weights[chosen] = 1.0 / len(chosen)
        c = torch.zeros(dim, requires_grad=True)
        opt = torch.optim.Adam([c], lr=lr)
        done = 0
        for steps in (int(s) for s in args.steps.split(",")):
            _train(
                model,
                lambda: c,
                opt,
                buffer,
                weights,
                baseline,
                cfg.batch_size,
                steps - done,
                schedule,
                torch.Generator().manual_seed(steps),
            )
            done = steps
            cond = c.detach().clone()
            eo = run.sample_scores(args.task, cond.numpy())
            r = paired(eo, null)
            fit = {
                "targets": targets,
                "target_scores": scores[chosen].tolist(),
                "loss_targets": fixed_loss(model, buffer.points[chosen], cond, schedule),
                "loss_targets_null": fixed_loss(model, buffer.points[chosen], null_c, schedule),
                "lr": lr,
                "steps": steps,
                "norm": float(cond.norm()),
                "loss_top": fixed_loss(model, top, cond, schedule),
                "loss_bottom": fixed_loss(model, bottom, cond, schedule),
                "scores": eo,
                "vs_null": r,
                "embedding": cond.tolist(),
            }
            result["fits"][f"{targets}, lr {lr:g}, {steps} steps"] = fit
            print(
                f"{targets} (mean score {scores[chosen].mean():.4f}), lr {lr:g}, {steps} steps: |c| {fit['norm']:.2f}, "
                f"loss targets {fit['loss_targets']:.4f} top {fit['loss_top']:.4f} "
                f"bottom {fit['loss_bottom']:.4f}; mean {np.mean(eo):.5f}; fit - null {describe(r)}",
                flush=True,
            )
            if args.output:
                args.output.write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
