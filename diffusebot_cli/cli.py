"""The ``diffusebot`` command line: thin Typer commands that parse, load, call one library function, write, report."""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

import typer

from diffusebot_cli import __version__, console
from diffusebot_cli.artifacts import all_or_none
from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.outputs import check_output
from diffusebot_cli.recipes import TASKS

app = typer.Typer(
    name="diffusebot",
    help="Breed soft robots with a physics-augmented diffusion model (DiffuseBot, NeurIPS 2023).",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
)

@dataclass
class RunOptions:
    """The options given before the command, shared by every command through ``ctx.obj``."""

    seed: int = 0
    debug: bool = False

RecipeOpt = Annotated[Path | None, typer.Option("--recipe", help="recipe YAML file (default: recipes/<task>.yaml)")]
ProfileOpt = Annotated[str, typer.Option(
    "--profile", help="recipe profile: quick (CPU-sized), standard (quick with Table 3's top-k, buffer and batch) or paper")]
SetOpt = Annotated[list[str] | None, typer.Option("--set", help="override a recipe key, e.g. --set codesign.mcmc_steps=3")]


def _version(value: bool) -> None:
    if value:
        typer.echo(f"diffusebot {__version__}")
        raise typer.Exit()


@app.callback()
def main_options(
    ctx: typer.Context,
    seed: Annotated[int, typer.Option("--seed", help="random seed of the run")] = 0,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="no progress bars or status lines")] = False,
    debug: Annotated[bool, typer.Option("--debug", help="show the full traceback of an error")] = False,
    version: Annotated[
        bool, typer.Option("--version", callback=_version, is_eager=True, help="print the version and exit")
    ] = False,
) -> None:
    """Breed soft robots with a physics-augmented diffusion model."""
    if not 0 <= seed < 2**63:
        raise DiffusebotError(f"--seed must be in 0..2^63-1, got {seed}")
    options = ctx.ensure_object(RunOptions)
    options.seed, options.debug = seed, debug
    console.set_quiet(quiet)


def load_task_recipe(task: str, recipe: Path | None, profile: str, sets: list[str] | None):
    """The resolved recipe of a command's ``--task/--recipe/--profile/--set`` options."""
    from diffusebot_cli.recipes import load_recipe

    loaded = load_recipe(recipe if recipe is not None else task, profile=profile, overrides=sets or ())
    if recipe is not None and loaded.task != task.replace("-", "_"):
        raise DiffusebotError(f"{recipe}: recipe is for task '{loaded.task}', not '{task}'")
    return loaded


PrecisionOpt = Annotated[str | None, typer.Option(
    "--precision", help="sampling precision: auto (bf16 where the CPU has bfloat16 instructions, else fp32; "
    "`diffusebot info` says which), bf16 or fp32; default: the recipe's prior.precision")]


def _check_precision(precision: str) -> None:
    from diffusebot_cli.info import PRECISIONS

    if precision not in PRECISIONS:
        raise DiffusebotError(f"--precision must be {', '.join(PRECISIONS[:-1])} or {PRECISIONS[-1]}, got '{precision}'")


def precision_overrides(sets: list[str] | None, precision: str | None) -> list[str]:
    """``sets`` plus the ``prior.precision`` that ``--precision`` resolves to on the CPU, where the
    design loops sample (none: the recipe's). As a recipe override it is part of every cache key."""
    if precision is None:
        return list(sets or [])
    from diffusebot_cli.info import resolve_precision

    _check_precision(precision)
    return list(sets or []) + [f"prior.precision={resolve_precision(precision, 'cpu')}"]


def _note_bf16(precision: str, option: str = "--precision auto") -> None:
    """Say when a command's sampling would run at an emulated bf16 (``info.bf16_note``): on a
    terminal only, like a progress bar, so a bad input's error stays a redirected run's one line."""
    from diffusebot_cli.info import bf16_note

    note = bf16_note(precision, option=option)
    if note:
        console.step(note)


@app.command("info")
def info_command() -> None:
    """Versions of the key packages, Taichi archs, the torch device, and the shipped weights."""
    from diffusebot_cli.info import system_info

    for key, value in system_info().items():
        console.out_console.print(f"[bold]{key:>16}[/]  {value}")


