"""The paper's tables as :class:`~diffusebot_cli.runs.table.TableSpec` rows: which cells each
table holds and which of its rows the paper orders.

Only the layout lives here; every row comes from :class:`~diffusebot_cli.runs.cells.TableRun`,
which computes the scores and keys the cells, so this module is not part of the cells' code key.
:class:`OverriddenRun` adds ``table --set`` to every recipe: it reaches a cell only through the
recipe, whose hash is in the cell's key.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from diffusebot_cli.design.baselines import METHODS as BASELINES
from diffusebot_cli.errors import RecipeError
from diffusebot_cli.prior.generate import EMBEDDINGS_DIR
from diffusebot_cli.recipes import TASKS, Recipe, load_recipe
from diffusebot_cli.runs.cells import TableRun
from diffusebot_cli.runs.table import CellCheck, Row, TableSpec

# Table 5's manually designed text (paper Sec. 3.4)
MANUAL_TEXT = "a legged animal or object that can crawl or run fast"
# its embedding, shipped: the text encoder's bits are the CPU's, so a cell keyed by an embedding
# computed here would be stale on another CPU (tests/runs/test_paper_tables.py keeps it the text's)
MANUAL_TEXT_EMBEDDING = EMBEDDINGS_DIR / "manual_text.npy"


def task_sets(sets: tuple[str, ...] | list[str], task: str) -> list[str]:
    """The ``sets`` that reach ``task``'s recipe: ``key=value`` reaches every task, ``TASK:key=value``
    only ``TASK`` (a colon after the ``=`` belongs to the value). Raises RecipeError on an unknown task."""
    reached = []
    for item in sets:
        key, eq, value = item.partition("=")
        target, colon, key = key.rpartition(":")
        target = target.replace("-", "_")
        if colon and target not in TASKS:
            raise RecipeError(f"--set {item}: '{target}' is not a task (one of {', '.join(TASKS)})")
        if not colon or target == task:
            reached.append(key + eq + value)
    return reached


@dataclass
class OverriddenRun(TableRun):
    """A table run whose recipes take ``sets`` (``key=value`` for every task, ``TASK:key=value`` for one:
    ``table --set`` and ``--precision``) before a row's own overrides (an ablation's ``codesign.t_max``).
    The overrides are in each recipe's hash, so in every cell's key: a folder's cells made without them
    are recomputed. A subclass here rather than a field of :class:`TableRun`, whose module is in the
    cells' code key, so adding it did not turn the committed cells stale."""

    sets: tuple[str, ...] = ()

    def recipe(self, task: str, overrides: tuple[str, ...] = ()) -> Recipe:
        return load_recipe(task, self.profile, [*task_sets(self.sets, task), *overrides])


def table1(run: TableRun, tasks: tuple[str, ...]) -> TableSpec:
    """Table 1: no optimisation / embedding optimisation / + diffusion as co-design."""
    return TableSpec(
        "Table 1",
        "physical utility with embedding optimisation (EO) and diffusion as co-design (CD)",
        (run.null_row("none"), run.optimised_row("EO"), run.codesign_row("EO + CD")),
        tasks,
        orderings=(("EO", "none"), ("EO + CD", "EO")),
    )


def table2(run: TableRun, tasks: tuple[str, ...]) -> TableSpec:
    """Table 2: the five baselines and DiffuseBot, one attempt per seed.

    A baseline's attempt i is one initialisation co-optimised from run seed ``seed + i``; DiffuseBot's
    is the co-design sample of seed ``seed + i`` (Table 1's "EO + CD" cell). The paper reports the
    best of 20 initialisations against the best of 20 samples: that is each cell's maximum (shown as
    "best of n"), and the per-attempt scores give its paired statistics. The two attempts of a seed
    share only the seed's index, so pairing removes no variance here; the signed-rank test is still
    one of the per-attempt difference."""
    rows = tuple(run.baseline_row(method) for method in BASELINES) + (run.codesign_row("DiffuseBot"),)
    return TableSpec("Table 2", "comparison with baselines (one attempt per seed; best of n: the paper's measure)",
                     rows, tasks, orderings=tuple(("DiffuseBot", method) for method in BASELINES), best_of=True)


def table5(run: TableRun) -> TableSpec:
    """Table 5 (crawling): manual text vs finetuning the prior vs embedding optimisation."""
    return TableSpec(
        "Table 5",
        "ablation on embedding optimisation (crawling): MT manual text, FT finetuning",
        (run.sample_row("MT", lambda task: np.load(MANUAL_TEXT_EMBEDDING)), run.finetuned_row("FT"), run.optimised_row("EO")),
        ("crawling",),
        orderings=(("EO", "MT"), ("EO", "FT")),
    )


