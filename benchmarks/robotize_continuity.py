"""Does a robot change continuously with its sample? Label agreement and score change under a
small perturbation of the sample (the loops issue's continuity check).

Usage: python benchmarks/robotize_continuity.py [--tasks crawling,hurdling] [--seeds 4] [--noise 1e-4]
For each task and seed: a sample from the task's shipped embedding, the same sample plus Gaussian
noise of ``noise`` times the body's size; both robotized (a fresh k-means for the plain labels, a
``RunRobotizer`` for the carried ones), both simulated with the prescribed controller. Prints the
particle counts, the share of labels that agree (by nearest neighbour) and the score change.
"""

import argparse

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
            print(f"{task} seed {seed}: particles {len(first.positions)} -> {len(plain.positions)}; labels agreeing "
                  f"plain {agree_plain:.3f}, carried {agree_carried:.3f}; score {s0:.5f} -> {s1:.5f} "
                  f"({abs(s1 - s0) / max(abs(s0), 1e-12):.1%})", flush=True)


if __name__ == "__main__":
    main()
