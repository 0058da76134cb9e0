"""``diffusebot codesign`` as a run: n seeded co-design samples fanned out to workers, controller
fine-tuning, the best written as a design file; the conditions it starts from; the evolution strip.
The algorithm (Algorithm 2, Eq. 6-7) is :mod:`diffusebot_cli.design.codesign`."""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch

from diffusebot_cli import console
from diffusebot_cli.design.codesign import (
    CodesignStep,
    check_codesign,
    codesign_times,
    finetune_controller,
    run_codesign,
)
from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.recipes import Recipe
from diffusebot_cli.robotize.robot import Robot


@dataclass
class CodesignOutcome:
    """One co-designed sample after controller fine-tuning (picklable, returned by workers)."""

    seed: int
    score: float
    robot: Robot | None
    controller_state: dict[str, np.ndarray]
    history: list[CodesignStep]
    simulations: int
    failed: bool = False
    message: str = ""
    skipped: int = 0  # co-design steps skipped because x0_hat enclosed no volume


@dataclass
class CodesignWorker:
    """Runs :func:`run_codesign` for a seed; built once per worker process from plain data."""

    config: dict
    cond: np.ndarray | None
    extra: list[tuple[np.ndarray, float]]
    post_hoc: bool
    arch: str | None = None  # None: the recipe's sim.arch
    gradient: str = "true"  # or a placebo (run_codesign)

    def __post_init__(self):
        from diffusebot_cli.design.objective import worst_score
        from diffusebot_cli.prior.weights import load_prior
        from diffusebot_cli.recipes import recipe_from_dict

        self.recipe = recipe_from_dict(self.config)
        self.model, _ = load_prior(self.recipe.prior.weights or None)
        self.worst_score = worst_score(self.recipe.task)

    def __call__(self, seed: int) -> CodesignOutcome:
        from diffusebot_cli.design.objective import TaskObjective
        from diffusebot_cli.robotize.points import RunRobotizer

        recipe = self.recipe
        objective = TaskObjective(recipe, arch=self.arch)
        # one robotizer per sample: its steps' robots and the final one share normals and labels
        robotize = RunRobotizer(recipe, where=f"sample (seed {seed})")

        cond = None if self.cond is None else torch.from_numpy(self.cond)
        extra = [(torch.from_numpy(c), s) for c, s in self.extra]
        steps = recipe.prior.steps + (len(codesign_times(recipe.codesign)) if self.post_hoc else 0)
        try:
            with console.progress(f"co-design {recipe.task}", steps) as bar:
                result = run_codesign(
                    recipe, self.model, cond, objective, robotize, seed=seed, extra=extra, post_hoc=self.post_hoc,
                    gradient=self.gradient, on_step=bar.advance,
                    on_design=lambda t, score: bar.update(description=f"co-design {recipe.task}: t={t} score {score:.4f}"),
                )
            robot = robotize(result.x0)
            score = finetune_controller(objective, robot, recipe.codesign.finetune_steps, recipe.codesign.gamma)
        except DiffusebotError as exc:
            return CodesignOutcome(seed, self.worst_score, None, {}, [], 0, failed=True, message=str(exc))
        state = {} if objective.controller is None else objective.controller.arrays()
        return CodesignOutcome(seed, float(score), robot, state, result.history, result.simulations, skipped=len(result.skipped))


def codesign_conditions(
    recipe: Recipe, embedding: str | None, feedback: str | None = None, feedback_scale: float = 1.0
) -> tuple[np.ndarray, list[tuple[np.ndarray, float]], list]:
    """The condition c, the extra (text, scale) conditions and the parent files of a co-design run.

    ``embedding`` is ``"null"`` (the null condition), a ``.h5``/``.npy`` file, or None for the
    task's shipped embedding. ``feedback`` is composed as a second condition (human feedback).
    """
    from pathlib import Path

    from diffusebot_cli.prior.generate import load_embedding_file, task_embedding_path
    from diffusebot_cli.prior.text import embed_prompts
    from diffusebot_cli.prior.weights import load_prior

    dim = load_prior(recipe.prior.weights or None)[0].config.cond_dim
    extra: list[tuple[np.ndarray, float]] = []
    if feedback is not None:
        if not feedback.strip():
            raise DiffusebotError('`feedback` is empty: give some text, e.g. "a unicorn"')
        extra = [(embed_prompts([feedback.strip()])[0], float(feedback_scale))]
    if embedding == "null":
        return np.zeros(dim, np.float32), extra, []
    path = Path(embedding) if embedding else task_embedding_path(recipe.task)
    if embedding is None and not path.exists():
        raise DiffusebotError(
            f"no shipped embedding for task '{recipe.task}' ({path}); run embedding optimisation for it "
            "and pass `embedding` FILE, or `embedding` null for the null condition"
        )
    return load_embedding_file(path, dim), extra, [path]


