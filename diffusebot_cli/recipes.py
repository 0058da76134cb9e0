"""Recipes: every number of a run, as dataclasses loaded from ``recipes/<task>.yaml``.

A recipe file holds the task's fixed setup (the paper appendix "Details in task setup") under
``setup:`` and per-profile sections under ``profiles: {paper: ..., quick: ...}``. The ``paper``
profile carries the paper's numbers (Tables 3 and 4); ``quick`` is sized for a 2-core CPU.
Resolution order: dataclass defaults < ``setup``/profile of the file < ``--set key.path=value``.
Each field's ``help`` metadata is the text ``diffusebot recipe`` prints beside it.
"""

from __future__ import annotations

import copy
import dataclasses
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from diffusebot_cli.errors import RecipeError

RECIPE_DIR = Path(__file__).resolve().parent.parent / "recipes"
PROFILES = ("quick", "standard", "paper")
TASKS = ("balancing", "landing", "crawling", "hurdling", "gripping", "moving_box")


def _f(default: Any, help: str) -> Any:
    """A dataclass field with its help text; mutable defaults are copied per instance."""
    if isinstance(default, (list, dict)) or dataclasses.is_dataclass(default):
        return field(default_factory=lambda: copy.deepcopy(default), metadata={"help": help})
    return field(default=default, metadata={"help": help})


# --- task setup (paper appendix "Details in task setup") ---------------------------------------


@dataclass
class Segment:
    """A linear ramp of the per-frame actuation between two frames (zero outside every segment)."""

    start_frame: int = _f(0, "first frame of the ramp")
    end_frame: int = _f(0, "frame at which the ramp reaches end_values (exclusive)")
    start_values: list[float] = _f([], "actuation of each actuator at start_frame")
    end_values: list[float] = _f([], "actuation of each actuator at end_frame")


@dataclass
class ControllerSetup:
    """The prescribed open-loop controller of a task (fixed during embedding optimisation)."""

    kind: str = _f("none", "none (passive), sine (sum of sines) or sequence (per-frame ramps)")
    frequency_hz: float = _f(0.0, "sine frequency per actuator, in Hz of simulated time")
    amplitude: float = _f(0.0, "sine amplitude")
    phases: list[float] = _f([], "sine phase of each actuator, radians")
    segments: list[Segment] = _f([], "per-frame ramps of a sequence controller")


@dataclass
class TaskSetup:
    """Scene and actuator layout common to every task."""

    workspace: list[float] = _f([0.08, 0.08, 0.08], "box the robot geometry is confined to: x length, y height, z width")
    initial_velocity: list[float] = _f([0.0, 0.0, 0.0], "initial velocity of the robot, units/s")
    actuator_groups: int = _f(0, "number of k-means actuator groups (0: passive robot)")
    actuator_axes: str = _f("", "local coordinates clustered by k-means: any of x, y, z ('' when passive)")
    fibre_direction: list[float] = _f([0.0, 1.0, 0.0], "muscle fibre direction of every actuator")
    controller: ControllerSetup = _f(ControllerSetup(), "the prescribed controller")


@dataclass
class BalancingSetup(TaskSetup):
    """Balancing: drop onto a stick-like platform and stay on it; metric IoU of first and last occupancy."""

    platform_size: list[float] = _f([0.02, 0.05, 0.02], "stick-like platform the robot starts on")
    iou_voxel: float = _f(0.004, "voxel edge of the occupancy grid the IoU is measured on")


@dataclass
class LandingSetup(TaskSetup):
    """Landing: thrown toward a target; metric exp(-|p_target - p_robot|) at the last frame."""

    target_size: list[float] = _f([0.02, 0.05, 0.02], "landing target block")
    robot_offset: list[float] = _f([0.08, 0.045, 0.0], "initial robot centre relative to the target top (x right, y up)")


@dataclass
class CrawlingSetup(TaskSetup):
    """Crawling: start at rest on the ground; metric x distance travelled by the centre of mass."""


@dataclass
class HurdlingSetup(TaskSetup):
    """Hurdling: an obstacle in front of the robot; metric distance travelled."""

    obstacle_size: list[float] = _f([0.01, 0.03, 0.12], "obstacle box")
    obstacle_distance: float = _f(0.07, "distance from the robot to the obstacle along +x")


