"""What limits Table 1's orderings and Table 2's ranking per task: the evidence beside each cell.

For each task it puts next to Table 1's paired differences (EO - none, EO + CD - EO) two probes:

- the embed-opt run's own record (its checkpoint in the table's run folder): the mean of each
  epoch's fresh samples and of the kept top-k, first epoch -> last. A top-k that rises while the
  fresh samples do not says the loop selects well but c does not carry the selection into what the
  prior samples (the condition is a weak lever);
- the prompt probe (``benchmarks/prompt_conditions.py``): the best of a few hand-written prompts
  against the null condition on seeds 0-19, and that same prompt again on seeds 20-39 (the best of
  several is chosen on the first seeds, so only the second is an unbiased test). A prompt that is
  ahead on fresh seeds says the prior has a condition that beats null which EO did not find.

    python benchmarks/table_limits.py --folder results/record_31d2abe6bd36_xeon --probes results/record_31d2abe6bd36_xeon/prompts \
        -o results/record_31d2abe6bd36_xeon/limits.md

Probe files: ``<probes>/<task>.json`` (seeds 0-19) and ``<probes>/<task>_confirm.json`` (seeds 20-39),
as ``prompt_conditions.py -o`` writes them. A task without them gets "not measured".

Beside EO + CD - EO, two tests of the co-design step: the ablation's "twice t_max" against EO + CD
(does more budget help?) and the placebo (``benchmarks/codesign_placebo.py --table-folder
<folder>``, read from ``<folder>/placebo/<task>.json``): the true gradient (the EO + CD cell
itself) against a random direction of its norm (does the simulator's direction help?). A placebo
file whose true arm is not the cell's scores is refused.

With ``--window PLACEBO.json ...`` it writes the co-design step at other settings than the recipe's
(a placebo run with ``--set`` and ``--table-folder``): per file, its true arm (co-design at those
settings from the table's EO embedding, read from the folder's keyed co-design cache, so a file
from other content is refused) against the EO cell, against the EO + CD cell (the recipe's
settings), and against its own random arm.

    python benchmarks/table_limits.py --window results/record_31d2abe6bd36_xeon/placebo/hurdling_t200_fill.json \
        -o results/record_31d2abe6bd36_xeon/limits_window.md

With ``--table2`` it writes Table 2's limits instead. Per task, the baseline with the largest mean
and against it:

- DiffuseBot (EO + CD);
- that baseline's own initial designs (``benchmarks/baseline_start.py``, read from
  ``<folder>/baseline_start/<task>.json``): what its optimisation adds, and the prior's own samples
  (Table 1's none row) against them. Does the baseline win by where it starts or by its steps?
- the prompt probe's best prompt (the best condition found for the prior);
- the co-design ablation's "twice t_max" (twice the recipe's t_max: about twice the simulations).
  Does more budget close the gap?

and beside them what DiffuseBot's loops add over the prior (EO + CD - none) and what the doubled
budget adds (twice t_max - t_max).

    python benchmarks/table_limits.py --table2 --folder results/record_31d2abe6bd36_xeon --probes results/record_31d2abe6bd36_xeon/prompts \
        -o results/record_31d2abe6bd36_xeon/limits_table2.md
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from diffusebot_cli.artifacts import atomic_path
from diffusebot_cli.design.baselines import METHODS as BASELINES
from diffusebot_cli.design.cache_key import weights_hash
from diffusebot_cli.design.stats import paired
from diffusebot_cli.recipes import load_recipe
from diffusebot_cli.runs.embed_opt import checkpoint_mismatch, checkpoint_parts, load_state

TASKS = ("balancing", "landing", "crawling", "hurdling", "gripping", "moving_box")


def paired_text(r: dict) -> str:
    text = f"{r['mean_diff']:+.4f} [{r['ci95'][0]:+.4f}, {r['ci95'][1]:+.4f}] p = {r['p_wilcoxon']:.2g}"
    return f"**{text}**" if r["mean_diff"] > 0 and r["p_wilcoxon"] < 0.05 else text


def _cell(folder: Path, row: str, task: str, table: str = "table_1") -> list[float] | None:
    path = folder / "cells" / table / row / f"{task}.json"
    return json.loads(path.read_text())["scores"] if path.exists() else None


def _diff_or_missing(a: list[float] | None, b: list[float] | None) -> str:
    return paired_text(paired(a, b)) if a is not None and b is not None else "not measured"


def _curve(folder: Path, task: str, profile: str) -> str:
    path = folder / "embed-opt" / f"{task}-embedding" / "embedding.h5"
    if not path.exists():
        return "no checkpoint"
    recipe = load_recipe(task, profile)
    parts = checkpoint_parts(recipe, seed=0, weights_sha256=weights_hash(recipe.prior.weights or None),
                             prompt_embedding=None)
    stale = checkpoint_mismatch(path, parts)
    if stale:
        return f"checkpoint of other content ({stale})"
    h = load_state(path, recipe, mode="embedding")[0].history
    return (f"{h['mean_score'][0]:.4f} -> {h['mean_score'][-1]:.4f}; "
            f"{h['topk_mean_score'][0]:.4f} -> {h['topk_mean_score'][-1]:.4f}")


def _chosen_prompt(vs_null: dict) -> str:
    """The probe's best prompt: the largest mean difference to null on the first seeds."""
    return max(vs_null, key=lambda k: vs_null[k]["mean_diff"])


