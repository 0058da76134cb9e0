"""Why a seed's score moves under a step of the condition too small to move its shape.

Usage: python benchmarks/score_continuity.py [--task crawling] [--seeds 3,19] [--radius 0.001]
           [--profile standard] [--set key=value ...] [-o continuity.json]
For each seed: the sample at the null condition (a) and at c = radius u (b), u the fixed random
direction of ``condition_sensitivity.py`` (numpy seed 0), both with the seed's x_T and sampler
noise. Robotizes both and prints how far the points moved, the normal estimator each robot used,
the particles only one robot has and the fill change on the lattice sites both share, the actuator
labels that differ on those sites, and the scores of a, of b, and of a's robot with its positions
jittered by 1e-5 and its fills by 1% (the simulator's own sensitivity, for scale).
"""

import argparse
import json
from pathlib import Path

import numpy as np
import torch
from condition_sensitivity import random_direction, seeded_sample  # this folder: run as a script

from diffusebot_cli.design.objective import robot_spec
from diffusebot_cli.prior.weights import load_prior
from diffusebot_cli.recipes import load_recipe
from diffusebot_cli.robotize.points import robotize_points
from diffusebot_cli.robotize.robot import particle_spacing
from diffusebot_cli.sim.simulate import evaluate
from diffusebot_cli.sim.tasks import RobotSpec


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--task", default="crawling")
    parser.add_argument("--seeds", default="3,19")
    parser.add_argument("--radius", type=float, default=0.001)
    parser.add_argument("--profile", default="standard")
    parser.add_argument("--set", dest="sets", action="append", default=[])
    parser.add_argument("-o", "--output", type=Path)
    args = parser.parse_args()
    torch.set_num_threads(1)

    recipe = load_recipe(args.task, args.profile, args.sets)
    model, _ = load_prior(recipe.prior.weights or None)
    u = random_direction(model.config.cond_dim)
    h = particle_spacing(recipe)
    rng = np.random.default_rng(0)

    def draw(c: np.ndarray, seed: int) -> np.ndarray:
        return seeded_sample(model, recipe, c, seed).numpy().astype(np.float64)

    def score(spec: RobotSpec) -> float:
        return float(evaluate(spec, recipe).metric)

    rows = []
    for seed in (int(s) for s in args.seeds.split(",")):
        a, b = draw(np.zeros_like(u), seed), draw(args.radius * u, seed)
        ra, rb = robotize_points(a, recipe), robotize_points(b, recipe)
        sites_a = {tuple(np.round(p / h - 0.5).astype(int)): i for i, p in enumerate(ra.positions)}
        sites_b = {tuple(np.round(p / h - 0.5).astype(int)): i for i, p in enumerate(rb.positions)}
        shared = sorted(set(sites_a) & set(sites_b))
        ia, ib = [sites_a[k] for k in shared], [sites_b[k] for k in shared]
        fill_change = np.abs(ra.fill[ia] - rb.fill[ib])
        jittered = RobotSpec(ra.positions + 1e-5 * rng.standard_normal(ra.positions.shape).astype(np.float32),
                             ra.actuator, ra.fibre, ra.stiffness, ra.fill)
        refilled = RobotSpec(ra.positions, ra.actuator, ra.fibre, ra.stiffness,
                             np.clip(ra.fill * (1 + 0.01 * rng.standard_normal(len(ra.fill))), 1e-3, 1).astype(np.float32))
        moved = np.abs(a - b).max(axis=1)
        row = {
            "seed": seed,
            "point_move_median": float(np.median(moved)), "point_move_max": float(moved.max()),
            "extent": np.ptp(a, axis=0).tolist(),
            "estimators": [ra.normal_estimator, rb.normal_estimator],
            "particles": [len(ra.positions), len(rb.positions)],
            "only_a": len(sites_a) - len(shared), "only_b": len(sites_b) - len(shared),
            "shared_fill_change_max": float(fill_change.max()), "shared_fill_change_over_0.05": int((fill_change > 0.05).sum()),
            "shared_labels_differ": int((ra.actuator[ia] != rb.actuator[ib]).sum()),
            "score_a": score(robot_spec(ra)), "score_b": score(robot_spec(rb)),
            "score_a_positions_jittered_1e-5": score(jittered), "score_a_fills_jittered_1pct": score(refilled),
        }
        rows.append(row)
        print(json.dumps(row), flush=True)
    if args.output:
        args.output.write_text(json.dumps({"task": args.task, "profile": args.profile, "sets": args.sets,
                                           "radius": args.radius, "seeds": rows}, indent=1))


if __name__ == "__main__":
    main()
