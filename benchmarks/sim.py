"""Simulator benchmark: throughput, backward/forward ratio, peak memory; Genesis side by side.

Every measurement runs in its own process (peak RSS is per process; Taichi picks its float type
once per process). Nothing here is a test: it prints one JSON line per measurement and a Markdown
table for docs/BENCHMARKS.md.

    python benchmarks/sim.py --json /tmp/sim_bench.jsonl                     # tasks x profiles
    python benchmarks/sim.py --only peer --genesis-python /tmp/gs/bin/python   # + the Genesis scene
    python benchmarks/sim.py --only cold                                       # cold compile
    python benchmarks/sim.py --only batch                  # several robots in one rollout vs a pool
    python benchmarks/sim.py --only ab --other ../wt-old --rounds 3   # this checkout vs another, in turn
    python benchmarks/sim.py --arch cuda --only tasks peer batch      # on a CUDA GPU (benchmarks/device/)

Task rows: the quadruped primitive robotized for each task, the prescribed controller, the full
horizon (recipe frames x substeps). "fwd" is a rollout without gradients; "fwd+bwd" records the
autograd graph and backpropagates the task loss to the robot's particle positions and the
controller parameters. Peer rows: the scene of ../shared/peers/genesis_mpm.py (an elastic
cube on a ground plane in a 0.4 x 0.2 x 0.2 box, grid density 64, substep 5e-4/17, 100 x 17
substeps, loss = x of the centre of mass, gradient to the initial velocity) built identically in
our solver on the task-sized grid and on a dense unit-cube grid.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# the shared folder beside the repository (``../shared/peers/``), wherever the checkout lives
PEER = Path(__file__).resolve().parent.parent.parent / "shared" / "peers" / "genesis_mpm.py"
TASKS = ("balancing", "landing", "crawling", "hurdling", "gripping", "moving_box")
BATCH_GAP_CELLS = 6  # empty cells between two robots of a batched rollout (a stencil reaches 1.5)
# the simulator's arch in the workers (``--arch``, passed down through the environment)
ARCH = os.environ.get("DIFFUSEBOT_BENCH_ARCH", "cpu")


def sync() -> None:
    """Wait for the device's queued kernels, so a timer read after a rollout on a GPU includes them."""
    if ARCH != "cpu":
        import taichi as ti

        ti.sync()


def peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


# ------------------------------------------------------------------------------------ workers


