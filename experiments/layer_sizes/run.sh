#!/usr/bin/env bash
# The paper's benchmark of autoencoder sizes: configs/paper.yaml (real CMU clips, scaled conjugate
# gradient) trained with 300, 150, 50 and 15 hidden units, then a Markdown table of the test errors
# of every stage, written to experiments/layer_sizes/results.md.
#
#   experiments/layer_sizes/run.sh            # from the repository root, after scripts/test.sh built it
#
# Runs go to runs/train/layers-hN (an existing run folder is resumed, not overwritten).
set -euo pipefail
cd "$(dirname "$0")/../.."
train=build/bin/decouple-train
[ -x "$train" ] || { echo "run.sh: error: $train not found; build first (scripts/test.sh)" >&2; exit 1; }
command -v jq >/dev/null || { echo "run.sh: error: jq not found (scripts/setup.sh installs it)" >&2; exit 1; }

sizes=(300 150 50 15)
for h in "${sizes[@]}"; do
  run="runs/train/layers-h$h"
  if [ -f "$run/summary.json" ]; then
    echo "== $run exists, kept"
  elif [ -f "$run/config.yaml" ]; then
    echo "== resuming $run"
    "$train" --resume "$run"
  else
    echo "== training $run"
    "$train" configs/paper.yaml --set network.hidden="$h" --set network.correlation_hidden="$h" --set run.name="layers-h$h"
  fi
done

# One stage's field from a run's summary.json (null prints as null).
field() { jq -r --arg stage "$2" --arg key "$3" '.stages[] | select(.stage == $stage) | .[$key]' "$1"; }

out=experiments/layer_sizes/results.md
tmp="$out.tmp"
{
  echo "# Autoencoder size on the CMU clips (configs/paper.yaml, scaled conjugate gradient)"
  echo
  echo "Made by \`experiments/layer_sizes/run.sh\` on $(date -u +%Y-%m-%d); $(nproc) cores; see each run's summary.json for the BLAS and threads."
  echo "Test MSE in raw units (quaternion components; code units for the correlation stage), angle errors in degrees."
  echo "The paper reports autoencoder MSE 0.0131 / 0.0135 / 0.0156 / 0.0196 for 300 / 150 / 50 / 15 units, correlation 0.037 and fine-tuned 0.0286."
  echo
  echo "| hidden | autoencoder test MSE | autoencoder angle error | iterations | correlation test MSE | finetune test MSE | finetune angle error | total seconds |"
  echo "|---|---|---|---|---|---|---|---|"
  for h in "${sizes[@]}"; do
    s="runs/train/layers-h$h/summary.json"
    total=$(awk -v a="$(field "$s" autoencoder seconds)" -v b="$(field "$s" correlation seconds)" -v c="$(field "$s" finetune seconds)" 'BEGIN { printf "%.1f", a + b + c }')
    echo "| $h | $(field "$s" autoencoder test_mse) | $(field "$s" autoencoder test_angle_error_deg) | $(field "$s" autoencoder epochs) | $(field "$s" correlation test_mse) | $(field "$s" finetune test_mse) | $(field "$s" finetune test_angle_error_deg) | $total |"
  done
} > "$tmp"
mv "$tmp" "$out"
cat "$out"
