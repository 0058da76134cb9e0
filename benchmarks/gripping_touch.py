"""How often a gripper finger from the prior touches the object: the gripping setup's sanity check.

Usage: python benchmarks/gripping_touch.py [--n 20] [--seed 0] [--workers 2]
Draws ``n`` null-condition samples with the seeds Table 1's "none" row uses (``seed + i``),
robotizes each as the gripping finger, simulates it with the prescribed controller and reports
how many move the object (its centre of mass displaced by more than 1e-4 at some frame), the
lift at frame 50 (the fingers closed), the lift at the last frame (after the release) and the
metric (the lift at ``setup.lift_frame``). Runs against
whatever ``diffusebot_cli`` is importable, so ``PYTHONPATH=<old checkout>`` measures older code.
"""

import argparse
import json
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import torch

from diffusebot_cli.prior.sampler import sample
from diffusebot_cli.prior.weights import load_prior
from diffusebot_cli.recipes import load_recipe

TOUCH = 1e-4


def score(points: np.ndarray) -> dict:
    from diffusebot_cli.design.objective import robot_spec
    from diffusebot_cli.robotize.points import robotize_points
    from diffusebot_cli.sim.tasks import get_task

    torch.set_num_threads(1)
    recipe = load_recipe("gripping", "quick")
    task = get_task("gripping")
    robot = robotize_points(points, recipe, where="sample")
    episode = task.build(robot_spec(robot), recipe, arch="cpu")
    with torch.no_grad():
        traj = episode.run()
    cube = episode.sim.particles.body == 1
    c = traj.positions()[:, cube].double().mean(1).numpy()
    moved = np.linalg.norm(c - c[0], axis=1)
    finger = np.asarray(robot.positions)
    return {
        "failed": bool(traj.failed),
        "touched": bool(moved.max() > TOUCH),
        "lift_50": float(c[min(50, len(c) - 1), 1] - c[0, 1]),
        "lift_last": float(c[-1, 1] - c[0, 1]),
        "metric": float(task.metric(traj, episode)),
        "finger_height": float(np.ptp(finger[:, 1])),
    }


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--n", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    recipe = load_recipe("gripping", "quick")
    model, _ = load_prior()
    cond = torch.zeros(model.config.cond_dim)
    clouds = [
        sample(model, cond, n=1, steps=recipe.prior.steps, method=recipe.prior.sampler,
               guidance=recipe.prior.guidance_scale, generator=torch.Generator().manual_seed(args.seed + i),
               precision=recipe.prior.precision).x0[0].numpy()
        for i in range(args.n)
    ]
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(score, clouds))
    touched = sum(r["touched"] for r in rows)
    lifts = np.array([r["lift_50"] for r in rows])
    last = np.array([r["lift_last"] for r in rows])
    metrics = np.array([r["metric"] for r in rows])
    print(json.dumps(rows))
    print(f"touched {touched} of {len(rows)}; lift at frame 50 mean {lifts.mean():.5f} sd {lifts.std(ddof=1):.5f} "
          f"(max {lifts.max():.5f}); at the last frame mean {last.mean():.5f} sd {last.std(ddof=1):.5f}; "
          f"metric mean {metrics.mean():.5f}; finger height median {np.median([r['finger_height'] for r in rows]):.4f}")


if __name__ == "__main__":
    main()
