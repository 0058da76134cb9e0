"""``diffusebot table``: the paper's Tables 1, 2 and 5, measured, cached cell by cell.

A table is rows x tasks; a *cell* is the list of scores one method gets on one task. Each cell is
computed by a row function and cached as JSON in the run folder (``cells/table_1/eo_cd/<task>.json``)
the moment it finishes, so a killed run continues where it stopped. A cell is keyed by the content
its scores depend on (the row's key function, see :mod:`~diffusebot_cli.design.cache_key`): one
cached from another seed, n, recipe, prior or condition is recomputed. The output is Markdown
(mean +- std and the sample count per cell), CSV (one line per cell) and a PNG bar chart per table,
and for every pair of rows the paper orders (``TableSpec.orderings``: EO above none, ...) the
paired difference over the same seeds with its 95% t interval and the Wilcoxon signed-rank
p-value (``design/stats.py``; Wilcoxon because n = 20 task scores are far from normal), in the
Markdown, in ``<name>_paired.csv`` and as stars on the chart.
Each cell also records the wall time it took, so a table built over several resumed runs still
says what it cost.
"""

from __future__ import annotations

import csv
import io
import json
import math
import re
import textwrap
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from diffusebot_cli import console
from diffusebot_cli.artifacts import atomic_path
from diffusebot_cli.design.cache_key import Parts, cache_key, key_mismatch, key_record
from diffusebot_cli.design.stats import paired

# row function: (task) -> scores of that method on that task
RowFn = Callable[[str], Sequence[float]]
# key function: (task) -> the parts of the content those scores depend on
KeyFn = Callable[[str], Parts]


class Row(NamedTuple):
    """One method of a table: its label, row function and key function."""

    label: str
    scores: RowFn
    key: KeyFn


@dataclass(frozen=True)
class TableSpec:
    """A table's name, caption, its rows in display order, and the pairs of rows (better, worse)
    the paper orders."""

    name: str
    caption: str
    rows: tuple[Row, ...]
    tasks: tuple[str, ...]
    orderings: tuple[tuple[str, str], ...] = ()
    best_of: bool = False  # also show each cell's maximum (Table 2: best of n attempts, the paper's measure)


# a paired difference counts as significant at this Wilcoxon p-value
ALPHA = 0.05


def _slug(text: str) -> str:
    """``EO + CD`` -> ``eo_cd``: a file-name-safe form of a table or row name."""
    return re.sub(r"[^a-z0-9]+", "_", text.lower()).strip("_")


def _cell_path(folder: Path, table: str, row: str, task: str) -> Path:
    return folder / "cells" / _slug(table) / _slug(row) / f"{task}.json"


@dataclass(frozen=True)
class Cell:
    """One method's scores on one task, and the wall time computing them took (None: not recorded)."""

    scores: list[float]
    wall_s: float | None = None


def _read_cell(path: Path) -> dict | None:
    """A cached cell, or None when there is none or it is unreadable (then it is recomputed)."""
    if not path.exists():
        return None
    try:
        saved = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        console.status(f"{path}: not a readable cell; recomputing it")
        return None
    if not isinstance(saved, dict) or not isinstance(saved.get("scores"), list):
        console.status(f"{path}: not a cell record; recomputing it")
        return None
    return saved


def _same_cell_elsewhere(folder: Path, row: str, task: str, parts: Parts) -> dict | None:
    """The cell of the same row in another table computed from the same ``parts`` (Table 5's "EO" is
    Table 1's), so that a table reuses it instead of recomputing it. The row must match as well as the
    key: a co-design row's key is its embedding's, which the "EO" row shares."""
    key = cache_key(**parts)
    for path in sorted((folder / "cells").glob(f"*/{_slug(row)}/{task}.json")):
        saved = _read_cell(path)
        if saved is not None and saved.get("key") == key:
            return saved
    return None


