#!/usr/bin/env bash
# One co-design sample (crawling, quick, seed 0, fp32) from this checkout and from another checkout of
# the package, in turn, each in its own process; one JSON line a run appended to OUT.
# Usage: bash benchmarks/codesign_sample_ab.sh OTHER_CHECKOUT OUT [ROUNDS=3]
# Round 1 compiles each build's kernels where the Taichi cache lacks them: compare the later rounds.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
other=$(cd "$1" && pwd)
out=$2
rounds=${3:-3}
python=${PYTHON:-$here/.venv/bin/python}
for r in $(seq 1 "$rounds"); do
  for build in this other; do
    if [ $build = this ]; then dir=$here; else dir=$other; fi
    line=$(cd "$dir" && PYTHONPATH=$dir "$python" benchmarks/profile_codesign.py --time-only --set prior.precision=fp32 | tail -1)
    echo "{\"round\": $r, \"build\": \"$build\", \"checkout\": \"$dir\", \"result\": $line}" | tee -a "$out"
  done
done
