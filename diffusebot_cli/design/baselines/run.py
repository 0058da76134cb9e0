"""Co-optimising a baseline representation's design and the controller with the simulator's
gradients (paper Sec. 3.2 "Comparison with baselines", appendix "baselines").

Budget: as many simulator gradient steps per initialisation as diffusion as co-design takes
(K = ``codesign.mcmc_steps`` at each of ``codesign_times``), unless ``baseline.steps`` sets it;
``baseline.inits`` random initialisations, the best kept. The design uses Adam at the method's
learning rate (0.01 particle/voxel, 0.001 implicit/cppn); the controller starts as the task's
prescribed one and uses Adam at ``codesign.gamma`` (Table 4), as Eq. 7 does in co-design.

Each step simulates the thresholded design (``materialize``) with the controller, scores it
with the task metric, and takes one gradient step of the task loss; a last forward-only run
scores the final design. An initialisation's result is its best-scoring (design, controller)
pair among those it simulated, so the reported score is one the written design achieves.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np
import torch

from diffusebot_cli.design.baselines.diffaqua import DiffAquaRep
from diffusebot_cli.design.baselines.representations import (
    CPPNRep,
    Head,
    ImplicitRep,
    Lattice,
    Materialized,
    ParticleRep,
    Representation,
    VoxelRep,
    materialize,
)
from diffusebot_cli.design.codesign import codesign_times
from diffusebot_cli.design.design_file import write_design
from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.recipes import Recipe
from diffusebot_cli.robotize.robot import Robot, particle_spacing
from diffusebot_cli.sim.controllers import Controller, prescribed_controller
from diffusebot_cli.sim.lattice import particle_lattice

METHODS = ("particle", "voxel", "implicit", "cppn", "diffaqua")


def check_method(method: str) -> str:
    if method not in METHODS:
        raise DiffusebotError(f"--method: unknown baseline {method!r} (expected one of {', '.join(METHODS)})")
    return method


def workspace_lattice(recipe: Recipe) -> Lattice:
    """The particle lattice of the task workspace (centred at the origin, the robot frame)."""
    ws = np.asarray(recipe.setup.workspace, dtype=np.float64)
    return Lattice(particle_lattice(-ws / 2, ws / 2, particle_spacing(recipe)), ws)


def n_groups(recipe: Recipe) -> int:
    """Actuator groups the design chooses among (0 for the passive tasks)."""
    return int(recipe.setup.actuator_groups) if recipe.setup.controller.kind != "none" else 0


def build_representation(method: str, recipe: Recipe, lattice: Lattice, generator: torch.Generator) -> Representation:
    """A freshly (randomly) initialised representation of ``method``."""
    cfg = recipe.baseline
    head = Head(recipe.sim.youngs_modulus, tuple(cfg.stiffness_range), cfg.occupancy_bias)
    a = n_groups(recipe)
    if method == "particle":
        return ParticleRep(lattice, a, head, generator)
    if method == "voxel":
        return VoxelRep(lattice, a, head, generator, voxel=cfg.voxel_particles * particle_spacing(recipe))
    if method == "implicit":
        return ImplicitRep(lattice, a, head, generator)
    if method == "cppn":
        return CPPNRep(lattice, a, head, generator)
    if method == "diffaqua":
        return DiffAquaRep(lattice, a, head, generator, shapes=tuple(cfg.diffaqua_shapes), points=cfg.diffaqua_points)
    raise DiffusebotError(f"--method: unknown baseline {method!r} (expected one of {', '.join(METHODS)})")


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
class Outcome:
    """One simulation of a design: its score, its loss (graph attached when asked for a gradient;
    None when the rollout failed) and why it failed."""

    score: float
    loss: torch.Tensor | None = None
    failure: str = ""


class Simulator(Protocol):
    worst_score: float

    def __call__(self, robot: Robot, mat: Materialized, controller: Controller | None, grad: bool) -> Outcome: ...


@dataclass
class BaselineResult:
    """The best initialisation's design, its controller and score, and the run's record."""

    method: str
    robot: Robot
    controller: Controller | None
    score: float
    history: dict[str, np.ndarray]  # the best initialisation's per-step t, score (and loss)
    init_scores: list[float] = field(default_factory=list)
    steps: int = 0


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
    arch: str = "auto",
) -> BaselineResult:
    """Co-optimise ``method``'s design and the controller from ``inits`` random starts; keep the best.

    Parameters
    ----------
    inits : initialisations (default ``baseline.inits``).
    progress : called after every simulation with (initialisation, step, score).
    simulator : the design -> (score, loss) function; default the task's differentiable simulation.
    """
    check_method(method)
    inits = recipe.baseline.inits if inits is None else int(inits)
    if inits < 1:
        raise DiffusebotError(f"--inits must be at least 1, got {inits}")
    if simulator is None:
        from diffusebot_cli.design.baselines.simulate import TaskSimulator

        simulator = TaskSimulator(recipe, arch=arch)
    lattice = workspace_lattice(recipe)
    steps = baseline_steps(recipe)
    best: BaselineResult | None = None
    init_scores = []
    for i in range(inits):
        result = _one_init(method, recipe, lattice, simulator, steps, _init_seed(seed, i),
                           None if progress is None else (lambda s, sc, i=i: progress(i, s, sc)))
        init_scores.append(result.score)
        if best is None or result.score > best.score:
            best = result
    assert best is not None
    best.init_scores = init_scores
    return best


def _one_init(method: str, recipe: Recipe, lattice: Lattice, simulator: Simulator, steps: int, seed: int,
              progress: Callable[[int, float], None] | None) -> BaselineResult:
    rep = build_representation(method, recipe, lattice, torch.Generator().manual_seed(seed))
    controller = prescribed_controller(recipe.setup, n_groups(recipe), recipe.sim.frames)
    design_opt = torch.optim.Adam(rep.parameters(), lr=design_lr(method, recipe))
    control_opt = None
    if controller is not None and recipe.codesign.gamma > 0:
        control_opt = torch.optim.Adam(controller.parameters(), lr=recipe.codesign.gamma)
    scores, losses = [], []
    best_score, best_robot, best_ctrl = -math.inf, None, None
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
        if outcome.score > best_score or best_robot is None:
            best_score, best_robot = outcome.score, robot
            best_ctrl = copy.deepcopy(controller)
        if progress is not None:
            progress(step, outcome.score)
        if final or outcome.loss is None:
            break  # done, or a failed rollout that gives no gradient to move on with
        design_opt.zero_grad(set_to_none=True)
        if control_opt is not None:
            control_opt.zero_grad(set_to_none=True)
        outcome.loss.backward()
        params = [p for group in design_opt.param_groups for p in group["params"]]
        if controller is not None:
            params += list(controller.parameters())
        if not all(p.grad is None or torch.isfinite(p.grad).all() for p in params):
            break  # a NaN/Inf simulator gradient would poison Adam's moments: keep the best so far
        design_opt.step()
        if control_opt is not None:
            control_opt.step()
    history = {"t": np.arange(len(scores), dtype=np.int32), "score": np.asarray(scores, dtype=np.float32)}
    if all(math.isfinite(v) for v in losses):  # artifacts hold no NaN: a failed step has no loss
        history["loss"] = np.asarray(losses, dtype=np.float32)
    return BaselineResult(method, best_robot, best_ctrl, float(best_score), history, steps=steps)


def write_baseline(path: Path, result: BaselineResult, recipe: Recipe, *, seed: int) -> Path:
    """The best design as a ``design`` artifact (attrs ``method``, ``score``, ``controller_kind``, ``init_scores``)."""
    attrs = {"inits": len(result.init_scores), "init_scores": np.asarray(result.init_scores, dtype=np.float64),
             "steps": result.steps, "threshold": recipe.baseline.threshold}
    return write_design(path, result.robot, result.controller, result.score, recipe, method=result.method, seed=seed,
                        history=result.history, attrs=attrs)
