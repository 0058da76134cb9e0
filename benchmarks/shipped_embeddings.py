"""Re-optimise the shipped task embeddings (``diffusebot_cli/prior/embeddings/<task>.npy``).

Usage: python benchmarks/shipped_embeddings.py [--tasks balancing,...] [--profile standard]
           [--seed 0] [--workers 2] [--set [TASK:]key=value ...] [--from-folder TABLE_FOLDER] [--write]
           [-o results/shipped_embeddings.json] [--plot docs/img/embed_opt_curves.png]
Runs ``embed_opt_for_task`` (Algorithm 1 from the null condition) per task, keeps each run's
per-epoch history and final c in the JSON, prints the pairwise cosine of the final embeddings and
draws the per-task curves (each epoch's fresh-sample mean and the top-k mean). ``--write`` copies
each final c over the shipped file; without it nothing in the package changes. A task already in
the JSON with the same content key (recipe, seed, weights, condition and scoring code, as an
embed-opt checkpoint's) is not run again, so a killed run resumes by task. With ``--from-folder`` a
task whose ``diffusebot table`` run folder holds a finished checkpoint of that content key
(``<folder>/embed-opt/<task>-embedding/embedding.h5``, Table 1's EO row) takes its c and history
from it instead of running; a checkpoint of other content, or unfinished, is refused.
"""

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from diffusebot_cli.design.cache_key import weights_hash
from diffusebot_cli.prior.generate import task_embedding_path
from diffusebot_cli.recipes import load_recipe
from diffusebot_cli.runs.embed_opt import checkpoint_mismatch, checkpoint_parts, embed_opt_for_task, load_state
from diffusebot_cli.runs.paper_tables import task_sets
from diffusebot_cli.sim.tasks import TASKS


def cosines(embeddings: dict[str, list[float]]) -> dict[str, float]:
    names = sorted(embeddings)
    unit = {k: np.asarray(embeddings[k]) / np.linalg.norm(embeddings[k]) for k in names}
    return {f"{a}/{b}": float(unit[a] @ unit[b]) for i, a in enumerate(names) for b in names[i + 1 :]}


def plot(tasks: dict[str, dict], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    fig, axes = plt.subplots(1, len(tasks), figsize=(max(2.6 * len(tasks), 4.6), 2.6), squeeze=False)
    for ax, (task, run) in zip(axes[0], tasks.items(), strict=True):
        h = run["history"]
        epochs = np.arange(1, len(h["mean_score"]) + 1)
        ax.plot(epochs, h["mean_score"], "-o", markersize=3, label="epoch's samples (mean)")
        ax.plot(epochs, h["topk_mean_score"], ":s", markersize=3, label="top-k (mean)")
        ax.set_title(task, fontsize=9)
        ax.set_xlabel("epoch", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    axes[0][0].set_ylabel("task score", fontsize=8)
    axes[0][0].legend(fontsize=6)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--tasks", default=",".join(TASKS))
    parser.add_argument("--profile", default="standard")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--set", dest="sets", action="append", default=[])
    parser.add_argument("--from-folder", type=Path, help="a `diffusebot table` run folder: its EO checkpoints, not new runs")
    parser.add_argument("--write", action="store_true", help="copy each final c over the shipped embedding")
    parser.add_argument("-o", "--output", type=Path, required=True)
    parser.add_argument("--plot", type=Path)
    args = parser.parse_args()
    torch.set_num_threads(1)  # the main process samples batch-of-one while workers simulate

    settings = {"profile": args.profile, "seed": args.seed, "sets": args.sets}
    result = json.loads(args.output.read_text()) if args.output.exists() else {}
    if {k: result.get(k) for k in settings} != settings:
        result = {**settings, "tasks": {}}
    with tempfile.TemporaryDirectory() as tmp:
        for task in args.tasks.split(","):
            recipe = load_recipe(task, args.profile, task_sets(args.sets, task))
            # the embed-opt checkpoint's own content key: recipe, seed, weights, condition, scoring code
            key = checkpoint_parts(recipe, seed=args.seed, weights_sha256=weights_hash(recipe.prior.weights or None),
                                   prompt_embedding=None)
            if result["tasks"].get(task, {}).get("key") != key:
                start = time.perf_counter()
                if args.from_folder:
                    out = args.from_folder / "embed-opt" / f"{task}-embedding" / "embedding.h5"
                    stale = checkpoint_mismatch(out, key) if out.exists() else "no checkpoint"
                    state = None if stale else load_state(out, recipe, mode="embedding")[0]
                    if stale or state.epochs_done < recipe.embed_opt.epochs:
                        raise SystemExit(f"{out}: {stale or 'unfinished'}; not this recipe's finished run")
                else:
                    out = Path(tmp) / task / "embedding.h5"
                    state = embed_opt_for_task(recipe, out, seed=args.seed, workers=args.workers)
                c = state.embedding.astype(np.float32)  # what the checkpoint holds (save_state)
                result["tasks"][task] = {
                    "key": key,
                    "history": state.history,
                    "embedding": [float(v) for v in c],
                    "norm": float(np.linalg.norm(c)),
                    # a folder's run: the epochs' own wall time, as recorded
                    "wall_s": float(sum(state.history["wall_s"])) if args.from_folder else time.perf_counter() - start,
                }
                args.output.write_text(json.dumps(result, indent=1))
            h = result["tasks"][task]["history"]
            print(
                f"{task}: mean per epoch {np.round(h['mean_score'], 4).tolist()}, top-k mean "
                f"{np.round(h['topk_mean_score'], 4).tolist()}, |c| {result['tasks'][task]['norm']:.2f}, "
                f"{result['tasks'][task]['wall_s']:.0f} s",
                flush=True,
            )
    embeddings = {t: r["embedding"] for t, r in result["tasks"].items()}
    result["cosine"] = cosines(embeddings)
    args.output.write_text(json.dumps(result, indent=1))
    for pair, value in result["cosine"].items():
        print(f"cosine {pair}: {value:+.3f}")
    if args.plot:
        plot(result["tasks"], args.plot, f"embedding optimisation, {args.profile} profile, seed {args.seed}")
    if args.write:
        for task, c in embeddings.items():
            np.save(task_embedding_path(task), np.asarray(c, np.float32))
        print(f"wrote {len(embeddings)} shipped embeddings")


if __name__ == "__main__":
    main()