def ablation(run: TableRun, tasks: tuple[str, ...] = ("crawling",)) -> TableSpec:
    """The co-design ablations (paper Sec. 4.4 and Fig. 6 left, on crawling): co-design inside the
    diffusion from the recipe's t_max against the same simulator steps after sampling (post-hoc), and
    co-design started at half and at twice each task's t_max (every ``codesign.delta_t``, so their
    number of simulations differs, as in the paper's sweep). Every row starts from the optimised
    embedding of Table 1's EO row; the in-diffusion row is Table 1's "EO + CD" cell."""

    def t_max_row(label: str, t_max_of: Callable[[int], int]) -> Row:
        def overrides(task: str) -> tuple[str, ...]:
            return (f"codesign.t_max={t_max_of(run.recipe(task).codesign.t_max)}",)

        return Row(label, lambda task: run.codesign_scores(task, False, overrides(task)),
                   lambda task: run.codesign_parts(task, False, overrides(task)))

    rows = (
        run.optimised_row("EO"),
        run.codesign_row("EO + CD"),
        run.codesign_row("post-hoc", post_hoc=True),
        t_max_row("half t_max", lambda t: t // 2),
        t_max_row("twice t_max", lambda t: 2 * t),
    )
    t_maxes = ", ".join(f"{task} {run.recipe(task).codesign.t_max}" for task in tasks)
    return TableSpec(
        "Ablation",
        f"co-design inside the diffusion (EO + CD, from the recipe's t_max: {t_maxes}) vs post-hoc, "
        "and from half and twice that t_max",
        rows,
        tasks,
        orderings=(("EO + CD", "EO"), ("EO + CD", "post-hoc"), ("EO + CD", "half t_max"), ("EO + CD", "twice t_max")),
    )


def select_rows(spec: TableSpec, rows: tuple[str, ...]) -> TableSpec:
    """``spec`` with only the rows named in ``rows`` (labels compared case-insensitively, so
    ``eo`` names "EO"; "EO + CD" may be given as ``eo+cd``); no ``rows``: all of them."""
    from diffusebot_cli.errors import DiffusebotError

    if not rows:
        return spec
    key = lambda label: label.lower().replace(" ", "")  # noqa: E731
    wanted = {key(r) for r in rows}
    kept = tuple(row for row in spec.rows if key(row.label) in wanted)
    if not kept:
        names = ", ".join(row.label for row in spec.rows)
        raise DiffusebotError(f"`rows`: {spec.name} has none of {', '.join(rows)} (its rows: {names})")
    labels = {row.label for row in kept}
    orderings = tuple(pair for pair in spec.orderings if set(pair) <= labels)
    return TableSpec(spec.name, spec.caption, kept, spec.tasks, orderings, spec.best_of)


def table_specs(
    run: TableRun, tables: tuple[str, ...], tasks: tuple[str, ...] = (), rows: tuple[str, ...] = ()
) -> dict[str, TableSpec]:
    """The requested tables (``1``, ``2``, ``5``, ``ablation``), each restricted to ``rows`` (method
    labels) when given, all checked before any work. ``tasks``: Tables 1 and 2 and the ablation on
    these; none given, Tables 1 and 2 on all six and the ablation on crawling, the paper's. Table 5
    is crawling's (its manual text is)."""
    from diffusebot_cli.errors import DiffusebotError

    builders = {"1": lambda: table1(run, tasks or TASKS), "2": lambda: table2(run, tasks or TASKS),
                "5": lambda: table5(run), "ablation": lambda: ablation(run, tasks or ("crawling",))}
    unknown = [t for t in tables if t not in builders]
    if unknown:
        raise DiffusebotError(f"`tables`: unknown table '{unknown[0]}' (expected 1, 2, 5 or ablation)")
    if run.n < 1:
        raise DiffusebotError(f"`n` must be at least 1, got {run.n}")
    return {name: select_rows(builders[name](), rows) for name in tables}


def run_tables(
    run: TableRun, tables: tuple[str, ...], tasks: tuple[str, ...] = (), rows: tuple[str, ...] = ()
) -> dict[str, dict[str, Path]]:
    """Compute and write the :func:`table_specs` into the run folder."""
    from diffusebot_cli.runs.table import write_table

    return {name: write_table(spec, run.folder) for name, spec in table_specs(run, tables, tasks, rows).items()}


def check_tables(
    run: TableRun, tables: tuple[str, ...], tasks: tuple[str, ...] = (), rows: tuple[str, ...] = ()
) -> list[CellCheck]:
    """What :func:`run_tables` would reuse and compute, cell by cell (:func:`~diffusebot_cli.runs.table.check_table`)."""
    from diffusebot_cli.runs.table import check_table

    return [c for spec in table_specs(run, tables, tasks, rows).values() for c in check_table(spec, run.folder)]