@dataclass
class GrippingSetup(TaskSetup):
    """Gripping: lift an object below a two-finger gripper; metric vertical lift of the object."""

    object_size: list[float] = _f([0.03, 0.03, 0.03], "the gripped cube")
    fingertip_height: float = _f(0.005, "height of the finger's lowest particle above the ground")
    finger_gap: float = _f(0.005, "gap between the finger's inner side (beside the cube) and the cube")
    mirror_finger: bool = _f(True, "the second finger is a mirror copy of the designed one")
    glued_base: bool = _f(True, "the base is glued to the upper boundary")
    lift_frame: int = _f(50, "frame whose lift is the metric (-1: the last; a shorter episode reads its last): 50 ends the "
                             "closing ramp, where the fingers hold the cube; the prescribed release drops it in 5 frames")


@dataclass
class MovingBoxSetup(TaskSetup):
    """Moving a box: a cube rests on the robot's right end; metric box x displacement."""

    object_size: list[float] = _f([0.03, 0.03, 0.03], "the moved box")
    object_offset_body_lengths: float = _f(0.5, "box placed this many robot body lengths right of the robot centre")


SETUPS: dict[str, type[TaskSetup]] = {
    "balancing": BalancingSetup,
    "landing": LandingSetup,
    "crawling": CrawlingSetup,
    "hurdling": HurdlingSetup,
    "gripping": GrippingSetup,
    "moving_box": MovingBoxSetup,
}


# --- per-profile sections ----------------------------------------------------------------------


@dataclass
class SimConfig:
    """Differentiable MPM simulation."""

    frames: int = _f(100, "frames per episode (paper: 100)")
    substeps: int = _f(17, "simulation substeps per frame (paper: 17)")
    dt: float = _f(2e-4, "substep time step, s (a frame is substeps * dt = 3.4 ms; 100 frames = 0.34 s)")
    dx: float = _f(0.01, "grid cell edge, units (the grid is a box sized to the task, not the unit cube)")
    particles_per_cell: int = _f(2, "particles per cell edge: particle spacing is dx / particles_per_cell")
    youngs_modulus: float = _f(1e5, "Young's modulus of robot material (wave speed sqrt(E/rho) = 10: CFL 0.2 at dx 0.01)")
    poisson_ratio: float = _f(0.3, "Poisson ratio")
    density: float = _f(1e3, "mass density")
    object_youngs_modulus: float = _f(2e5, "Young's modulus of task objects (gripped cube, moved box)")
    object_density: float = _f(2e3, "mass density of task objects (E/rho as the robot's: same stable dt)")
    actuation_strength: float = _f(
        3e4,
        "muscle stress scale s in s * a(t) * F d d^T F^T (kept below the shear modulus so |a| <= 1 cannot stretch a "
        "fibre without bound)",
    )
    friction: float = _f(0.5, "Coulomb friction coefficient of ground and colliders")
    gravity: float = _f(-9.8, "gravity along y")
    dtype: str = _f("float32", "float32 or float64")
    arch: str = _f("auto", "auto, cpu or cuda")


@dataclass
class RobotizeConfig:
    """Point cloud -> robot (paper Sec. 2.3)."""

    grid_resolution: int = _f(64, "DPSR grid resolution per axis")
    sap_iterations: int = _f(200, "Shape-As-Points Adam iterations")
    sap_lr: float = _f(2e-3, "Shape-As-Points learning rate")
    lambda_mesh: float = _f(1.0, "modified Chamfer weight on mesh-to-target distances")
    lambda_target: float = _f(10.0, "modified Chamfer weight on target-to-mesh distances")
    inside_weight: float = _f(0.1, "w(v) for target points inside the mesh (1 outside)")
    kernel_alpha: float = _f(20.0, "alpha of the Gaussian kernel gradient map")
    normal_neighbours: int = _f(16, "k nearest neighbours for PCA normals")
    normals: str = _f(
        "pca", "the normal estimator tried first: pca (spanning-tree oriented), signed_pca (centroid-signed, smooth in "
        "the points), centroid, or local_pca (PCA normals signed point by point by signed_pca); pca, signed_pca and "
        "centroid follow when the rebuilt solid leaks, is a speck or overshoots"
    )
    dpsr_sigma: float = _f(2.0, "DPSR Gaussian smoothing width, grid cells (SAP's sig)")
    outlier_z: float = _f(
        15.0, "points whose mean k-NN distance has a robust z-score above this are strays, left out (0: keep all)"
    )


