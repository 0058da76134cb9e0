"""The null condition's seeded scores per task (Table 1's "none" row), from whatever code is
imported: point PYTHONPATH at a worktree of another commit to score its robotizing and simulation.

Usage: [PYTHONPATH=WORKTREE] python benchmarks/null_scores.py OUT.json crawling,landing
Seeds 0-19 at the quick profile, evaluated in-process (TableRun.sample_scores).
"""

import json
import sys
import tempfile
from pathlib import Path

import numpy as np
import torch

from diffusebot_cli.prior.weights import load_prior
from diffusebot_cli.runs.cells import TableRun


def main() -> None:
    torch.set_num_threads(1)
    dim = load_prior(None)[0].config.cond_dim
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        run = TableRun(Path(tmp), profile="quick", n=20, seed=0, workers=0)
        for task in sys.argv[2].split(","):
            out[task] = run.sample_scores(task, np.zeros(dim, np.float32))
            print(task, np.mean(out[task]), flush=True)
    Path(sys.argv[1]).write_text(json.dumps(out))


if __name__ == "__main__":
    main()
