"""The shipped caption basis of ``embed_opt.space: captions``: today's captions, orthogonal rows."""

import numpy as np
import pytest

from diffusebot_cli.prior.caption_space import BASIS_FILE, fit_basis, load_basis, training_captions
from diffusebot_cli.prior.text import embed_prompts


def test_the_shipped_basis_is_fitted_to_todays_captions():
    # a family or caption edited since the file was written fails here: rewrite it with
    # `python -m diffusebot_cli.prior.caption_space`
    captions = training_captions()
    assert len(captions) == 337
    np.testing.assert_allclose(np.load(BASIS_FILE), fit_basis(embed_prompts(captions)), atol=2e-4)


def test_the_rows_are_orthogonal_and_scaled_to_the_captions_spread():
    vectors = np.random.default_rng(0).normal(size=(50, 12)) + 2.0
    basis = fit_basis(vectors, rank=5).astype(np.float64)
    norms = np.linalg.norm(basis, axis=1)
    unit = basis / norms[:, None]
    np.testing.assert_allclose(unit @ unit.T, np.eye(5), atol=1e-6)
    # each row's length is the RMS of the vectors' coordinates along it; the first is the shared mean
    np.testing.assert_allclose(norms, np.sqrt(np.mean((vectors @ unit.T) ** 2, axis=0)), rtol=1e-5)
    assert abs(unit[0] @ vectors.mean(0)) / np.linalg.norm(vectors.mean(0)) > 0.99
    assert np.all(np.abs(unit).max(1) == unit.max(1))  # signed so the largest entry is positive


def test_a_rank_outside_the_file_is_refused():
    with pytest.raises(ValueError, match="embed_opt.rank must lie in"):
        load_basis(65)
