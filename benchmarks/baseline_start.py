"""Where each Table 2 baseline starts: the score of every attempt's initial design, before any step.

Attempt i of a Table 2 baseline cell co-optimises one initialisation from run seed ``seed + i``.
This scores that same initial design (step 0 of the attempt, forward only), so that per attempt
``final - start`` is what the simulator-gradient optimisation gained, paired exactly. Beside the
prior's own samples (Table 1's none row) it says whether a baseline is ahead of DiffuseBot by where
its representation starts or by what its optimisation adds (``benchmarks/table_limits.py --table2``).

    python benchmarks/baseline_start.py --task balancing --profile standard --workers 2 \
        -o results/standard/baseline_start/balancing.json

The file holds each method's start scores and the key parts of the Table 2 cells they pair with
(recipe, seed, n, code), so a reader can refuse a file measured on other content.
"""

from __future__ import annotations

import argparse
import functools
import json
import time
from pathlib import Path

from diffusebot_cli.artifacts import atomic_path
from diffusebot_cli.design.baselines.run import (
    METHODS,
    Simulator,
    _init_seed,
    _one_init,
    check_method,
    workspace_lattice,
)
from diffusebot_cli.design.objective import EvalResult
from diffusebot_cli.recipes import Recipe, recipe_from_dict, recipe_to_dict


def start_score(method: str, recipe: Recipe, simulator: Simulator, seed: int) -> EvalResult:
    """The score of the initial design of the Table 2 attempt from run seed ``seed``: that attempt's
    own step 0 (``_one_init`` with no gradient step: one forward simulation)."""
    result = _one_init(check_method(method), recipe, workspace_lattice(recipe), simulator, 0, _init_seed(seed, 0), None)
    return EvalResult(score=result.score, message=result.failure)


class StartScore:
    """:func:`start_score` as an evaluator for ``evaluate_all`` (the simulator built once per worker)."""

    def __init__(self, method: str, config: dict, arch: str):
        from diffusebot_cli.design.baselines.simulate import TaskSimulator
        from diffusebot_cli.sim.runtime import check_arch

        self.method, self.recipe = method, recipe_from_dict(config)
        self.simulator = TaskSimulator(self.recipe, arch=check_arch(arch))

    def __call__(self, seed: int) -> EvalResult:
        return start_score(self.method, self.recipe, self.simulator, int(seed))


def main() -> None:
    from diffusebot_cli.runs.cells import TableRun
    from diffusebot_cli.runs.evaluate import evaluate_all

    parser = argparse.ArgumentParser()
    parser.add_argument("--task", required=True)
    parser.add_argument("--profile", default="standard")
    parser.add_argument("--seed", type=int, default=0, help="run seed of attempt 0 (Table 2's --seed)")
    parser.add_argument("--n", type=int, default=20, help="attempts per method (Table 2's --n)")
    parser.add_argument("--methods", default=",".join(METHODS))
    parser.add_argument("--workers", type=int, default=0)
    parser.add_argument("-o", "--output", type=Path, required=True)
    args = parser.parse_args()
    run = TableRun(args.output.parent, profile=args.profile, n=args.n, seed=args.seed)
    recipe = run.recipe(args.task)
    out = {"task": args.task, "profile": args.profile, "parts": run.key_parts(args.task, None), "scores": {},
           "wall_s": {}}
    for method in (m.strip() for m in args.methods.split(",") if m.strip()):
        start = time.perf_counter()
        results = evaluate_all(functools.partial(StartScore, check_method(method), recipe_to_dict(recipe),
                                                 recipe.sim.arch),
                               [args.seed + i for i in range(args.n)], workers=args.workers,
                               description=f"{args.task}: {method} starts")
        out["scores"][method] = [r.score for r in results]
        out["wall_s"][method] = time.perf_counter() - start
        print(f"{method}: start mean {sum(out['scores'][method]) / args.n:.4f} ({out['wall_s'][method]:.0f} s)")
    args.output.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(args.output) as tmp:
        tmp.write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
