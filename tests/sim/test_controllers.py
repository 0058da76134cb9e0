"""Controllers: the appendix prescriptions, round trips through JSON and arrays, bad files."""

import json
import math

import numpy as np
import pytest
import torch

from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.recipes import load_recipe
from diffusebot_cli.sim.controllers import (
    MLPController,
    SequenceController,
    SineController,
    from_arrays,
    load_controller,
    prescribed_controller,
)


def test_crawling_prescription_is_four_30hz_sines():
    c = prescribed_controller(load_recipe("crawling").setup, 4, 100)
    assert isinstance(c, SineController)
    a0 = c(0, 0.0).detach().numpy()
    assert np.allclose(a0, 0.3 * np.sin([0.5 * math.pi, 1.5 * math.pi, 0.0, math.pi]))
    t = 1 / 120  # a quarter period later every phase advanced by pi/2
    assert np.allclose(c(0, t).detach().numpy(), 0.3 * np.sin(np.array([0.5, 1.5, 0.0, 1.0]) * math.pi + math.pi / 2))


def test_hurdling_and_gripping_ramps_follow_the_appendix():
    h = prescribed_controller(load_recipe("hurdling").setup, 2, 100)
    assert np.allclose(h(0, 0).detach(), [0, 0]) and np.allclose(h(15, 0).detach(), [0.5, 0.15])
    assert np.allclose(h(30, 0).detach(), [0, 0]) and np.allclose(h(99, 0).detach(), [0, 0])
    g = prescribed_controller(load_recipe("gripping").setup, 2, 100)
    assert np.allclose(g(25, 0).detach(), [0.0, 0.5])  # (outer, inner): inner closes first
    assert np.allclose(g(50, 0).detach(), [1.0, 0.0]) and np.allclose(g(75, 0).detach(), [0.5, 0.0])
    assert prescribed_controller(load_recipe("landing").setup, 0, 100) is None


@pytest.mark.parametrize("make", [
    lambda: SineController(np.full(3, 30.0), np.array([0.1, 0.2, 0.3]), np.array([0.0, 1.0, 2.0])),
    lambda: SequenceController(np.random.default_rng(0).uniform(-1, 1, (10, 2))),
    lambda: MLPController(3, hidden=8, seed=3),
])
def test_json_and_array_round_trips_reproduce_the_output(make, tmp_path):
    c = make()
    state = torch.from_numpy(np.random.default_rng(1).normal(size=(40, 24)))
    actuator, body = np.arange(40) % c.n_act, np.zeros(40, np.int32)
    c.bind(actuator, body)
    path = tmp_path / "ctrl.json"
    path.write_text(json.dumps(c.document()))
    for d in (load_controller(path), from_arrays(c.kind, c.config(), c.arrays())):
        d.bind(actuator, body)
        for f, t in [(0, 0.0), (3, 0.0137)]:
            assert torch.allclose(c(f, t, state).double(), d(f, t, state).double(), atol=1e-6)


def test_mlp_output_depends_on_the_state_and_is_bounded():
    c = MLPController(2, seed=0)
    c.bind(np.array([0, 0, 1, 1]), np.zeros(4, np.int32))
    s = torch.zeros(4, 24, dtype=torch.float64)
    s2 = s.clone()
    s2[:, 3] = 0.5  # the robot moves along x
    a, b = c(0, 0.0, s), c(0, 0.0, s2)
    assert not torch.allclose(a, b) and b.abs().max() < 1


def test_bad_controller_files_raise_one_line_errors(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(DiffusebotError, match="bad.json"):
        load_controller(bad)
    bad.write_text('{"kind": "spline", "params": {}}')
    with pytest.raises(DiffusebotError, match="unknown controller kind"):
        load_controller(bad)
    with pytest.raises(DiffusebotError, match="no such controller file"):
        load_controller(tmp_path / "missing.json")