@app.command("inspect")
def inspect_command(
    path: Annotated[Path, typer.Argument(help="an artifact (.h5), a point cloud (.ply) or a mesh (.stl/.obj)")],
    as_json: Annotated[bool, typer.Option("--json", help="print the report as JSON")] = False,
) -> None:
    """Show what a file holds and whether it is valid."""
    from diffusebot_cli.info import inspect_file

    report = inspect_file(path)
    if as_json:
        typer.echo(json.dumps(report, indent=2, default=str))
        return
    for key, value in report.items():
        if isinstance(value, dict):
            console.out_console.print(f"[bold]{key}[/]")
            for sub, item in value.items():
                console.out_console.print(f"  {sub}: {item}")
        else:
            console.out_console.print(f"[bold]{key}[/]: {value}")


@app.command("recipe")
def recipe_command(
    task: Annotated[str, typer.Argument(help=f"task name: {', '.join(TASKS)}")],
    recipe: RecipeOpt = None,
    profile: ProfileOpt = "quick",
    sets: SetOpt = None,
) -> None:
    """Print a task's resolved recipe as YAML, each field with its help text."""
    from diffusebot_cli.recipes import describe

    typer.echo(describe(load_task_recipe(task, recipe, profile, sets)), nl=False)


@app.command("robotize")
def robotize_command(
    ctx: typer.Context,
    task: Annotated[str, typer.Option("--task", help="task whose workspace, lattice and actuators to use")],
    source: Annotated[Path | None, typer.Argument(help="samples.h5 or a .ply point cloud")] = None,
    index: Annotated[int | None, typer.Option("--index", help="robotize only this sample of SOURCE")] = None,
    output: Annotated[Path, typer.Option("--output", "-o", help="robot artifact to write (.h5)")] = Path("robot.h5"),
    mesh: Annotated[Path | None, typer.Option("--mesh", help="watertight STL/OBJ/PLY mesh")] = None,
    primitive: Annotated[str | None, typer.Option("--primitive", help="box, sphere or quadruped")] = None,
    png: Annotated[Path | None, typer.Option("--png", help="also save a picture coloured by actuator")] = None,
    recipe: RecipeOpt = None,
    profile: ProfileOpt = "quick",
    sets: SetOpt = None,
) -> None:
    """Turn a point cloud, a mesh or a primitive into a simulatable robot (solid particles, actuators, stiffness)."""
    from diffusebot_cli.runs.robotize import robotize_to_files

    check_output(output, "-o", kind="robot", inputs=[source, mesh])
    check_output(png, "--png", suffixes=(".png",), inputs=[source, mesh])
    loaded = load_task_recipe(task, recipe, profile, sets)
    written = robotize_to_files(
        loaded, output, source=source, index=index, mesh=mesh, primitive=primitive, png=png, seed=ctx.obj.seed
    )
    for path, robot in written:
        groups = int(robot.actuator.max()) + 1
        console.status(f"wrote {path}: {len(robot.positions)} particles, {groups} actuator groups")


