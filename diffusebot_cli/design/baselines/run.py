"""Co-optimising a baseline representation's design and the controller with the simulator's
gradients (paper Sec. 3.2 "Comparison with baselines", appendix "baselines").

Budget: as many simulator gradient steps per initialisation as diffusion as co-design takes
(K = ``codesign.mcmc_steps`` at each of ``codesign_times``), unless ``baseline.steps`` sets it;
``baseline.inits`` random initialisations. The design uses Adam at the method's learning rate
(0.01 particle/voxel, 0.001 implicit/cppn); the controller starts as the task's prescribed one and
uses Adam at ``codesign.gamma`` (Table 4), as Eq. 7 does in co-design.

Start: a random design, not a workspace block (``representations.py``): the logit-based
representations occupy half the lattice sites, DiffAqua is a random barycentre of its basis solids
(redrawn when it holds no particle, :func:`build_representation`).

Each step simulates the thresholded design (``materialize``) with the controller, scores it
with the task metric, and takes one gradient step of the task loss; a last forward-only run
scores the final design.

Reported design: an initialisation's result is its final design, the one after its last gradient
step, with the controller it was simulated with and that simulation's score (as DiffuseBot reports
its final samples, not its best intermediate ones). A step fails when its design has no particle or
its rollout fails or gives a non-finite score or loss; a failed step gives no gradient, so the initialisation
stops there and reports its last step that did not fail (``BaselineResult.init_steps`` records
which step each initialisation reports, and ``failure`` why the reported one stopped early). The
run reports the initialisation whose final design scores best (the paper: the best of 20 random
initialisations).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import torch

from diffusebot_cli.design.baselines.diffaqua import DiffAquaRep
from diffusebot_cli.design.baselines.representations import (
    DTYPE,
    CPPNRep,
    Head,
    ImplicitRep,
    Lattice,
    Materialized,
    ParticleRep,
    Representation,
    VoxelRep,
    centre_occupancy,
    materialize,
)
from diffusebot_cli.design.baselines.simulate import Outcome, Simulator, TaskSimulator
from diffusebot_cli.design.codesign import codesign_times
from diffusebot_cli.design.objective import EvalResult, worst_score
from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.lattice import particle_lattice
from diffusebot_cli.recipes import Recipe, recipe_from_dict, recipe_to_dict
from diffusebot_cli.robotize.robot import Robot, particle_spacing
from diffusebot_cli.sim.controllers import Controller, prescribed_controller

METHODS = ("particle", "voxel", "implicit", "cppn", "diffaqua")


def check_method(method: str) -> str:
    if method not in METHODS:
        raise DiffusebotError(f"`method`: unknown baseline {method!r} (expected one of {', '.join(METHODS)})")
    return method


def workspace_lattice(recipe: Recipe) -> Lattice:
    """The particle lattice of the task workspace (centred at the origin, the robot frame)."""
    ws = np.asarray(recipe.setup.workspace, dtype=np.float64)
    return Lattice(particle_lattice(-ws / 2, ws / 2, particle_spacing(recipe)), ws)


def n_groups(recipe: Recipe) -> int:
    """Actuator groups the design chooses among (0 for the passive tasks)."""
    return int(recipe.setup.actuator_groups) if recipe.setup.controller.kind != "none" else 0


DIFFAQUA_REDRAWS = 100


def build_representation(method: str, recipe: Recipe, lattice: Lattice, generator: torch.Generator) -> Representation:
    """A freshly (randomly) initialised representation of ``method``, never an empty design.

    The logit-based ones are centred (half the sites are particles). A DiffAqua start with no
    site above the threshold (a thin barycentre on a coarse lattice) redraws its barycentric
    weights from ``generator``, up to :data:`DIFFAQUA_REDRAWS` times.
    """
    cfg = recipe.baseline
    head = Head(recipe.sim.youngs_modulus, tuple(cfg.stiffness_range))
    a = n_groups(recipe)
    check_method(method)
    if method == "diffaqua":
        aqua = DiffAquaRep(lattice, a, head, generator, shapes=tuple(cfg.diffaqua_shapes), points=cfg.diffaqua_points)
        for _ in range(DIFFAQUA_REDRAWS):
            with torch.no_grad():
                if (aqua().occupancy >= cfg.threshold).any():
                    return aqua
                aqua.weight_logits.copy_(torch.randn(aqua.weight_logits.shape, generator=generator, dtype=DTYPE))
        raise DiffusebotError(f"diffaqua: no random barycentre has a lattice site above baseline.threshold="
                              f"{cfg.threshold} ({DIFFAQUA_REDRAWS} draws)")
    if method == "particle":
        rep: Representation = ParticleRep(lattice, a, head, generator)
    elif method == "voxel":
        rep = VoxelRep(lattice, a, head, generator, voxel=cfg.voxel_particles * particle_spacing(recipe))
    elif method == "implicit":
        rep = ImplicitRep(lattice, a, head, generator)
    else:
        rep = CPPNRep(lattice, a, head, generator)
    centre_occupancy(rep, cfg.threshold)
    return rep


def design_lr(method: str, recipe: Recipe) -> float:
    return float(getattr(recipe.baseline, f"lr_{check_method(method)}"))


def baseline_steps(recipe: Recipe) -> int:
    """Gradient steps per initialisation: ``baseline.steps``, or co-design's K x number of co-design times."""
    if recipe.baseline.steps > 0:
        return recipe.baseline.steps
    return recipe.codesign.mcmc_steps * len(codesign_times(recipe.codesign))