def codesign_for_task(
    recipe: Recipe,
    out,
    *,
    cond: np.ndarray | None,
    extra: Sequence[tuple[np.ndarray, float]] = (),
    n: int = 1,
    seed: int = 0,
    post_hoc: bool = False,
    workers: int = 0,
    ray_address: str | None = None,
    parents: Sequence = (),
    arch: str | None = None,
    gradient: str = "true",
) -> tuple[CodesignOutcome, list[CodesignOutcome]]:
    """``diffusebot codesign``: ``n`` seeded co-design samples (fanned out), the best written to ``out``.

    Returns the best outcome and all outcomes (in seed order). ``arch`` None: the recipe's ``sim.arch``.
    """
    from diffusebot_cli.recipes import recipe_to_dict
    from diffusebot_cli.runs.design_file import write_design
    from diffusebot_cli.runs.evaluate import evaluate_all
    from diffusebot_cli.sim.controllers import prescribed_controller
    from diffusebot_cli.sim.runtime import check_arch

    check_codesign(recipe.codesign)
    arch = check_arch(arch or recipe.sim.arch)
    if n < 1:
        raise DiffusebotError(f"`n` must be at least 1, got {n}")
    factory = functools.partial(
        CodesignWorker, recipe_to_dict(recipe), cond, [(np.asarray(c, np.float32), float(s)) for c, s in extra], post_hoc,
        arch, gradient,
    )
    seeds = [seed + i for i in range(n)]
    outcomes = evaluate_all(
        factory, seeds, workers=workers, ray_address=ray_address, description=f"co-design {recipe.task}: samples"
    )
    valid = [o for o in outcomes if isinstance(o, CodesignOutcome) and not o.failed]
    if not valid:
        reasons = "; ".join(getattr(o, "message", "") for o in outcomes)[:300]
        raise DiffusebotError(f"co-design {recipe.task}: every sample failed ({reasons})")
    best = max(valid, key=lambda o: o.score)
    controller = prescribed_controller(recipe.setup, recipe.setup.actuator_groups, recipe.sim.frames)
    if controller is not None and best.controller_state:
        controller.load_state_dict({k: torch.from_numpy(v.astype(np.float64)) for k, v in best.controller_state.items()})
    history = {}
    if best.history:
        columns = {
            "t": np.array([h.t for h in best.history]),
            "score": np.array([h.score for h in best.history]),
            "loss": np.array([h.loss for h in best.history]),
            "score_term": np.array([h.score_term for h in best.history]),
            "physics_term": np.array([h.physics_term for h in best.history]),
            "control_change": np.array([h.control_change for h in best.history]),
            "x0_hat": np.stack([h.x0_hat for h in best.history]),
        }
        # a passive task has no controller to change, a skipped step no terms: those columns are left out
        history = {name: v for name, v in columns.items() if np.isfinite(v).all()}
    all_scores = np.array([getattr(o, "score", math.nan) for o in outcomes], np.float64)
    write_design(
        out,
        best.robot,
        controller,
        best.score,
        recipe,
        method="diffusebot-codesign" if not post_hoc else "diffusebot-posthoc",
        seed=best.seed,
        history=history,
        parents=parents,
        attrs={
            "sample_scores": all_scores,
            "sample_seeds": np.array(seeds),
            "simulations": best.simulations,
            "skipped_steps": best.skipped,
        },
    )
    return best, list(outcomes)


def save_evolution_strip(outcome: CodesignOutcome, path, final_points: np.ndarray | None = None):
    """The design across diffusion time (paper Fig. 13): x0_hat at each co-design step, then the result."""
    from diffusebot_cli.runs.sheet import save_sheet

    clouds = [h.x0_hat for h in outcome.history]
    titles = [f"t={h.t}  score {h.score:.3f}" for h in outcome.history]
    if final_points is not None:
        clouds.append(final_points)
        titles.append(f"final  score {outcome.score:.3f}")
    if not clouds:
        raise DiffusebotError("no co-design steps ran (kappa = gamma = 0 or K = 0): nothing to draw")
    return save_sheet(path, np.stack(clouds), titles, cols=len(clouds))