@app.command("simulate")
def simulate_command(
    ctx: typer.Context,
    robot: Annotated[Path, typer.Argument(help="robot.h5 (or design.h5) to simulate")],
    task: Annotated[str | None, typer.Option("--task", help="task to run (default: the robot's own task)")] = None,
    controller: Annotated[
        Path | None,
        typer.Option("--controller", help="controller JSON (default: a design's own, else the task's prescribed one)"),
    ] = None,
    frames: Annotated[int | None, typer.Option("--frames", help="frames to simulate (default: the recipe's sim.frames)")] = None,
    arch: Annotated[str | None, typer.Option("--arch", help="Taichi backend: auto, cpu or cuda (default: the recipe's)")] = None,
    output: Annotated[Path, typer.Option("--output", "-o", help="rollout artifact to write (.h5)")] = Path("rollout.h5"),
    video: Annotated[Path | None, typer.Option("--video", help="also render the rollout (.mp4 or .gif)")] = None,
    png: Annotated[Path | None, typer.Option("--png", help="also save the last frame as a PNG")] = None,
    recipe: RecipeOpt = None,
    profile: ProfileOpt = "quick",
    sets: SetOpt = None,
) -> None:
    """Simulate a robot on a task with the differentiable MPM solver; write the rollout and its score."""
    from diffusebot_cli.runs.simulate import simulate_to_files, task_of

    if frames is not None and frames <= 0:
        raise DiffusebotError(f"--frames must be positive, got {frames}")
    check_output(output, "-o", kind="rollout", inputs=[robot, controller])
    check_output(video, "--video", suffixes=(".mp4", ".gif"), inputs=[robot, controller])
    check_output(png, "--png", suffixes=(".png",), inputs=[robot, controller])
    loaded = load_task_recipe(task or task_of(robot), recipe, profile, sets)
    with console.progress(f"simulating {loaded.task}", total=frames or loaded.sim.frames) as bar:
        res = simulate_to_files(robot, loaded, output, controller=controller, frames=frames, arch=arch, video=video,
                                png=png, seed=ctx.obj.seed, on_frame=lambda f: bar.advance())
    if res.failed:
        console.error(f"{robot}: failed rollout ({res.trajectory.failure}); wrote {output} with failed=true")
    else:
        console.status(f"wrote {output}: {loaded.task} metric {res.metric:.4f} (loss {res.loss:.4f})")
    for extra in (video, png):
        if extra is not None:
            console.status(f"wrote {extra}")
    typer.echo(f"{res.metric:.6f}" if not res.failed else "nan")


@app.command("generate")
def generate_command(
    ctx: typer.Context,
    prompt: Annotated[str | None, typer.Option("--prompt", help="text prompt, e.g. 'a four-legged animal'")] = None,
    n: Annotated[int, typer.Option("--n", help="number of samples")] = 4,
    seed: Annotated[int | None, typer.Option("--seed", help="sampling seed (default: the global --seed)")] = None,
    steps: Annotated[int, typer.Option("--steps", help="sampler steps on the respaced schedule (1024 = full)")] = 128,
    sampler: Annotated[
        str, typer.Option("--sampler", help="ddpm (ancestral; keeps thin parts such as legs) or ddim (deterministic)")
    ] = "ddpm",
    guidance: Annotated[float, typer.Option("--guidance", help="classifier-free guidance scale s (Eq. 3)")] = 3.0,
    embedding: Annotated[
        str | None, typer.Option("--embedding", help="condition from an embedding .h5/.npy, or null (the null condition)")
    ] = None,
    task: Annotated[str | None, typer.Option("--task", help="use the shipped embedding of this task")] = None,
    feedback: Annotated[str | None, typer.Option("--feedback", help="human feedback text composed in")] = None,
    feedback_scale: Annotated[float, typer.Option("--feedback-scale", help="guidance scale of --feedback")] = 1.0,
    points: Annotated[int | None, typer.Option("--points", help="points per sample (default: the model's)")] = None,
    weights: Annotated[Path | None, typer.Option("--weights", help="prior weights (.safetensors or Point-E .pt)")] = None,
    output: Annotated[Path, typer.Option("--output", "-o", help="samples artifact to write (.h5)")] = Path("samples.h5"),
    ply: Annotated[Path | None, typer.Option("--ply", help="also write one PLY per sample into this folder")] = None,
    png: Annotated[Path | None, typer.Option("--png", help="also save a PNG sheet of the samples")] = None,
    precision: Annotated[
        str, typer.Option("--precision", help="auto (bf16 where the device has bfloat16 instructions, else fp32; "
                     "`diffusebot info` says which), bf16 (network under bfloat16 autocast: 2.4x faster on a CPU "
                     "with AMX, several times slower where bfloat16 is emulated) or fp32 (the reference)")
    ] = "auto",
    device: Annotated[
        str, typer.Option("--device", help="cpu, cuda, cuda:N or auto (CUDA when there is a GPU); the same seed and precision "
                          "give the same samples up to float rounding on any device")
    ] = "cpu",
) -> None:
    """Sample surface point clouds from the diffusion prior."""
    from diffusebot_cli.info import resolve_precision
    from diffusebot_cli.prior.device import resolve_device
    from diffusebot_cli.prior.generate import generate_samples
    from diffusebot_cli.runs.generate import write_generated

    if sampler not in ("ddim", "ddpm"):
        raise DiffusebotError(f"--sampler must be ddim or ddpm, got '{sampler}'")
    condition_file = None if embedding in (None, "null") else Path(embedding)
    check_output(output, "-o", kind="samples", inputs=[condition_file, weights])
    check_output(ply, "--ply", folder=True, inputs=[condition_file, weights])
    check_output(png, "--png", suffixes=(".png",), inputs=[condition_file, weights])
    seed = ctx.obj.seed if seed is None else seed
    if not 0 <= seed < 2**63:
        raise DiffusebotError(f"--seed must be in 0..2^63-1, got {seed}")
    _check_precision(precision)
    where = resolve_device(device, flag="--device")
    precision = resolve_precision(precision, where.type)
    if where.type == "cpu":
        _note_bf16(precision, option="--precision fp32")
    with console.progress("sampling", total=steps) as bar:
        result = generate_samples(
            prompt,
            n=n,
            seed=seed,
            steps=steps,
            method=sampler,
            guidance=guidance,
            embedding=embedding,
            task=task,
            feedback=feedback,
            feedback_scale=feedback_scale,
            weights=weights,
            n_points=points,
            on_step=bar.advance,
            precision=precision,
            device=device,
        )
    path = write_generated(result, output, seed=seed, ply_dir=ply, png=png)
    console.status(
        f"wrote {path}: {result.points.shape[0]} samples x {result.points.shape[1]} points with {result.attrs['model']} "
        f"at {precision}"
    )


