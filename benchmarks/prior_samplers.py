"""The shipped prior's samplers side by side: one prompt, one generator seed, DDIM and ancestral DDPM.

    python benchmarks/prior_samplers.py [--prompt "a four-legged animal"] [--out docs/prior/sampler_comparison.png]

Each row is one sampler (method x respaced steps) drawing a batch from generator seed 0; 512
points, guidance 3, fp32. It is the evidence behind DDPM-128 being the default sampler (see docs/MODEL_CARD.md).
"""

import argparse

import numpy as np
import torch

from diffusebot_cli.prior.sampler import sample
from diffusebot_cli.prior.text import embed_prompts
from diffusebot_cli.prior.weights import load_prior
from diffusebot_cli.runs.sheet import save_sheet

SAMPLERS = (("ddim", 64), ("ddim", 128), ("ddpm", 64), ("ddpm", 128))


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--prompt", default="a four-legged animal")
    parser.add_argument("--n", type=int, default=4, help="samples per sampler")
    parser.add_argument("--out", default="docs/prior/sampler_comparison.png")
    args = parser.parse_args()
    model, meta = load_prior()
    cond = torch.from_numpy(embed_prompts([args.prompt] * args.n))
    rows, titles = [], []
    for method, steps in SAMPLERS:
        x = sample(model, cond, steps=steps, method=method, guidance=3.0, n_points=512,
                   generator=torch.Generator().manual_seed(0)).x0.numpy()
        rows.append(x)
        titles += [f"{method} {steps} steps, #{i}" for i in range(args.n)]
    save_sheet(args.out, np.concatenate(rows), titles, cols=args.n, size=2.0)
    print(f"{args.out}: prior step {meta.get('step')}, prompt {args.prompt!r}")


if __name__ == "__main__":
    main()
