"""How far does a small step of the condition move a seeded sample, and its score?

Usage: python benchmarks/condition_sensitivity.py [--task crawling] [--n 12] [--radii 0.05,0.5,5]
           [--direction-from EO.json --run 0] [--profile standard] [--set key=value ...] [--workers 1]
           [--chamfer-only] [-o sensitivity.json]
For each radius r: the n seeded samples (seeds 0..n-1, the same x_T and sampler noise) at c = r u
and at the null condition, u a unit direction (an EO run's final c from an ``eo_vs_null.py`` file,
or a fixed random direction). Prints per radius the Chamfer distance of each seed's sample to its
null-condition sample, as a share of the median distance between two different seeds' null samples
(0: the same shape, 1: as different as two unrelated samples), and the correlation of the seeds'
scores with their null scores (1: the step keeps each seed's score, 0: it re-rolls them), with
the paired score difference (``--chamfer-only``: no scores). Embedding optimisation's paired test can only resolve a step whose
scores stay correlated with its origin's.
"""

import argparse
import json
from pathlib import Path

import numpy as np
import torch

from diffusebot_cli.design.objective import evaluator_factory
from diffusebot_cli.design.stats import describe, paired
from diffusebot_cli.prior.evaluate import chamfer_matrix
from diffusebot_cli.prior.sampler import sample
from diffusebot_cli.prior.weights import load_prior
from diffusebot_cli.recipes import load_recipe
from diffusebot_cli.runs.evaluate import evaluate_all


def random_direction(dim: int) -> np.ndarray:
    """The fixed random unit direction of c (numpy seed 0) that the sensitivity runs step along."""
    u = np.random.default_rng(0).standard_normal(dim)
    return (u / np.linalg.norm(u)).astype(np.float32)


def seeded_sample(model, recipe, c: np.ndarray, seed: int) -> torch.Tensor:
    """Seed ``seed``'s sample at condition ``c`` (batch of one: its x_T and noise whatever else is drawn)."""
    return sample(model, torch.from_numpy(c), n=1, steps=recipe.prior.steps, method=recipe.prior.sampler,
                  guidance=recipe.prior.guidance_scale, generator=torch.Generator().manual_seed(seed),
                  precision=recipe.prior.precision).x0[0].float()


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--task", default="crawling")
    parser.add_argument("--n", type=int, default=12)
    parser.add_argument("--radii", default="0.05,0.5,5")
    parser.add_argument("--direction-from", type=Path, help="an eo_vs_null.py JSON: the direction of a run's final c")
    parser.add_argument("--run", default="0", help="which run of --direction-from")
    parser.add_argument("--profile", default="standard")
    parser.add_argument("--set", dest="sets", action="append", default=[])
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--chamfer-only", action="store_true", help="measure the samples only, score nothing")
    parser.add_argument("-o", "--output", type=Path)
    args = parser.parse_args()
    torch.set_num_threads(1)

    recipe = load_recipe(args.task, args.profile, args.sets)
    model, _ = load_prior(recipe.prior.weights or None)
    dim = model.config.cond_dim
    if args.direction_from:
        u = np.asarray(json.loads(args.direction_from.read_text())["tasks"][args.task]["runs"][args.run]["embedding"])
        u = (u / np.linalg.norm(u)).astype(np.float32)
        source = f"{args.direction_from} run {args.run}"
    else:
        u = random_direction(dim)
        source = "random (numpy seed 0)"

    def samples(c: np.ndarray) -> torch.Tensor:
        return torch.stack([seeded_sample(model, recipe, c, i) for i in range(args.n)])

    def scores(points: torch.Tensor) -> list[float]:
        if args.chamfer_only:
            return []
        results = evaluate_all(evaluator_factory(recipe), list(points.numpy()), workers=args.workers,
                               description=f"{args.task}: scoring samples")
        return [r.score for r in results]

    null_points = samples(np.zeros(dim, np.float32))
    between = chamfer_matrix(null_points, null_points).numpy()
    unrelated = float(np.median(between[~np.eye(args.n, dtype=bool)]))
    null = scores(null_points)
    result = {"task": args.task, "profile": args.profile, "sets": args.sets, "n": args.n, "direction": source,
              "null": null, "unrelated_chamfer": unrelated, "radii": {}}
    print(f"{args.task}: direction {source}; median Chamfer between two seeds' null samples {unrelated:.4g}")
    for r in (float(v) for v in args.radii.split(",")):
        points = samples(r * u)
        moved = torch.diagonal(chamfer_matrix(points, null_points)).numpy() / unrelated
        moved_scores = scores(points)
        line = (f"|c| = {r:g}: Chamfer to the null sample {np.median(moved):.3f} of two unrelated samples' (median; "
                f"min {moved.min():.3f}, max {moved.max():.3f})")
        result["radii"][str(r)] = {"chamfer_share": moved.tolist(), "scores": moved_scores}
        if moved_scores:
            diff = paired(moved_scores, null)
            corr = float(np.corrcoef(moved_scores, null)[0, 1])
            result["radii"][str(r)].update(corr=corr, vs_null=diff)
            line += f"; score correlation with null {corr:+.2f}; c - null {describe(diff)}"
        print(line, flush=True)
        if args.output:
            args.output.write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