@app.command("train-prior")
def train_prior_command(
    recipe: Annotated[Path, typer.Option("--recipe", help="training recipe")] = Path("recipes/prior.yaml"),
    profile: Annotated[str, typer.Option("--profile", help="full (the shipped prior) or quick (smoke run)")] = "full",
    sets: SetOpt = None,
    output: Annotated[Path, typer.Option("--output", "-o", help="run folder")] = Path("runs/prior"),
    resume: Annotated[bool, typer.Option("--resume", help="continue from the run folder's checkpoint")] = False,
    force: Annotated[bool, typer.Option("--force", help="start over, replacing the run in the folder")] = False,
    ship: Annotated[bool, typer.Option("--ship", help="install the EMA weights as the package's prior")] = False,
    device: Annotated[
        str | None, typer.Option("--device", help="auto (CUDA when there is a GPU), cpu, cuda or cuda:N; default: the "
                                 "recipe's device")
    ] = None,
    pack: Annotated[
        Path | None, typer.Option("--pack", help="write the recipe's corpus and caption vectors to this .npz and stop "
                                  "(train elsewhere with --set corpus.file=FILE)")
    ] = None,
    pack_points: Annotated[int, typer.Option("--pack-points", help="points per shape in the --pack file")] = 512,
) -> None:
    """Train the point-cloud prior on the procedural shape corpus (checkpoints, EMA, sample sheets)."""
    from diffusebot_cli.prior.train import load_train_config
    from diffusebot_cli.prior.weights import ship as ship_weights
    from diffusebot_cli.runs.train_prior import pack_corpus, train_prior

    cfg = load_train_config(recipe, profile, sets or ())
    if device is not None:
        cfg.device = device
    if pack is not None:
        check_output(pack, "--pack", suffixes=[".npz"])
        console.status(f"wrote {pack_corpus(cfg, pack, pack_points, log=console.status)}")
        return
    check_output(output, "-o", folder=True)
    with console.progress("training prior", total=cfg.max_steps) as bar:
        done = [0]

        def report(step: int, total: int, loss: float, it_s: float) -> None:
            bar.advance(step - done[0])
            done[0] = step
            bar.update(description=f"training prior  loss {loss:.4f}  {it_s:.2f} it/s")

        path = train_prior(cfg, output, resume=resume, force=force, progress=report, log=console.status)
    console.status(f"wrote {path}")
    if ship:
        console.status(f"installed {ship_weights(path)}")


WorkersOpt = Annotated[int, typer.Option("--workers", help="local worker processes for simulation (0: in-process)")]
RayAddressOpt = Annotated[str | None, typer.Option("--ray-address", help="evaluate on a Ray cluster: auto or HOST:PORT")]
RayOpt = Annotated[bool, typer.Option("--ray", help="start a local Ray cluster for evaluation")]