@dataclass
class PriorConfig:
    """Sampling from the diffusion prior."""

    weights: str = _f("", "Point-E/diffusebot weights file; empty: the shipped prior")
    sampler: str = _f("ddpm", "ddpm (ancestral) or ddim (deterministic), both on a respaced schedule")
    steps: int = _f(128, "sampler steps on the respaced schedule (1024: the full chain)")
    guidance_scale: float = _f(3.0, "classifier-free guidance scale s (Eq. 3)")
    precision: str = _f("bf16", "bf16 (the network under bfloat16 autocast when sampling, 2.4x faster on a CPU with AMX) or fp32")


@dataclass
class EmbedOptConfig:
    """Embedding optimisation (Algorithm 1, Table 3)."""

    epochs: int = _f(100, "epochs of data collection and training")
    buffer_size: int = _f(60, "capacity of the online dataset D")
    min_buffer_size: int = _f(60, "samples in D before training starts")
    samples_per_epoch: int = _f(60, "new samples generated per epoch")
    train_iters_per_epoch: int = _f(1, "gradient steps on c per epoch")
    top_k: int = _f(6, "best samples retained by Filter beside the newest")
    train_on: str = _f(
        "topk", "Eq. 5's training samples: topk (the Filter's top_k best, as the paper), epoch (the top_k best "
        "of the epoch's own samples, so each step is fitted to new data), weighted (all of D, drawn with "
        "probability softmax of the z-scored task scores) or advantage (the epoch's fresh samples, each loss "
        "weighted by its z-scored score, at shared t and noise: a policy gradient; docs/RESULTS.md)"
    )
    baseline: str = _f(
        "none", "Eq. 5's control variate: none (the paper) or fresh (subtract the same loss on the epoch's own "
        "samples, whose expected gradient is zero for a prior consistent with its sampler; docs/RESULTS.md)"
    )
    space: str = _f(
        "full", "where c is trained: full (all of its coordinates, as the paper) or captions (c = start + w B, "
        "B the training captions' leading principal directions; docs/RESULTS.md)"
    )
    rank: int = _f(16, "principal directions of the captions that space captions trains (1 to 64)")
    accept: str = _f(
        "none", "none (every Eq. 5 step is kept, as the paper) or paired (each trained c is sampled beside the c it "
        "came from on the same noise; it is kept only if it raised the mean score there, else it is undone (c and "
        "Adam's moments) and the learning rate multiplied by accept_shrink; docs/RESULTS.md)"
    )
    accept_shrink: float = _f(0.5, "accept paired: the learning rate's factor after each undone step (1 keeps it)")
    accept_margin: float = _f(
        0.0, "accept paired: a step is kept if its mean gain exceeds this many standard errors of the paired "
        "differences (0: any gain)"
    )
    batch_size: int = _f(
        6, "batch size of the Eq. 5 objective (train_on advantage: draws of t and noise per step, each over all "
        "of the epoch's samples)"
    )
    learning_rate: float = _f(1e-3, "Adam learning rate for c")
    finetune_learning_rate: float = _f(
        1e-4, "Adam learning rate for the prior's weights in --mode finetune (Table 5's FT; the paper gives none: "
        "this is the shipped prior's final training rate)"
    )


@dataclass
class CodesignConfig:
    """Diffusion as co-design (Algorithm 2, Eq. 6-7, Table 4)."""

    t_max: int = _f(400, "largest diffusion time with co-design steps")
    t_min: int = _f(0, "smallest diffusion time with co-design steps")
    delta_t: int = _f(50, "diffusion time between co-design steps")
    mcmc_steps: int = _f(5, "K, Langevin steps per co-design step")
    sigma_scale: float = _f(
        0.1, "MCMC variance sigma^2 = sigma_scale * beta_t of the sampled schedule (Table 4 has 1e-4, under which "
        "a physics term of epsilon's size moves x_t by ~1e-5 per step: docs/RESULTS.md)"
    )
    kappa: float = _f(1e4, "weight of the simulator gradient in Eq. 6 (Table 4), before renorm_scale caps it")
    gamma: float = _f(
        0.01, "controller step (Eq. 7) relative to each parameter tensor's RMS (Adam's learning rate is gamma x RMS); "
        "0 for passive tasks"
    )
    renorm_scale: float = _f(10.0, "cap on the physics term's RMS, in units of epsilon's RMS (Table 4's renorm scale)")
    gradient_map: str = _f(
        "kernel", "d solid / d x0_hat: kernel (the paper's Gaussian kernel on particle positions), fill (the "
        "derivative of the particles' fill, the solid robotizing builds) or both"
    )
    reset_controller: bool = _f(False, "reset the controller at each diffusion step instead of inheriting it")
    finetune_steps: int = _f(0, "controller fine-tuning steps after sampling")