def worker_task(task: str, profile: str, frames: int | None, grad: bool) -> dict:
    import torch

    torch.set_num_threads(1)
    from diffusebot_cli.recipes import load_recipe
    from diffusebot_cli.robotize.primitives import primitive_mesh
    from diffusebot_cli.robotize.robot import robot_from_mesh
    from diffusebot_cli.sim.tasks import RobotSpec, get_task

    recipe = load_recipe(task, profile=profile)
    robot = robot_from_mesh(primitive_mesh("quadruped", recipe.setup.workspace), recipe)
    spec = RobotSpec(robot.positions, robot.actuator, robot.fibre, robot.stiffness)
    t = get_task(task)
    ep = t.build(spec, recipe, arch=ARCH, frames=frames)
    n_frames = ep.frames
    sub = n_frames * ep.sim.scene.substeps
    tc = time.perf_counter()
    with torch.no_grad():
        ep.run(frames=1)  # compile / load the forward kernels
    out = dict(kind="task", arch=ARCH, task=task, profile=profile, particles=ep.sim.n, robot_particles=ep.n_robot,
               grid=list(ep.sim.scene.dims), cells=ep.sim.scene.n_cells, frames=n_frames, substeps=sub,
               dx=recipe.sim.dx, dt=recipe.sim.dt, warmup_fwd_s=round(time.perf_counter() - tc, 2))
    t0, c0 = time.perf_counter(), time.process_time()
    with torch.no_grad():
        traj = ep.run()
        sync()
    fwd = time.perf_counter() - t0
    out.update(fwd_cpu_s=round(time.process_time() - c0, 3), fwd_s=round(fwd, 3), fwd_pss=ep.sim.n * sub / fwd,
               metric=t.metric(traj, ep),
               failed=traj.failed, peak_rss_fwd_mb=round(peak_rss_mb(), 1))
    if grad:
        x0 = torch.from_numpy(ep.sim.initial_state()[:, 0:3]).requires_grad_(True)
        params = list(ep.controller.parameters()) if ep.controller is not None else []

        def fwd_bwd():
            traj = ep.run(x0=x0)
            loss = t.loss(traj, ep)
            tb, cb = time.perf_counter(), time.process_time()
            loss.backward()
            sync()
            out["bwd_cpu_s"] = round(time.process_time() - cb, 3)
            return time.perf_counter() - tb

        tw = time.perf_counter()
        warm = ep.run(x0=x0, frames=1)
        warm.positions()[-1].sum().backward()  # compile / load the reverse kernels
        out["warmup_bwd_s"] = round(time.perf_counter() - tw, 2)
        x0.grad = None
        t1 = time.perf_counter()
        bwd = fwd_bwd()
        total = time.perf_counter() - t1
        out["bwd_cpu_over_fwd_cpu"] = round(out["bwd_cpu_s"] / out["fwd_cpu_s"], 2)
        g = x0.grad.abs().sum().item() + sum(float(p.grad.abs().sum()) for p in params if p.grad is not None)
        out.update(fwdbwd_s=round(total, 3), bwd_s=round(bwd, 3), fwd_graph_s=round(total - bwd, 3),
                   bwd_over_fwd=round(bwd / fwd, 2), fwdbwd_pss=ep.sim.n * sub / total,
                   grad_abs_sum=g, peak_rss_fwdbwd_mb=round(peak_rss_mb(), 1))
    return out


def worker_cube(layout: str, grad: bool, steps: int) -> dict:
    """Genesis's peer scene in our solver: ``layout`` 'task' (0.4 x 0.2 x 0.2 box) or 'dense' (unit cube)."""
    import numpy as np
    import torch

    torch.set_num_threads(1)
    from diffusebot_cli.sim.mpm import Simulation
    from diffusebot_cli.sim.rollout import rollout
    from diffusebot_cli.sim.scene import Particles, Scene

    # the dense grid needs its own field bucket, i.e. a minutes-long reverse-mode compile; its
    # forward pass already shows what the unit-cube grid costs
    grad = grad and layout == "task"

    dx, psize, side, plane = 1 / 64, 0.0078, 0.1, 0.05
    dt = 5e-4 / 17
    # Genesis is z-up; ours is y-up: its (x, y, z) is our (x, z, y)
    lo = np.array([0.1, plane + 0.005, 0.05])
    k = int(round(side / psize))  # Genesis's regular sampler: 13 per axis, 2,197 particles
    g = (np.arange(k) + 0.5) * (side / k)
    x = lo + np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    upper = (0.4, 0.2, 0.2) if layout == "task" else (1.0, 1.0, 1.0)
    scene = Scene.around((0.0, 0.0, 0.0), upper, dx, ground_y=plane, dt=dt, substeps=17, friction=0.5,
                         actuation_strength=0.0, spacing=psize)
    sim = Simulation(scene, Particles.solid(x, psize, 3e5, 0.2, 1000.0), arch=ARCH)
    v = torch.tensor([0.3, -0.3, 0.0], dtype=sim.torch_dtype)

    def run(n, with_grad):
        vv = v.clone().requires_grad_(with_grad)
        ctx = torch.enable_grad() if with_grad else torch.no_grad()
        with ctx:
            traj = rollout(sim, None, n, v0=vv.expand(sim.n, 3))
            com_x = traj.positions()[-1][:, 0].mean()
        sync()
        return vv, com_x, traj

    tw = time.perf_counter()
    run(2, grad)[1].backward() if grad else run(2, False)
    out = dict(kind="cube", arch=ARCH, layout=layout, particles=sim.n, grid=list(scene.dims), cells=scene.n_cells,
               dt_sub=dt, substeps=steps * 17, warmup_s=round(time.perf_counter() - tw, 2),
               threads=os.environ.get("TI_NUM_THREADS", "taichi default (all cores)"))
    t0, c0 = time.perf_counter(), time.process_time()
    _, com_x, traj = run(steps, False)
    fwd = time.perf_counter() - t0
    out.update(fwd_cpu_s=round(time.process_time() - c0, 3), fwd_s=round(fwd, 3), fwd_pss=sim.n * steps * 17 / fwd,
               com_x_final=float(com_x), failed=traj.failed,
               peak_rss_mb=round(peak_rss_mb(), 1))
    if grad:
        t1, c1 = time.perf_counter(), time.process_time()
        vv, com_x, _ = run(steps, True)
        tf = time.perf_counter() - t1
        tb = time.perf_counter()
        com_x.backward()
        sync()
        bwd = time.perf_counter() - tb
        out.update(fwdbwd_cpu_s=round(time.process_time() - c1, 3), fwd_graph_s=round(tf, 3), bwd_s=round(bwd, 3),
                   fwdbwd_s=round(tf + bwd, 3),
                   fwdbwd_pss=sim.n * steps * 17 / (tf + bwd), grad_v=[float(g) for g in vv.grad],
                   peak_rss_fwdbwd_mb=round(peak_rss_mb(), 1))
    return out


