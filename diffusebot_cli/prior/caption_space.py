"""The captions' subspace of the condition space, for embedding optimisation (``embed_opt.space``).

The prior was trained on 337 distinct captions (``shapes/families.py``, encoded by ``prior/text.py``),
each a 384-d vector of norm sqrt(384). A c off their span is a condition the prior never saw: on
crawling, random full-space directions of an optimiser step's size lower the score, random
directions in the span do not. ``embed_opt.space: captions`` optimises c = c_start + sum_k w_k b_k
over the leading principal directions b_k of the caption vectors (uncentred, so the captions'
shared direction is one of them), each scaled to the captions' RMS coordinate along it: w_k = +-1
moves c by a typical caption's extent along b_k. Measured on crawling it did not make Eq. 5 beat
the null condition (docs/RESULTS.md, "A policy gradient for Eq. 5, and Eq. 5 in the captions'
subspace"), so ``full`` stays the default.

The basis is a shipped file, because the design loops must not need the text encoder;
``tests/prior/test_caption_space.py`` checks it against the families and the encoder of today.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

BASIS_FILE = Path(__file__).parent / "embeddings" / "caption_basis.npy"
MAX_RANK = 64
# the training corpus the shipped prior saw (recipes/prior.yaml, train.corpus)
PER_FAMILY, CORPUS_SEED = 400, 0


def training_captions(per_family: int = PER_FAMILY, seed: int = CORPUS_SEED) -> list[str]:
    """The distinct captions of the corpus's training split, sorted (no shapes are built)."""
    from diffusebot_cli.shapes.corpus import FAMILIES, _seed, corpus_indices

    captions = {
        FAMILIES[family](np.random.default_rng(_seed(family, i, seed)))[1]
        for family in FAMILIES
        for i in corpus_indices(per_family, "train")
    }
    return sorted(captions)


def fit_basis(vectors: np.ndarray, rank: int = MAX_RANK) -> np.ndarray:
    """(rank, D) float32: the leading right singular vectors of the uncentred ``vectors``, each
    scaled by the RMS of the vectors' coordinates along it, signed so its largest entry is positive."""
    v = np.asarray(vectors, np.float64)
    _, s, vt = np.linalg.svd(v, full_matrices=False)
    vt = vt[:rank] * np.where(np.abs(vt[:rank]).max(1) == vt[:rank].max(1), 1.0, -1.0)[:, None]
    return (vt * (s[:rank] / np.sqrt(len(v)))[:, None]).astype(np.float32)


def load_basis(rank: int) -> np.ndarray:
    """The first ``rank`` rows of the shipped basis, (rank, D) float32."""
    basis = np.load(BASIS_FILE)
    if not 1 <= rank <= len(basis):
        raise ValueError(f"embed_opt.rank must lie in [1, {len(basis)}], got {rank}")
    return basis[:rank]


def write_basis(path: Path = BASIS_FILE) -> Path:
    """Fit the basis to today's training captions and write it (``python -m diffusebot_cli.prior.caption_space``)."""
    from diffusebot_cli.prior.text import embed_prompts

    np.save(path, fit_basis(embed_prompts(training_captions())))
    return path


if __name__ == "__main__":
    print(write_basis())
