"""Do the paired tests' wins carry over to the evaluation seeds? (``embed_opt.accept: paired``)

Usage: python benchmarks/paired_test_carryover.py [--task crawling] EO.json [EO.json ...]
For every run of the given ``eo_vs_null.py`` files: the sum of the paired gains of the tests the run
kept (a test is kept when the step scale did not shrink after it, so runs with
``accept_shrink=1`` cannot be read and are refused) against the run's final c minus null on the
evaluation seeds. Prints both means, their paired difference (:func:`~diffusebot_cli.design.stats.paired`), and the
Pearson and Spearman correlations over the runs.
"""

import argparse
import json
from pathlib import Path

import numpy as np
from scipy import stats

from diffusebot_cli.design.stats import describe, paired


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("files", type=Path, nargs="+")
    parser.add_argument("--task", default="crawling")
    args = parser.parse_args()
    kept, evaluated = [], []
    for path in args.files:
        data = json.loads(path.read_text())
        if any(s.startswith("embed_opt.accept_shrink=1") for s in data["sets"]):
            raise SystemExit(f"{path}: accept_shrink=1 leaves no trace of which tests were kept")
        for run in data["tasks"][args.task]["runs"].values():
            gain, scale = run["history"]["paired_gain"], run["history"]["step_scale"]
            kept.append(sum(gain[e] for e in range(1, len(scale)) if scale[e] == scale[e - 1]))
            evaluated.append(run["vs_null"]["mean_diff"])
    x, y = np.array(kept), np.array(evaluated)
    print(f"{len(x)} runs: kept tests' gains {x.mean():+.4f} on average, evaluation - null {y.mean():+.4f}")
    print(f"evaluation - kept {describe(paired(y, x))}")
    slope, intercept = np.polyfit(x, y, 1)
    pearson, spearman = stats.pearsonr(x, y), stats.spearmanr(x, y)
    print(f"Pearson {pearson[0]:+.2f} (p {pearson[1]:.2g}), Spearman {spearman[0]:+.2f} (p {spearman[1]:.2g}); "
          f"evaluation = {slope:.2f} kept {intercept:+.4f}")


if __name__ == "__main__":
    main()
