"""Why the particle baseline leads balancing and gripping: its starts against the prior's samples,
each varied in one property (stiffness, fill, outline, placement).

Table 2's particle baseline starts at 0.69 on balancing (0.016 on gripping) where the prior's
samples score 0.20 (0.007) and the paper's particle baseline scores 0.040 (-0.010)
(``benchmarks/baseline_start.py``). This scores, on the same seeds,

- the particle starts as they are (attempt i's step 0), with every site's stiffness set to the
  recipe's (``uniform stiffness``), and with every workspace site filled (``solid block``);
- the prior's null-condition samples (Table 1's none row) as they are, with their bounding box
  filled solid (``bounding block``: their outline and size kept, their shape lost) and, on
  balancing, placed over the stick by their centre of mass instead of their bounding box's centre
  (``centred by mass``);

and records per design its horizontal centre-of-mass offset from its bounding box's centre, its
size and its share of its bounding box. A variant that moves the score from one family's level to
the other's names the property that decides it. A block's actuators are laid out as the
robotizer lays out a sample's.

    python benchmarks/start_variants.py --task balancing --profile standard --workers 2 \
        -o results/standard/baseline_start/balancing_variants.json
    python benchmarks/start_variants.py --task gripping --picture docs/img/gripping_starts.png
"""

from __future__ import annotations

import argparse
import functools
import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch
from table_limits import paired_text

from diffusebot_cli.artifacts import atomic_path
from diffusebot_cli.design.baselines.representations import materialize
from diffusebot_cli.design.baselines.run import _init_seed, build_representation, design_robot, workspace_lattice
from diffusebot_cli.design.objective import EvalResult, robot_spec, worst_score
from diffusebot_cli.design.stats import describe, paired
from diffusebot_cli.lattice import particle_lattice
from diffusebot_cli.recipes import Recipe, recipe_from_dict, recipe_to_dict
from diffusebot_cli.robotize.actuators import assign_actuators
from diffusebot_cli.sim.tasks import RobotSpec, Task, get_task
from diffusebot_cli.sim.tasks.balancing import Balancing
from diffusebot_cli.sim.tasks.base import solid_bounds, spacing_of

TASKS = ("balancing", "gripping")


def variants(task: str) -> dict[str, tuple[str, ...]]:
    prior = ("as is", "bounding block") + (("centred by mass",) if task == "balancing" else ())
    return {"particle": ("as is", "uniform stiffness", "solid block"), "prior": prior}


class CentredByMass(Balancing):
    """Balancing with the robot's centre of mass, not its bounding box's centre, over the stick."""

    def placement(self, robot: RobotSpec, recipe) -> np.ndarray:
        offset = super().placement(robot, recipe)
        com = np.average(robot.positions, axis=0, weights=robot.fill)
        offset[[0, 2]] = -com[[0, 2]]
        return offset


def block(lo: np.ndarray, hi: np.ndarray, recipe: Recipe) -> RobotSpec:
    """Every lattice site of the box ``[lo, hi]``, full, at the recipe's stiffness."""
    x = particle_lattice(lo, hi, spacing_of(recipe))
    st = recipe.setup
    groups = int(st.actuator_groups) if st.controller.kind != "none" else 0
    actuator, fibre = assign_actuators(x, groups, st.actuator_axes, st.fibre_direction)
    return RobotSpec(x, actuator, fibre, np.full(len(x), recipe.sim.youngs_modulus))


def variant(robot: RobotSpec, name: str, recipe: Recipe) -> tuple[RobotSpec, Task]:
    task = get_task(recipe.task)
    if name == "uniform stiffness":
        return replace(robot, stiffness=np.full(len(robot.positions), recipe.sim.youngs_modulus)), task
    if name == "solid block":
        ws = np.asarray(recipe.setup.workspace, float)
        return block(-ws / 2, ws / 2, recipe), task
    if name == "bounding block":
        return block(*solid_bounds(robot, spacing_of(recipe)), recipe), task
    if name == "centred by mass":
        return robot, CentredByMass()
    return robot, task


def anatomy(robot: RobotSpec, recipe: Recipe) -> dict[str, float]:
    """Horizontal centre-of-mass offset from the bounding box's centre (balancing's stick axis), the
    bounding box's size and the share of it the particles fill."""
    h = spacing_of(recipe)
    lo, hi = solid_bounds(robot, h)
    com = np.average(robot.positions, axis=0, weights=robot.fill)
    off = com - (lo + hi) / 2
    return {"com_offset": float(np.hypot(off[0], off[2])), "width": float(max(hi[0] - lo[0], hi[2] - lo[2])),
            "height": float(hi[1] - lo[1]), "fill": float(robot.fill.sum() * h**3 / np.prod(hi - lo))}


