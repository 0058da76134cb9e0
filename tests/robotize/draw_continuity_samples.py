"""Draw the samples the noise-continuity tests robotize (``tests/data/continuity_samples_<task>.npz``).

Usage: python -m tests.robotize.draw_continuity_samples [--tasks crawling,hurdling] [--seeds 8]

Seed ``s`` is ``sample(..., generator=torch.Generator().manual_seed(s))`` of the task's shipped
embedding at the quick recipe's prior settings, on one thread. The tests read them from the file
because a sample's bits are the CPU's (an emulated bf16 draws other samples than AMX does, and at
~50 s a sample it cost the suite 15 minutes); the file records the weights, the condition and the
prior settings it was drawn with, and the tests refuse it once any of them changes.
"""

from __future__ import annotations

import argparse
import json
import platform
from pathlib import Path

import numpy as np
import torch

from diffusebot_cli.design.cache_key import condition_hash, weights_hash
from diffusebot_cli.info import cpu_bf16
from diffusebot_cli.prior.generate import task_embedding_path
from diffusebot_cli.prior.sampler import sample
from diffusebot_cli.prior.weights import load_prior
from diffusebot_cli.recipes import load_recipe

DATA = Path(__file__).resolve().parents[1] / "data"


def samples_path(task: str) -> Path:
    return DATA / f"continuity_samples_{task}.npz"


def prior_settings(task: str) -> dict:
    """The quick recipe's prior section, which (with the weights) decides the samples."""
    p = load_recipe(task, "quick").prior
    return dict(steps=p.steps, sampler=p.sampler, guidance=p.guidance_scale, precision=p.precision)


def provenance(task: str) -> dict[str, str]:
    """What the samples are drawn from: the shipped weights, the task's shipped embedding and the
    quick recipe's prior settings (the seed of sample ``s`` is ``s``)."""
    return dict(weights_sha256=weights_hash(None), condition_sha256=condition_hash(np.load(task_embedding_path(task))),
                prior_settings=json.dumps(prior_settings(task), sort_keys=True))


def draw(task: str, seeds: int) -> Path:
    torch.set_num_threads(1)
    model, _ = load_prior()
    settings = prior_settings(task)
    cond = torch.from_numpy(np.load(task_embedding_path(task)))
    xs = [sample(model, cond, n=1, steps=settings["steps"], method=settings["sampler"], guidance=settings["guidance"],
                 precision=settings["precision"], generator=torch.Generator().manual_seed(seed)).x0[0].numpy()
          for seed in range(seeds)]
    path = samples_path(task)
    tmp = path.with_suffix(".tmp.npz")
    np.savez_compressed(tmp, samples=np.stack(xs).astype(np.float32), **provenance(task),
                        drawn_on=f"{platform.machine()}, cpu bfloat16 {cpu_bf16()}, torch {torch.__version__}")
    tmp.replace(path)
    return path


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--tasks", default="crawling,hurdling")
    parser.add_argument("--seeds", type=int, default=8)
    args = parser.parse_args()
    for task in args.tasks.split(","):
        print(draw(task, args.seeds), flush=True)


if __name__ == "__main__":
    main()
