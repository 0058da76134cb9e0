"""Pair one arm of a placebo run with an arm of another over the same seeds (e.g. the true
gradient at two co-design settings).

Usage: python benchmarks/pair_placebo_arms.py A.json:MODE B.json:MODE

Both files are ``codesign_placebo.py`` outputs; they must share task, profile, seed, n and table
folder, so their arms start from the same x_T per seed. Prints A's arm minus B's: the paired mean
difference, its 95% t interval, the t-test's and Wilcoxon's p-values, and the settings that differ.
"""

import json
import sys
from pathlib import Path

from diffusebot_cli.design.stats import describe, paired

SAME = ("task", "profile", "seed", "n", "table_folder")
# the pairs of modes a placebo file reports, where it holds both
MODE_PAIRS = (("true", "random"), ("true", "flipped"), ("random", "flipped"), ("true", "none"),
              ("random", "none"), ("none", "null"), ("true", "null"))


def mode_pairs(scores: dict[str, list[float]]) -> dict[str, dict]:
    """``{"A - B": paired(A, B)}`` for the :data:`MODE_PAIRS` of which ``scores`` holds both modes."""
    return {f"{a} - {b}": paired(scores[a], scores[b]) for a, b in MODE_PAIRS if a in scores and b in scores}


def main() -> None:
    if len(sys.argv) != 3 or any(":" not in a for a in sys.argv[1:]):
        raise SystemExit(__doc__.split("\n\n")[1])
    (pa, ma), (pb, mb) = (a.rsplit(":", 1) for a in sys.argv[1:])
    a, b = json.loads(Path(pa).read_text()), json.loads(Path(pb).read_text())
    differ = [k for k in SAME if a.get(k) != b.get(k)]
    if differ:
        raise SystemExit(f"not the same seeds: {', '.join(f'{k} {a.get(k)!r} vs {b.get(k)!r}' for k in differ)}")
    print(f"{pa} {ma} (sets {a['sets']}) - {pb} {mb} (sets {b['sets']}):")
    print(describe(paired(a["scores"][ma], b["scores"][mb])))


if __name__ == "__main__":
    main()
