"""Is a robot the solid of its sample? Per sample: the normal estimator robotizing used, the
particles, the share of the workspace the solid fills, and the share of the sample's points within
two particle spacings of the solid's surface (its vertices).

Usage: python benchmarks/robotize_faithful.py --task crawling [--condition null|shipped|RUN.json]
           [--seeds 12] [--profile quick]
``RUN.json`` is an ``eo_vs_null.py`` result: the first run's c of the task. A sample robotizing
refuses is printed with its one-line reason.
"""

import argparse
import json

import numpy as np
import torch
from scipy.spatial import cKDTree

from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.prior.generate import task_embedding_path
from diffusebot_cli.prior.sampler import sample
from diffusebot_cli.prior.weights import load_prior
from diffusebot_cli.recipes import load_recipe
from diffusebot_cli.robotize.points import robotize_points
from diffusebot_cli.robotize.robot import particle_spacing


def condition(task: str, name: str) -> torch.Tensor | None:
    if name == "null":
        return None
    if name == "shipped":
        return torch.from_numpy(np.load(task_embedding_path(task)).astype(np.float32))
    runs = json.loads(open(name).read())["tasks"][task]["runs"]
    return torch.tensor(runs[sorted(runs)[0]]["embedding"], dtype=torch.float32)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--task", default="crawling")
    parser.add_argument("--condition", default="shipped")
    parser.add_argument("--seeds", type=int, default=12)
    parser.add_argument("--profile", default="quick")
    args = parser.parse_args()
    torch.set_num_threads(1)
    model, _ = load_prior()
    recipe = load_recipe(args.task, args.profile)
    cond, spacing = condition(args.task, args.condition), particle_spacing(recipe)
    for seed in range(args.seeds):
        x = sample(model, cond, n=1, steps=recipe.prior.steps, method=recipe.prior.sampler,
                   guidance=recipe.prior.guidance_scale, precision=recipe.prior.precision,
                   generator=torch.Generator().manual_seed(seed)).x0[0].numpy()
        try:
            robot = robotize_points(x, recipe, where="sample")
        except DiffusebotError as exc:
            print(f"{args.task} {args.condition} seed {seed}: refused: {exc}", flush=True)
            continue
        core = (np.asarray(x, np.float64)[robot.core_mask] - robot.normalisation_center) * robot.normalisation_scale
        near = np.mean(cKDTree(np.asarray(robot.mesh.vertices)).query(core)[0] < 2 * spacing)
        share = abs(robot.mesh.volume) / np.prod(recipe.setup.workspace)
        print(f"{args.task} {args.condition} seed {seed}: {robot.normal_estimator}, {len(robot.positions)} particles, "
              f"fills {share:.2%} of the workspace, {near:.0%} of the points within 2 spacings", flush=True)


if __name__ == "__main__":
    main()
