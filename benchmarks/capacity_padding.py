"""Does padding the solver's field capacities off powers of two change a rollout's speed or bits?

Usage: python benchmarks/capacity_padding.py [--task crawling] [--rounds 2] [--pad-particles 80]
       [--pad-cells 208]

The Taichi fields are allocated at power-of-two capacities (``sim.mpm._bucket``), so the same
particle's slots in the thirty-odd fields the adjoint reads lie a multiple of 4 KiB apart: a
candidate for cache-set conflicts on a CPU with 8-way caches. This runs the quadruped's quick
rollout, forward and forward + backward, with the capacities as they are and padded, in turn in
one process, and prints one JSON line per run: CPU seconds, the metric and the sum of |d loss / d
x0| as reprs (equal strings: the same bits).
"""

import argparse
import json
import time

import torch

from diffusebot_cli.recipes import load_recipe
from diffusebot_cli.robotize.primitives import primitive_mesh
from diffusebot_cli.robotize.robot import robot_from_mesh
from diffusebot_cli.sim import mpm
from diffusebot_cli.sim.tasks import RobotSpec, get_task

_BUCKET = mpm._bucket
_PARTICLE_MINIMUM = 1 << 15  # the particle bucket's minimum in ``mpm._solver_for``


def run(task, spec, recipe, pad_particles: int, pad_cells: int) -> dict:
    pad = lambda n, minimum: _BUCKET(n, minimum) + (pad_particles if minimum == _PARTICLE_MINIMUM else pad_cells)  # noqa: E731
    mpm._bucket = pad
    mpm._SOLVERS.clear()  # a solver at the new capacities
    ep = task.build(spec, recipe, arch="cpu")
    with torch.no_grad():
        ep.run(frames=1)  # compile the forward kernels
    x0 = torch.from_numpy(ep.sim.initial_state()[:, 0:3]).requires_grad_(True)
    warm = ep.run(x0=x0, frames=1)
    warm.positions()[-1].sum().backward()  # and the reverse ones
    x0.grad = None
    c0 = time.process_time()
    with torch.no_grad():
        traj = ep.run()
    fwd = time.process_time() - c0
    metric = task.metric(traj, ep)
    loss = task.loss(ep.run(x0=x0), ep)
    c1 = time.process_time()
    loss.backward()
    bwd = time.process_time() - c1
    return dict(pad=[pad_particles, pad_cells], n_cap=ep.sim.solver.n_cap, g_cap=ep.sim.solver.g_cap,
                fwd_cpu_s=round(fwd, 3), bwd_cpu_s=round(bwd, 3), metric=repr(float(metric)),
                grad_abs_sum=repr(float(x0.grad.double().abs().sum())))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="crawling")
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--pad-particles", type=int, default=80)
    parser.add_argument("--pad-cells", type=int, default=208)
    args = parser.parse_args()
    torch.set_num_threads(1)
    recipe = load_recipe(args.task, profile="quick")
    robot = robot_from_mesh(primitive_mesh("quadruped", recipe.setup.workspace), recipe)
    spec = RobotSpec(robot.positions, robot.actuator, robot.fibre, robot.stiffness)
    task = get_task(args.task)
    variants = [(0, 0), (args.pad_particles, args.pad_cells)]
    for r in range(args.rounds):
        for v in variants if r % 2 == 0 else variants[::-1]:
            print(json.dumps(dict(task=args.task, round=r, **run(task, spec, recipe, *v))), flush=True)


if __name__ == "__main__":
    main()
