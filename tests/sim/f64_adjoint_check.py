"""The hand-written reverse kernels against Taichi's autodiff of the same forward kernels, float64.

Run as its own process (``python -m tests.sim.f64_adjoint_check``; Taichi picks its float type once
per process) by ``test_adjoints.py``. One frame of the gradient-check block (oblique fibres, a glued
face, two actuator groups, moving) is recomputed, a random output gradient is pulled back through
its 17 substeps once with the product's ``g2p_adjoint`` / ``particle_adjoint`` and once with
Taichi's autodiff of one kernel per forward loop (stress, scatter, gather), built here from the
same per-particle functions the product's ``substep`` runs, and the largest relative differences
are printed as JSON.
"""


import json

import numpy as np
import taichi as ti

from diffusebot_cli.sim.mpm import Simulation
from diffusebot_cli.sim.runtime import init_taichi
from diffusebot_cli.sim.scene import Particles
from tests.sim.f64_gradcheck import check_block


@ti.kernel
def stress(k: ti.template(), s: ti.i32, n: ti.i32):
    for p in range(n):
        k.stress_particle(s, p)


@ti.kernel
def p2g(k: ti.template(), s: ti.i32, n: ti.i32):
    for p in range(n):
        k.p2g_particle(s, p)


@ti.kernel
def g2p(k: ti.template(), s: ti.i32, n: ti.i32):
    for p in range(n):
        k.g2p_particle(s, p)


def main() -> None:
    init_taichi("cpu", "f64")
    rng = np.random.default_rng(0)
    x, h, scene, block = check_block(rng)
    sim = Simulation(scene, Particles.solid(x, h, 3e4, 0.3, 1e3, **block))
    act = np.array([0.7, -0.4])
    state = sim.initial_state(v=rng.normal(size=x.shape) * 0.3)
    for _ in range(3):
        state = sim.forward_frame(state, act)
    g_out = rng.normal(size=state.shape)
    k, n, nc, S = sim.solver.k, sim.n, scene.n_cells, scene.substeps

    def pull_back(hand: bool) -> dict[str, np.ndarray]:
        sim._set_act(act)
        k.load_state(0, n, np.ascontiguousarray(state))
        sim._substeps_forward()
        k.clear_grads(n, nc)
        k.load_state_grad(S, n, np.ascontiguousarray(g_out))
        if hand:
            k.g2p_adjoint(S - 1, n)
        for s in reversed(range(S)):
            if not hand:
                g2p.grad(k, s, n)
            k.grid_op.grad(s, nc)
            if hand:
                k.particle_adjoint(s, n)  # and substep s - 1's g2p adjoint
            else:
                p2g.grad(k, s, n)
                stress.grad(k, s, n)
        if hand:
            k.reduce_act_grad(n)
        g_state = np.empty((n, 24))
        k.store_state_grad(0, n, g_state)
        g_mat = np.empty((n, 19))
        k.store_material_grad(n, g_mat)
        return {"state": g_state, "actuation": k.act.grad.to_numpy()[:2].copy(), "material": g_mat[:, :5]}

    auto, hand = pull_back(False), pull_back(True)
    print(json.dumps({name: float(np.abs(auto[name] - hand[name]).max() / np.abs(auto[name]).max()) for name in auto}))


if __name__ == "__main__":
    main()
