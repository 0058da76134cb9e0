"""Which of a baseline's freedoms carries its optimisation's gain: the shape, the material and
actuator layout, or the controller?

A Table 2 baseline attempt co-optimises, with the simulator's gradient, every channel of its
representation (occupancy, stiffness, actuator-group membership) and the controller (Adam at
``codesign.gamma``). DiffuseBot's co-design moves only the shape (through the diffusion) and the
controller; its robotizing fixes the actuator layout and the stiffness. This reruns the Table 2
attempts of one baseline whose design is made from per-site logits (particle, voxel, implicit,
cppn) on the same run seeds with some freedoms held at their random start: the held channels of
the logits are the start's at every step, with no gradient through them (for particle and voxel,
whose logits are per-channel maps of their parameters, those parameters never move; for the
implicit function and the CPPN the shared network still moves the free channels):

* ``shape_control``: occupancy and the controller move; stiffness and membership held;
* ``shape``: occupancy alone moves (stiffness, membership and the controller held);
* ``layout_control``: stiffness, membership and the controller move; occupancy held;
* ``all`` (not run by default): nothing held, which must give the cell's own scores;
* ``start``: the attempt's initial design, before any step (``baseline_start.py``'s score), so
  that arm - start is what an arm's steps added, attempt by attempt.

Attempt i starts from the same initialisation as the Table 2 cell's attempt i (run seed
``seed + i``), so each arm pairs seed by seed with the cell (``placebo_table.py``, the cell's
mode ``cell``):

    python benchmarks/baseline_freedoms.py --task crawling --method voxel --workers 2 \\
        -o results/standard_amd/baseline_freedoms/crawling_voxel.json

The file holds the key parts of the Table 2 cell it pairs with (recipe, seed, n, code); a later
run with other ``--arms`` adds them to it, and one of other content is refused.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import functools
import json
import time
from collections.abc import Iterator
from pathlib import Path

import torch
from baseline_start import StartScore, start_score

from diffusebot_cli.artifacts import atomic_path
from diffusebot_cli.design.baselines import run as baseline_run
from diffusebot_cli.design.baselines.simulate import Simulator
from diffusebot_cli.design.objective import EvalResult
from diffusebot_cli.recipes import Recipe, recipe_to_dict

# arm -> (raw channels held at their start, controller held)
ARMS = {
    "all": (slice(0, 0), False),  # nothing held: the Table 2 cell's own attempts (a check of this script)
    "shape_control": (slice(1, None), False),
    "shape": (slice(1, None), True),
    "layout_control": (slice(0, 1), False),
}
START = "start"
METHODS = ("particle", "voxel", "implicit", "cppn")  # DiffAqua's design is not made from logits


@contextlib.contextmanager
def holding(channels: slice) -> Iterator[list[tuple[torch.nn.Module, torch.Tensor]]]:
    """Within it, every representation ``run_baseline`` builds gives its start's values on the raw
    design ``channels`` (axis 1 of ``logits()``) at every step, and no gradient through them; the
    other channels are its own. Yields the list of (representation, its logits at the start)
    built so far."""
    build = baseline_run.build_representation
    built: list[tuple[torch.nn.Module, torch.Tensor]] = []

    def held_build(*args, **kwargs):
        rep = build(*args, **kwargs)
        own = rep.logits
        with torch.no_grad():
            start = own().clone()
        free = torch.ones(start.shape[1], dtype=start.dtype)
        free[channels] = 0.0
        # exactly the start on held channels (0 * x + s) and the own values elsewhere (x + 0 * s)
        rep.logits = lambda: own() * free + start * (1.0 - free)
        built.append((rep, start))
        return rep

    baseline_run.build_representation = held_build  # what _one_init calls
    try:
        yield built
    finally:
        baseline_run.build_representation = build


def held_score(method: str, recipe: Recipe, simulator: Simulator, seed: int, arm: str) -> EvalResult:
    """The Table 2 attempt of ``method`` from run seed ``seed`` (``BaselineAttempt``'s), with the
    freedoms ``arm`` names held at their start; arm ``start``: its initial design's score."""
    if arm == START:
        return start_score(method, recipe, simulator, seed)
    channels, hold_controller = ARMS[arm]
    if hold_controller:  # run_baseline builds no controller optimiser at gamma 0
        recipe = dataclasses.replace(recipe, codesign=dataclasses.replace(recipe.codesign, gamma=0.0))
    with holding(channels):
        result = baseline_run.run_baseline(method, recipe, seed=int(seed), inits=1, simulator=simulator)
    return EvalResult(score=result.score, message=result.failure)


class HeldAttempt(StartScore):
    """:func:`held_score` as an evaluator for ``evaluate_all`` (the simulator built once per worker)."""

    def __init__(self, method: str, config: dict, arch: str, arm: str):
        super().__init__(method, config, arch)
        self.arm = arm

    def __call__(self, seed: int) -> EvalResult:
        return held_score(self.method, self.recipe, self.simulator, seed, self.arm)


def main() -> None:
    from diffusebot_cli.runs.cells import TableRun
    from diffusebot_cli.runs.evaluate import evaluate_all

    parser = argparse.ArgumentParser()
    parser.add_argument("--task", required=True)
    parser.add_argument("--method", default="voxel", choices=METHODS)
    parser.add_argument("--profile", default="standard")
    parser.add_argument("--seed", type=int, default=0, help="run seed of attempt 0 (Table 2's --seed)")
    parser.add_argument("--n", type=int, default=20, help="attempts (Table 2's --n)")
    parser.add_argument("--arms", default="shape_control,shape,layout_control", help=f"some of {START}, {', '.join(ARMS)}")
    parser.add_argument("--workers", type=int, default=0)
    parser.add_argument("-o", "--output", type=Path, required=True)
    args = parser.parse_args()
    arms = [a.strip() for a in args.arms.split(",") if a.strip()]
    unknown = [a for a in arms if a not in (START, *ARMS)]
    if unknown:
        parser.error(f"--arms: unknown {', '.join(unknown)} (expected some of {START}, {', '.join(ARMS)})")
    run = TableRun(args.output.parent, profile=args.profile, n=args.n, seed=args.seed)
    recipe = run.recipe(args.task)
    out = {"task": args.task, "profile": args.profile, "seed": args.seed, "n": args.n, "table_folder": None,
           "method": args.method, "parts": {**run.key_parts(args.task, None), "baseline": args.method},  # the cell's
           "scores": {}, "wall_s": {}}
    if args.output.exists():  # add these arms to the file's, never mix attempts of other content
        kept = json.loads(args.output.read_text())
        if any(kept.get(k) != out[k] for k in ("task", "profile", "seed", "n", "method", "parts")):
            parser.error(f"{args.output} holds attempts of other content (task, method, seed, n or key parts): "
                         "name another file")
        out["scores"], out["wall_s"] = kept["scores"], kept["wall_s"]
    for arm in arms:
        start = time.perf_counter()
        results = evaluate_all(functools.partial(HeldAttempt, args.method, recipe_to_dict(recipe), recipe.sim.arch, arm),
                               [args.seed + i for i in range(args.n)], workers=args.workers,
                               description=f"{args.task}: {args.method}, {arm}")
        out["scores"][arm] = [r.score for r in results]
        out["wall_s"][arm] = time.perf_counter() - start
        print(f"{arm}: mean {sum(out['scores'][arm]) / args.n:.4f} ({out['wall_s'][arm]:.0f} s)", flush=True)
        args.output.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(args.output) as tmp:  # after every arm, so an interrupted run keeps what it made
            tmp.write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
