#!/usr/bin/env bash
# The main job end to end on the embedded default (no downloads, no data on disk needed):
# set-up, build, the training environment check, then a synthetic corpus with ground truth, and a
# clip from it inspected, resampled to 30 Hz, written and read back.
#
#   scripts/quickstart.sh [clip.bvh]
#
# With a clip argument, that clip is inspected and resampled too. Outputs go to runs/quickstart/
# (ignored by git). Later stages (training, export, decoupling) extend this script as they land.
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

echo "== synthetic corpus with ground truth (src/synth/README.md)"
build/bin/decouple synth --out "$out/corpus" --seed 1
clip=$(awk -F'\t' '$2 == "expressive" { print $1; exit }' "$out/corpus/MANIFEST.tsv")
clips=("$out/corpus/$clip")
if [ $# -gt 0 ]; then clips+=("$@"); fi

for c in "${clips[@]}"; do
  name=$(basename "$c" .bvh)
  echo "== $c"
  build/bin/decouple info "$c"
  echo "== $name resampled to 30 Hz"
  build/bin/decouple resample "$c" --fps 30 -o "$out/${name}_30hz.bvh"
  build/bin/decouple info "$out/${name}_30hz.bvh" | grep -E '^(frames|frame rate|duration)'
done
echo "quickstart: done; outputs in $out/"