class VariantScore:
    """One (design, variant) -> its score and anatomy, in a worker."""

    def __init__(self, config: dict):
        self.recipe = recipe_from_dict(config)

    def __call__(self, item: tuple[RobotSpec, str]) -> EvalResult:
        robot, ep, traj, score = simulate_variant(item[0], item[1], self.recipe)
        if traj.failed:
            return EvalResult(score=worst_score(self.recipe.task), failed=True, message=traj.failure)
        return EvalResult(score=score, message=json.dumps(anatomy(robot, self.recipe)))


def simulate_variant(design: RobotSpec, name: str, recipe: Recipe):
    """The variant ``name`` of ``design``, its episode, its forward rollout and its score (nan if it failed)."""
    robot, task = variant(design, name, recipe)
    ep = task.build(robot, recipe, arch=recipe.sim.arch)
    with torch.no_grad():
        traj = ep.run()
    return robot, ep, traj, float("nan") if traj.failed else task.metric(traj, ep)


def save_picture(path: Path, panels: list[tuple[str, RobotSpec, str]], recipe: Recipe) -> None:
    """Side views (x right, y up) of each panel's first frame and the frame its metric reads
    (gripping's lift frame, else the last), with its score."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, len(panels), figsize=(3.2 * len(panels), 6.2), dpi=110, sharex=True, sharey=True)
    for col, (label, design, name) in enumerate(panels):
        _, ep, traj, score = simulate_variant(design, name, recipe)
        body = ep.sim.particles.body
        scored = int(ep.info.get("lift_frame", ep.frames))
        for row, frame in enumerate((0, scored)):
            ax = axes[row, col]
            x = traj.states[frame][:, 0:3].numpy()
            ax.scatter(x[:, 0], x[:, 1], c=np.where(body == 0, "tab:blue", "tab:orange"), s=1, linewidths=0)
            for box in ep.sim.scene.colliders:
                c, h = np.asarray(box.center), np.asarray(box.half)
                ax.add_patch(plt.Rectangle((c[0] - h[0], c[1] - h[1]), 2 * h[0], 2 * h[1], color="0.5"))
            ax.set_aspect("equal")
            ax.set_title(f"{label}\nscore {score:.4f}" if row == 0 else f"frame {scored}", fontsize=9)
    axes[0, 0].set_ylabel("first frame: y")
    axes[1, 0].set_ylabel("scored frame: y")
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)


def particle_starts(recipe: Recipe, seed: int, n: int) -> list[RobotSpec]:
    """The initial designs of Table 2's particle attempts from run seeds seed..seed+n-1."""
    lattice = workspace_lattice(recipe)
    out = []
    for i in range(n):
        rep = build_representation("particle", recipe, lattice, torch.Generator().manual_seed(_init_seed(seed + i, 0)))
        with torch.no_grad():
            out.append(robot_spec(design_robot(recipe, lattice, materialize(rep(), recipe.baseline.threshold))))
    return out


def prior_samples(recipe: Recipe, seed: int, n: int) -> list[RobotSpec]:
    """Table 1's none row: sample i from x_T of seed + i at the null condition, robotized."""
    from diffusebot_cli.prior.sampler import sample
    from diffusebot_cli.prior.weights import load_prior
    from diffusebot_cli.robotize.points import robotize_points

    model, _ = load_prior(recipe.prior.weights or None)
    c = torch.zeros(model.config.cond_dim)  # the null condition, as Table 1's none row
    out = []
    for i in range(n):
        x0 = sample(model, c, n=1, steps=recipe.prior.steps, method=recipe.prior.sampler,
                    guidance=recipe.prior.guidance_scale, generator=torch.Generator().manual_seed(seed + i),
                    precision=recipe.prior.precision).x0[0].numpy()
        out.append(robot_spec(robotize_points(x0, recipe, where=f"sample {i}")))
    return out