@dataclass
class BaselineConfig:
    """Baseline design representations co-optimised with the simulator (Table 2, appendix)."""

    inits: int = _f(20, "random initialisations per baseline; the one whose final design scores best is kept (paper: 20)")
    steps: int = _f(0, "design/controller gradient steps per initialisation; 0: K x co-design times (co-design's budget)")
    threshold: float = _f(0.5, "occupancy below which a lattice site is not a particle")
    stiffness_range: list[float] = _f([0.5, 2.0], "Young's modulus range as multiples of sim.youngs_modulus")
    lr_particle: float = _f(0.01, "design learning rate of the particle-based representation (paper: 0.01)")
    lr_voxel: float = _f(0.01, "design learning rate of the voxel-based representation (paper: 0.01)")
    lr_implicit: float = _f(0.001, "design learning rate of the implicit function (paper: 0.001)")
    lr_cppn: float = _f(0.001, "design learning rate of Diff-CPPN (paper: 0.001)")
    lr_diffaqua: float = _f(0.01, "design learning rate of the DiffAqua-style barycenter (not in the paper)")
    voxel_particles: int = _f(4, "voxel edge of the voxel-based representation, in particle spacings")
    diffaqua_shapes: list[str] = _f(
        ["quadruped", "camel", "horned", "biped", "turtle", "ball", "box", "table"],
        "corpus shape families whose solids the DiffAqua-style barycenter interpolates",
    )
    diffaqua_points: int = _f(512, "sample points per basis solid of the DiffAqua-style barycenter")


@dataclass
class Recipe:
    """A resolved recipe: the task, its fixed setup and the chosen profile's sections."""

    task: str
    profile: str
    setup: TaskSetup
    sim: SimConfig = field(default_factory=SimConfig)
    robotize: RobotizeConfig = field(default_factory=RobotizeConfig)
    prior: PriorConfig = field(default_factory=PriorConfig)
    embed_opt: EmbedOptConfig = field(default_factory=EmbedOptConfig)
    codesign: CodesignConfig = field(default_factory=CodesignConfig)
    baseline: BaselineConfig = field(default_factory=BaselineConfig)


SECTIONS: dict[str, type] = {
    "sim": SimConfig,
    "robotize": RobotizeConfig,
    "prior": PriorConfig,
    "embed_opt": EmbedOptConfig,
    "codesign": CodesignConfig,
    "baseline": BaselineConfig,
}


# --- loading and type checking -----------------------------------------------------------------


def _coerce(value: Any, hint: Any, key: str) -> Any:
    """Return ``value`` as type ``hint`` or raise RecipeError naming ``key``."""
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        for arg in typing.get_args(hint):
            if arg is type(None) and value is None:
                return None
        inner = [a for a in typing.get_args(hint) if a is not type(None)]
        return _coerce(value, inner[0], key)
    if dataclasses.is_dataclass(hint):
        if not isinstance(value, dict):
            raise RecipeError(f"recipe key '{key}' must be a mapping, got {type(value).__name__}")
        return _build(hint, value, key)
    if origin is list:
        (item,) = typing.get_args(hint)
        if not isinstance(value, list):
            raise RecipeError(f"recipe key '{key}' must be a list, got {value!r}")
        return [_coerce(v, item, f"{key}[{i}]") for i, v in enumerate(value)]
    if hint is bool:
        if not isinstance(value, bool):
            raise RecipeError(f"recipe key '{key}' must be true or false, got {value!r}")
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise RecipeError(f"recipe key '{key}' must be an integer, got {value!r}")
        return value
    if hint is float:
        if isinstance(value, str):
            # YAML 1.1 reads "1e-4" (no dot) as a string; accept what Python reads as a number.
            try:
                value = float(value)
            except ValueError:
                pass
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise RecipeError(f"recipe key '{key}' must be a number, got {value!r}")
        return float(value)
    if hint is str:
        if not isinstance(value, str):
            raise RecipeError(f"recipe key '{key}' must be a string, got {value!r}")
        return value
    raise TypeError(f"unsupported recipe field type {hint!r} at {key}")


