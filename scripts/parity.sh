#!/usr/bin/env bash
# Digests of what the tools produce on the quickstart, to show that a refactoring changed no output.
#
#   scripts/parity.sh BUILD_DIR OUT_DIR > digests.txt
#   diff <(scripts/parity.sh build-before runs/p1) <(scripts/parity.sh build runs/p2)
#
# Runs, with the binaries of BUILD_DIR: the synthetic corpus (seed 1), the quickstart training
# (data cache off, so the data sets are prepared again), then split, modulate, mix and blend on two
# corpus clips, and prints one "sha256  name" line per output. metrics.jsonl and summary.json are
# hashed as their JSON values (jq -S, key order and layout aside) without the wall-clock fields
# (seconds, samples_per_second); everything else must match byte for byte.
# config.yaml is left out: it restates the settings, and its layout may change between versions
# (it is checked by loading it again in the tests instead).
set -euo pipefail
[ $# -eq 2 ] || { echo "usage: $0 BUILD_DIR OUT_DIR" >&2; exit 2; }
root=$(cd "$(dirname "$0")/.." && pwd)
bin=$(cd "$1" && pwd)/bin
out=$2
rm -rf "$out"
mkdir -p "$out"
out=$(cd "$out" && pwd)
cd "$root"

"$bin/decouple" synth --out "$out/corpus" --seed 1 >/dev/null
"$bin/decouple-train" configs/quickstart.yaml --set run.output="$out" --set run.name=run --set data.cache_dir='""' >"$out/train.log" 2>&1
model="$out/run/model.dcm"
[ -f "$model" ] || "$bin/decouple-train" export "$out/run" -o "$model" >/dev/null
expressive=$(awk -F'\t' '$2 == "expressive" { print $1; exit }' "$out/corpus/MANIFEST.tsv")
neutral=$(awk -F'\t' '$2 == "neutral" { print $1; exit }' "$out/corpus/MANIFEST.tsv")
a="$out/corpus/$expressive" b="$out/corpus/$neutral"
"$bin/decouple" split "$model" "$a" --out "$out/split" >/dev/null
"$bin/decouple" modulate "$model" "$a" --gain 1.5 -o "$out/modulated.bvh" >/dev/null
"$bin/decouple" mix "$model" --mechanics "$b" --expression "$a" -o "$out/mix.bvh" >/dev/null
# The expression at half the rate: mix resamples it back, and with --length loop repeats it.
"$bin/decouple" resample "$a" --fps 30 -o "$out/expression_30hz.bvh" >/dev/null
"$bin/decouple" mix "$model" --mechanics "$b" --expression "$out/expression_30hz.bvh" -o "$out/mix_30hz.bvh" >/dev/null
"$bin/decouple" mix "$model" --mechanics "$b" --expression "$out/expression_30hz.bvh" --length loop -o "$out/mix_loop.bvh" >/dev/null
"$bin/decouple" blend "$model" "$b" "$a" --mechanics-window 1:2 --expression-window 2:3 -o "$out/blend.bvh" >/dev/null
"$bin/decouple" blend "$model" "$b" "$a" --mechanics-window 1:2 --naive -o "$out/blend_naive.bvh" >/dev/null

# Wall-clock fields differ between any two runs; drop them before hashing.
command -v jq >/dev/null || { echo "parity.sh: error: jq not found (scripts/setup.sh installs it)" >&2; exit 1; }
untimed() { jq -S -c 'del(.seconds, .samples_per_second, .stages[]?.seconds, .stages[]?.samples_per_second)' "$1"; }
cd "$out"
for f in run/model.dcm run/*.pt split/* modulated.bvh expression_30hz.bvh mix.bvh mix_30hz.bvh mix_loop.bvh blend.bvh blend_naive.bvh; do
  sha256sum "$f"
done
for f in run/metrics.jsonl run/summary.json; do
  echo "$(untimed "$f" | sha256sum | cut -d' ' -f1)  $f (timings dropped)"
done
