"""Where the prior runs: ``--device`` for train-prior and generate, refused clearly without CUDA."""

import pytest
import torch

from diffusebot_cli.errors import DiffusebotError
from diffusebot_cli.prior.device import resolve_device, torch_threads

from ..conftest import REPO, assert_one_line_error

no_cuda = pytest.mark.skipif(torch.cuda.is_available(), reason="the refusals are for machines without CUDA")


def test_resolve_device_names():
    assert resolve_device("cpu") == torch.device("cpu")
    assert resolve_device(" CPU ") == torch.device("cpu")
    assert resolve_device("auto") == torch.device("cuda" if torch.cuda.is_available() else "cpu")
    for bad in ("tpu", "cuda1", "cuda:x", "gpu"):
        with pytest.raises(DiffusebotError, match="^device must be auto, cpu, cuda or cuda:N"):
            resolve_device(bad)


@no_cuda
def test_cuda_is_refused_in_one_line_without_a_gpu():
    for name in ("cuda", "cuda:0"):
        with pytest.raises(DiffusebotError, match=rf"^device {name}: .*use device cpu"):
            resolve_device(name)


@no_cuda
def test_train_prior_device_cuda_refused_before_anything_is_written(run_cli, tmp_path):
    out = tmp_path / "run"
    proc = run_cli("train-prior", "--recipe", REPO / "recipes" / "prior.yaml", "--profile", "quick", "--device", "cuda",
                   "-o", out)
    assert_one_line_error(proc, "--device cuda")
    assert not out.exists()
    proc = run_cli("train-prior", "--recipe", REPO / "recipes" / "prior.yaml", "--profile", "quick", "--set",
                   "device=tpu", "-o", out)
    assert_one_line_error(proc, "--device must be")
    assert not out.exists()


@no_cuda
def test_generate_device_cuda_refused(run_cli, tmp_path):
    proc = run_cli("generate", "--prompt", "a ball", "--n", "1", "--steps", "2", "--device", "cuda", "-o", tmp_path / "s.h5")
    assert_one_line_error(proc, "--device cuda")
    assert not (tmp_path / "s.h5").exists()


def test_generate_on_cpu_by_name_is_the_default(run_cli, tmp_path):
    from diffusebot_cli.prior.generate import generate_samples

    a = generate_samples("a ball", n=1, steps=3, n_points=32, seed=3)
    b = generate_samples("a ball", n=1, steps=3, n_points=32, seed=3, device="auto" if not torch.cuda.is_available() else "cpu")
    assert (a.points == b.points).all()


def test_torch_threads_sets_the_count_inside_and_restores_it_after():
    before = torch.get_num_threads()
    other = 1 if before > 1 else 2
    with torch_threads(other):
        assert torch.get_num_threads() == other
    assert torch.get_num_threads() == before
    with pytest.raises(RuntimeError), torch_threads(other):
        raise RuntimeError("inside")
    assert torch.get_num_threads() == before
    with torch_threads(None):
        assert torch.get_num_threads() == before
