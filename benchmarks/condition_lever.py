"""How strongly does the prior's denoiser use its condition? Eq. 5's loss of a prompt's own samples
under the prompt's embedding against the null condition.

Usage: python benchmarks/condition_lever.py [--prompts "a snake;a flat disk"] [--n 12] [--weights W] [-o lever.json]
For each prompt: n samples from its embedding (guidance and steps of the crawling recipe's quick
profile, seed 0), then their denoising loss at fixed t and noise under the prompt's c and under
the null condition. A prior that uses c strongly explains its own samples much better given c.
"""

import argparse
import json
from pathlib import Path

import numpy as np
import torch
from eo_fit_depth import fixed_loss

from diffusebot_cli.prior.sampler import sample
from diffusebot_cli.prior.schedule import Schedule
from diffusebot_cli.prior.text import embed_prompts
from diffusebot_cli.prior.weights import load_prior
from diffusebot_cli.recipes import load_recipe


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--prompts", default="a snake;a quadruped with four long thin legs;a flat disk")
    parser.add_argument("--n", type=int, default=12)
    parser.add_argument("--weights", default="", help="prior weights file; empty: the recipe's (the shipped prior)")
    parser.add_argument("-o", "--output", type=Path)
    args = parser.parse_args()
    torch.set_num_threads(1)
    recipe = load_recipe("crawling", "quick")
    model, _ = load_prior(args.weights or recipe.prior.weights or None)
    schedule = Schedule.cosine()
    null = torch.zeros(model.config.cond_dim)
    result = {}
    for prompt in args.prompts.split(";"):
        c = torch.from_numpy(np.asarray(embed_prompts([prompt])[0], np.float32))
        x = (
            sample(
                model,
                c,
                n=args.n,
                steps=recipe.prior.steps,
                method=recipe.prior.sampler,
                guidance=recipe.prior.guidance_scale,
                generator=torch.Generator().manual_seed(0),
                precision=recipe.prior.precision,
            )
            .x0.numpy()
            .astype(np.float32)
        )
        under_c, under_null = fixed_loss(model, x, c, schedule), fixed_loss(model, x, null, schedule)
        result[prompt] = {"norm": float(c.norm()), "loss_under_c": under_c, "loss_under_null": under_null}
        print(
            f"{prompt!r}: |c| {float(c.norm()):.1f}; own samples' loss under c {under_c:.4f}, under null "
            f"{under_null:.4f} ({100 * (under_null - under_c) / under_null:.1f}% lower under c)",
            flush=True,
        )
    if args.output:
        args.output.write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