def _cached(folder: Path, table: str, row: str, task: str, parts: Parts) -> tuple[dict | None, str | None, bool]:
    """A cell's cached record made from ``parts``: from its own place, else the same row's in another
    table (``shared``). Returns (record or None, why its own place's record does not match or None,
    shared)."""
    saved = _read_cell(_cell_path(folder, table, row, task))
    stale = key_mismatch(saved, parts) if saved is not None else None
    if saved is not None and stale is None:
        return saved, None, False
    shared = _same_cell_elsewhere(folder, row, task, parts)
    if shared is not None:
        return {**shared, "row": row}, None, True
    return None, stale, False


class CellCheck(NamedTuple):
    """What :func:`compute_table` would do with one cell: ``status`` is "cached" (its key matches),
    "shared" (the same row's cell in another table has its key), "stale" (cached from other content;
    ``detail`` says which parts differ) or "missing"."""

    table: str
    row: str
    task: str
    status: str
    detail: str = ""

    @property
    def read(self) -> bool:
        """A run reads this cell instead of computing it."""
        return self.status in ("cached", "shared")


def check_table(spec: TableSpec, folder: Path) -> list[CellCheck]:
    """Each cell's :class:`CellCheck`, computing no score and writing nothing."""
    out = []
    for row in spec.rows:
        for task in spec.tasks:
            saved, stale, shared = _cached(folder, spec.name, row.label, task, row.key(task))
            status = "shared" if shared else "cached" if saved is not None else "stale" if stale else "missing"
            out.append(CellCheck(spec.name, row.label, task, status, stale or ""))
    return out


def compute_table(spec: TableSpec, folder: Path) -> dict[tuple[str, str], Cell]:
    """Every cell of ``spec``: from the cache where its key matches (in this table's place, else the
    same row's in another table), else computed, timed and cached."""
    cells: dict[tuple[str, str], Cell] = {}
    todo = [(row, task) for row in spec.rows for task in spec.tasks]
    with console.progress(f"{spec.name}", len(todo)) as bar:
        for row, task in todo:
            path = _cell_path(folder, spec.name, row.label, task)
            parts = row.key(task)
            saved, stale, shared = _cached(folder, spec.name, row.label, task, parts)
            if shared:
                with atomic_path(path) as tmp:
                    tmp.write_text(json.dumps(saved))
            if saved is not None:
                cells[(row.label, task)] = Cell(saved["scores"], saved.get("wall_s"))
            else:
                if stale:
                    console.status(f"{path}: cached from other content ({stale}); recomputing")
                bar.update(description=f"{spec.name}: {row.label} / {task}")
                start = time.perf_counter()
                scores = [float(s) for s in row.scores(task)]
                wall_s = time.perf_counter() - start
                record = {"row": row.label, "task": task, **key_record(**parts), "scores": scores, "wall_s": wall_s}
                with atomic_path(path) as tmp:
                    tmp.write_text(json.dumps(record))
                cells[(row.label, task)] = Cell(scores, wall_s)
            bar.advance()
    return cells


def _stats(scores: Sequence[float]) -> tuple[float, float, int]:
    arr = np.asarray(scores, dtype=np.float64)
    if len(arr) == 0:
        return math.nan, math.nan, 0
    return float(arr.mean()), float(arr.std()), len(arr)


def paired_cells(spec: TableSpec, cells: dict[tuple[str, str], Cell]) -> dict[tuple[str, str, str], dict | None]:
    """For each ordering (a, b) and task: :func:`~diffusebot_cli.design.stats.paired` of a's scores
    minus b's, seed by seed; None where the two cells differ in length or hold one score (best-of
    cells), which pairs nothing."""
    out: dict[tuple[str, str, str], dict | None] = {}
    for a, b in spec.orderings:
        for task in spec.tasks:
            sa, sb = cells[(a, task)].scores, cells[(b, task)].scores
            out[(a, b, task)] = paired(sa, sb) if len(sa) == len(sb) > 1 else None
    return out


def significant(r: dict | None) -> bool:
    """The better row is ahead, at Wilcoxon p < ALPHA."""
    return r is not None and r["mean_diff"] > 0 and r["p_wilcoxon"] < ALPHA


