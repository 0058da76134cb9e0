"""Does the design gradient dL/dx0 point where the robot gets better? A line probe on final samples.

Usage: python benchmarks/gradient_probe.py [--task crawling] [--n 12] [--steps 0.005,0.02]
           [--profile quick] [--set key=value ...] [-o probe.json]
For seeds 0..n-1: a plain sample x0 from the task's shipped embedding, its robot (labels and normals
carried to the perturbed robots, as within a co-design run), the loss gradient g = dL/dx0 through
the recipe's ``codesign.gradient_map`` with the prescribed controller, and the task score after moving x0 by h (RMS
per coordinate) along three unit-RMS directions: -g (descent), +g (ascent) and a random direction.
If the gradient carries information, descent beats random beats ascent, paired over the seeds.
Also prints the first-order prediction h |g| sqrt(3P) against the realised change along -g.
"""

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch

from diffusebot_cli.design.codesign import design_gradient
from diffusebot_cli.design.objective import TaskObjective
from diffusebot_cli.design.stats import describe, paired
from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.prior.generate import task_embedding_path
from diffusebot_cli.prior.sampler import sample
from diffusebot_cli.prior.weights import load_prior
from diffusebot_cli.recipes import load_recipe
from diffusebot_cli.robotize.points import RunRobotizer

DIRECTIONS = ("descent", "ascent", "random")


def score_of(objective: TaskObjective, robotizer: RunRobotizer, base, points: np.ndarray) -> float:
    robotizer.previous, robotizer.normals = base, base.normal_estimator
    try:
        robot = robotizer(points)
    except DiffusebotError:
        return objective.worst_score
    with torch.no_grad():
        episode, traj = objective.rollout(robot)
    return objective.worst_score if traj.failed else float(objective.task.metric(traj, episode))


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--task", default="crawling")
    parser.add_argument("--n", type=int, default=12)
    parser.add_argument("--steps", default="0.005,0.02")
    parser.add_argument("--profile", default="quick")
    parser.add_argument("--set", dest="sets", action="append", default=[])
    parser.add_argument("-o", "--output", type=Path)
    args = parser.parse_args()
    torch.set_num_threads(1)
    steps = [float(h) for h in args.steps.split(",")]
    recipe = load_recipe(args.task, args.profile, args.sets)
    model, _ = load_prior(recipe.prior.weights or None)
    cond = torch.from_numpy(np.load(task_embedding_path(args.task)))
    rows = []
    for seed in range(args.n):
        start = time.perf_counter()
        x0 = sample(model, cond, n=1, steps=recipe.prior.steps, method=recipe.prior.sampler,
                    guidance=recipe.prior.guidance_scale, generator=torch.Generator().manual_seed(seed),
                    precision=recipe.prior.precision).x0[0].numpy().astype(np.float64)
        robotizer = RunRobotizer(recipe, where=f"seed {seed}")
        try:
            base = robotizer(x0)
        except DiffusebotError as exc:
            print(f"seed {seed}: {exc}", flush=True)
            continue
        objective = TaskObjective(recipe)
        _, score, grad = design_gradient(objective, base, torch.tensor(x0, dtype=torch.float32),
                                         recipe.codesign.gradient_map, recipe.robotize.kernel_alpha)
        g = grad.double().numpy()
        rms = float(np.sqrt(np.mean(g**2)))
        if rms == 0:
            print(f"seed {seed}: zero gradient", flush=True)
            continue
        unit = g / rms
        rand = np.random.default_rng(seed).standard_normal(x0.shape)
        rand /= np.sqrt(np.mean(rand**2))
        row = {"seed": seed, "score": score, "grad_rms": rms, "changes": {}}
        for h in steps:
            moves = {"descent": -unit, "ascent": unit, "random": rand}
            row["changes"][str(h)] = {d: score_of(objective, robotizer, base, x0 + h * moves[d]) - score for d in DIRECTIONS}
            # first-order prediction of the loss change along -g, as a score change (score = -loss here)
            row["changes"][str(h)]["predicted"] = h * rms * x0.size
        rows.append(row)
        print(f"seed {seed}: score {score:.5f}, |g| rms {rms:.3g}, "
              + "; ".join(f"h={h}: " + ", ".join(f"{d} {row['changes'][str(h)][d]:+.5f}" for d in DIRECTIONS + ("predicted",))
                          for h in steps) + f" ({time.perf_counter() - start:.0f} s)", flush=True)
    summary = {}
    for h in steps:
        ch = {d: np.array([r["changes"][str(h)][d] for r in rows]) for d in DIRECTIONS}
        summary[str(h)] = {f"{a} - {b}": paired(ch[a], ch[b])
                           for a, b in (("descent", "random"), ("descent", "ascent"), ("random", "ascent"))}
        for name, r in summary[str(h)].items():
            print(f"h={h} {name}: {describe(r)}")
    if args.output:
        args.output.write_text(json.dumps({"task": args.task, "profile": args.profile, "sets": args.sets,
                                           "steps": steps, "rows": rows, "summary": summary}, indent=1))


if __name__ == "__main__":
    main()
