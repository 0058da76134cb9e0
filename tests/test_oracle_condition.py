"""benchmarks/oracle_condition.py: Eq. 5 fitted to chosen samples, and the chamfer distance."""

import numpy as np
import torch

from diffusebot_cli.prior.schedule import Schedule
from diffusebot_cli.prior.train import denoising_loss

from .conftest import load_benchmark
from .prior.helpers import tiny_model

oracle = load_benchmark("oracle_condition")


def test_chamfer_is_zero_on_itself_symmetric_and_the_mean_nearest_distance():
    a = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    b = a + np.array([0.0, 0.0, 0.3])
    assert oracle.chamfer(a, a) == 0.0
    assert np.isclose(oracle.chamfer(a, b), 0.3) and np.isclose(oracle.chamfer(b, a), 0.3)
    # one extra far point in b: a's side stays 0, b's side averages 0 and 2
    assert np.isclose(oracle.chamfer(a, np.vstack([a, [[3.0, 0.0, 0.0]]])), 0.5 * (0.0 + 2.0 / 3.0))


def test_fit_lowers_eq5_loss_of_its_targets_against_the_null_condition():
    model = tiny_model(seed=1, cond_dim=8)
    for p in model.parameters():
        p.requires_grad_(False)
    targets = np.random.default_rng(0).normal(size=(2, 32, 3)).astype(np.float32)
    c, curve = oracle.fit(model, targets, 8, steps=150, lr=0.05, seed=0)
    assert c.shape == (8,) and len(curve) == 3 and np.linalg.norm(c) > 0
    schedule = Schedule.cosine()
    g = torch.Generator().manual_seed(5)
    m = 64
    t = torch.randint(0, schedule.T, (m,), generator=g)
    noise = torch.randn((m, 32, 3), generator=g)

    def loss(cond: np.ndarray) -> float:
        with torch.no_grad():
            return float(np.mean([denoising_loss(model, torch.from_numpy(x).expand(m, -1, -1),
                                                 torch.from_numpy(cond).expand(m, -1), t, noise, schedule)
                                  for x in targets]))

    # on held-out draws of t and noise, not only on the draws it was fitted with
    assert loss(c) < loss(np.zeros(8, np.float32)) - 1e-3
