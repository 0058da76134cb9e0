"""Taichi's kernel profiler over one forward + backward rollout: time and count per kernel task.

    python benchmarks/kernel_profile.py [--task crawling] [--profile quick] [--frames 20]

The quadruped primitive robotized for the task, the prescribed controller, ``--frames`` frames
forward with the autograd graph and the task loss backward. Prints the forward and backward wall
times and Taichi's table (``count`` mode: total, calls, min/avg/max per kernel task); the forward
substeps appear twice as often as the frames' substeps because each frame's backward recomputes
them. The profiler adds a little to each launch: read shares, not absolute times.
"""

import argparse
import time

import taichi as ti
import torch

from diffusebot_cli.recipes import load_recipe
from diffusebot_cli.robotize.primitives import primitive_mesh
from diffusebot_cli.robotize.robot import robot_from_mesh
from diffusebot_cli.sim.tasks import RobotSpec, get_task


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--task", default="crawling")
    p.add_argument("--profile", default="quick")
    p.add_argument("--frames", type=int, default=20)
    a = p.parse_args()
    init = ti.init
    ti.init = lambda *args, **kw: init(*args, **{**kw, "kernel_profiler": True})  # the simulator's own ti.init
    torch.set_num_threads(1)
    recipe = load_recipe(a.task, profile=a.profile)
    robot = robot_from_mesh(primitive_mesh("quadruped", recipe.setup.workspace), recipe)
    task = get_task(a.task)
    ep = task.build(RobotSpec(robot.positions, robot.actuator, robot.fibre, robot.stiffness), recipe, arch="cpu",
                    frames=a.frames)
    x0 = torch.from_numpy(ep.sim.initial_state()[:, 0:3]).requires_grad_(True)
    warm = ep.run(x0=x0, frames=1)
    warm.positions()[-1].sum().backward()  # compile / load every kernel before profiling
    ti.profiler.clear_kernel_profiler_info()
    t0 = time.perf_counter()
    loss = task.loss(ep.run(x0=x0), ep)
    t1 = time.perf_counter()
    loss.backward()
    t2 = time.perf_counter()
    print(f"{a.task} {a.profile}: {ep.sim.n} particles, {a.frames} frames; forward {t1 - t0:.3f} s, "
          f"backward {t2 - t1:.3f} s")
    ti.profiler.print_kernel_profiler_info("count")


if __name__ == "__main__":
    main()