def _probe(probes: Path, task: str) -> tuple[str, str]:
    first, confirm = probes / f"{task}.json", probes / f"{task}_confirm.json"
    if not first.exists():
        return "not measured", "not measured"
    vs_null = json.loads(first.read_text())["vs_null"]
    best = _chosen_prompt(vs_null)
    chosen = f"\"{best}\" {paired_text(vs_null[best])} (best of {len(vs_null)})"
    if not confirm.exists():
        return chosen, "not measured"
    again = json.loads(confirm.read_text())
    if best not in again["scores"]:
        raise ValueError(f"{confirm}: holds no scores of {best!r}, the best prompt of {first}")
    return chosen, paired_text(paired(again["scores"][best], again["scores"]["null"]))


def _placebo(folder: Path, task: str, cd: list[float] | None) -> str:
    """The placebo's true - random, refused unless its true arm is the EO + CD cell's scores."""
    path = folder / "placebo" / f"{task}.json"
    if not path.exists() or cd is None:
        return "not measured"
    placebo = json.loads(path.read_text())
    if placebo.get("sets") or placebo["scores"].get("true") != cd:
        raise ValueError(f"{path}: its true arm is not the EO + CD cell of {task} (another recipe or older cell)")
    return paired_text(paired(placebo["scores"]["true"], placebo["scores"]["random"]))


