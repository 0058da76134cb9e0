"""Does a robot change continuously with its sample? Label agreement and score change under a
small perturbation of the sample (the loops issue's continuity check).

Usage: python benchmarks/robotize_continuity.py [--tasks crawling,hurdling] [--seeds 4] [--noise 1e-4]
    [--set key=value ...] [-o OUT.jsonl]
For each task and seed: a sample from the task's shipped embedding, the same sample plus Gaussian
noise of ``noise`` times the body's size; both robotized (a fresh k-means for the plain labels, a
``RunRobotizer`` for the carried ones), both simulated with the prescribed controller. Prints the
particle counts, the share of labels that agree (by nearest neighbour), the filled volume's change,
how many surface normals flipped sign and the score change; ``-o`` appends one JSON line per seed.
"""

import argparse
import json

import numpy as np
import torch

from diffusebot_cli.design.objective import robot_spec
from diffusebot_cli.prior.generate import task_embedding_path
from diffusebot_cli.prior.sampler import sample
from diffusebot_cli.prior.weights import load_prior
from diffusebot_cli.recipes import load_recipe
from diffusebot_cli.robotize.points import RunRobotizer, carry_labels, robotize_points
from diffusebot_cli.sim.simulate import evaluate


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--tasks", default="crawling,hurdling")
    parser.add_argument("--seeds", type=int, default=4)
    parser.add_argument("--noise", type=float, default=1e-4)
    parser.add_argument("--set", dest="sets", action="append", default=[], help="recipe override, key=value")
    parser.add_argument("-o", "--out", default=None, help="append one JSON line per task and seed")
    args = parser.parse_args()
    torch.set_num_threads(1)
    model, _ = load_prior()
    for task in args.tasks.split(","):
        recipe = load_recipe(task, "quick", args.sets)
        cond = torch.from_numpy(np.load(task_embedding_path(task)))
        for seed in range(args.seeds):
            x = sample(model, cond, n=1, steps=recipe.prior.steps, method=recipe.prior.sampler,
                       guidance=recipe.prior.guidance_scale, precision=recipe.prior.precision,
                       generator=torch.Generator().manual_seed(seed)).x0[0].numpy()
            noisy = x + np.random.default_rng(seed).normal(0, args.noise * np.ptp(x, axis=0).max(), x.shape)
            run = RunRobotizer(recipe)
            first, carried = run(x), run(noisy.astype(np.float32))
            plain = robotize_points(noisy.astype(np.float32), recipe)
            agree_plain = np.mean(carry_labels(first.positions, first.actuator, plain.positions) == plain.actuator)
            agree_carried = np.mean(carry_labels(first.positions, first.actuator, carried.positions) == carried.actuator)
            s0 = evaluate(robot_spec(first), recipe, arch="cpu").metric
            s1 = evaluate(robot_spec(carried), recipe, arch="cpu").metric
            fill = float(carried.fill.sum() / first.fill.sum() - 1)
            a, b = first.surface.normals, carried.surface.normals
            flips = int(np.sum(np.einsum("ij,ij->i", a, b) < 0)) if a.shape == b.shape else None
            print(f"{task} seed {seed}: particles {len(first.positions)} -> {len(plain.positions)}; labels agreeing "
                  f"plain {agree_plain:.3f}, carried {agree_carried:.3f}; volume {fill:+.2%}; normals flipped "
                  f"{flips} of {len(a)}; score {s0:.5f} -> {s1:.5f} ({abs(s1 - s0) / max(abs(s0), 1e-12):.1%})", flush=True)
            if args.out:
                row = dict(task=task, seed=seed, sets=args.sets, noise=args.noise,
                           normals=[first.normal_estimator, carried.normal_estimator],
                           agree_plain=float(agree_plain), agree_carried=float(agree_carried), volume_change=fill,
                           normals_flipped=flips, score=float(s0), score_noisy=float(s1))
                with open(args.out, "a") as f:
                    f.write(json.dumps(row) + "\n")


if __name__ == "__main__":
    main()
