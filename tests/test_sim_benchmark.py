"""benchmarks/sim.py: ``--arch`` reaches the rows and their tables, and is refused where it cannot run."""

import json
import subprocess
import sys

import pytest

from diffusebot_cli.sim.runtime import _cuda_available

from .conftest import REPO, load_benchmark

sim_benchmark = load_benchmark("sim", "sim_benchmark")


def _task_row(**extra) -> dict:
    return dict(kind="task", task="crawling", profile="quick", particles=3160, grid=[45, 18, 17], substeps=1700,
                fwd_cpu_s=1.0, bwd_cpu_s=3.0, bwd_cpu_over_fwd_cpu=3.0, fwd_s=1.0, fwdbwd_s=4.0, bwd_over_fwd=3.0,
                peak_rss_fwd_mb=700.0, peak_rss_fwdbwd_mb=750.0, **extra)


def test_table_names_the_arch_of_rows_measured_off_the_cpu(tmp_path):
    path = tmp_path / "rows.jsonl"
    rows = [_task_row(arch="cuda"), _task_row(), _task_row(arch="cpu")]
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))
    lines = [ln for ln in sim_benchmark.table(path).splitlines() if ln.startswith("| crawling")]
    assert [ln.split(" | ")[1] for ln in lines] == ["quick (cuda)", "quick", "quick"]


@pytest.mark.skipif(_cuda_available(), reason="this machine has CUDA: --arch cuda would run")
def test_arch_cuda_is_refused_in_one_line_on_a_machine_without_cuda():
    proc = subprocess.run([sys.executable, str(REPO / "benchmarks" / "sim.py"), "--arch", "cuda", "--only", "peer"],
                          capture_output=True, text=True, timeout=120, cwd=REPO)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == ["sim.py: sim.arch cuda: no CUDA device on this machine; use cpu or auto"]
    assert proc.stdout == ""