def wall_time_line(cells: dict[tuple[str, str], Cell]) -> str:
    """What the cells cost: total wall minutes of the timed ones, and how many carry no time."""
    timed = [c.wall_s for c in cells.values() if c.wall_s is not None]
    if not timed:
        return f"Wall time of the cells: not recorded (all {len(cells)} were cached before cells were timed)."
    line = f"Wall time of the cells: {sum(timed) / 60:.1f} min over {len(timed)} of {len(cells)} cells"
    untimed = len(cells) - len(timed)
    return line + (f"; {untimed} cached without a time." if untimed else ".")


def to_markdown(spec: TableSpec, cells: dict[tuple[str, str], Cell]) -> str:
    """The table as Markdown: mean +- std (n) per cell (the value alone when n = 1), the best mean per
    task in bold, then the wall time."""
    best = {task: max(_stats(cells[(row.label, task)].scores)[0] for row in spec.rows) for task in spec.tasks}
    lines = [
        f"**{spec.name}**: {spec.caption}",
        "",
        "| method | " + " | ".join(spec.tasks) + " |",
        "|---|" + "---|" * len(spec.tasks),
    ]
    for row in spec.rows:
        parts = []
        for task in spec.tasks:
            mean, std, n = _stats(cells[(row.label, task)].scores)
            text = f"{mean:.3f} ({n})" if n == 1 else f"{mean:.3f} ± {std:.3f} ({n})"  # best-of cells hold one value
            parts.append(f"**{text}**" if mean == best[task] and len(spec.rows) > 1 else text)
        lines.append(f"| {row.label} | " + " | ".join(parts) + " |")
    if len(spec.rows) > 1:
        lines += ["", "Mean ± std (n) over the seeds; **bold**: the largest mean per task, not a test (the paired "
                  "differences are)."]
    if spec.best_of:
        peak = {key: max(cell.scores) for key, cell in cells.items()}
        top = {task: max(peak[(row.label, task)] for row in spec.rows) for task in spec.tasks}
        lines += ["", "Best of each cell's attempts (the paper's measure):", "",
                  "| method | " + " | ".join(spec.tasks) + " |", "|---|" + "---|" * len(spec.tasks)]
        for row in spec.rows:
            parts = [f"**{peak[(row.label, t)]:.3f}**" if peak[(row.label, t)] == top[t] else f"{peak[(row.label, t)]:.3f}"
                     for t in spec.tasks]
            lines.append(f"| {row.label} | " + " | ".join(parts) + " |")
    if spec.orderings:
        lines += [
            "",
            f"Paired differences over the same seeds (row - row: mean [95% t interval], Wilcoxon p; "
            f"**bold**: ahead at p < {ALPHA}):",
            "",
            "| pair | " + " | ".join(spec.tasks) + " |",
            "|---|" + "---|" * len(spec.tasks),
        ]
        pairs = paired_cells(spec, cells)
        for a, b in spec.orderings:
            parts = []
            for task in spec.tasks:
                r = pairs[(a, b, task)]
                if r is None:
                    parts.append("not paired (n = 1)")
                    continue
                text = f"{r['mean_diff']:+.4f} [{r['ci95'][0]:+.4f}, {r['ci95'][1]:+.4f}] p = {r['p_wilcoxon']:.2g}"
                parts.append(f"**{text}**" if significant(r) else text)
            lines.append(f"| {a} - {b} | " + " | ".join(parts) + " |")
    lines += ["", wall_time_line(cells)]
    return "\n".join(lines) + "\n"


def paired_csv(spec: TableSpec, cells: dict[tuple[str, str], Cell]) -> str:
    """One line per ordering and task: better, worse, task, n, mean_diff, ci_low, ci_high, p_t,
    p_wilcoxon, wins, significant (empty statistics where the cells are not paired)."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["table", "better", "worse", "task", "n", "mean_diff", "ci_low", "ci_high", "p_t", "p_wilcoxon",
                     "wins", "significant"])
    for (a, b, task), r in paired_cells(spec, cells).items():
        if r is None:
            writer.writerow([spec.name, a, b, task, "", "", "", "", "", "", "", ""])
            continue
        writer.writerow([spec.name, a, b, task, r["n"], f"{r['mean_diff']:.6g}", f"{r['ci95'][0]:.6g}",
                         f"{r['ci95'][1]:.6g}", f"{r['p_t']:.4g}", f"{r['p_wilcoxon']:.4g}", r["wins"],
                         int(significant(r))])
    return buf.getvalue()


def to_csv(spec: TableSpec, cells: dict[tuple[str, str], Cell]) -> str:
    """One line per cell: table, method, task, mean, std, n, max, wall_s (empty where not recorded)."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["table", "method", "task", "mean", "std", "n", "max", "wall_s"])
    for row in spec.rows:
        for task in spec.tasks:
            cell = cells[(row.label, task)]
            mean, std, n = _stats(cell.scores)
            best = f"{max(cell.scores):.6g}" if cell.scores else ""
            wall = "" if cell.wall_s is None else f"{cell.wall_s:.1f}"
            writer.writerow([spec.name, row.label, task, f"{mean:.6g}", f"{std:.6g}", n, best, wall])
    return buf.getvalue()