@app.command("embed-opt")
def embed_opt_command(
    ctx: typer.Context,
    task: Annotated[str, typer.Option("--task", help="task to optimise the embedding for")],
    output: Annotated[Path | None, typer.Option("--output", "-o", help="embedding.h5 (default runs/embed-opt/<task>/)")] = None,
    mode: Annotated[
        str, typer.Option("--mode", help="embedding (train c), finetune (train the prior), text (no training)")
    ] = "embedding",
    prompt: Annotated[str, typer.Option("--prompt", help="text condition of --mode text (starting c otherwise)")] = "",
    resume: Annotated[bool, typer.Option("--resume", help="continue the run at --output from its last epoch")] = False,
    force: Annotated[bool, typer.Option("--force", help="start over, replacing the run at --output")] = False,
    workers: WorkersOpt = 0,
    ray_address: RayAddressOpt = None,
    ray: RayOpt = False,
    recipe: RecipeOpt = None,
    profile: ProfileOpt = "quick",
    sets: SetOpt = None,
    precision: PrecisionOpt = None,
) -> None:
    """Embedding optimisation (Algorithm 1): train the condition c on the prior's own best samples."""
    from diffusebot_cli.runs.embed_opt import embed_opt_for_task
    from diffusebot_cli.runs.evaluate import fan_out

    loaded = load_task_recipe(task, recipe, profile, precision_overrides(sets, precision))
    _note_bf16(loaded.prior.precision)
    out = output or Path("runs") / "embed-opt" / loaded.task / "embedding.h5"
    check_output(out, "-o", kind="embedding")
    state = embed_opt_for_task(
        loaded,
        out,
        mode=mode,
        prompt=prompt,
        seed=ctx.obj.seed,
        resume=resume,
        force=force,
        workers=workers,
        ray_address=fan_out(ray_address, ray, workers),
    )
    h = state.history
    console.status(
        f"wrote {out} after {state.epochs_done} epochs: mean score {h['mean_score'][0]:.4f} -> "
        f"{h['mean_score'][-1]:.4f}, best {max(h['max_score']):.4f}"
    )


@app.command("codesign")
def codesign_command(
    ctx: typer.Context,
    task: Annotated[str, typer.Option("--task", help="task to co-design a robot for")],
    output: Annotated[Path, typer.Option("--output", "-o", help="design artifact to write")] = Path("design.h5"),
    embedding: Annotated[
        str | None, typer.Option("--embedding", help="embedding .h5/.npy, or 'null'; default: the shipped one")
    ] = None,
    feedback: Annotated[str | None, typer.Option("--feedback", help="human text feedback composed with the embedding")] = None,
    feedback_scale: Annotated[float, typer.Option("--feedback-scale", help="guidance scale of --feedback")] = 1.0,
    n: Annotated[int, typer.Option("--n", help="co-designed samples; the best is written")] = 1,
    post_hoc: Annotated[bool, typer.Option("--post-hoc", help="ablation: the same simulator steps after sampling")] = False,
    t_max: Annotated[int | None, typer.Option("--t-max", help="override codesign.t_max (Fig. 6 sweep)")] = None,
    video: Annotated[Path | None, typer.Option("--video", help="render the final rollout (.mp4 or .gif)")] = None,
    evolution_png: Annotated[
        Path | None, typer.Option("--evolution-png", help="strip of the design across diffusion time")
    ] = None,
    workers: WorkersOpt = 0,
    ray_address: RayAddressOpt = None,
    ray: RayOpt = False,
    recipe: RecipeOpt = None,
    profile: ProfileOpt = "quick",
    sets: SetOpt = None,
    precision: PrecisionOpt = None,
) -> None:
    """Diffusion as co-design (Algorithm 2): sample a robot with simulator gradients in the loop."""
    from diffusebot_cli.runs.codesign import codesign_conditions, codesign_for_task, save_evolution_strip
    from diffusebot_cli.runs.evaluate import fan_out

    overrides = precision_overrides(sets, precision) + ([f"codesign.t_max={t_max}"] if t_max is not None else [])
    condition_file = None if embedding in (None, "null") else Path(embedding)
    check_output(output, "-o", kind="design", inputs=[condition_file])
    check_output(video, "--video", suffixes=(".mp4", ".gif"), inputs=[condition_file])
    check_output(evolution_png, "--evolution-png", suffixes=(".png",), inputs=[condition_file])
    loaded = load_task_recipe(task, recipe, profile, overrides)
    _note_bf16(loaded.prior.precision)
    cond, extra, parents = codesign_conditions(loaded, embedding, feedback, feedback_scale)
    with all_or_none() as stage:  # the design, its strip and its video together, or none of them
        design = stage(output)
        best, outcomes = codesign_for_task(
            loaded,
            design,
            cond=cond,
            extra=extra,
            n=n,
            seed=ctx.obj.seed,
            post_hoc=post_hoc,
            workers=workers,
            ray_address=fan_out(ray_address, ray, workers),
            parents=parents,
        )
        if evolution_png is not None:
            save_evolution_strip(best, stage(evolution_png), best.robot.source_points)
        if video is not None:
            from diffusebot_cli.runs.simulate import render_design_video

            render_design_video(design, stage(video))
    scores = ", ".join(f"{getattr(o, 'score', float('nan')):.4f}" for o in outcomes)
    console.status(f"wrote {output}: best score {best.score:.4f} (seed {best.seed}; samples: {scores})")
    for extra_output in (evolution_png, video):
        if extra_output is not None:
            console.status(f"wrote {extra_output}")


