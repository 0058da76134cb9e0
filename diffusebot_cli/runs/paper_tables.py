"""The paper's Tables 1, 2 and 5 as :class:`~diffusebot_cli.runs.table.TableSpec` rows.

Every row draws the same seeds (``seed + i`` for sample i, one sample per seed), so a sample of the
"embedding optimisation" row and of the "+ co-design" row start from the same x_T, as the paper's
sample-level comparison requires. Intermediate products (optimised embeddings, the finetuned
prior, co-design runs) live in the table's run folder and are reused by every row that needs them,
each only while its content key (:mod:`~diffusebot_cli.design.cache_key`) matches this run's.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from diffusebot_cli import console
from diffusebot_cli.artifacts import atomic_path
from diffusebot_cli.design.cache_key import code_hash, condition_hash, key_mismatch, key_record, recipe_hash, weights_hash
from diffusebot_cli.design.objective import evaluator_factory
from diffusebot_cli.prior.device import torch_threads
from diffusebot_cli.prior.sampler import sample
from diffusebot_cli.prior.text import embed_prompts
from diffusebot_cli.prior.weights import load_prior
from diffusebot_cli.recipes import Recipe, load_recipe
from diffusebot_cli.runs.codesign import codesign_for_task
from diffusebot_cli.runs.embed_opt import checkpoint_mismatch, checkpoint_parts, embed_opt_for_task, load_state
from diffusebot_cli.runs.evaluate import evaluate_all, idle_worker_threads
from diffusebot_cli.runs.table import Row, TableSpec

# Table 5's manually designed text (paper Sec. 3.4)
MANUAL_TEXT = "a legged animal or object that can crawl or run fast"
BASELINES = ("particle", "voxel", "implicit", "cppn", "diffaqua")


@dataclass
class TableRun:
    """Shared settings and the run folder of one ``diffusebot table`` invocation."""

    folder: Path
    profile: str = "quick"
    n: int = 20
    seed: int = 0
    workers: int = 0
    ray_address: str | None = None

    def recipe(self, task: str) -> Recipe:
        return load_recipe(task, self.profile)

    def key_parts(self, task: str, cond: np.ndarray | None, weights: Path | None = None) -> dict[str, str | int]:
        """The key parts of ``n`` seeded samples of ``task`` from ``cond`` (a cell or a co-design result)."""
        recipe = self.recipe(task)
        return {
            "recipe": recipe_hash(recipe),
            "seed": self.seed,
            "n": self.n,
            "weights": weights_hash(weights or recipe.prior.weights or None),
            "condition": condition_hash(cond),
            "code": code_hash(),
        }

    def embed_opt_key(self, task: str, mode: str = "embedding") -> str:
        """What an embed-opt run's result is made from (recipe, seed, prior, starting condition, code
        and mode), known before the run: the key part a cell derived from its c or weights takes
        instead of their hash, so cells committed under ``results/`` resume the table on a fresh
        clone without running embed-opt again."""
        recipe = self.recipe(task)
        parts = checkpoint_parts(recipe, seed=self.seed, weights_sha256=weights_hash(recipe.prior.weights or None),
                                 prompt_embedding=None)
        digest = hashlib.sha256(json.dumps({**parts, "mode": mode}, sort_keys=True).encode()).hexdigest()
        return f"{digest} (embed-opt {mode})"

    def optimised_parts(self, task: str) -> dict[str, str | int]:
        """The key parts of samples from the optimised embedding (Table 1's EO and EO + CD rows)."""
        return {**self.key_parts(task, None), "condition": self.embed_opt_key(task)}

    def embedding(self, task: str, mode: str = "embedding") -> Path:
        """The run folder's embed-opt checkpoint for ``task``, run (or resumed) to completion; one
        made from another recipe, seed or prior is run afresh, never resumed."""
        out = self.folder / "embed-opt" / f"{task}-{mode}" / "embedding.h5"
        recipe = self.recipe(task)
        parts = checkpoint_parts(
            recipe, seed=self.seed, weights_sha256=weights_hash(recipe.prior.weights or None), prompt_embedding=None
        )
        resume = out.exists()
        if resume:
            stale = checkpoint_mismatch(out, parts)
            if stale:
                console.status(f"{out}: made from other content ({stale}); running embed-opt afresh")
                resume = False
            elif load_state(out, recipe, mode=mode)[0].epochs_done >= recipe.embed_opt.epochs:
                return out
        embed_opt_for_task(
            recipe, out, mode=mode, seed=self.seed, resume=resume, force=not resume, workers=self.workers,
            ray_address=self.ray_address,
        )
        return out

    def sample_scores(self, task: str, cond: np.ndarray | None, weights: Path | None = None) -> list[float]:
        """Scores of ``n`` seeded samples from ``cond`` under the prescribed controller."""
        recipe = self.recipe(task)
        model, _ = load_prior(weights or recipe.prior.weights or None)
        c = None if cond is None else torch.from_numpy(np.asarray(cond, np.float32))
        with torch_threads(idle_worker_threads(self.workers, self.ray_address)):
            points = [
                sample(
                    model,
                    c,
                    n=1,
                    steps=recipe.prior.steps,
                    method=recipe.prior.sampler,
                    guidance=recipe.prior.guidance_scale,
                    generator=torch.Generator().manual_seed(self.seed + i),
                    precision=recipe.prior.precision,
                )
                .x0[0]
                .numpy()
                for i in range(self.n)
            ]
        results = evaluate_all(
            evaluator_factory(recipe),
            points,
            workers=self.workers,
            ray_address=self.ray_address,
            description=f"{task}: scoring samples",
        )
        return [r.score for r in results]

    def optimised(self, task: str) -> np.ndarray:
        from diffusebot_cli.artifacts import read_artifact

        return read_artifact(self.embedding(task), "embedding").data["embedding"]

    def codesign_scores(self, task: str) -> list[float]:
        """Scores of ``n`` co-design samples from the optimised embedding, kept in
        ``codesign/<task>.json`` beside the best design: Table 1's "EO + CD" row and Table 2's
        "DiffuseBot" row read the same samples, so co-design runs once per task."""
        cache = self.folder / "codesign" / f"{task}.json"
        parts = self.optimised_parts(task)
        if cache.exists():
            saved = json.loads(cache.read_text())
            stale = key_mismatch(saved, parts)
            if stale is None:
                return saved["scores"]
            console.status(f"{cache}: made from other content ({stale}); running co-design afresh")
        cond = self.optimised(task)
        _, outcomes = codesign_for_task(
            self.recipe(task), cache.with_suffix(".h5"), cond=cond, n=self.n, seed=self.seed,
            workers=self.workers, ray_address=self.ray_address,
        )
        scores = [float(o.score) for o in outcomes]
        with atomic_path(cache) as tmp:
            tmp.write_text(json.dumps({**key_record(**parts), "scores": scores}))
        return scores

    def sample_row(
        self,
        label: str,
        cond: Callable[[str], np.ndarray],
        weights: Callable[[str], Path | None] = lambda task: None,
        key: Callable[[str], dict[str, str | int]] | None = None,
    ) -> Row:
        """A row of seeded samples from ``cond(task)`` under the prior ``weights(task)`` (None: the
        recipe's), keyed by ``key(task)`` (default: the hashes of the condition and the weights)."""
        return Row(
            label,
            lambda task: self.sample_scores(task, cond(task), weights(task)),
            key or (lambda task: self.key_parts(task, cond(task), weights(task))),
        )

    def codesign_row(self, label: str) -> Row:
        """A row of the co-design samples' scores, keyed like their cache."""
        return Row(label, self.codesign_scores, self.optimised_parts)


def table1(run: TableRun, tasks: tuple[str, ...]) -> TableSpec:
    """Table 1: no optimisation / embedding optimisation / + diffusion as co-design."""
    model_dim = load_prior(None)[0].config.cond_dim
    return TableSpec(
        "Table 1",
        "physical utility with embedding optimisation (EO) and diffusion as co-design (CD)",
        (
            run.sample_row("none", lambda task: np.zeros(model_dim, np.float32)),
            run.sample_row("EO", run.optimised, key=run.optimised_parts),
            run.codesign_row("EO + CD"),
        ),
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
    from diffusebot_cli.design.baselines import attempt_factory

    def baseline_row(method: str) -> Row:
        def fn(task: str) -> list[float]:
            results = evaluate_all(
                attempt_factory(method, run.recipe(task)),
                [run.seed + i for i in range(run.n)],
                workers=run.workers,
                ray_address=run.ray_address,
                description=f"{task}: {method} baseline attempts",
            )
            return [r.score for r in results]

        # keyed like every cell, although a baseline uses neither the prior nor a condition
        return Row(method, fn, lambda task: run.key_parts(task, None))

    rows = tuple(baseline_row(method) for method in BASELINES)
    rows += (run.codesign_row("DiffuseBot"),)
    return TableSpec("Table 2", "comparison with baselines (one attempt per seed; best of n: the paper's measure)",
                     rows, tasks, orderings=tuple(("DiffuseBot", method) for method in BASELINES), best_of=True)


def table5(run: TableRun) -> TableSpec:
    """Table 5 (crawling): manual text vs finetuning the prior vs embedding optimisation."""

    def finetuned(task: str) -> Path:
        return run.embedding(task, mode="finetune").with_name("finetuned.safetensors")

    def null(task: str) -> np.ndarray:
        return np.zeros(load_prior(finetuned(task))[0].config.cond_dim, np.float32)

    return TableSpec(
        "Table 5",
        "ablation on embedding optimisation (crawling): MT manual text, FT finetuning",
        (
            run.sample_row("MT", lambda task: embed_prompts([MANUAL_TEXT])[0]),
            run.sample_row("FT", null, finetuned,
                           key=lambda task: {**run.key_parts(task, None), "weights": run.embed_opt_key(task, "finetune")}),
            run.sample_row("EO", run.optimised, key=run.optimised_parts),
        ),
        ("crawling",),
        orderings=(("EO", "MT"), ("EO", "FT")),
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


def run_tables(
    run: TableRun, tables: tuple[str, ...], tasks: tuple[str, ...], rows: tuple[str, ...] = ()
) -> dict[str, dict[str, Path]]:
    """Compute and write the requested tables (``1``, ``2``, ``5``) into the run folder, each
    restricted to ``rows`` (method labels) when given."""
    from diffusebot_cli.errors import DiffusebotError
    from diffusebot_cli.runs.table import write_table

    builders = {"1": lambda: table1(run, tasks), "2": lambda: table2(run, tasks), "5": lambda: table5(run)}
    unknown = [t for t in tables if t not in builders]
    if unknown:
        raise DiffusebotError(f"`tables`: unknown table '{unknown[0]}' (expected 1, 2 or 5)")
    if run.n < 1:
        raise DiffusebotError(f"`n` must be at least 1, got {run.n}")
    specs = {name: select_rows(builders[name](), rows) for name in tables}  # all checked before any work
    return {name: write_table(spec, run.folder) for name, spec in specs.items()}
