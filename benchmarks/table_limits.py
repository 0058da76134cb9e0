"""What limits Table 1's orderings per task: the evidence beside each cell, in one Markdown table.

For each task it puts next to Table 1's paired differences (EO - none, EO + CD - EO) two probes:

- the embed-opt run's own record (its checkpoint in the table's run folder): the mean of each
  epoch's fresh samples and of the kept top-k, first epoch -> last. A top-k that rises while the
  fresh samples do not says the loop selects well but c does not carry the selection into what the
  prior samples (the condition is a weak lever);
- the prompt probe (``benchmarks/prompt_conditions.py``): the best of a few hand-written prompts
  against the null condition on seeds 0-19, and that same prompt again on seeds 20-39 (the best of
  several is chosen on the first seeds, so only the second is an unbiased test). A prompt that is
  ahead on fresh seeds says the prior has a condition that beats null which EO did not find.

    python benchmarks/table_limits.py --folder results/standard --probes results/standard/prompts \
        -o results/standard/limits.md

Probe files: ``<probes>/<task>.json`` (seeds 0-19) and ``<probes>/<task>_confirm.json`` (seeds 20-39),
as ``prompt_conditions.py -o`` writes them. A task without them gets "not measured".
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from diffusebot_cli.artifacts import atomic_path
from diffusebot_cli.design.stats import paired
from diffusebot_cli.recipes import load_recipe
from diffusebot_cli.runs.embed_opt import load_state

TASKS = ("balancing", "landing", "crawling", "hurdling", "gripping", "moving_box")


def _diff(r: dict) -> str:
    text = f"{r['mean_diff']:+.4f} [{r['ci95'][0]:+.4f}, {r['ci95'][1]:+.4f}] p = {r['p_wilcoxon']:.2g}"
    return f"**{text}**" if r["mean_diff"] > 0 and r["p_wilcoxon"] < 0.05 else text


def _cell(folder: Path, row: str, task: str) -> list[float] | None:
    path = folder / "cells" / "table_1" / row / f"{task}.json"
    return json.loads(path.read_text())["scores"] if path.exists() else None


def _curve(folder: Path, task: str, profile: str) -> str:
    path = folder / "embed-opt" / f"{task}-embedding" / "embedding.h5"
    if not path.exists():
        return "no checkpoint"
    h = load_state(path, load_recipe(task, profile), mode="embedding")[0].history
    return (f"{h['mean_score'][0]:.4f} -> {h['mean_score'][-1]:.4f}; "
            f"{h['topk_mean_score'][0]:.4f} -> {h['topk_mean_score'][-1]:.4f}")


def _probe(probes: Path, task: str) -> tuple[str, str]:
    first, confirm = probes / f"{task}.json", probes / f"{task}_confirm.json"
    if not first.exists():
        return "not measured", "not measured"
    vs_null = json.loads(first.read_text())["vs_null"]
    best = max(vs_null, key=lambda k: vs_null[k]["mean_diff"])
    chosen = f"\"{best}\" {_diff(vs_null[best])} (best of {len(vs_null)})"
    if not confirm.exists():
        return chosen, "not measured"
    again = json.loads(confirm.read_text())
    if best not in again["scores"]:
        raise ValueError(f"{confirm}: holds no scores of {best!r}, the best prompt of {first}")
    return chosen, _diff(paired(again["scores"][best], again["scores"]["null"]))


def limits_table(folder: Path, probes: Path, profile: str = "standard", tasks: tuple[str, ...] = TASKS) -> str:
    """The Markdown table: one line per task with a Table 1 cell in ``folder``."""
    lines = [
        "| task | EO - none | EO + CD - EO | EO run: fresh-sample mean, first -> last epoch; top-k mean | "
        "best prompt - null, seeds 0-19 | that prompt - null, seeds 20-39 |",
        "|---|---|---|---|---|---|",
    ]
    for task in tasks:
        none, eo, cd = (_cell(folder, row, task) for row in ("none", "eo", "eo_cd"))
        if none is None:
            continue
        eo_none = _diff(paired(eo, none)) if eo else "not measured"
        cd_eo = _diff(paired(cd, eo)) if cd and eo else "not measured"
        chosen, confirmed = _probe(probes, task)
        lines.append(f"| {task} | {eo_none} | {cd_eo} | {_curve(folder, task, profile)} | {chosen} | {confirmed} |")
    note = "Paired over the same seeds (mean [95% t interval], Wilcoxon p; **bold**: ahead at p < 0.05)."
    return "\n".join(lines) + "\n\n" + note + "\n"


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--folder", type=Path, default=Path("results/standard"), help="the table's run folder")
    parser.add_argument("--probes", type=Path, default=Path("results/standard/prompts"))
    parser.add_argument("--profile", default="standard")
    parser.add_argument("-o", "--output", type=Path)
    args = parser.parse_args()
    text = limits_table(args.folder, args.probes, args.profile)
    print(text)
    if args.output:
        with atomic_path(args.output) as tmp:
            tmp.write_text(text)


if __name__ == "__main__":
    main()