def limits_table(folder: Path, probes: Path, profile: str = "standard", tasks: tuple[str, ...] = TASKS) -> str:
    """The Markdown table: one line per task with a Table 1 cell in ``folder``."""
    lines = [
        "| task | EO - none | EO + CD - EO | twice t_max - EO + CD | placebo: true - random | "
        "EO run: fresh-sample mean, first -> last epoch; top-k mean | "
        "best prompt - null, seeds 0-19 | that prompt - null, seeds 20-39 |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for task in tasks:
        none, eo, cd = (_cell(folder, row, task) for row in ("none", "eo", "eo_cd"))
        if none is None:
            continue
        eo_none = paired_text(paired(eo, none)) if eo else "not measured"
        cd_eo = paired_text(paired(cd, eo)) if cd and eo else "not measured"
        wide = _diff_or_missing(_cell(folder, "twice_t_max", task, "ablation"), cd)
        chosen, confirmed = _probe(probes, task)
        lines.append(f"| {task} | {eo_none} | {cd_eo} | {wide} | {_placebo(folder, task, cd)} | "
                     f"{_curve(folder, task, profile)} | {chosen} | {confirmed} |")
    note = "Paired over the same seeds (mean [95% t interval], Wilcoxon p; **bold**: ahead at p < 0.05)."
    return "\n".join(lines) + "\n\n" + note + "\n"


def _keyed(path: Path, parts: dict, refusal: str) -> list[float]:
    """The scores of a cached file, refused (``refusal`` and why) unless its content key is ``parts``'."""
    from diffusebot_cli.design.cache_key import key_mismatch

    saved = json.loads(path.read_text()) if path.exists() else {}
    stale = key_mismatch(saved, parts) if saved else f"no file {path}"
    if stale:
        raise ValueError(f"{refusal} ({stale})")
    return saved["scores"]


def window_table(folder: Path, placebos: list[Path]) -> str:
    """The Markdown table of co-design at other settings (one line per placebo file) against Table 1's
    EO and EO + CD cells; the placebo's true arm must be the folder's co-design cache at its settings,
    and every cell is read under its content key."""
    from diffusebot_cli.runs.cells import TableRun

    lines = [
        "| task | settings | EO + CD at them - EO | - EO + CD at the recipe's | - a random direction of the same norm |",
        "|---|---|---|---|---|",
    ]
    for path in placebos:
        placebo = json.loads(path.read_text())
        task, sets = placebo["task"], tuple(placebo["sets"])
        table = TableRun(folder, profile=placebo["profile"], n=placebo["n"], seed=placebo["seed"])
        variant = "".join(f"_{o.replace('codesign.', '').replace('=', '')}" for o in sets)  # TableRun.codesign_scores' file
        true = _keyed(folder / "codesign" / f"{task}{variant}.json", table.codesign_parts(task, overrides=sets),
                      f"{task} at {', '.join(sets)}: the true arm is not the current co-design cache")
        if true != placebo["scores"]["true"]:
            raise ValueError(f"{task} at {', '.join(sets)}: the true arm is not the current co-design cache (scores)")
        cells = folder / "cells" / "table_1"
        eo = _keyed(cells / "eo" / f"{task}.json", table.optimised_parts(task), f"{task}: the EO cell is not the current cache")
        eo_cd = _keyed(cells / "eo_cd" / f"{task}.json", table.codesign_parts(task),
                       f"{task}: the EO + CD cell is not the current cache")
        lines.append(f"| {task} | {', '.join(s.replace('codesign.', '') for s in sets)} | "
                     f"{_diff_or_missing(true, eo)} | {_diff_or_missing(true, eo_cd)} | "
                     f"{_diff_or_missing(true, placebo['scores'].get('random'))} |")
    note = "Paired over the same seeds (mean [95% t interval], Wilcoxon p; **bold**: ahead at p < 0.05)."
    return "\n".join(lines) + "\n\n" + note + "\n"


def _best_prompt_scores(probes: Path, task: str) -> list[float] | None:
    path = probes / f"{task}.json"
    if not path.exists():
        return None
    probe = json.loads(path.read_text())
    return probe["scores"][_chosen_prompt(probe["vs_null"])]


def _starts(folder: Path, task: str, method: str) -> list[float] | None:
    """``method``'s start scores on ``task`` (``benchmarks/baseline_start.py``), checked against the
    key parts of the Table 2 cell they pair with; None where not measured."""
    path = folder / "baseline_start" / f"{task}.json"
    if not path.exists():
        return None
    starts = json.loads(path.read_text())
    cell = json.loads((folder / "cells" / "table_2" / method / f"{task}.json").read_text())
    if starts["parts"] != {k: v for k, v in cell["parts"].items() if k != "baseline"}:
        raise ValueError(f"{path}: measured on other content than its Table 2 cell ({method}, {task})")
    return starts["scores"].get(method)


def table2_limits(folder: Path, probes: Path, tasks: tuple[str, ...] = TASKS) -> str:
    """The Markdown table of Table 2's limits: one line per task with every baseline cell in ``folder``."""
    lines = [
        "| task | best baseline (mean) | DiffuseBot - it | its optimisation: final - start | "
        "prior's samples (none) - its start | prior's best prompt - it | twice t_max - it | DiffuseBot - none | "
        "twice t_max - t_max |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for task in tasks:
        cells = {b: _cell(folder, b, task, "table_2") for b in BASELINES}
        if any(v is None for v in cells.values()):
            continue
        best = max(cells, key=lambda b: float(np.mean(cells[b])))
        ours = _cell(folder, "diffusebot", task, "table_2")
        none = _cell(folder, "none", task)
        start = _starts(folder, task, best)
        wide = _cell(folder, "twice_t_max", task, "ablation")
        narrow = ours  # the ablation's in-diffusion row is Table 1's EO + CD cell, as is DiffuseBot's
        lines.append(
            f"| {task} | {best} ({np.mean(cells[best]):.4f}) | {_diff_or_missing(ours, cells[best])} | "
            f"{_diff_or_missing(cells[best], start)} | {_diff_or_missing(none, start)} | "
            f"{_diff_or_missing(_best_prompt_scores(probes, task), cells[best])} | "
            f"{_diff_or_missing(wide, cells[best])} | {_diff_or_missing(ours, none)} | {_diff_or_missing(wide, narrow)} |")
    note = ("Paired over the same seeds (mean [95% t interval], Wilcoxon p; **bold**: ahead at p < 0.05). "
            "\"it\" is the task's best baseline by mean; the best of five is chosen on these seeds, "
            "so the gap to it is, if anything, overstated. Its start is the score of each attempt's initial design "
            "(`benchmarks/baseline_start.py`), so final - start pairs each attempt with itself; the other "
            "columns pair by seed index only. The best prompt is the prompt probe's best of five "
            "on seeds 0-19 (chosen on them: its gap, if anything, understated).")
    return "\n".join(lines) + "\n\n" + note + "\n"


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--folder", type=Path, default=Path("results/standard"), help="the table's run folder")
    parser.add_argument("--probes", type=Path, default=Path("results/record_31d2abe6bd36_xeon/prompts"))
    parser.add_argument("--profile", default="standard")
    parser.add_argument("--table2", action="store_true", help="Table 2's limits instead of Table 1's")
    parser.add_argument("--window", type=Path, nargs="+", help="placebo files run with --set: co-design at other settings")
    parser.add_argument("-o", "--output", type=Path)
    args = parser.parse_args()
    if args.window:
        text = window_table(args.folder, args.window)
    elif args.table2:
        text = table2_limits(args.folder, args.probes)
    else:
        text = limits_table(args.folder, args.probes, args.profile)
    print(text)
    if args.output:
        with atomic_path(args.output) as tmp:
            tmp.write_text(text)


if __name__ == "__main__":
    main()
