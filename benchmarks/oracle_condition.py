"""Can any condition make the prior draw a task's best samples? An upper bound on what embedding
optimisation (Algorithm 1) can find, by fitting c to chosen samples with Eq. 5 until the loss stops.

    python benchmarks/oracle_condition.py [--task crawling] [--profile standard] [--pool-seed 1000]
        [--pool-n 60] [--ks 1,6] [--steps 400] [--lr 0.05] [--n 20] [--workers 2] [--set key=value ...]
        [-o results/oracle_condition_crawling.json]
    python benchmarks/oracle_condition.py --leverage FILE.json [--prompts "a;b"]

1. A pool of ``--pool-n`` null-condition samples (sampler seeds ``--pool-seed`` on, disjoint from
   the evaluation seeds 0..n-1), each robotized and scored under the prescribed controller.
2. For each k of ``--ks``: c fitted from the null condition by ``--steps`` Adam steps of Eq. 5
   (the denoising loss of the chosen samples, only c trained; batches of min(k, 6) drawn from them)
   on the pool's k best ("top k") and, as a control, on k of its samples drawn at random ("random
   k": fitting alone, whatever the scores).
3. Each fitted c sampled on seeds 0..n-1 (Table 1's x_T) and scored, paired with the null row.

If c fitted to the best samples scores no better than c fitted to random ones, no condition the
optimiser could reach draws the task's good designs more often: the prior's conditioning, not the
search, bounds embedding optimisation. The chamfer column says how close a condition's samples come
to the pool's best sample (is it reproduced at all?).

``--leverage FILE`` simulates nothing: for each arm of an earlier run it redraws the arm's targets
and prints their Eq. 5 loss under the fitted c and under the null condition, on 64 fixed draws of t
and noise; with ``--prompts``, the same for three samples drawn from each prompt, under the prompt
and under null. How much lower a condition makes its own samples' loss is its leverage on the
denoiser, which is all that Eq. 5's gradient can follow.
"""

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch

from diffusebot_cli.design.objective import evaluator_factory
from diffusebot_cli.design.stats import describe, paired
from diffusebot_cli.prior.sampler import sample
from diffusebot_cli.prior.schedule import Schedule
from diffusebot_cli.prior.text import embed_prompts
from diffusebot_cli.prior.train import denoising_loss
from diffusebot_cli.prior.weights import load_prior
from diffusebot_cli.recipes import load_recipe
from diffusebot_cli.runs.evaluate import evaluate_all


def draw(model, recipe, cond: np.ndarray, seeds: range) -> np.ndarray:
    """One sample per sampler seed, as ``TableRun.sample_scores`` draws them."""
    c = torch.from_numpy(np.asarray(cond, np.float32))
    return np.stack([
        sample(model, c, n=1, steps=recipe.prior.steps, method=recipe.prior.sampler,
               guidance=recipe.prior.guidance_scale, generator=torch.Generator().manual_seed(s),
               precision=recipe.prior.precision).x0[0].numpy()
        for s in seeds
    ]).astype(np.float32)


def chamfer(a: np.ndarray, b: np.ndarray) -> float:
    """Symmetric mean nearest-neighbour distance between two point clouds."""
    d = np.sqrt(((a[:, None, :] - b[None, :, :]) ** 2).sum(-1))
    return float(0.5 * (d.min(1).mean() + d.min(0).mean()))


def fit(model, targets: np.ndarray, dim: int, steps: int, lr: float, seed: int) -> tuple[np.ndarray, list[float]]:
    """c from zero by Adam on Eq. 5's loss over ``targets``; the loss every 50 steps."""
    schedule = Schedule.cosine()
    gen = torch.Generator().manual_seed(seed)
    c = torch.zeros(dim, requires_grad=True)
    opt = torch.optim.Adam([c], lr=lr)
    x = torch.from_numpy(targets)
    batch = min(len(targets), 6)
    curve, window = [], []
    for step in range(steps):
        idx = torch.randint(0, len(targets), (batch,), generator=gen)
        t = torch.randint(0, schedule.T, (batch,), generator=gen)
        noise = torch.randn(x[idx].shape, generator=gen)
        loss = denoising_loss(model, x[idx], c.expand(batch, -1), t, noise, schedule)  # Eq. 5
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        window.append(float(loss.detach()))
        if (step + 1) % 50 == 0:
            curve.append(float(np.mean(window)))
            window = []
    return c.detach().numpy().astype(np.float32), curve


def fixed_loss(model, cond: np.ndarray, points: np.ndarray, m: int = 64) -> float:
    """Eq. 5's loss of ``points`` (K, P, 3) under ``cond``, averaged over the same m draws of t and
    noise for every call, so two conditions compare without the draws' noise."""
    schedule = Schedule.cosine()
    g = torch.Generator().manual_seed(123)
    t = torch.randint(0, schedule.T, (m,), generator=g)
    noise = torch.randn((m,) + points.shape[1:], generator=g)
    c = torch.from_numpy(np.asarray(cond, np.float32)).expand(m, -1)
    with torch.no_grad():
        return float(np.mean([denoising_loss(model, torch.from_numpy(x).expand(m, -1, -1), c, t, noise, schedule)
                              for x in points]))