@app.command("baseline")
def baseline_command(
    ctx: typer.Context,
    method: Annotated[str, typer.Option("--method", help="particle, voxel, implicit, cppn or diffaqua")],
    task: Annotated[str, typer.Option("--task", help="task to design a robot for")],
    inits: Annotated[
        int | None, typer.Option("--inits", help="random initialisations, best kept (default: baseline.inits)")
    ] = None,
    arch: Annotated[
        str | None, typer.Option("--arch", help="Taichi backend: auto, cpu or cuda (default: the recipe's)")
    ] = None,
    output: Annotated[Path, typer.Option("--output", "-o", help="design artifact to write (.h5)")] = Path("design.h5"),
    recipe: RecipeOpt = None,
    profile: ProfileOpt = "quick",
    sets: SetOpt = None,
) -> None:
    """Co-optimise a baseline design representation and its controller with simulator gradients (Table 2)."""
    from diffusebot_cli.design.baselines.run import baseline_steps, check_method, run_baseline
    from diffusebot_cli.runs.baseline import write_baseline

    check_method(method)
    check_output(output, "-o", kind="design")
    if inits is not None and inits < 1:
        raise DiffusebotError(f"--inits must be at least 1, got {inits}")
    loaded = load_task_recipe(task, recipe, profile, sets)
    n = loaded.baseline.inits if inits is None else inits
    steps = baseline_steps(loaded)
    with console.progress(f"{method} on {loaded.task}", total=n * (steps + 1)) as bar:

        def report(i: int, step: int, score: float) -> None:
            bar.advance()
            bar.update(description=f"{method} on {loaded.task}: init {i + 1}/{n} step {step}/{steps} score {score:.4f}")

        result = run_baseline(method, loaded, seed=ctx.obj.seed, inits=n, progress=report, arch=arch)
    write_baseline(output, result, loaded, seed=ctx.obj.seed)
    console.status(
        f"wrote {output}: {method} score {result.score:.4f} (best of {n}: "
        f"{', '.join(f'{s:.4f}' for s in result.init_scores)}), {len(result.robot.positions)} particles"
    )


