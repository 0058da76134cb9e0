"""Simulator gradients against central finite differences in float64 (run in a subprocess)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def checks() -> dict:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.run([sys.executable, "-m", "tests.sim.f64_gradcheck"], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=1500)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("name", ["position", "position_direction", "actuation", "initial_velocity_x",
                                  "controller_amplitude", "controller_phase", "material_mass", "material_mu",
                                  "material_lambda", "material_group_weight"])
def test_gradient_matches_finite_difference(checks, name):
    analytic, fd = checks[name]
    assert abs(fd) > 1e-8, f"{name}: finite difference is zero, the check would be vacuous"
    assert abs(analytic - fd) / abs(fd) < 1e-2, f"{name}: autodiff {analytic} vs FD {fd}"
