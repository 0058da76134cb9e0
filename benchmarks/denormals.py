"""Do subnormal floats slow the simulator? One forward + backward rollout timed with the CPU's
flush-to-zero / denormals-are-zero modes off and on, in alternating rounds in one process.

    python benchmarks/denormals.py [--task crawling] [--profile quick] [--rounds 5] [-o OUT.json]

The quadruped primitive robotized for the task, the prescribed controller, the task loss backward
(as ``kernel_profile.py``, without its profiler). ``torch.set_flush_denormal`` sets the modes on
the calling thread, which runs Taichi's serial kernels. Reports each mode's forward and backward
wall times per round, the paired ratio, and how far the loss and d loss / d x0 move between modes.
"""

import argparse
import json
import platform
import statistics
import time

import numpy as np
import torch

from diffusebot_cli.info import cpu_bf16
from diffusebot_cli.recipes import load_recipe
from diffusebot_cli.robotize.primitives import primitive_mesh
from diffusebot_cli.robotize.robot import robot_from_mesh
from diffusebot_cli.sim.tasks import RobotSpec, get_task


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--task", default="crawling")
    p.add_argument("--profile", default="quick")
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("-o", "--out")
    a = p.parse_args()
    torch.set_num_threads(1)
    recipe = load_recipe(a.task, profile=a.profile)
    robot = robot_from_mesh(primitive_mesh("quadruped", recipe.setup.workspace), recipe)
    task = get_task(a.task)
    ep = task.build(RobotSpec(robot.positions, robot.actuator, robot.fibre, robot.stiffness), recipe, arch="cpu")

    def rollout(flush: bool):
        if not torch.set_flush_denormal(flush) and flush:
            raise SystemExit("this CPU has no flush-to-zero mode (torch.set_flush_denormal returned False)")
        x0 = torch.from_numpy(ep.sim.initial_state()[:, 0:3]).requires_grad_(True)
        t0 = time.perf_counter()
        loss = task.loss(ep.run(x0=x0), ep)
        t1 = time.perf_counter()
        loss.backward()
        t2 = time.perf_counter()
        torch.set_flush_denormal(False)
        return t1 - t0, t2 - t1, float(loss.detach()), x0.grad.numpy().copy()

    rollout(False)  # compile / load every kernel
    times = {False: [], True: []}
    out = {}
    for r in range(a.rounds):
        for flush in ((False, True) if r % 2 == 0 else (True, False)):
            fwd, bwd, loss, grad = rollout(flush)
            times[flush].append((fwd, bwd))
            out[flush] = (loss, grad)
            print(f"round {r} flush {'on ' if flush else 'off'}: forward {fwd:.3f} s, backward {bwd:.3f} s", flush=True)
    ratio = [(off[0] + off[1]) / (on[0] + on[1]) for off, on in zip(times[False], times[True])]
    (l0, g0), (l1, g1) = out[False], out[True]
    row = dict(task=a.task, profile=a.profile, particles=int(ep.sim.n), rounds=a.rounds,
               machine=f"{platform.processor() or platform.machine()}, cpu bfloat16 {cpu_bf16()}",
               off=times[False], on=times[True], ratio_off_over_on=ratio,
               loss_off=l0, loss_on=l1, grad_rel_change=float(np.abs(g1 - g0).max() / max(np.abs(g0).max(), 1e-30)),
               subnormal_grads=int(np.sum((np.abs(g0) > 0) & (np.abs(g0) < np.finfo(np.float32).tiny))))
    print(f"forward + backward, off / on: median {statistics.median(ratio):.3f} (rounds {min(ratio):.3f}-{max(ratio):.3f}); "
          f"loss {l0:.9g} vs {l1:.9g}; max |d grad| / max |grad| {row['grad_rel_change']:.2e}", flush=True)
    if a.out:
        with open(a.out, "w") as f:
            json.dump(row, f, indent=1)


if __name__ == "__main__":
    main()
