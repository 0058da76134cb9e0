"""A table of ``codesign_placebo.py`` arms across tasks: each row's mean per task, and the paired
differences of the rows named by ``--pair``, seed by seed (Table 1's rows drawn on one machine).

Usage: python benchmarks/placebo_table.py --arm TASK:ROW=FILE:MODE [--arm ...] --pair "A - B" [--pair ...] [-o out.md]
       python benchmarks/placebo_table.py @ARGS_FILE [-o out.md]   (the arguments, one a line)

An arm is one mode of one placebo file (``none``, ``null``, ``true``, ...), named ROW for TASK. The
arms of a task must share what ``pair_placebo_arms.py`` checks (task, profile, seed, n, table
folder: the same x_T per seed), so their differences pair. A ``diffusebot table`` cell file
(``<folder>/cells/<table>/<row>/<task>.json``) is an arm too, with MODE ``cell``: it pairs on its
task, seed and n (x_T of sample i comes from seed + i whatever the recipe). Rows and tasks appear
in the order of their first ``--arm``; a task without one of a pair's rows says so. Differences: mean [95% t interval], the t-test's and
Wilcoxon's p, and the seeds where A is ahead; bold where both p < 0.05.
"""

import argparse
import json
from pathlib import Path

import numpy as np
from pair_placebo_arms import SAME

from diffusebot_cli.design.stats import paired


# what a table cell shares with the arms it pairs with (it records no profile or placebo settings)
CELL_SAME = ("task", "seed", "n")


def _cell_arm(cell: dict, spec: str) -> dict:
    """A table cell record as a placebo file of one mode, ``cell``."""
    if not isinstance(cell.get("scores"), list) or "parts" not in cell:
        raise SystemExit(f"--arm {spec!r}: not a `diffusebot table` cell (no scores list and key parts)")
    return {"task": cell["task"], "seed": cell["parts"]["seed"], "n": cell["parts"]["n"], "scores": {"cell": cell["scores"]}}


def load_arms(specs: list[str]) -> dict[str, dict[str, list[float]]]:
    """``{task: {row: scores}}`` from ``TASK:ROW=FILE:MODE`` specs, checked to pair within a task."""
    arms: dict[str, dict[str, list[float]]] = {}
    origin: dict[str, dict] = {}
    for spec in specs:
        try:
            name, source = spec.split("=", 1)
            task, row = name.split(":", 1)
            path, mode = source.rsplit(":", 1)
        except ValueError:
            raise SystemExit(f"--arm {spec!r}: expected TASK:ROW=FILE:MODE") from None
        data = json.loads(Path(path).read_text())
        if mode == "cell":
            data = _cell_arm(data, spec)
        elif not isinstance(data.get("scores"), dict):
            raise SystemExit(f"--arm {spec!r}: {path} is a table cell: its mode is 'cell'")
        if mode not in data["scores"]:
            raise SystemExit(f"--arm {spec!r}: {path} has no mode {mode!r} (it has {', '.join(data['scores'])})")
        first = origin.setdefault(task, data)
        checked = CELL_SAME if "cell" in data["scores"] or "cell" in first["scores"] else SAME
        differ = [k for k in checked if data.get(k) != first.get(k)]
        if data.get("task") != task or differ:
            raise SystemExit(f"--arm {spec!r}: not {task}'s seeds ({', '.join(differ) or 'task'} differ)")
        arms.setdefault(task, {})[row] = data["scores"][mode]
    return arms


def markdown(arms: dict[str, dict[str, list[float]]], pairs: list[tuple[str, str]]) -> str:
    tasks = list(arms)
    rows = list(dict.fromkeys(row for task in tasks for row in arms[task]))
    out = ["| row | " + " | ".join(tasks) + " |", "|---|" + "---|" * len(tasks)]
    for row in rows:
        cells = [f"{np.mean(arms[t][row]):.4f} ± {np.std(arms[t][row], ddof=1):.4f} ({len(arms[t][row])})"
                 if row in arms[t] else "not measured" for t in tasks]
        out.append(f"| {row} | " + " | ".join(cells) + " |")
    out += ["", "| pair | " + " | ".join(tasks) + " |", "|---|" + "---|" * len(tasks)]
    for a, b in pairs:
        cells = []
        for t in tasks:
            if a not in arms[t] or b not in arms[t]:
                cells.append("not measured")
                continue
            r = paired(arms[t][a], arms[t][b])
            text = (f"{r['mean_diff']:+.4f} [{r['ci95'][0]:+.4f}, {r['ci95'][1]:+.4f}] p {r['p_t']:.2g} / "
                    f"{r['p_wilcoxon']:.2g}, {r['wins']} of {r['n']}")
            cells.append(f"**{text}**" if max(r["p_t"], r["p_wilcoxon"]) < 0.05 else text)
        out.append(f"| {a} - {b} | " + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0], fromfile_prefix_chars="@")
    parser.add_argument("--arm", action="append", default=[], required=True, help="TASK:ROW=FILE:MODE")
    parser.add_argument("--pair", action="append", default=[], help='"A - B": two rows')
    parser.add_argument("-o", "--output", type=Path)
    args = parser.parse_args(argv)
    pairs = []
    for p in args.pair:
        if " - " not in p:
            raise SystemExit(f"--pair {p!r}: expected 'A - B'")
        pairs.append(tuple(s.strip() for s in p.split(" - ", 1)))
    text = markdown(load_arms(args.arm), pairs)
    print(text, end="")
    if args.output:
        args.output.write_text(text)


if __name__ == "__main__":
    main()