def design_robot(recipe: Recipe, lattice: Lattice, mat: Materialized) -> Robot:
    """The robot a thresholded design stands for (what the design artifact stores)."""
    fibre = np.asarray(recipe.setup.fibre_direction, dtype=np.float64)
    fibre = fibre / max(np.linalg.norm(fibre), 1e-12)
    k = int(mat.keep.sum())
    return Robot(
        task=recipe.task,
        positions=lattice.positions[mat.keep].astype(np.float32),
        actuator=mat.actuator.astype(np.int32),
        fibre=np.tile(fibre, (k, 1)).astype(np.float32),
        stiffness=mat.stiffness.detach().numpy().astype(np.float32),
        workspace=np.asarray(lattice.workspace, dtype=np.float64),
    )


@dataclass
class BaselineResult:
    """The reported initialisation's final design, its controller and score, and the run's record."""

    method: str
    robot: Robot
    controller: Controller | None
    score: float
    history: dict[str, np.ndarray]  # the reported initialisation's per-step t, score (and loss)
    init_scores: list[float] = field(default_factory=list)  # each initialisation's reported score
    init_steps: list[int] = field(default_factory=list)  # the step each reports; ``steps`` unless it failed
    steps: int = 0
    failure: str = ""  # why the reported initialisation stopped before ``steps``; "" when it did not


def _init_seed(seed: int, i: int) -> int:
    return int(np.random.SeedSequence([seed, i]).generate_state(1)[0])


def run_baseline(
    method: str,
    recipe: Recipe,
    *,
    seed: int,
    inits: int | None = None,
    progress: Callable[[int, int, float], None] | None = None,
    simulator: Simulator | None = None,
    arch: str | None = None,
) -> BaselineResult:
    """Co-optimise ``method``'s design and the controller from ``inits`` random starts; report the
    start whose final design scores best.

    Parameters
    ----------
    inits : initialisations (default ``baseline.inits``).
    progress : called after every simulation with (initialisation, step, score).
    simulator : the design -> (score, loss) function; default the task's differentiable simulation.
    """
    check_method(method)
    inits = recipe.baseline.inits if inits is None else int(inits)
    if inits < 1:
        raise DiffusebotError(f"`inits` must be at least 1, got {inits}")
    if simulator is None:
        from diffusebot_cli.sim.runtime import check_arch

        simulator = TaskSimulator(recipe, arch=check_arch(arch or recipe.sim.arch))
    lattice = workspace_lattice(recipe)
    steps = baseline_steps(recipe)
    results = [_one_init(method, recipe, lattice, simulator, steps, _init_seed(seed, i),
                         None if progress is None else (lambda s, sc, i=i: progress(i, s, sc)))
               for i in range(inits)]
    best = max(results, key=lambda r: r.score)  # the first of equals
    best.init_scores = [r.score for r in results]
    best.init_steps = [r.init_steps[0] for r in results]
    return best


