"""The kernels' two schedules: serial loops (the CPU's) and parallel loops with atomic scatters
(a GPU's), both run here on the CPU so that the path no CI machine runs on CUDA is exercised."""

import numpy as np

from diffusebot_cli.lattice import particle_lattice
from diffusebot_cli.sim.mpm import Simulation, _Solver
from diffusebot_cli.sim.scene import Box, Particles, Scene

DX, H = 0.01, 0.005


def frame_and_gradients(sim: Simulation, state: np.ndarray, act: np.ndarray, g_out: np.ndarray):
    nxt = sim.forward_frame(state, act)
    g_state, g_act, g_mat = sim.backward_frame(state, act, g_out, n_material=5)
    return nxt, g_state, g_act, g_mat


def test_parallel_schedule_gives_the_serial_rollout_and_gradients():
    rng = np.random.default_rng(0)
    x = particle_lattice([0.0, 0.0, 0.0], [0.06, 0.03, 0.04], H) + [0.05, 0.5 * H, 0.04]  # resting on the ground
    group = (x[:, 0] > 0.08).astype(np.int32)
    fibre = rng.normal(size=x.shape)
    fibre /= np.linalg.norm(fibre, axis=1, keepdims=True)
    p = Particles.solid(x, H, 3e4, 0.3, 1e3, actuator=group, fibre=fibre)
    scene = Scene.around([0, 0, 0], [0.2, 0.08, 0.12], DX, dt=2e-4, substeps=17, friction=0.5,
                         actuation_strength=1.5e4, spacing=H, gravity=(0.0, -9.8, 0.0),
                         colliders=(Box(center=(0.12, 0.02, 0.06), half=(0.005, 0.02, 0.03)),))  # at its front face
    sim = Simulation(scene, p)
    act = np.array([0.6, -0.5])
    state = sim.initial_state(v=rng.normal(size=x.shape) * 0.3 + [0.4, 0.0, 0.0])
    for _ in range(2):
        state = sim.forward_frame(state, act)  # into contact with the ground and the box
    g_out = rng.normal(size=state.shape)
    serial = frame_and_gradients(sim, state, act, g_out)
    assert sim.solver.k.serial

    sim.solver = _Solver(sim.solver.n_cap, sim.solver.g_cap, scene.substeps, serial=False)
    parallel = frame_and_gradients(sim, state, act, g_out)

    for name, a, b in zip(("state", "state gradient", "actuation gradient", "material gradient"), serial, parallel):
        scale = np.abs(a).max()
        assert scale > 0, name
        assert np.abs(a - b).max() <= 1e-4 * scale, name