def bar_chart(spec: TableSpec, cells: dict[tuple[str, str], Cell], path: Path) -> Path:
    """Grouped bars (one group per task, one bar per method) with std error bars; a cross at each
    cell's best score when the table shows best-of-n."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pairs = paired_cells(spec, cells)
    width = max(3.0 * len(spec.tasks), 6.0)  # inches; a one-task table still has room for its caption
    fig, axes = plt.subplots(1, len(spec.tasks), figsize=(width, 3.6), squeeze=False)
    colors = plt.cm.tab10(np.arange(len(spec.rows)))
    labels = [row.label for row in spec.rows]
    for ax, task in zip(axes[0], spec.tasks):
        stats = [_stats(cells[(row.label, task)].scores) for row in spec.rows]
        ax.bar(range(len(stats)), [s[0] for s in stats], yerr=[s[1] for s in stats], color=colors, capsize=3)
        if spec.best_of:  # the paper's measure: each cell's best attempt
            ax.scatter(range(len(stats)), [max(cells[(row.label, task)].scores) for row in spec.rows], marker="x",
                       color="black", zorder=3)
        beaten: dict[str, list[str]] = {}  # over the better row, a star for each ordering it wins significantly
        for a, b in spec.orderings:
            if significant(pairs[(a, b, task)]):
                beaten.setdefault(a, []).append(b)
        for a, rows in beaten.items():
            i = labels.index(a)
            ax.annotate("\n".join(f"*>{b}" for b in rows), (i, stats[i][0] + stats[i][1]), ha="center", va="bottom",
                        fontsize=7)
        ax.set_title(task)
        ax.set_xticks([])
    handles = [plt.Rectangle((0, 0), 1, 1, color=c) for c in colors]
    names = list(labels)
    if spec.best_of:
        handles.append(plt.Line2D([], [], marker="x", color="black", linestyle=""))
        names.append("best of n")
    columns = min(len(names), max(1, int(width / 1.8)))
    legend_rows = math.ceil(len(names) / columns)
    fig.legend(handles, names, loc="lower center", ncol=columns, fontsize=8)
    title = textwrap.wrap(f"{spec.name}: {spec.caption}", width=int(width * 13))
    fig.suptitle("\n".join(title), fontsize=10)
    fig.tight_layout(rect=(0, 0.03 + 0.06 * legend_rows, 1, 1))
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return path


def write_table(spec: TableSpec, folder: Path) -> dict[str, Path]:
    """Compute (or load) every cell and write ``<name>.md``, ``<name>.csv``, ``<name>.png`` and, for a
    table with orderings, ``<name>_paired.csv`` into ``folder``."""
    cells = compute_table(spec, folder)
    slug = _slug(spec.name).replace("_", "")
    outputs = {"md": folder / f"{slug}.md", "csv": folder / f"{slug}.csv", "png": folder / f"{slug}.png"}
    texts = [("md", to_markdown(spec, cells)), ("csv", to_csv(spec, cells))]
    if spec.orderings:
        outputs["paired_csv"] = folder / f"{slug}_paired.csv"
        texts.append(("paired_csv", paired_csv(spec, cells)))
    for kind, text in texts:
        with atomic_path(outputs[kind]) as tmp:
            tmp.write_text(text)
    bar_chart(spec, cells, outputs["png"])
    return outputs