def leverage(path: Path, prompts: list[str]) -> None:
    run = json.loads(path.read_text())
    recipe = load_recipe(run["task"], run["profile"], run["sets"])
    model, _ = load_prior(recipe.prior.weights or None)
    null = np.zeros(model.config.cond_dim, np.float32)
    for arm, v in run["arms"].items():
        targets = draw(model, recipe, null, [run["pool_seed"] + i for i in v["chosen"]])
        own, base = fixed_loss(model, np.array(v["embedding"]), targets), fixed_loss(model, null, targets)
        print(f"{arm}: its targets' Eq. 5 loss {own:.4f} under its c, {base:.4f} under null ({(base - own) / base:+.2%})")
    for prompt, c in zip(prompts, embed_prompts(prompts)):
        points = draw(model, recipe, c, range(3))
        own, base = fixed_loss(model, c, points), fixed_loss(model, null, points)
        print(f"{prompt!r}: its samples' Eq. 5 loss {own:.4f} under it, {base:.4f} under null ({(base - own) / base:+.2%})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", default="crawling")
    parser.add_argument("--profile", default="standard")
    parser.add_argument("--pool-seed", type=int, default=1000)
    parser.add_argument("--pool-n", type=int, default=60)
    parser.add_argument("--ks", default="1,6")
    parser.add_argument("--steps", type=int, default=400)
    parser.add_argument("--lr", type=float, default=0.05)
    parser.add_argument("--n", type=int, default=20)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--set", dest="sets", action="append", default=[])
    parser.add_argument("-o", "--output", type=Path)
    parser.add_argument("--leverage", type=Path, help="an earlier run's JSON: its conditions' leverage, no simulation")
    parser.add_argument("--prompts", default="", help="with --leverage, prompts to compare, separated by ;")
    args = parser.parse_args()
    if args.leverage:
        leverage(args.leverage, [p for p in args.prompts.split(";") if p])
        return
    recipe = load_recipe(args.task, args.profile, args.sets)
    model, _ = load_prior(recipe.prior.weights or None)
    for p in model.parameters():
        p.requires_grad_(False)
    dim = model.config.cond_dim
    factory = evaluator_factory(recipe)

    def scores_of(points: np.ndarray, what: str) -> list[float]:
        return [r.score for r in evaluate_all(factory, list(points), workers=args.workers, description=what)]

    out = {"task": args.task, "profile": args.profile, "sets": args.sets, "pool_seed": args.pool_seed,
           "pool_n": args.pool_n, "steps": args.steps, "lr": args.lr, "n": args.n, "arms": {}}
    start = time.perf_counter()
    null = np.zeros(dim, np.float32)
    pool = draw(model, recipe, null, range(args.pool_seed, args.pool_seed + args.pool_n))
    pool_scores = np.array(scores_of(pool, "the pool"))
    order = np.argsort(-pool_scores)
    out["pool_scores"] = pool_scores.tolist()
    print(f"pool: mean {pool_scores.mean():.4f}, best {pool_scores[order[:6]].round(4).tolist()} "
          f"({time.perf_counter() - start:.0f} s)", flush=True)
    eval_seeds = range(args.n)
    null_points = draw(model, recipe, null, eval_seeds)
    null_scores = scores_of(null_points, "null")
    best = pool[order[0]]
    out["null"] = {"scores": null_scores, "chamfer_to_best": [chamfer(p, best) for p in null_points]}
    print(f"null: {np.mean(null_scores):.4f} ± {np.std(null_scores, ddof=1):.4f}; chamfer to the pool's best "
          f"{np.mean(out['null']['chamfer_to_best']):.4f}", flush=True)
    rng = np.random.default_rng(args.pool_seed)
    for k in (int(v) for v in args.ks.split(",")):
        for arm, chosen in ((f"top {k}", order[:k]), (f"random {k}", rng.choice(args.pool_n, k, replace=False))):
            start = time.perf_counter()
            c, curve = fit(model, pool[chosen], dim, args.steps, args.lr, seed=k)
            points = draw(model, recipe, c, eval_seeds)
            scores = scores_of(points, arm)
            r = paired(scores, null_scores)
            out["arms"][arm] = {"chosen": chosen.tolist(), "chosen_scores": pool_scores[chosen].tolist(),
                                "loss_curve": curve, "norm": float(np.linalg.norm(c)), "embedding": c.tolist(),
                                "scores": scores, "vs_null": r,
                                "chamfer_to_best": [chamfer(p, best) for p in points]}
            print(f"{arm} (targets mean {pool_scores[chosen].mean():.4f}; |c| {np.linalg.norm(c):.2f}; "
                  f"loss {curve[0]:.4f} -> {curve[-1]:.4f}): {np.mean(scores):.4f}; - null {describe(r)}; "
                  f"chamfer to best {np.mean(out['arms'][arm]['chamfer_to_best']):.4f} "
                  f"({time.perf_counter() - start:.0f} s)", flush=True)
            if args.output:
                args.output.write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