@app.command("table")
def table_command(
    ctx: typer.Context,
    output: Annotated[Path, typer.Option("--output", "-o", help="run folder (cells are cached here; rerun to resume)")] = Path(
        "runs/table"
    ),
    profile: ProfileOpt = "quick",
    tasks: Annotated[str, typer.Option(
        "--tasks", help="comma-separated tasks (default: Tables 1 and 2 on all six, the ablation on crawling)")] = "",
    tables: Annotated[
        str, typer.Option("--tables", help="comma-separated tables: 1, 2, 5 (crawling) and ablation (co-design's)")
    ] = "1,2,5,ablation",
    n: Annotated[int, typer.Option("--n", help="samples (seeds) per cell")] = 20,
    rows: Annotated[str, typer.Option("--rows", help="only these methods, comma-separated (e.g. none,EO); default all")] = "",
    workers: WorkersOpt = 0,
    ray_address: RayAddressOpt = None,
    ray: RayOpt = False,
    check: Annotated[bool, typer.Option(
        "--check", help="only say which cells the folder holds for these settings and which a run would compute "
        "(stale: cached from other content, and what differs); computes and writes nothing")] = False,
    sets: Annotated[list[str] | None, typer.Option(
        "--set", help="override a key of every task's recipe, e.g. --set codesign.sigma_scale=1.0, or of one "
        "task's, e.g. --set balancing:prior.guidance_scale=1.0 (part of each cell's key: cells made without it "
        "are recomputed, so give such a run its own -o)")] = None,
    precision: PrecisionOpt = None,
) -> None:
    """Measure the paper's Tables 1, 2 and 5 and the co-design ablations; write them as Markdown, CSV and PNG."""
    from diffusebot_cli.recipes import TASKS, load_recipe
    from diffusebot_cli.runs.evaluate import fan_out
    from diffusebot_cli.runs.paper_tables import OverriddenRun, check_tables, run_tables, task_sets

    task_list = tuple(t.strip().replace("-", "_") for t in tasks.split(",") if t.strip())
    overrides = tuple(precision_overrides(sets, precision))
    # an unknown task or a bad --set (of any task's) stops here, before hours of work
    recipes = [load_recipe(task, profile, task_sets(overrides, task)) for task in dict.fromkeys((*task_list, *TASKS))]
    check_output(output, "-o", folder=True)
    table_list = tuple(t.strip() for t in tables.split(",") if t.strip())
    row_list = tuple(r.strip() for r in rows.split(",") if r.strip())
    settings = dict(profile=profile, n=n, seed=ctx.obj.seed, sets=overrides)
    if check:
        checks = check_tables(OverriddenRun(output, **settings), table_list, task_list, row_list)
        for c in checks:
            if not c.read:
                typer.echo(f"{c.status:>7}  {c.table} / {c.row} / {c.task}" + (f": {c.detail}" if c.detail else ""))
        reused = sum(c.read for c in checks)
        typer.echo(f"{reused} of {len(checks)} cells would be read from {output}, {len(checks) - reused} computed")
        return
    _note_bf16(recipes[0].prior.precision)
    run = OverriddenRun(output, **settings, workers=workers, ray_address=fan_out(ray_address, ray, workers))
    written = run_tables(run, table_list, task_list, row_list)
    for name, paths in written.items():
        typer.echo(paths["md"].read_text())  # verbatim Markdown: never wrapped or parsed as markup
        console.status(f"{'Table ' + name if name.isdigit() else name}: {paths['md']}, {paths['csv']}, {paths['png']}")


