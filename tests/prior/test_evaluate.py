"""Set metrics of the prior: the Chamfer matrix against a per-pair loop, and 1-NNA / COV / MMD on sets with known answers."""

import pytest
import torch

from diffusebot_cli.prior.evaluate import chamfer_matrix, set_metrics


def clouds(n, p, seed):
    return torch.randn(n, p, 3, generator=torch.Generator().manual_seed(seed))


def test_chamfer_matrix_equals_the_per_pair_definition():
    a, b = clouds(11, 40, 0), clouds(7, 33, 1)  # sizes not multiples of the block
    got = chamfer_matrix(a, b, chunk=4)
    for i in range(len(a)):
        for j in range(len(b)):
            d = ((a[i][:, None] - b[j][None]) ** 2).sum(-1)
            assert float(got[i, j]) == pytest.approx(float(d.min(1).values.mean() + d.min(0).values.mean()), rel=1e-5, abs=1e-6)
    assert float(chamfer_matrix(a, a).diagonal().abs().max()) < 1e-5


def test_set_metrics_known_answers():
    ref = clouds(16, 32, 2)
    same = set_metrics(ref.clone(), ref)  # every shape's nearest neighbour is its copy in the other set
    assert same.one_nna == 0.0 and same.cov == 100.0 and same.mmd == pytest.approx(0.0, abs=1e-5)
    far = set_metrics(ref + 100.0, ref)  # the sets never mix: a 1-NN classifier is always right
    assert far.one_nna == 100.0 and far.mmd > 1e3
    assert (far.n_gen, far.n_ref) == (16, 16)
