"""Content keys of the cached results: table cells, embed-opt checkpoints and co-design results.

A cached entry is reused only if it was computed from what would compute it now, not merely found at
the same path. Its *parts* name that content: ``recipe`` (hash of the resolved recipe), ``seed``,
``n``, ``weights`` (hash of the prior's weights file), ``condition`` (hash of the condition
vector) and ``code`` (hash of the source that turns them into scores: a simulator fix changes every
score), whichever the entry depends on. An entry stores its key beside its parts, so a mismatch can
be named (``seed 0 -> 7``).
"""

from __future__ import annotations

import functools
import hashlib
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from diffusebot_cli.artifacts import sha256_file
from diffusebot_cli.prior.weights import weights_file
from diffusebot_cli.recipes import Recipe, recipe_to_dict

Parts = Mapping[str, str | int]


def _sha256_json(value: Any) -> str:
    text = json.dumps(value, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def recipe_hash(recipe: Recipe) -> str:
    """SHA-256 of the resolved recipe's config dict as canonical JSON."""
    return _sha256_json(recipe_to_dict(recipe))


def condition_hash(cond: np.ndarray | None) -> str:
    """SHA-256 of a condition vector's float32 bytes; ``"null"`` for no condition."""
    if cond is None:
        return "null"
    return hashlib.sha256(np.ascontiguousarray(cond, np.float32).tobytes()).hexdigest()


def weights_hash(weights: str | Path | None) -> str:
    """SHA-256 of the weights file ``load_prior(weights)`` loads (None or empty: the shipped prior)."""
    return sha256_file(weights_file(weights))


# the packages whose source decides a score: sampling, robotizing (and the particle lattice), simulation, the design loops
_SCORING_SOURCE = ("prior", "robotize", "sim", "design", "runs", "shapes", "recipes.py", "lattice.py")
# modules there that only present or test scores already made (tables' layout and statistics,
# pictures): editing them must not throw away hours of cached cells
_PRESENTATION = (
    "runs/table.py", "runs/paper_tables.py", "runs/picture.py", "runs/sheet.py", "design/stats.py", "sim/render.py",
)


def scoring_files(root: Path) -> list[Path]:
    """The source files :func:`code_hash` reads under the package folder ``root``, in order."""
    files = []
    for name in _SCORING_SOURCE:
        files += [root / name] if name.endswith(".py") else sorted((root / name).rglob("*.py"))
    return [f for f in files if f.relative_to(root).as_posix() not in _PRESENTATION]


@functools.cache
def code_hash() -> str:
    """SHA-256 of the Python source of the scoring packages (file paths and bytes, sorted), less the
    modules that only present scores."""
    root = Path(__file__).resolve().parents[1]
    digest = hashlib.sha256()
    for f in scoring_files(root):
        digest.update(f.relative_to(root).as_posix().encode() + b"\0" + f.read_bytes())
    return digest.hexdigest()


def cache_key(**parts: str | int) -> str:
    """The key of an entry computed from ``parts``: SHA-256 of their canonical JSON."""
    return _sha256_json(parts)


def key_record(**parts: str | int) -> dict[str, Any]:
    """What an entry stores to be checked later: ``{"key": ..., "parts": {...}}``."""
    return {"key": cache_key(**parts), "parts": dict(parts)}


def _short(value: str | int | None) -> str:
    return "none" if value is None else str(value)[:12]


def key_mismatch(saved: Mapping[str, Any], parts: Parts) -> str | None:
    """None if ``saved`` (a mapping holding a :func:`key_record`) was computed from ``parts``, else
    the difference in words, e.g. ``seed 0 -> 7, n 1 -> 3``."""
    if "key" not in saved:
        return "no content key (cached by an older diffusebot)"
    if saved["key"] == cache_key(**parts):
        return None
    old = saved.get("parts") or {}
    names = sorted(set(old) | set(parts))
    diffs = [f"{name} {_short(old.get(name))} -> {_short(parts.get(name))}" for name in names if old.get(name) != parts.get(name)]
    return ", ".join(diffs) or "another key"
