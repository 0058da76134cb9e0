#!/usr/bin/env bash
# The main job on the shipped defaults (`make demo`): breed a crawler with diffusion as co-design,
# render it, and export it for printing. Everything goes to out/demo/.
set -euo pipefail
cd "$(dirname "$0")/.."
DB=".venv/bin/diffusebot"
OUT="out/demo"
mkdir -p "$OUT"
start=$(date +%s)

$DB info
# What the prior proposes for a prompt (a sheet of samples).
$DB generate --prompt "a four-legged animal" --n 8 -o "$OUT/samples.h5" --png "$OUT/samples.png"
# Co-design a crawler from the shipped crawling embedding (best of 2 seeds), with its video and
# the design's evolution across diffusion time; sampling at bf16 where the CPU has bfloat16
# instructions and at fp32 where it would emulate them (several times slower), as `generate` does.
$DB codesign --task crawling --profile quick --n 2 --precision auto -o "$OUT/design.h5" \
    --video "$OUT/design.mp4" --evolution-png "$OUT/evolution.png"
$DB inspect "$OUT/design.h5"
# Printable files: the body in millimetres, one mesh per actuator region, the controller.
$DB export "$OUT/design.h5" --stl "$OUT/robot.stl" --actuators "$OUT/regions" --controller "$OUT/controller.csv"
$DB inspect "$OUT/robot.stl"
# One page to look at: the crawler in 3D with its rollout, the design history, the samples.
$DB report "$OUT/design.h5" "$OUT/samples.h5" -o "$OUT/report.html"
echo "demo finished in $(( $(date +%s) - start )) s; outputs in $OUT/"