def worker_batch(batch: int, grad: bool) -> dict:
    """``batch`` copies of crawling's quick robot side by side along z in one grid, one rollout.

    The copies are ``BATCH_GAP_CELLS`` empty cells apart, more than a stencil and a frame's travel,
    so no two touch a node; they share the four actuator groups, which the prescribed controller
    drives alike. What a batched solver would pay per robot-substep on this machine."""
    import dataclasses

    import numpy as np
    import torch

    torch.set_num_threads(1)
    from diffusebot_cli.recipes import load_recipe
    from diffusebot_cli.robotize.primitives import primitive_mesh
    from diffusebot_cli.robotize.robot import robot_from_mesh
    from diffusebot_cli.sim.mpm import Simulation
    from diffusebot_cli.sim.rollout import rollout
    from diffusebot_cli.sim.scene import Particles
    from diffusebot_cli.sim.tasks import RobotSpec, get_task

    recipe = load_recipe("crawling", profile="quick")
    robot = robot_from_mesh(primitive_mesh("quadruped", recipe.setup.workspace), recipe)
    task = get_task("crawling")
    ep = task.build(RobotSpec(robot.positions, robot.actuator, robot.fibre, robot.stiffness), recipe, arch=ARCH)
    one, scene = ep.sim.particles, ep.sim.scene
    pitch = int(np.ceil(np.ptp(one.x[:, 2]) / scene.dx)) + BATCH_GAP_CELLS
    parts = Particles.concat([dataclasses.replace(one, x=one.x + [0.0, 0.0, b * pitch * scene.dx]) for b in range(batch)])
    dims = (scene.dims[0], scene.dims[1], scene.dims[2] + (batch - 1) * pitch)
    sim = Simulation(dataclasses.replace(scene, dims=dims), parts, arch=ARCH)
    frames, sub = ep.frames, ep.frames * scene.substeps

    def run(with_grad: bool, n_frames: int = frames):
        x0 = torch.from_numpy(sim.initial_state()[:, 0:3]).requires_grad_(with_grad)
        with torch.enable_grad() if with_grad else torch.no_grad():
            traj = rollout(sim, ep.controller, n_frames, x0=x0)
            loss = traj.positions()[-1][:, 0].mean()
        if with_grad:
            loss.backward()
        sync()
        return traj

    run(grad, 1)  # compile / load the kernels
    out = dict(kind="batch", arch=ARCH, batch=batch, particles=sim.n, cells=sim.scene.n_cells, substeps=sub,
               threads=os.environ.get("TI_CPU_MAX_NUM_THREADS", "taichi default (all cores)"))
    t0, c0 = time.perf_counter(), time.process_time()
    traj = run(False)
    wall = time.perf_counter() - t0
    x = traj.positions()
    n1 = one.n
    travel = [float((x[-1][b * n1:(b + 1) * n1, 0] - x[0][b * n1:(b + 1) * n1, 0]).mean()) for b in range(batch)]
    out.update(fwd_s=round(wall, 3), fwd_cpu_s=round(time.process_time() - c0, 3),
               fwd_robot_substeps_per_s=round(batch * sub / wall, 1), travel_first_last=[travel[0], travel[-1]],
               failed=traj.failed)
    if grad:
        t1, c1 = time.perf_counter(), time.process_time()
        run(True)
        wall = time.perf_counter() - t1
        out.update(fwdbwd_s=round(wall, 3), fwdbwd_cpu_s=round(time.process_time() - c1, 3),
                   fwdbwd_robot_substeps_per_s=round(batch * sub / wall, 1))
    out["peak_rss_mb"] = round(peak_rss_mb(), 1)
    return out


