#!/usr/bin/env bash
# The main job on the shipped defaults; `make demo` runs it. Outputs go to out/demo/.
set -euo pipefail
cd "$(dirname "$0")/.."
DB=".venv/bin/diffusebot"
OUT="out/demo"
mkdir -p "$OUT"

$DB info
.venv/bin/python examples/artifact_round_trip.py "$OUT"
$DB inspect "$OUT/robot.h5"
$DB inspect "$OUT/robot.ply"
echo "demo outputs in $OUT/"
