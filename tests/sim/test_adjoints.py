"""The hand-written reverse kernels equal Taichi's autodiff (float64, run in a subprocess).

Slow: it compiles Taichi's reverse-mode kernels, which the product itself never builds. The
finite-difference checks in ``test_gradients.py`` cover the same kernels in the default run.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_hand_adjoints_match_taichi_autodiff():
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.run([sys.executable, "-m", "tests.sim.f64_adjoint_check"], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=1500)
    assert proc.returncode == 0, proc.stderr[-2000:]
    errors = json.loads(proc.stdout.strip().splitlines()[-1])
    assert set(errors) == {"state", "actuation", "material"}
    for name, err in errors.items():
        assert err < 1e-10, f"{name}: hand adjoint differs from autodiff by {err:.2e} (relative)"