@app.command("export")
def export_command(
    ctx: typer.Context,
    design: Annotated[Path, typer.Argument(help="a robot or design artifact (.h5)")],
    stl: Annotated[Path | None, typer.Option("--stl", help="write the printable mesh as binary STL (mm)")] = None,
    obj: Annotated[Path | None, typer.Option("--obj", help="write the printable mesh as OBJ (mm)")] = None,
    ply: Annotated[Path | None, typer.Option("--ply", help="write the printable mesh as binary PLY (mm)")] = None,
    size_mm: Annotated[float, typer.Option("--size-mm", help="length of the part's longest side, mm")] = 80.0,
    scale: Annotated[float | None, typer.Option("--scale", help="mm per workspace unit (instead of --size-mm)")] = None,
    assembly: Annotated[bool, typer.Option("--assembly", help="gripping: also the mirrored finger and the base")] = False,
    actuators: Annotated[Path | None, typer.Option("--actuators", help="folder: region meshes, regions.ply/json")] = None,
    controller: Annotated[Path | None, typer.Option("--controller", help="per-frame actuation table, .csv or .json")] = None,
    rollout: Annotated[Path | None, typer.Option("--rollout", help="take the controller's actuation from this rollout")] = None,
    lattice: Annotated[bool, typer.Option("--lattice", help="infill the mesh with a Voronoi foam inside a solid shell")] = False,
    spacing_mm: Annotated[float, typer.Option("--spacing-mm", help="lattice seed spacing, mm (paper: 2.5)")] = 2.5,
    beam_mm: Annotated[float, typer.Option("--beam-mm", help="lattice beam diameter, mm (paper: 0.4)")] = 0.4,
    shell_mm: Annotated[float, typer.Option("--shell-mm", help="solid outer wall of the lattice, mm")] = 1.0,
    from_particles: Annotated[bool, typer.Option("--from-particles", help="mesh the particles, not the stored mesh")] = False,
    png: Annotated[Path | None, typer.Option("--png", help="cut-away picture of the printed part (shows a lattice)")] = None,
) -> None:
    """Write fabrication files: a watertight mesh in mm, actuator regions, the controller, a lattice infill."""
    from diffusebot_cli.runs.export import ExportOptions, export_design

    sources = [design, rollout]
    for flag, path, suffix in (("--stl", stl, ".stl"), ("--obj", obj, ".obj"), ("--ply", ply, ".ply")):
        check_output(path, flag, suffixes=(suffix,), inputs=sources)
    check_output(actuators, "--actuators", folder=True, inputs=sources)
    check_output(controller, "--controller", suffixes=(".csv", ".json"), inputs=sources)
    check_output(png, "--png", suffixes=(".png",), inputs=sources)
    opts = ExportOptions(
        meshes=[p for p in (stl, obj, ply) if p is not None],
        size_mm=size_mm,
        scale=scale,
        assembly=assembly,
        actuators=actuators,
        controller=controller,
        rollout=rollout,
        lattice=lattice,
        spacing_mm=spacing_mm,
        beam_mm=beam_mm,
        shell_mm=shell_mm,
        from_particles=from_particles,
        png=png,
        seed=ctx.obj.seed,
    )
    for path, what in export_design(design, opts):
        console.status(f"wrote {path}: {what}")


@app.command("report")
def report_command(
    paths: Annotated[list[Path], typer.Argument(help="artifacts (.h5) and run or table folders")],
    output: Annotated[Path, typer.Option("--output", "-o", help="the HTML page to write")] = Path("report.html"),
    simulate: Annotated[
        bool, typer.Option("--simulate/--no-simulate", help="simulate a robot or design given without its rollout")
    ] = True,
) -> None:
    """One self-contained HTML page (opens offline): 3D robots, rollout playback, curves, provenance."""
    from diffusebot_cli.report import write_report

    check_output(output, "-o", suffixes=(".html",), inputs=paths)
    with console.progress("writing the report", total=None):
        path = write_report(paths, output, simulate)
    console.status(f"wrote {path} ({path.stat().st_size / 1e6:.1f} MB)")


INTERRUPTED = "interrupted: the outputs reported as written are complete; nothing else was written"


def _usage_line(exc) -> str:
    """A click usage error as one line: the command it concerns and what was wrong."""
    where = exc.ctx.command_path if exc.ctx is not None else "diffusebot"
    hint = " (see --help)" if exc.ctx is not None else ""
    return f"{where}: {' '.join(exc.format_message().split())}{hint}"


def main() -> None:
    """Console-script entry point: one-line errors with exit code 2 unless ``--debug`` (usage
    errors included: click's boxed panel is kept for ``--help`` only); Ctrl-C exits 130 saying so."""
    # typer vendors click and exports BadParameter, not its base UsageError (unknown command or
    # option, missing argument)
    usage_error = next(c for c in typer.BadParameter.__mro__ if c.__name__ == "UsageError")
    options = RunOptions()
    try:
        code = app(standalone_mode=False, obj=options)
    except usage_error as exc:
        console.error(_usage_line(exc))
        sys.exit(2)
    except (KeyboardInterrupt, typer.Abort):
        console.error(INTERRUPTED)
        sys.exit(130)
    except DiffusebotError as exc:
        if options.debug:
            raise
        console.error(exc.for_cli())
        sys.exit(2)
    if code == 130:  # typer turns Ctrl-C into Exit(130), which standalone_mode=False returns
        console.error(INTERRUPTED)
    sys.exit(code if isinstance(code, int) else 0)