# ------------------------------------------------------------------------------------ driver


def spawn(args: list[str], env: dict | None = None, timeout: float = 3600, root: Path = ROOT) -> dict:
    """Run a worker of this script in ``root``'s checkout (its own copy of the script and package)."""
    # the checkout first, then whatever the caller's path holds (packages installed beside it)
    path = os.pathsep.join(filter(None, [str(root), os.environ.get("PYTHONPATH", "")]))
    e = dict(os.environ, PYTHONPATH=path, **(env or {}))
    proc = subprocess.run([sys.executable, str(root / "benchmarks" / "sim.py"), *args], capture_output=True, text=True,
                          env=e, timeout=timeout, cwd=root)
    if proc.returncode != 0:
        return {"error": proc.stderr[-1500:], "args": args}
    return json.loads(proc.stdout.strip().splitlines()[-1])


def genesis(python: str, grad: bool, threads: int) -> dict:
    cmd = [python, str(PEER), "--grid", "64", "--psize", "0.0078", "--material", "muscle", "--model", "neohooken"]
    if grad:
        cmd.append("--grad")
    env = dict(os.environ, XDG_CACHE_HOME="/tmp/gs/cache", QD_NUM_THREADS=str(threads))
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=3600)
    if proc.returncode != 0:
        return {"kind": "genesis", "error": proc.stderr[-1500:]}
    res = json.loads([ln for ln in proc.stdout.splitlines() if ln.startswith("{")][-1])
    res["kind"] = "genesis"
    return res


def machine() -> dict:
    cpu = next((ln.split(":", 1)[1].strip() for ln in Path("/proc/cpuinfo").read_text().splitlines()
                if ln.startswith("model name")), platform.processor())
    out = {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(), "arch": ARCH}
    if ARCH == "cuda":
        import torch

        out["gpu"] = torch.cuda.get_device_name() if torch.cuda.is_available() else "none visible to torch"
    return out


def _on(row: dict) -> str:
    """`` (cuda)`` for a row measured off the CPU; rows before ``--arch`` existed ran on the CPU."""
    return "" if row.get("arch", "cpu") == "cpu" else f" ({row['arch']})"


