"""Finite-difference check of the simulator's gradients in float64, run as its own process.

Taichi picks its float type once per process, so the float64 checks live in this script and
``test_gradients.py`` runs it with ``python -m tests.sim.f64_gradcheck`` and reads one JSON line.
Scene: a small elastic block with two actuator groups, random fibre directions and its left
face glued, resting on the ground (friction on), 3 frames x 17 substeps. Loss: a random linear
functional of the final positions plus the x-coordinate of the centre of mass, so every particle
and every direction matters. The material checks perturb every particle's mass, mu, lambda or
actuator-group weight along a random direction.
"""

from __future__ import annotations

import json

import numpy as np
import torch

from diffusebot_cli.lattice import particle_lattice
from diffusebot_cli.sim.controllers import SineController
from diffusebot_cli.sim.mpm import Simulation
from diffusebot_cli.sim.rollout import rollout
from diffusebot_cli.sim.runtime import init_taichi
from diffusebot_cli.sim.scene import Particles, Scene

FRAMES = 3
EPS = 1e-6


def check_block(rng: np.random.Generator) -> tuple[np.ndarray, float, Scene, dict]:
    """The checks' scene: lattice positions, spacing, the scene and the block's particle options
    (two actuator groups split along x; ``rng`` draws the fibres)."""
    dx = 0.01
    h = dx / 2
    x = particle_lattice([0.0, 0.0, 0.0], [0.03, 0.03, 0.03], h) + [0.05, 0.5 * h, 0.03]
    scene = Scene.around([0, 0, 0], [0.12, 0.06, 0.09], dx, dt=2e-4, substeps=17, friction=0.5,
                         actuation_strength=1.5e4, spacing=h)
    act = (x[:, 0] > x[:, 0].mean()).astype(np.int32)
    # oblique fibres and a glued left face (as a gripper's base) exercise every adjoint branch
    fibre = rng.normal(size=x.shape)
    fibre /= np.linalg.norm(fibre, axis=1, keepdims=True)
    glued = x[:, 0] < x[:, 0].min() + 0.5 * h
    return x, h, scene, dict(actuator=act, fibre=fibre, glued=glued)


def main() -> None:
    init_taichi("cpu", "f64")
    rng = np.random.default_rng(0)
    x, h, scene, block = check_block(rng)
    act = block["actuator"]
    sim = Simulation(scene, Particles.solid(x, h, 3e4, 0.3, 1e3, **block))
    w = torch.tensor(rng.normal(size=x.shape))

    def loss(x0, v0, ctrl):
        traj = rollout(sim, ctrl, FRAMES, x0=x0, v0=v0)
        end = traj.positions()[-1]
        return (end * w).sum() * 0.1 + end[:, 0].mean() * 10

    x0 = torch.tensor(x, requires_grad=True)
    v0 = torch.zeros((len(x), 3), dtype=torch.float64, requires_grad=True)
    table = torch.tensor(rng.uniform(-1, 1, size=(FRAMES, 2)), requires_grad=True)
    seq = lambda f, t, s: table[f]  # noqa: E731
    loss(x0, v0, seq).backward()
    sine = SineController(np.full(2, 30.0), np.full(2, 0.6), np.array([0.5, 2.0]))
    loss(x0.detach(), v0.detach(), sine).backward()

    out = {}
    with torch.no_grad():
        def central(fn):
            return float((fn(EPS) - fn(-EPS)) / (2 * EPS))

        i = 7
        e = torch.zeros_like(x0)
        e[i, 1] = 1
        out["position"] = [float(x0.grad[i, 1]), central(lambda s: loss(x0 + s * e, v0, seq))]
        d = torch.tensor(rng.normal(size=x.shape))
        out["position_direction"] = [float((x0.grad * d).sum()), central(lambda s: loss(x0 + s * d, v0, seq))]
        e = torch.zeros_like(table)
        e[1, 0] = 1
        out["actuation"] = [float(table.grad[1, 0]), central(lambda s: loss(x0, v0, lambda f, t, st: (table + s * e)[f]))]
        out["initial_velocity_x"] = [float(v0.grad[:, 0].sum()),
                                     central(lambda s: loss(x0, v0 + s * torch.tensor([1.0, 0, 0]), seq))]

        def with_amp(s):
            c = SineController(np.full(2, 30.0), np.array([0.6 + s, 0.6]), np.array([0.5, 2.0]))
            return loss(x0, v0, c)

        def with_phase(s):
            c = SineController(np.full(2, 30.0), np.full(2, 0.6), np.array([0.5, 2.0 + s]))
            return loss(x0, v0, c)

        out["controller_amplitude"] = [float(sine.amplitude.grad[0, 0]), central(with_amp)]
        out["controller_phase"] = [float(sine.phase.grad[0, 1]), central(with_phase)]
        # per-particle material (mass, mu, lambda, actuator-group weights), the design baselines'
        # gradient: a fresh simulation of the same block with perturbed, non-one-hot material
        msim = Simulation(scene, Particles.solid(x, h, 3e4, 0.3, 1e3, **block))
        p = msim.particles
        groups = np.column_stack([act == 0, act == 1]).astype(np.float64) * 0.5 + 0.25
        base = np.column_stack([p.mass, p.mu, p.lam, groups]) * rng.uniform(0.8, 1.2, size=(len(x), 5))
        mat = torch.tensor(base)

        def mat_loss(m):
            end = rollout(msim, seq, FRAMES, material=m).positions()[-1]
            return (end * w).sum() * 0.1 + end[:, 0].mean() * 10

        with torch.enable_grad():
            m_var = mat.clone().requires_grad_(True)
            mat_loss(m_var).backward()
        for col, name in ((0, "material_mass"), (1, "material_mu"), (2, "material_lambda"), (3, "material_group_weight")):
            d = torch.zeros_like(mat)
            d[:, col] = torch.tensor(rng.normal(size=len(x))) * mat[:, col].abs().mean()
            out[name] = [float((m_var.grad * d).sum()), central(lambda s, d=d: mat_loss(mat + s * d))]
    print(json.dumps(out))


if __name__ == "__main__":
    main()
