"""The particle adjoint as one fused loop (the product's ``Kernels.particle_adjoint``) against the
same three adjoints in three loops of one kernel, interleaved frame by frame in one process.

    python benchmarks/adjoint_loops.py [--task crawling] [--profile quick] [--frames 40] [-o FILE.json]

The quadruped primitive robotized for the task, ``--frames`` frames forward; then each frame's
backward (its substeps recomputed, ``grid_op.grad`` and the particle adjoint per substep) is run
once with each variant, in alternating order, on the same random output gradient, and the CPU
seconds of each variant's backward are summed. Both variants run under the same load at the same
moments, so their ratio holds on a busy machine; the absolute times do not. Also prints how far
the two variants' state gradients differ on one frame (float rounding: the compiled bodies differ).
With ``-o`` the line is appended, and the runs in the file with the same task, profile and frames
are paired run by run (fused - three loops, CPU seconds: mean, 95% t interval, p).
"""

import argparse
import json
import time

import numpy as np
import taichi as ti
import torch

import diffusebot_cli.sim._kernels as kernels
from diffusebot_cli.design.stats import describe, paired


@ti.data_oriented
class _ThreeLoops(kernels.Kernels):
    @ti.kernel
    def particle_adjoint_three_loops(self, s: ti.i32, n: ti.i32):
        ti.loop_config(serialize=self.serial)
        for p in range(n):
            self.p2g_particle_adjoint(s, p)
        ti.loop_config(serialize=self.serial)
        for p in range(n):
            self.stress_particle_adjoint(s, p)
        if s > 0:
            ti.loop_config(serialize=self.serial)
            for p in range(n):
                self.g2p_particle_adjoint(s - 1, p)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", default="crawling")
    parser.add_argument("--profile", default="quick")
    parser.add_argument("--frames", type=int, default=40)
    parser.add_argument("-o", "--output", default=None, help="also write the JSON line to this file")
    args = parser.parse_args()
    kernels.Kernels = _ThreeLoops  # the solver pool builds its kernels from this name
    from diffusebot_cli.recipes import load_recipe
    from diffusebot_cli.robotize.primitives import primitive_mesh
    from diffusebot_cli.robotize.robot import robot_from_mesh
    from diffusebot_cli.sim.tasks import RobotSpec, get_task

    torch.set_num_threads(1)
    recipe = load_recipe(args.task, profile=args.profile)
    robot = robot_from_mesh(primitive_mesh("quadruped", recipe.setup.workspace), recipe)
    spec = RobotSpec(robot.positions, robot.actuator, robot.fibre, robot.stiffness)
    ep = get_task(args.task).build(spec, recipe, arch="cpu", frames=args.frames)
    sim = ep.sim
    traj = ep.run(frames=args.frames)
    states = [s.detach().numpy() for s in traj.states]
    acts = [a.detach().numpy() for a in traj.actions]
    k = sim.solver.k
    n, n_cells, substeps = sim.n, sim.scene.n_cells, sim.scene.substeps

    def backward(frame: int, three_loops: bool, seed: int) -> np.ndarray:
        adjoint = k.particle_adjoint_three_loops if three_loops else k.particle_adjoint
        sim._bind()
        sim._set_act(acts[frame])
        k.load_state(0, n, np.ascontiguousarray(states[frame]))
        sim._substeps_forward()
        k.clear_grads(n, n_cells)
        grad_out = np.random.default_rng(seed).standard_normal(states[frame].shape).astype(states[frame].dtype)
        k.load_state_grad(substeps, n, np.ascontiguousarray(grad_out))
        k.g2p_adjoint(substeps - 1, n)
        for s in reversed(range(substeps)):
            k.grid_op.grad(s, n_cells)
            adjoint(s, n)
        out = np.empty_like(states[frame])
        k.store_state_grad(0, n, out)
        return out

    fused, three = backward(0, False, 0), backward(0, True, 0)  # also compiles both kernels
    cpu = {False: 0.0, True: 0.0}
    for frame in range(args.frames):
        for three_loops in (False, True) if frame % 2 == 0 else (True, False):
            start = time.process_time()
            backward(frame, three_loops, frame)
            cpu[three_loops] += time.process_time() - start
    result = {
        "task": args.task, "profile": args.profile, "particles": n, "frames": args.frames,
        "cpu_s_fused": round(cpu[False], 4), "cpu_s_three_loops": round(cpu[True], 4),
        "three_loops_over_fused": round(cpu[True] / cpu[False], 4),
        "max_abs_difference": float(np.abs(fused - three).max()), "max_abs_gradient": float(np.abs(fused).max()),
    }
    line = json.dumps(result)
    print(line)
    if args.output:
        with open(args.output, "a") as f:
            f.write(line + "\n")
        with open(args.output) as f:
            runs = [r for r in map(json.loads, f) if all(r[k] == result[k] for k in ("task", "profile", "frames"))]
        if len(runs) > 1:  # the runs so far, paired by run: fused - three loops, CPU s
            print(f"{len(runs)} runs, fused - three loops:",
                  describe(paired([r["cpu_s_fused"] for r in runs], [r["cpu_s_three_loops"] for r in runs])))


if __name__ == "__main__":
    main()