class BaselineAttempt:
    """One baseline initialisation as an evaluator for :func:`~diffusebot_cli.runs.evaluate.evaluate_all`:
    the item is a run seed, the result that seed's single initialisation's final score (Table 2 at
    the sample level, one attempt per seed, as DiffuseBot draws one sample per seed). Built from
    plain data so it pickles to worker processes; the simulator is built once per worker."""

    def __init__(self, method: str, config: dict, arch: str):
        self.method, self.recipe = check_method(method), recipe_from_dict(config)
        from diffusebot_cli.sim.runtime import check_arch

        self.simulator = TaskSimulator(self.recipe, arch=check_arch(arch))
        self.worst_score = worst_score(self.recipe.task)

    def __call__(self, seed: int) -> EvalResult:
        result = run_baseline(self.method, self.recipe, seed=int(seed), inits=1, simulator=self.simulator)
        return EvalResult(score=result.score, message=result.failure)  # a failure there only stopped it early


@dataclass(frozen=True)
class BaselineAttemptFactory:
    method: str
    config: dict
    arch: str

    def __call__(self) -> BaselineAttempt:
        return BaselineAttempt(self.method, self.config, self.arch)


def attempt_factory(method: str, recipe: Recipe, arch: str | None = None) -> BaselineAttemptFactory:
    """A picklable factory of :class:`BaselineAttempt` evaluators for ``method`` on ``recipe``'s task."""
    return BaselineAttemptFactory(check_method(method), recipe_to_dict(recipe), arch or recipe.sim.arch)


def _one_init(method: str, recipe: Recipe, lattice: Lattice, simulator: Simulator, steps: int, seed: int,
              progress: Callable[[int, float], None] | None) -> BaselineResult:
    rep = build_representation(method, recipe, lattice, torch.Generator().manual_seed(seed))
    controller = prescribed_controller(recipe.setup, n_groups(recipe), recipe.sim.frames)
    design_opt = torch.optim.Adam(rep.parameters(), lr=design_lr(method, recipe))
    control_opt = None
    if controller is not None and recipe.codesign.gamma > 0:
        control_opt = torch.optim.Adam(controller.parameters(), lr=recipe.codesign.gamma)
    scores, losses = [], []
    # (step, score, robot, controller) of the last step that did not fail; step 0's if it failed
    reported: tuple[int, float, Robot, Controller | None] | None = None
    failure = ""
    for step in range(steps + 1):
        final = step == steps
        mat = materialize(rep(), recipe.baseline.threshold)
        robot = design_robot(recipe, lattice, mat)
        if not mat.keep.any():
            outcome = Outcome(simulator.worst_score, failure="no lattice site is above the occupancy threshold")
        else:
            outcome = simulator(robot, mat, controller, grad=not final)
        scores.append(outcome.score)
        losses.append(math.nan if outcome.loss is None else float(outcome.loss.detach()))
        if outcome.loss is not None or reported is None:  # the controller copied before this step's update
            reported = (step, outcome.score, robot, copy.deepcopy(controller))
        if progress is not None:
            progress(step, outcome.score)
        if outcome.loss is None:
            failure = f"step {step}: {outcome.failure}"
            break  # a failed step gives no gradient to move on with
        if final:
            break
        design_opt.zero_grad(set_to_none=True)
        if control_opt is not None:
            control_opt.zero_grad(set_to_none=True)
        outcome.loss.backward()
        params = [p for group in design_opt.param_groups for p in group["params"]]
        if controller is not None:
            params += list(controller.parameters())
        if not all(p.grad is None or torch.isfinite(p.grad).all() for p in params):
            # a NaN/Inf gradient would poison Adam's moments: this step's design is the last sound one
            failure = f"step {step}: non-finite simulator gradient"
            break
        design_opt.step()
        if control_opt is not None:
            control_opt.step()
    assert reported is not None
    step, score, robot, ctrl = reported
    history = {"t": np.arange(len(scores), dtype=np.int32), "score": np.asarray(scores, dtype=np.float32)}
    if all(math.isfinite(v) for v in losses):  # artifacts hold no NaN: a failed step has no loss
        history["loss"] = np.asarray(losses, dtype=np.float32)
    return BaselineResult(method, robot, ctrl, float(score), history, init_steps=[step], steps=steps, failure=failure)
