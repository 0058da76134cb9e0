"""Join ``codesign_placebo.py`` files of consecutive seeds, run in chunks, into one file of all
their seeds, as if one run had drawn them.

Usage: python benchmarks/join_placebo.py A.json B.json [...] -o JOINED.json

The files must hold one recipe's runs: the same task, profile, ``--set`` overrides, table folder,
embedding and modes, each file's first seed the previous file's last plus one. The joined file has
the first file's seed, the summed n, each mode's scores in seed order, its wall times summed, its
step terms the n-weighted mean of the files' (every sample takes the same co-design steps), and
its pairs recomputed over all the seeds. Prints the pairs.
"""

import argparse
import json
from pathlib import Path

import numpy as np
from pair_placebo_arms import mode_pairs

from diffusebot_cli.design.stats import describe

# what the chunks of one run share
RECIPE = ("task", "profile", "sets", "table_folder", "embedding")


def join(runs: list[dict], names: list[str]) -> dict:
    """One placebo record of ``runs`` (records in seed order; ``names`` for the errors)."""
    first = runs[0]
    for prev, run, name in zip(runs, runs[1:], names[1:]):
        differ = [k for k in RECIPE if run.get(k) != first.get(k)]
        if list(run["scores"]) != list(first["scores"]):
            differ.append("modes")
        if differ:
            raise SystemExit(f"{name}: not {names[0]}'s recipe ({', '.join(differ)} differ)")
        if run["seed"] != prev["seed"] + prev["n"]:
            raise SystemExit(f"{name}: starts at seed {run['seed']}, not {prev['seed'] + prev['n']} after the file before")
    n = [run["n"] for run in runs]
    scores = {mode: [s for run in runs for s in run["scores"][mode]] for mode in first["scores"]}
    terms = {mode: {term: float(np.average([run["terms"][mode][term] for run in runs], weights=n))
                    for term in first["terms"][mode]} for mode in first["terms"]}
    return {**{k: first[k] for k in RECIPE}, "seed": first["seed"], "n": sum(n), "scores": scores,
            "wall_s": {mode: sum(run["wall_s"][mode] for run in runs) for mode in first["wall_s"]},
            "terms": terms, "pairs": mode_pairs(scores)}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("files", type=Path, nargs="+", help="placebo files, in seed order")
    parser.add_argument("-o", "--output", type=Path, required=True)
    args = parser.parse_args(argv)
    if args.output.resolve() in [f.resolve() for f in args.files]:
        raise SystemExit(f"-o {args.output}: is one of the files joined")
    joined = join([json.loads(f.read_text()) for f in args.files], [str(f) for f in args.files])
    args.output.write_text(json.dumps(joined, indent=1))
    for name, r in joined["pairs"].items():
        print(f"{name}: {describe(r)}")


if __name__ == "__main__":
    main()