def table(path: Path) -> str:
    """Markdown tables of a results file."""
    rows = [json.loads(ln) for ln in path.read_text().splitlines() if ln.strip()]
    out = ["| task | profile | particles | grid | fwd CPU s | fwd Mpss (CPU) | bwd CPU s | bwd/fwd (CPU) | "
           "fwd+bwd CPU s | fwd / fwd+bwd wall s | bwd/fwd (wall) | peak RSS MB (fwd / f+b) |",
           "|---|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        if r.get("kind") == "task" and "bwd_cpu_s" in r:
            sub = r["particles"] * r["substeps"]
            out.append(f"| {r['task']} | {r['profile']}{_on(r)} | {r['particles']:,} | {'x'.join(map(str, r['grid']))} | "
                       f"{r['fwd_cpu_s']:.2f} | {sub / r['fwd_cpu_s'] / 1e6:.2f} | {r['bwd_cpu_s']:.2f} | "
                       f"{r['bwd_cpu_over_fwd_cpu']:.2f} | {r['fwd_cpu_s'] + r['bwd_cpu_s']:.2f} | "
                       f"{r['fwd_s']:.1f} / {r['fwdbwd_s']:.1f} | {r['bwd_over_fwd']:.2f} | "
                       f"{r['peak_rss_fwd_mb']:.0f} / {r['peak_rss_fwdbwd_mb']:.0f} |")
    hz = [r for r in rows if r.get("kind") == "horizon" and "fwdbwd_s" in r]
    if hz:
        out += ["", "| horizon (crawling, quick) | substeps | fwd+bwd s | peak RSS MB |", "|---|---:|---:|---:|"]
        out += [f"| {r['frames']} frames | {r['substeps']} | {r['fwdbwd_s']:.2f} | {r['peak_rss_fwdbwd_mb']:.0f} |" for r in hz]
    peer = [r for r in rows if r.get("kind") in ("cube", "genesis")]
    if peer:
        out += ["", "| peer scene (2,197-particle cube, 1,700 substeps) | grid | fwd wall s | fwd CPU s | "
                "fwd Mpss (wall) | fwd+bwd wall s | fwd+bwd CPU s |", "|---|---|---:|---:|---:|---:|---:|"]
        for r in peer:
            if "error" in r:
                out.append(f"| {r['kind']} | error: {r['error'].strip().splitlines()[-1][:80]} | | | | | |")
                continue
            if r["kind"] == "cube":
                name, grid = f"ours, {r['layout']} grid{_on(r)}", "x".join(map(str, r["grid"]))
                fcpu, fb, fbcpu = r.get("fwd_cpu_s"), r.get("fwdbwd_s"), r.get("fwdbwd_cpu_s")
                pss = r["fwd_pss"]
            else:
                name = f"Genesis {r['material']}/{r['model']}" + (" (grad build)" if r["grad"] else "")
                grid = "x".join(map(str, r["grid_res"]))
                fcpu = r["fwd_s"] * r["fwd_cpu_over_wall"]
                fb = r.get("fwd_bwd_s")
                fbcpu = None if fb is None else fcpu + r["bwd_s"] * r["bwd_cpu_over_wall"]
                pss = r["particle_substeps_per_s"]
            fmt = lambda v: "" if v is None else f"{v:.2f}"  # noqa: E731
            out.append(f"| {name} | {grid} | {r['fwd_s']:.2f} | {fmt(fcpu)} | {pss / 1e6:.2f} | {fmt(fb)} | {fmt(fbcpu)} |")
    ab = [r for r in rows if r.get("kind") == "ab"]
    if ab:
        med = lambda name, part, key: statistics.median(r[part][key] for r in ab if r["checkout"] == name)  # noqa: E731
        cond = f"Taichi threads {ab[0].get('ti_threads') or 'all'}" + (", other core busy" if ab[0].get("busy_core") else "")
        out += ["", f"| median of {len(ab) // 2} runs in turn ({cond}) | crawling fwd s | crawling fwd+bwd s "
                "| crawling bwd CPU s | cube fwd s | cube fwd+bwd s |", "|---|---:|---:|---:|---:|---:|"]
        cols = (("task", "fwd_s"), ("task", "fwdbwd_s"), ("task", "bwd_cpu_s"), ("cube", "fwd_s"), ("cube", "fwdbwd_s"))
        for name in ("other", "this"):
            root = next(r["root"] for r in ab if r["checkout"] == name)
            out.append(f"| {name} ({Path(root).name}) | " + " | ".join(f"{med(name, *c):.2f}" for c in cols) + " |")
        from diffusebot_cli.design.stats import paired

        # round by round: each round ran this checkout, then the other
        this = [r for r in ab if r["checkout"] == "this"]
        other = [r for r in ab if r["checkout"] == "other"]
        cells = []
        for part, key in cols:
            d = paired([r[part][key] for r in this], [r[part][key] for r in other])
            cells.append(f"{d['mean_diff']:+.2f} [{d['ci95'][0]:+.2f}, {d['ci95'][1]:+.2f}], p {d['p_t']:.2g}")
        out.append("| this - other, paired by round [95% CI], p (t) | " + " | ".join(cells) + " |")
    batched = [r for r in rows if r.get("kind") in ("pool", "batch") and "error" not in r]
    if batched:
        out += ["", "| crawling quick robots (3,160 particles, 1,700 substeps) | robots | cells | fwd robot-substeps/s "
                "| fwd+bwd robot-substeps/s | CPU s per robot, fwd / fwd+bwd |", "|---|---:|---:|---:|---:|---:|"]
        for r in batched:
            if r["kind"] == "pool":
                runs = r["runs"]
                fwd = sum(x["substeps"] / x["fwd_s"] for x in runs)
                fb = sum(x["substeps"] / x["fwdbwd_s"] for x in runs)
                cpu = (sum(x["fwd_cpu_s"] for x in runs) / len(runs),
                       sum(x["fwd_cpu_s"] + x["bwd_cpu_s"] for x in runs) / len(runs))
                out.append(f"| process pool, {r['workers']} one-thread workers at once | {len(runs)} | {runs[0]['cells']:,} | "
                           f"{fwd:.0f} | {fb:.0f} | {cpu[0]:.2f} / {cpu[1]:.2f} |")
            else:
                where = _on(r) or " (2 threads)"
                out.append(f"| one rollout, batch {r['batch']} side by side{where} | {r['batch']} | {r['cells']:,} | "
                           f"{r['fwd_robot_substeps_per_s']:.0f} | {r['fwdbwd_robot_substeps_per_s']:.0f} | "
                           f"{r['fwd_cpu_s'] / r['batch']:.2f} / {r['fwdbwd_cpu_s'] / r['batch']:.2f} |")
    return "\n".join(out) + "\n"


def main() -> None:
    global ARCH
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--worker", nargs="*", help=argparse.SUPPRESS)
    p.add_argument("--json", type=Path, default=None, help="append result lines here")
    p.add_argument("--only", choices=["tasks", "peer", "horizon", "cold", "batch", "ab"], nargs="*",
                   default=["tasks", "peer", "horizon"])
    p.add_argument("--other", type=Path, help="ab: another checkout (e.g. a git worktree of an older commit)")
    p.add_argument("--rounds", type=int, default=3, help="ab: rounds of (this, other) in turn")
    p.add_argument("--ti-threads", type=int, help="ab: Taichi's CPU threads in the workers (default: all cores)")
    p.add_argument("--busy-core", action="store_true", help="ab: keep a spinning process on another core")
    p.add_argument("--tasks", default=",".join(TASKS))
    p.add_argument("--profiles", default="quick,paper")
    p.add_argument("--genesis-python", default="/tmp/gs/bin/python")
    p.add_argument("--arch", choices=["cpu", "cuda"], default=ARCH, help="the simulator's arch in every worker")
    p.add_argument("--table", type=Path, default=None, help="print Markdown tables of a results file and exit")
    a = p.parse_args()
    if a.table is not None:
        print(table(a.table), end="")
        return
    ARCH = os.environ["DIFFUSEBOT_BENCH_ARCH"] = a.arch  # the workers read it from the environment
    if a.worker is not None:
        kind, *rest = a.worker
        if kind == "task":
            task, profile, frames, grad = rest
            res = worker_task(task, profile, None if frames == "-" else int(frames), grad == "1")
        elif kind == "batch":
            res = worker_batch(int(rest[0]), rest[1] == "1")
        else:
            layout, grad, steps = rest
            res = worker_cube(layout, grad == "1", int(steps))
        print(json.dumps(res))
        return
    if ARCH != "cpu":
        from diffusebot_cli.sim.runtime import SimulationError, check_arch

        try:
            check_arch(ARCH)
        except SimulationError as err:
            p.exit(2, f"sim.py: {err}\n")
    def emit(r):
        print(json.dumps(r), flush=True)
        if a.json:
            with open(a.json, "a") as fh:
                fh.write(json.dumps(r) + "\n")

    emit(dict(kind="machine", **machine()))

    if "cold" in (a.only or []):
        with tempfile.TemporaryDirectory() as cache:
            r = spawn(["--worker", "task", "crawling", "quick", "-", "1"], env={"TI_OFFLINE_CACHE_FILE_PATH": cache})
            emit({"kind": "cold", **r})
        r = spawn(["--worker", "task", "crawling", "quick", "-", "1"])
        emit({"kind": "warm", **r})
    if "tasks" in a.only:
        for profile in a.profiles.split(","):
            for task in a.tasks.split(","):
                emit(spawn(["--worker", "task", task, profile, "-", "1"]))
    if "horizon" in a.only:
        for frames in (10, 100):
            emit({**spawn(["--worker", "task", "crawling", "quick", str(frames), "1"]), "kind": "horizon"})
    if "ab" in a.only:
        # the crawling robot and the peer cube, this checkout and the other one in turn, so a drift
        # in the machine's speed falls on both; one line per run, the medians from --table
        if a.other is None:
            p.error("--only ab needs --other PATH")
        env = {} if a.ti_threads is None else {"TI_CPU_MAX_NUM_THREADS": str(a.ti_threads)}
        # this VM runs a process 1.5x faster while its other core is busy than while it idles
        # (docs/BENCHMARKS.md): --busy-core keeps it busy, as a design loop's second worker does
        spin = subprocess.Popen([sys.executable, "-c", "while True: pass"]) if a.busy_core else None
        try:
            for _ in range(a.rounds):
                for name, root in (("this", ROOT), ("other", a.other.resolve())):
                    emit({"kind": "ab", "checkout": name, "root": str(root), "ti_threads": a.ti_threads,
                          "busy_core": a.busy_core,
                          "task": spawn(["--worker", "task", "crawling", "quick", "-", "1"], env=env, root=root),
                          "cube": spawn(["--worker", "cube", "task", "1", "100"], env=env, root=root)})
        finally:
            if spin is not None:
                spin.kill()
    if "batch" in a.only:
        # the process pool's side: two one-robot rollouts at once, a Taichi thread each
        one_thread = {"TI_CPU_MAX_NUM_THREADS": "1"}
        with concurrent.futures.ThreadPoolExecutor(2) as pool:
            pair = list(pool.map(lambda _: spawn(["--worker", "task", "crawling", "quick", "-", "1"], env=one_thread),
                                 range(2)))
        emit({"kind": "pool", "workers": 2, "runs": pair})
        for batch in (1, 4, 16):
            emit(spawn(["--worker", "batch", str(batch), "1"]))
    if "peer" in a.only:
        for layout in ("task", "dense"):
            emit(spawn(["--worker", "cube", layout, "1" if layout == "task" else "0", "100"]))
        if Path(a.genesis_python).exists():
            emit(genesis(a.genesis_python, grad=False, threads=os.cpu_count() or 1))
            emit(genesis(a.genesis_python, grad=True, threads=os.cpu_count() or 1))
        else:
            emit({"kind": "genesis", "error": f"{a.genesis_python} not found: install Genesis as {PEER} says"})


if __name__ == "__main__":
    main()
