"""How many paired seeds the tables' orderings need: per task and ordering, the paired t-test's power
at the cells' own n, and the n at which it reaches 80%, both at the observed mean difference and
spread of the paired differences.

    python benchmarks/table_power.py --folder results/standard \
        -o results/standard_amd/paired_window/power.md
    python benchmarks/table_power.py --folder results/standard --table2 -o results/standard/power_table2.md

The cells are ``<folder>/cells/table_1/<row>/<task>.json`` (rows ``none``, ``eo``, ``eo_cd``), with
``--table2`` ``<folder>/cells/table_2/<row>/<task>.json`` (DiffuseBot against each baseline); then a
second table says per task whether more seeds could make DiffuseBot significantly best: not where a
baseline is ahead of it by mean, else at no fewer pairs than the largest of the five orderings needs.
``--pool "TASK:ORDERING=FILE:A-B"`` adds the differences of a ``codesign_placebo.py`` file's modes A
and B (the same recipe, embedding and code as the cells, on other seeds) for the seeds the cells do
not hold, e.g. ``"landing:EO + CD - EO=<folder>/levers/landing_base_seeds20_39.json:true-none"``. The
power is the two-sided paired t-test's at alpha 0.05 under the noncentral t with noncentrality
mean / (sd / sqrt(n)), taking the observed mean and sd as the truth: a plug-in estimate, as noisy as
the mean it starts from (its interval is the table's). An ordering whose observed mean is not above
zero needs no n to be shown (there is no gain to detect) and says so.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from scipy import stats

from diffusebot_cli.design.stats import paired

# (name, table folder, row a, row b): the ordering a - b
TABLE1 = (("EO - none", "table_1", "eo", "none"), ("EO + CD - EO", "table_1", "eo_cd", "eo"))
BASELINES = ("particle", "voxel", "implicit", "cppn", "diffaqua")
TABLE2 = tuple((f"DiffuseBot - {b}", "table_2", "diffusebot", b) for b in BASELINES)
TARGET = 0.8
N_MAX = 2000


def t_power(mean: float, sd: float, n: int, alpha: float = 0.05) -> float:
    """Power of the two-sided paired t-test on ``n`` pairs whose differences have ``mean`` and ``sd``."""
    nc = mean / (sd / np.sqrt(n))
    crit = stats.t.ppf(1 - alpha / 2, n - 1)
    # scipy's noncentral t gives nan for a tail whose probability underflows (the far tail of
    # noncentralities past about 10): that tail is 0
    tails = np.nan_to_num([stats.nct.sf(crit, n - 1, nc), stats.nct.cdf(-crit, n - 1, nc)], nan=0.0)
    return float(tails.sum())


def pairs_needed(mean: float, sd: float, target: float = TARGET) -> int | None:
    """Smallest n whose power reaches ``target`` (None past ``N_MAX`` or without a gain)."""
    if mean <= 0:
        return None
    return next((n for n in range(2, N_MAX + 1) if t_power(mean, sd, n) >= target), None)


def pooled_differences(spec: str) -> tuple[str, str, dict[int, float]]:
    """(task, ordering, {seed: difference}) of a ``--pool`` spec ``TASK:ORDERING=FILE:A-B``."""
    try:
        name, source = spec.split("=", 1)
        task, ordering = name.split(":", 1)
        path, modes = source.rsplit(":", 1)
        a, b = modes.split("-")
    except ValueError:
        raise SystemExit(f"--pool {spec!r}: expected TASK:ORDERING=FILE:A-B") from None
    if ordering not in {o for o, *_ in TABLE1}:
        raise SystemExit(f"--pool {spec!r}: the ordering is one of {', '.join(o for o, *_ in TABLE1)}")
    data = json.loads(Path(path).read_text())
    if data.get("task") != task or a not in data.get("scores", {}) or b not in data["scores"]:
        raise SystemExit(f"--pool {spec!r}: {path} holds no {task} scores of modes {a} and {b}")
    diffs = np.asarray(data["scores"][a], np.float64) - np.asarray(data["scores"][b], np.float64)
    return task, ordering, {data["seed"] + i: float(v) for i, v in enumerate(diffs)}


def power_rows(folder: Path, pools: list[str] = (), orderings=TABLE1) -> list[dict]:
    """One record per task and ordering with both rows' cells in ``folder``, with the ``pools``'
    differences of the seeds the cells do not hold (Table 1's orderings only)."""
    extra: dict[tuple[str, str], dict[int, float]] = {}
    for spec in pools:
        task, ordering, diffs = pooled_differences(spec)
        extra.setdefault((task, ordering), {}).update(diffs)
    cells = folder / "cells"
    tasks = sorted({p.stem for _, table, a, _ in orderings for p in (cells / table / a).glob("*.json")})
    rows = []
    for task in tasks:
        for name, table, a, b in orderings:
            fa, fb = cells / table / a / f"{task}.json", cells / table / b / f"{task}.json"
            if not (fa.exists() and fb.exists()):
                continue
            ca, cb = json.loads(fa.read_text()), json.loads(fb.read_text())
            d = np.asarray(ca["scores"], np.float64) - np.asarray(cb["scores"], np.float64)
            first = ca.get("parts", {}).get("seed", 0)
            held = set(range(first, first + len(d)))
            more = [v for seed, v in sorted(extra.get((task, name), {}).items()) if seed not in held]
            d = np.concatenate([d, more])
            test = paired(d, np.zeros_like(d))
            mean, sd = test["mean_diff"], float(d.std(ddof=1))
            rows.append({"task": task, "ordering": name, "n": test["n"], "mean": mean, "sd": sd, "ci95": test["ci95"],
                         "p_t": test["p_t"], "p_wilcoxon": test["p_wilcoxon"],
                         "power": t_power(mean, sd, len(d)) if mean > 0 else None,
                         "needed": pairs_needed(mean, sd)})
    return rows


def markdown(rows: list[dict]) -> str:
    out = ["| task | ordering | n | mean difference [95% t interval], p (t / Wilcoxon) | sd of the differences "
           "| power at n | pairs for 80% power |", "|---|---|---:|---|---:|---:|---:|"]
    for r in rows:
        power = "no gain" if r["power"] is None else f"{r['power']:.2f}"
        needed = "no gain" if r["mean"] <= 0 else (f"> {N_MAX}" if r["needed"] is None else str(r["needed"]))
        diff = f"{r['mean']:+.4f} [{r['ci95'][0]:+.4f}, {r['ci95'][1]:+.4f}], p {r['p_t']:.2g} / {r['p_wilcoxon']:.2g}"
        out.append(f"| {r['task']} | {r['ordering']} | {r['n']} | {diff} | {r['sd']:.4f} | {power} | {needed} |")
    return "\n".join(out) + "\n"


def best_summary(rows: list[dict]) -> str:
    """Per task of Table 2's rows: the baselines ahead of DiffuseBot by mean, else the pairs at which
    each of the five orderings alone reaches 80% power (a lower bound for all five at once)."""
    out = ["| task | baselines ahead of DiffuseBot by mean | can more seeds make DiffuseBot significantly best? |",
           "|---|---|---|"]
    for task in sorted({r["task"] for r in rows}):
        mine = [r for r in rows if r["task"] == task]
        ahead = [r["ordering"].removeprefix("DiffuseBot - ") for r in mine if r["mean"] <= 0]
        if ahead:
            answer = "no: a baseline is ahead by mean"
        else:
            needed = [r["needed"] for r in mine]
            answer = f"> {N_MAX} pairs" if None in needed else f"at no fewer than {max(needed)} pairs"
            answer = "yes, " + answer + f" (the cells hold {min(r['n'] for r in mine)})"
        out.append(f"| {task} | {', '.join(ahead) or 'none'} | {answer} |")
    return "\n".join(out) + "\n"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--folder", type=Path, required=True, help="a `diffusebot table` run folder")
    parser.add_argument("--pool", action="append", default=[], help="TASK:ORDERING=FILE:A-B, more seeds' differences")
    parser.add_argument("--table2", action="store_true", help="DiffuseBot against each baseline (Table 2's cells)")
    parser.add_argument("-o", "--output", type=Path)
    args = parser.parse_args(argv)
    if args.table2 and args.pool:
        raise SystemExit("--pool adds seeds to Table 1's orderings only")
    rows = power_rows(args.folder, args.pool, TABLE2 if args.table2 else TABLE1)
    if not rows:
        raise SystemExit(f"{args.folder}: no Table {2 if args.table2 else 1} cells with both rows of an ordering")
    text = markdown(rows) + ("\n" + best_summary(rows) if args.table2 else "")
    print(text, end="")
    if args.output:
        args.output.write_text(text)


if __name__ == "__main__":
    main()
