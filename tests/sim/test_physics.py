"""Physical validation of the MLS-MPM solver against analytic references (float32, in process)."""

import numpy as np
import torch

from diffusebot_cli.lattice import particle_lattice
from diffusebot_cli.sim.mpm import Simulation
from diffusebot_cli.sim.rollout import rollout
from diffusebot_cli.sim.scene import Box, Particles, Scene

DX = 0.01
H = DX / 2
DT = 2e-4
S = 17


def scene(upper, gravity=(0.0, -9.8, 0.0), friction=0.5, colliders=()):
    return Scene.around([0, 0, 0], upper, DX, dt=DT, substeps=S, friction=friction, actuation_strength=0.0,
                        spacing=H, gravity=gravity, colliders=colliders)


def block(lower, size, E=3e4, nu=0.3, rho=1e3, **kw):
    x = particle_lattice(lower, np.add(lower, size), H)
    return Particles.solid(x, H, E, nu, rho, **kw)


def run(sim, frames, v0=None):
    with torch.no_grad():
        traj = rollout(sim, None, frames, v0=None if v0 is None else torch.as_tensor(v0))
    assert not traj.failed, traj.failure
    return traj.positions().double().numpy(), traj.velocities().double().numpy()


def test_free_fall_follows_ballistic_motion():
    p = block([0.1, 0.12, 0.04], [0.02, 0.02, 0.02])
    v0 = np.array([0.3, 0.5, -0.1])
    sim = Simulation(scene([0.3, 0.2, 0.1]), p)
    frames = 40  # 0.136 s: the block's bottom stays above the ground
    pos, _ = run(sim, frames, np.tile(v0, (p.n, 1)))
    t = np.arange(frames + 1) * DT * S
    g = np.array([0.0, -9.8, 0.0])
    want = p.x.mean(0) + v0 * t[:, None] + 0.5 * g * t[:, None] ** 2
    got = pos.mean(1)
    assert pos[-1][:, 1].min() > 3 * DX
    moved = np.linalg.norm(want[-1] - want[0])
    assert np.linalg.norm(got[-1] - want[-1]) / moved < 0.01
    assert np.abs(got - want).max() / moved < 0.01


def test_linear_momentum_is_conserved_in_free_flight():
    p = block([0.05, 0.05, 0.05], [0.03, 0.03, 0.03])
    c = p.x.mean(0)
    rng = np.random.default_rng(1)
    spin = np.cross([0.0, 0.0, 20.0], p.x - c)  # rigid rotation plus a random velocity field
    v0 = spin + np.array([0.2, -0.1, 0.05]) + 0.05 * rng.normal(size=p.x.shape)
    sim = Simulation(scene([0.15, 0.15, 0.15], gravity=(0.0, 0.0, 0.0)), p)
    _, vel = run(sim, 20, v0)
    mom = (vel * p.mass[None, :, None]).sum(1)
    ref = (v0 * p.mass[:, None]).sum(0)
    assert np.abs(mom - ref).max() / np.linalg.norm(ref) < 1e-4


def test_dropped_cube_comes_to_rest_and_stays_bounded():
    p = block([0.1, 0.03, 0.04], [0.03, 0.03, 0.03])
    sim = Simulation(scene([0.25, 0.12, 0.11]), p)
    pos, vel = run(sim, 150)
    drop = 9.8 * (p.x[:, 1].mean() - 0.015)  # potential energy per unit mass released
    ke_end = 0.5 * (vel[-10:] ** 2).sum(-1).mean()
    assert ke_end < 0.02 * drop
    assert pos[:, :, 1].min() > -DX  # never sinks through the ground
    assert pos[-1][:, 1].max() < p.x[:, 1].max()  # never climbs above where it was released
    assert np.abs(pos[-1].mean(0)[[0, 2]] - p.x.mean(0)[[0, 2]]).max() < 0.01


def test_dropped_cube_rests_on_the_ground_not_a_cell_above_it():
    # A grid node on the ground reaches particles 1.5 cells above it: applied to every node of the
    # ground row, it caught a falling cube with its bottom 9 mm (0.9 cells) up. The cube must come to
    # rest about as a cube placed on the ground does: bottom near the plane, centre near its rest.
    def rest(y0):
        p = block([0.1, y0, 0.04], [0.03, 0.03, 0.03])
        pos, _ = run(Simulation(scene([0.25, 0.12, 0.11]), p), 200)  # an elastic cube bounces first
        return pos[-1][:, 1].min() - H / 2, pos[-1][:, 1].mean()

    for y0 in (0.03, 0.06):
        bottom, centre = rest(y0)
        assert abs(bottom) < 0.25 * DX, (y0, bottom)
        assert abs(centre - rest(0.0)[1]) < 0.15 * DX, (y0, centre)


def test_slider_is_stopped_by_a_box_three_cells_tall():
    # a frictionless block sliding at 0.4 m/s into a 0.01 x 0.03 x 0.12 wall (the hurdle): nodes
    # inside the wall take its nearest face's normal, so the side faces block it (it used to pass)
    wall = Box((0.15, 0.015, 0.05), (0.005, 0.015, 0.06))
    p = block([0.08, 0.0, 0.035], [0.02, 0.02, 0.03])
    sim = Simulation(scene([0.3, 0.1, 0.12], friction=0.0, colliders=(wall,)), p)
    pos, vel = run(sim, 100, np.tile([0.4, 0.0, 0.0], (p.n, 1)))
    assert pos[:, :, 0].max() < 0.145 + DX  # the wall's left face, within the one cell of contact
    assert vel[-1][:, 0].mean() < 0.0  # bounced back


