"""The scores behind the paper's tables: :class:`TableRun` computes every kind of cell (seeded
samples from a condition, co-design samples, baseline attempts) and the content key of each.

This module is scoring source (``design/cache_key.py`` hashes it into every key); the tables'
layout in :mod:`~diffusebot_cli.runs.paper_tables` is not, so a new table or row does not throw
away cached cells. That holds because the rows are built here: a row's score function and its key
come from the same arguments, so whatever a table chooses (condition, prior, recipe overrides,
post-hoc, baseline method) is in the key.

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
from diffusebot_cli.design.baselines import attempt_factory
from diffusebot_cli.design.baselines.run import check_method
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
from diffusebot_cli.runs.table import Row


@dataclass
class TableRun:
    """Shared settings and the run folder of one ``diffusebot table`` invocation."""

    folder: Path
    profile: str = "quick"
    n: int = 20
    seed: int = 0
    workers: int = 0
    ray_address: str | None = None

    def recipe(self, task: str, overrides: tuple[str, ...] = ()) -> Recipe:
        """``task``'s recipe at this run's profile, with ``key=value`` ``overrides`` (an ablation's)."""
        return load_recipe(task, self.profile, list(overrides))

    def key_parts(
        self, task: str, cond: np.ndarray | None, weights: Path | None = None, overrides: tuple[str, ...] = ()
    ) -> dict[str, str | int]:
        """The key parts of ``n`` seeded samples of ``task`` from ``cond`` (a cell or a co-design result)."""
        recipe = self.recipe(task, overrides)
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

    def codesign_parts(self, task: str, post_hoc: bool = False, overrides: tuple[str, ...] = ()) -> dict[str, str | int]:
        """The key parts of ``n`` co-design samples from the optimised embedding: its provenance as the
        condition, the (overridden) recipe, and ``post_hoc`` when set."""
        parts = {**self.key_parts(task, None, overrides=overrides), "condition": self.embed_opt_key(task)}
        return {**parts, "post_hoc": 1} if post_hoc else parts

    def codesign_scores(self, task: str, post_hoc: bool = False, overrides: tuple[str, ...] = ()) -> list[float]:
        """Scores of ``n`` co-design samples from the optimised embedding, kept in
        ``codesign/<task>.json`` beside the best design: Table 1's "EO + CD" row and Table 2's
        "DiffuseBot" row read the same samples, so co-design runs once per task. An ablation's
        variant (``post_hoc``, recipe ``overrides`` such as ``codesign.t_max=400``) has its own file."""
        variant = "".join(f"_{o.replace('codesign.', '').replace('=', '')}" for o in overrides)
        cache = self.folder / "codesign" / f"{task}{'_post_hoc' if post_hoc else ''}{variant}.json"
        parts = self.codesign_parts(task, post_hoc, overrides)
        if cache.exists():
            saved = json.loads(cache.read_text())
            stale = key_mismatch(saved, parts)
            if stale is None:
                return saved["scores"]
            console.status(f"{cache}: made from other content ({stale}); running co-design afresh")
        cond = self.optimised(task)
        _, outcomes = codesign_for_task(
            self.recipe(task, overrides), cache.with_suffix(".h5"), cond=cond, n=self.n, seed=self.seed,
            post_hoc=post_hoc, workers=self.workers, ray_address=self.ray_address,
        )
        scores = [float(o.score) for o in outcomes]
        with atomic_path(cache) as tmp:
            tmp.write_text(json.dumps({**key_record(**parts), "scores": scores}))
        return scores

    def baseline_scores(self, task: str, method: str) -> list[float]:
        """Scores of ``n`` attempts of the baseline ``method``: attempt i is one initialisation
        co-optimised from run seed ``seed + i`` (fanned out over the workers)."""
        results = evaluate_all(
            attempt_factory(method, self.recipe(task)),
            [self.seed + i for i in range(self.n)],
            workers=self.workers,
            ray_address=self.ray_address,
            description=f"{task}: {method} baseline attempts",
        )
        return [r.score for r in results]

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

    def null_row(self, label: str) -> Row:
        """Samples from the null condition (Table 1's "no optimisation")."""
        return self.sample_row(label, lambda task: np.zeros(load_prior(None)[0].config.cond_dim, np.float32))

    def prompt_row(self, label: str, text: str) -> Row:
        """Samples from the embedding of the prompt ``text`` (Table 5's manual text)."""
        return self.sample_row(label, lambda task: embed_prompts([text])[0])

    def optimised_row(self, label: str) -> Row:
        """Samples from the embed-opt run's final c, keyed by the run's provenance (Table 1's "EO")."""
        return self.sample_row(label, self.optimised, key=self.optimised_parts)

    def finetuned_row(self, label: str) -> Row:
        """Samples from the null condition under the prior finetuned by embed-opt's ``finetune`` mode
        (Table 5's "FT"), keyed by that run's provenance."""

        def weights(task: str) -> Path:
            return self.embedding(task, mode="finetune").with_name("finetuned.safetensors")

        def null(task: str) -> np.ndarray:
            return np.zeros(load_prior(weights(task))[0].config.cond_dim, np.float32)

        return self.sample_row(label, null, weights,
                               key=lambda task: {**self.key_parts(task, None), "weights": self.embed_opt_key(task, "finetune")})

    def codesign_row(self, label: str, post_hoc: bool = False, overrides: tuple[str, ...] = ()) -> Row:
        """A row of the co-design samples' scores, keyed like their cache."""
        return Row(
            label,
            lambda task: self.codesign_scores(task, post_hoc, overrides),
            lambda task: self.codesign_parts(task, post_hoc, overrides),
        )

    def baseline_row(self, method: str) -> Row:
        """A row of ``n`` attempts of the baseline ``method`` (its label), keyed by the recipe, seed, n,
        code and method (a baseline uses neither the prior nor a condition)."""
        check_method(method)
        return Row(
            method,
            lambda task: self.baseline_scores(task, method),
            lambda task: {**self.key_parts(task, None), "baseline": method},
        )