def _build(cls: type, values: dict[str, Any], prefix: str) -> Any:
    """Instantiate dataclass ``cls`` from ``values``, refusing unknown keys and wrong types."""
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    kwargs = {}
    for key, value in values.items():
        path = f"{prefix}.{key}" if prefix else key
        if key not in names:
            raise RecipeError(f"unknown recipe key '{path}'")
        kwargs[key] = _coerce(value, hints[key], path)
    return cls(**kwargs)


def _merge(base: dict[str, Any], update: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in update.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


def _apply_override(tree: dict[str, Any], override: str) -> None:
    if "=" not in override:
        raise RecipeError(f"override '{override}' must look like key.path=value")
    path, text = override.split("=", 1)
    keys = path.strip().split(".")
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        raise RecipeError(f"override '{override}': value is not valid YAML") from None
    node = tree
    for key in keys[:-1]:
        node = node.setdefault(key, {})
        if not isinstance(node, dict):
            raise RecipeError(f"override '{override}': '{key}' is not a section")
    if isinstance(node.get(keys[-1]), dict) or (len(keys) == 1 and keys[0] in ("setup", *SECTIONS)):
        raise RecipeError(f"override '{override}': '{path.strip()}' is a section; set one of its fields, "
                          f"e.g. {keys[0]}.<field>=value")
    node[keys[-1]] = value


def recipe_path(task_or_path: str | Path) -> Path:
    """The recipe file of a task name, or the given path."""
    candidate = Path(task_or_path)
    if candidate.suffix in (".yaml", ".yml"):
        if not candidate.exists():
            raise RecipeError(f"{candidate}: no such recipe file")
        if not candidate.is_file():
            raise RecipeError(f"{candidate}: is a folder, not a recipe file")
        return candidate
    name = str(task_or_path).replace("-", "_")
    if name not in TASKS and (candidate.exists() or candidate.suffix):
        raise RecipeError(f"{candidate}: a recipe file must end in .yaml or .yml")
    if name not in TASKS:
        raise RecipeError(f"unknown task '{task_or_path}' (expected one of {', '.join(TASKS)})")
    return RECIPE_DIR / f"{name}.yaml"


def load_recipe(task_or_path: str | Path, profile: str = "quick", overrides: list[str] | tuple[str, ...] = ()) -> Recipe:
    """Load, merge and type-check a recipe.

    Parameters
    ----------
    task_or_path : a task name (``crawling``) or a recipe ``.yaml`` path.
    profile : ``quick`` or ``paper``.
    overrides : ``key.path=value`` strings (YAML values), e.g. ``codesign.mcmc_steps=3``.
    """
    path = recipe_path(task_or_path)
    try:
        raw = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
    except yaml.YAMLError as exc:
        raise RecipeError(f"{path}: not valid YAML ({exc.__class__.__name__})") from None
    except UnicodeDecodeError:
        raise RecipeError(f"{path}: not UTF-8 text") from None
    except OSError as exc:
        raise RecipeError(f"{path}: cannot read it ({exc.strerror})") from None
    if not isinstance(raw, dict):
        raise RecipeError(f"{path}: a recipe must be a mapping")
    unknown = set(raw) - {"task", "setup", "profiles"}
    if unknown:
        raise RecipeError(f"{path}: unknown recipe key '{sorted(unknown)[0]}'")
    task = raw.get("task")
    if not isinstance(task, str) or task not in SETUPS:
        raise RecipeError(f"{path}: 'task' must be one of {', '.join(TASKS)}, got {task!r}")
    profiles = raw.get("profiles") or {}
    if not isinstance(profiles, dict):
        raise RecipeError(f"{path}: 'profiles' must be a mapping of profile names to sections")
    if profile not in profiles:
        raise RecipeError(f"{path}: no profile '{profile}' (has {', '.join(map(str, profiles)) or 'none'})")
    for what, value in (("setup", raw.get("setup") or {}), (f"profiles.{profile}", profiles[profile] or {})):
        if not isinstance(value, dict):
            raise RecipeError(f"{path}: '{what}' must be a mapping, got {type(value).__name__}")
    tree: dict[str, Any] = {"setup": raw.get("setup") or {}}
    tree = _merge(tree, profiles[profile] or {})
    for override in overrides:
        _apply_override(tree, override)
    unknown = set(tree) - {"setup", *SECTIONS}
    if unknown:
        raise RecipeError(f"{path}: unknown recipe key '{sorted(unknown)[0]}'")
    for name in ("setup", *SECTIONS):
        if not isinstance(tree.get(name) or {}, dict):
            raise RecipeError(f"{path}: '{name}' must be a section (a mapping), got {tree[name]!r}")
    try:
        sections = {name: _build(cls, tree.get(name) or {}, name) for name, cls in SECTIONS.items()}
        recipe = Recipe(task=task, profile=profile, setup=_build(SETUPS[task], tree["setup"], "setup"), **sections)
    except RecipeError as exc:  # name the file the bad key or value came from (or the --set over it)
        raise RecipeError(f"{path}: {exc}") from None
    check_recipe(recipe)
    return recipe


def check_recipe(recipe: Recipe) -> None:
    """Refuse values that type-check but make no sense, naming the field."""
    rules: list[tuple[bool, str]] = [
        (recipe.sim.frames > 0, "sim.frames must be positive"),
        (recipe.sim.substeps > 0, "sim.substeps must be positive"),
        (recipe.sim.dt > 0, "sim.dt must be positive"),
        (recipe.sim.dx > 0, "sim.dx must be positive"),
        (recipe.sim.particles_per_cell >= 1, "sim.particles_per_cell must be at least 1"),
        (recipe.sim.youngs_modulus > 0, "sim.youngs_modulus must be positive"),
        (0 <= recipe.sim.poisson_ratio < 0.5, "sim.poisson_ratio must lie in [0, 0.5)"),
        (recipe.sim.density > 0, "sim.density must be positive"),
        (recipe.setup.actuator_groups >= 0, "setup.actuator_groups must not be negative"),
        (not isinstance(recipe.setup, GrippingSetup) or recipe.setup.lift_frame == -1 or recipe.setup.lift_frame >= 1,
         "setup.lift_frame must be -1 (the last frame) or a frame from 1 on"),
        (
            len(recipe.setup.fibre_direction) == 3 and any(v != 0 for v in recipe.setup.fibre_direction),
            "setup.fibre_direction must be a non-zero vector of 3 entries",
        ),
        (recipe.sim.dtype in ("float32", "float64"), "sim.dtype must be float32 or float64"),
        (recipe.sim.arch in ("auto", "cpu", "cuda"), "sim.arch must be auto, cpu or cuda"),
        (recipe.robotize.normals in ("pca", "signed_pca", "centroid", "local_pca"),
         "robotize.normals must be pca, signed_pca, centroid or local_pca"),
        (recipe.prior.sampler in ("ddpm", "ddim"), "prior.sampler must be ddpm or ddim"),
        (recipe.prior.steps > 0, "prior.steps must be positive"),
        (recipe.prior.precision in ("bf16", "fp32"), "prior.precision must be bf16 or fp32"),
        (recipe.embed_opt.top_k <= recipe.embed_opt.buffer_size, "embed_opt.top_k must not exceed embed_opt.buffer_size"),
        (recipe.embed_opt.batch_size > 0, "embed_opt.batch_size must be positive"),
        (recipe.embed_opt.top_k >= 1, "embed_opt.top_k must be at least 1"),
        (recipe.embed_opt.train_on in ("topk", "epoch", "weighted", "advantage"),
         "embed_opt.train_on must be topk, epoch, weighted or advantage"),
        (recipe.embed_opt.baseline in ("none", "fresh"), "embed_opt.baseline must be none or fresh"),
        (recipe.embed_opt.baseline == "none" or recipe.embed_opt.train_on != "advantage",
         "embed_opt.baseline fresh does not apply to train_on advantage, whose weights are already centred"),
        (recipe.embed_opt.space in ("full", "captions"), "embed_opt.space must be full or captions"),
        (recipe.embed_opt.accept in ("none", "paired"), "embed_opt.accept must be none or paired"),
        (0 < recipe.embed_opt.accept_shrink <= 1, "embed_opt.accept_shrink must be in (0, 1]"),
        (recipe.embed_opt.accept_margin >= 0, "embed_opt.accept_margin must be >= 0"),
        (1 <= recipe.embed_opt.rank <= 64, "embed_opt.rank must lie in [1, 64]"),
        (recipe.codesign.gradient_map in ("kernel", "fill", "both"), "codesign.gradient_map must be kernel, fill or both"),
        (recipe.codesign.mcmc_steps >= 0, "codesign.mcmc_steps (K) must not be negative"),
        (recipe.codesign.t_min <= recipe.codesign.t_max, "codesign.t_min must not exceed codesign.t_max"),
        (recipe.codesign.delta_t > 0, "codesign.delta_t must be positive"),
        (len(recipe.setup.workspace) == 3, "setup.workspace must have 3 entries"),
        (len(recipe.setup.initial_velocity) == 3, "setup.initial_velocity must have 3 entries"),
        (set(recipe.setup.actuator_axes) <= set("xyz"), "setup.actuator_axes may only contain x, y, z"),
        (recipe.baseline.inits >= 1, "baseline.inits must be at least 1"),
        (recipe.baseline.steps >= 0, "baseline.steps must not be negative"),
        (0.0 < recipe.baseline.threshold < 1.0, "baseline.threshold must lie in (0, 1)"),
        (
            len(recipe.baseline.stiffness_range) == 2
            and 0 < recipe.baseline.stiffness_range[0] <= recipe.baseline.stiffness_range[1],
            "baseline.stiffness_range must be [low, high] with 0 < low <= high",
        ),
        (recipe.baseline.voxel_particles >= 1, "baseline.voxel_particles must be at least 1"),
    ]
    for ok, message in rules:
        if not ok:
            raise RecipeError(f"recipe {recipe.task}/{recipe.profile}: {message}")


def recipe_to_dict(recipe: Recipe) -> dict[str, Any]:
    """The resolved recipe as plain data (what artifacts store as ``config``)."""
    return dataclasses.asdict(recipe)


def recipe_from_dict(config: dict[str, Any]) -> Recipe:
    """Rebuild a recipe stored in an artifact's ``config``."""
    try:
        task, profile = config["task"], config["profile"]
    except (KeyError, TypeError):
        raise RecipeError("stored config has no task/profile") from None
    if task not in SETUPS:
        raise RecipeError(f"stored config names unknown task {task!r}")
    sections = {name: _build(cls, config.get(name) or {}, name) for name, cls in SECTIONS.items()}
    return Recipe(task=task, profile=profile, setup=_build(SETUPS[task], config.get("setup") or {}, "setup"), **sections)


def describe(recipe: Recipe) -> str:
    """The resolved recipe as commented YAML: each field followed by its help text."""
    lines = [f"task: {recipe.task}", f"profile: {recipe.profile}"]

    def walk(obj: Any, indent: int) -> None:
        pad = "  " * indent
        for f in dataclasses.fields(obj):
            value = getattr(obj, f.name)
            help_text = f.metadata.get("help", "")
            if dataclasses.is_dataclass(value):
                lines.append(f"{pad}{f.name}:  # {help_text}")
                walk(value, indent + 1)
            elif isinstance(value, list) and value and dataclasses.is_dataclass(value[0]):
                lines.append(f"{pad}{f.name}:  # {help_text}")
                for item in value:
                    text = yaml.safe_dump(dataclasses.asdict(item), default_flow_style=True, width=200).strip()
                    lines.append(f"{pad}  - {text}")
            else:
                text = yaml.safe_dump(value, default_flow_style=True, width=200).strip().removesuffix("...").strip()
                lines.append(f"{pad}{f.name}: {text}  # {help_text}")

    for name in ("setup", *SECTIONS):
        lines.append(f"{name}:")
        walk(getattr(recipe, name), 1)
    return "\n".join(lines) + "\n"