def main() -> None:
    from diffusebot_cli.runs.cells import TableRun
    from diffusebot_cli.runs.evaluate import evaluate_all

    parser = argparse.ArgumentParser()
    parser.add_argument("--task", choices=TASKS, required=True)
    parser.add_argument("--profile", default="standard")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--n", type=int, default=20)
    parser.add_argument("--workers", type=int, default=0)
    parser.add_argument("--picture", type=Path, help="also draw one seed's designs (first and last frame) to this PNG")
    parser.add_argument("--picture-seed", type=int, default=0, help="which of the n seeds --picture draws")
    parser.add_argument("-o", "--output", type=Path, help="the scores' JSON (a Markdown table beside it); "
                        "without it only --picture is drawn")
    args = parser.parse_args()
    if not (args.output or args.picture):
        parser.error("give -o, --picture or both")
    run = TableRun(Path("."), profile=args.profile, n=args.n, seed=args.seed)
    recipe = run.recipe(args.task)
    torch.set_num_threads(1)
    out = {"task": args.task, "profile": args.profile, "parts": run.key_parts(args.task, None), "scores": {},
           "anatomy": {}, "wall_s": {}}
    n = args.n if args.output else args.picture_seed + 1
    families = {"particle": particle_starts(recipe, args.seed, n), "prior": prior_samples(recipe, args.seed, n)}
    if args.picture:
        i = args.picture_seed
        save_picture(args.picture, [(f"{f}: {v}, seed {args.seed + i}", families[f][i], v) for f, v in
                                    (("particle", "as is"), ("particle", "solid block"), ("prior", "as is"),
                                     ("prior", "bounding block"))], recipe)
    if not args.output:
        return
    for family, designs in families.items():
        for name in variants(args.task)[family]:
            start = time.perf_counter()
            results = evaluate_all(functools.partial(VariantScore, recipe_to_dict(recipe)), [(d, name) for d in designs],
                                   workers=args.workers, description=f"{family}: {name}")
            label = f"{family}: {name}"
            out["scores"][label] = [r.score for r in results]
            out["anatomy"][label] = [json.loads(r.message) if not r.failed else None for r in results]
            out["wall_s"][label] = time.perf_counter() - start
            print(f"{label}: mean {np.mean(out['scores'][label]):.4f} ({out['wall_s'][label]:.0f} s)", flush=True)
    out["paired"] = {}
    for family, names in variants(args.task).items():
        base = out["scores"][f"{family}: as is"]
        for name in names[1:]:
            r = paired(out["scores"][f"{family}: {name}"], base)
            out["paired"][f"{family}: {name} - as is"] = r
            print(f"{family}: {name} - as is: {describe(r)}")
    # two blocks that differ only in their extent: the workspace's and the sample's bounding box
    r = paired(out["scores"]["particle: solid block"], out["scores"]["prior: bounding block"])
    out["paired"]["particle: solid block - prior: bounding block"] = r
    print(f"particle: solid block - prior: bounding block: {describe(r)}")
    args.output.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(args.output) as tmp:
        tmp.write_text(json.dumps(out, indent=1))
    with atomic_path(args.output.with_suffix(".md")) as tmp:
        tmp.write_text(variants_table(out))


def variants_table(out: dict) -> str:
    """Markdown: each variant's score, its paired difference from its family's design as is, and
    the designs' mean anatomy."""
    lines = [f"| {out['task']}: design | score, mean ± sd (n) | - as is | centre-of-mass offset | width | "
             "height | share of its box filled |", "|---|---|---|---|---|---|---|"]
    for label, scores in out["scores"].items():
        r = out["paired"].get(f"{label} - as is")
        shape = [a for a in out["anatomy"][label] if a is not None]
        mean = {k: np.mean([a[k] for a in shape]) for k in ("com_offset", "width", "height", "fill")}
        lines.append(f"| {label} | {np.mean(scores):.4f} ± {np.std(scores, ddof=1):.4f} ({len(scores)}) | "
                     f"{paired_text(r) if r else '(as is)'} | {mean['com_offset']:.4f} | "
                     f"{mean['width']:.4f} | {mean['height']:.4f} | {mean['fill']:.2f} |")
    r = out["paired"].get("particle: solid block - prior: bounding block")
    if r:
        lines.append(f"| the workspace's block - the sample's bounding block | | {paired_text(r)} | | | | |")
    return "\n".join(lines) + (
        "\n\nPaired over the same seeds (mean [95% t interval], Wilcoxon p; **bold**: ahead at p < 0.05). "
        "Anatomy: means over the designs, in the task's length units (balancing's stick is 0.02 wide); "
        "width: the larger horizontal side of the bounding box. Command: `python benchmarks/start_variants.py --task "
        f"{out['task']} --profile {out['profile']} --workers 2 -o <this file>.json`.\n")


if __name__ == "__main__":
    main()
