#!/usr/bin/env bash
# The main job end to end on what exists so far: set-up, build, the training environment check,
# then read a clip, resample it to 30 Hz, write it and read it back.
#
#   scripts/quickstart.sh [clip.bvh]
#
# Without an argument it uses a CMU clip from DECOUPLE_DATA_DIR (default ../shared/mocap).
# Outputs go to runs/quickstart/ (ignored by git).
set -euo pipefail
cd "$(dirname "$0")/.."

bash scripts/setup.sh
jobs=$(nproc 2>/dev/null || echo 2)
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j"$jobs" --target decouple decouple-train

out=runs/quickstart
mkdir -p "$out"
echo "== training environment (recorded in $out/runtime.json)"
build/bin/decouple-train env
build/bin/decouple-train env --json > "$out/runtime.json.tmp" && mv "$out/runtime.json.tmp" "$out/runtime.json"

clip=${1:-}
if [ -z "$clip" ]; then
  data=${DECOUPLE_DATA_DIR:-../shared/mocap}
  clip="$data/neutral/02_01.bvh"
fi
if [ ! -f "$clip" ]; then
  echo "quickstart: error: no clip at '$clip'; pass one (scripts/quickstart.sh walk.bvh) or set DECOUPLE_DATA_DIR" >&2
  exit 1
fi
echo "== $clip"
build/bin/decouple info "$clip"
echo "== resampled to 30 Hz"
build/bin/decouple resample "$clip" --fps 30 -o "$out/resampled_30hz.bvh"
build/bin/decouple info "$out/resampled_30hz.bvh"
echo "quickstart: done; outputs in $out/"