def test_block_slides_on_a_stick_two_cells_wide_as_coulomb_friction_says():
    # the balancing stick (0.02 x 0.05 x 0.02): its top holds a block up, and the row of nodes below
    # the top keeps the top normal, so side normals do not brake what slides on it: a block thrown
    # at v = 0.2 m/s travels about v^2 / (2 mu g) = 4.1 mm under friction mu = 0.5
    stick = Box((0.1, 0.025, 0.05), (0.01, 0.025, 0.01))
    p = block([0.09, 0.05 + H / 2, 0.04], [0.02, 0.02, 0.02])
    pos, _ = run(Simulation(scene([0.2, 0.12, 0.1], colliders=(stick,)), p), 60, np.tile([0.2, 0.0, 0.0], (p.n, 1)))
    assert pos[-1][:, 1].min() > 0.05
    assert abs(pos[-1][:, 1].mean() - p.x[:, 1].mean()) < 0.1 * DX
    travel = pos[-1][:, 0].mean() - p.x[:, 0].mean()
    assert 0.5 * 4.1e-3 < travel < 1.5 * 4.1e-3


def test_clamped_bar_axial_period_matches_quarter_wave():
    # a bar along x glued at x = 0, no gravity, nu = 0 (1D wave speed c = sqrt(E / rho));
    # fundamental axial mode of a fixed-free bar: period 4 L / c
    L, E, rho = 0.3, 3e4, 1e3
    p = block([0.03, 0.05, 0.03], [L, 0.02, 0.02], E=E, nu=0.0, rho=rho)
    p.glued = p.x[:, 0] < 0.03 + 1.0 * H
    s = (p.x[:, 0] - 0.03) / L
    v0 = np.zeros_like(p.x)
    v0[:, 0] = 0.2 * np.sin(0.5 * np.pi * s)
    sim = Simulation(scene([0.4, 0.1, 0.08], gravity=(0.0, 0.0, 0.0), friction=0.0), p)
    pos, _ = run(sim, 120, v0)
    tip = pos[:, p.x[:, 0] > 0.03 + L - 2 * H, 0].mean(1)
    u = tip - tip[0]
    t = np.arange(len(u)) * DT * S
    # period from the up-crossings of the mean-removed displacement
    z = u - u.mean()
    ups = [t[i] - z[i] * (t[i + 1] - t[i]) / (z[i + 1] - z[i]) for i in range(len(z) - 1) if z[i] < 0 <= z[i + 1]]
    assert len(ups) >= 2
    period = float(np.mean(np.diff(ups)))
    want = 4 * L / np.sqrt(E / rho)
    assert abs(period - want) / want < 0.10, (period, want)


def test_positive_actuation_contracts_along_the_fibre():
    # SoftZoo's muscle adds tension s a (F d)(F d)^T along the fibre d: a free bar with fibres along
    # x shortens in x under a > 0 and lengthens under a < 0 (a reversed sign passes no task test)
    p = block([0.05, 0.05, 0.04], [0.06, 0.02, 0.02])
    p.actuator[:] = 0
    p.fibre[:] = [1.0, 0.0, 0.0]
    sc = Scene.around([0, 0, 0], [0.16, 0.12, 0.1], DX, dt=DT, substeps=S, friction=0.5,
                      actuation_strength=1e4, spacing=H, gravity=(0.0, 0.0, 0.0))
    sim = Simulation(sc, p)

    def length(a):
        with torch.no_grad():
            traj = rollout(sim, lambda f, t, st: torch.tensor([a]), 20)
        x = traj.positions()[-1][:, 0].double().numpy()
        return np.ptp(x)

    rest = np.ptp(p.x[:, 0])
    assert length(0.5) < 0.97 * rest
    assert length(-0.5) > 1.01 * rest


def test_particles_leaving_the_grid_fail_the_rollout_cleanly():
    p = block([0.05, 0.05, 0.04], [0.02, 0.02, 0.02])
    sim = Simulation(scene([0.1, 0.1, 0.1]), p)
    far = torch.as_tensor(p.x + [1.0, 0.0, 0.0])
    traj = rollout(sim, None, 3, x0=far)
    assert traj.failed and "left the simulation grid" in traj.failure and len(traj.states) == 1


def test_capacity_is_reused_across_robot_sizes():
    sc = scene([0.2, 0.1, 0.1])
    small = Simulation(sc, block([0.05, 0.02, 0.03], [0.02, 0.02, 0.02]))
    big = Simulation(sc, block([0.05, 0.02, 0.03], [0.04, 0.03, 0.03]))
    assert small.solver is big.solver
    a, _ = run(small, 2)
    b, _ = run(big, 2)
    a2, _ = run(small, 2)  # rebinding the first robot reproduces its rollout exactly
    assert np.array_equal(a, a2) and b.shape[1] == big.n
