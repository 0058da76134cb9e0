"""The captioned shape corpus: deterministic per (family, index), with a held-out split."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .families import FAMILIES
from .primitives import union_surface

HELD_OUT_EVERY = 10  # every 10th index of every family is held out for evaluation
# Longest side of the normalised frame: shapes fill [-1, 1] on their longest axis.  Measured: with
# the longest side 1 (coordinate std ~0.25 against unit noise) x0_hat barely improved between
# steps 250 and 1000 of training; doubling the signal scale (4x the SNR at every t) is the
# input scaling that Chen (2023) recommends for low-dimensional data.
EXTENT = 2.0


@dataclass(frozen=True)
class Shape:
    family: str
    index: int
    caption: str
    points: np.ndarray  # (P, 3) float32, normalised


def normalise(points: np.ndarray) -> np.ndarray:
    """Centre the bounding box at the origin and scale its longest side to ``EXTENT`` (y stays up)."""
    lo, hi = points.min(0), points.max(0)
    return ((points - (lo + hi) / 2) * (EXTENT / float(np.max(hi - lo)))).astype(np.float32)


def _seed(family: str, index: int, seed: int) -> int:
    digest = hashlib.sha256(f"{family}:{index}:{seed}".encode()).digest()
    return int.from_bytes(digest[:8], "little")


def make_shape(family: str, index: int, n_points: int = 1024, seed: int = 0) -> Shape:
    """Shape ``index`` of ``family``; the same arguments always give the same shape."""
    if family not in FAMILIES:
        raise KeyError(f"unknown shape family {family!r}; known: {', '.join(FAMILIES)}")
    rng = np.random.default_rng(_seed(family, index, seed))
    prims, caption = FAMILIES[family](rng)
    pts = union_surface(prims, n_points, rng)
    return Shape(family, index, caption, normalise(pts))


def is_held_out(index: int) -> bool:
    return index % HELD_OUT_EVERY == HELD_OUT_EVERY - 1


def corpus_indices(n_per_family: int, split: str) -> list[int]:
    if split not in ("train", "test", "all"):
        raise ValueError(f"split must be train, test or all, got {split!r}")
    idx = range(n_per_family)
    if split == "all":
        return list(idx)
    return [i for i in idx if is_held_out(i) == (split == "test")]


def build_corpus(n_per_family: int, n_points: int = 1024, split: str = "train", seed: int = 0,
                 families: list[str] | None = None, progress=None) -> dict[str, np.ndarray]:
    """Arrays ``points (S, P, 3) float32``, ``family (S,) int32`` (index into ``names``),
    ``names``, ``captions``, ``index``."""
    names = list(families or FAMILIES)
    pts, fam, caps, index = [], [], [], []
    for fi, name in enumerate(names):
        for i in corpus_indices(n_per_family, split):
            s = make_shape(name, i, n_points, seed)
            pts.append(s.points)
            fam.append(fi)
            caps.append(s.caption)
            index.append(i)
            if progress is not None:
                progress()
    return {
        "points": np.stack(pts).astype(np.float32),
        "family": np.asarray(fam, dtype=np.int32),
        "names": np.asarray(names),
        "captions": np.asarray(caps),
        "index": np.asarray(index, dtype=np.int32),
    }


def load_or_build(path: Path, n_per_family: int, n_points: int, split: str, seed: int = 0,
                  progress=None) -> dict[str, np.ndarray]:
    """``build_corpus`` cached as an ``.npz`` keyed by its arguments."""
    path = Path(path)
    # keyed by the code that draws the shapes too: a family edited in place must not reuse old points
    code = hashlib.sha256(b"".join((Path(__file__).parent / f).read_bytes()
                                   for f in ("families.py", "primitives.py", "corpus.py"))).hexdigest()[:16]
    key = f"{n_per_family}-{n_points}-{split}-{seed}-{len(FAMILIES)}-{EXTENT}-{code}"
    if path.exists():
        with np.load(path, allow_pickle=False) as z:
            if str(z["key"]) == key:
                return {k: z[k] for k in z.files if k != "key"}
    data = build_corpus(n_per_family, n_points, split, seed, progress=progress)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.npz")
    np.savez_compressed(tmp, key=np.asarray(key), **data)
    tmp.replace(path)
    return data
