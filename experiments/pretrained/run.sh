#!/usr/bin/env bash
# The shipped model: trains experiments/pretrained/config.yaml (every CMU person in ../shared/mocap
# in their ASF/AMC trials, mirrored; no Bandai or HDM05 clip), exports it as float32 and float16,
# measures what float16 costs on the layers of
# test clips, writes experiments/pretrained/results.md and puts the float16 model in
# models/cmu-neutral-300.dcm.
#
#   experiments/pretrained/run.sh        # from the repository root, after scripts/test.sh built it
#
# The run goes to runs/train/pretrained (an existing run is resumed, not overwritten).
set -euo pipefail
cd "$(dirname "$0")/../.."
bin=build/bin
[ -x "$bin/decouple-train" ] || { echo "run.sh: error: $bin/decouple-train not found; build first (scripts/test.sh)" >&2; exit 1; }
command -v jq >/dev/null || { echo "run.sh: error: jq not found (scripts/setup.sh installs it)" >&2; exit 1; }
data=${DECOUPLE_DATA_DIR:-../shared/mocap}
run=runs/train/pretrained
if [ -f "$run/summary.json" ]; then
  echo "== $run exists, kept"
elif [ -f "$run/config.yaml" ]; then
  "$bin/decouple-train" --resume "$run"
else
  "$bin/decouple-train" experiments/pretrained/config.yaml
fi
"$bin/decouple-train" export "$run" -o "$run/model-float32.dcm" > /dev/null
"$bin/decouple-train" export "$run" -o "$run/model-float16.dcm" --float16 > /dev/null

# float16 against float32: the layers of two neutral and two expressive clips (storage precision
# only, so whether a clip was in the training part does not matter here).
out=runs/pretrained
rm -rf "$out" && mkdir -p "$out"
clips=("$data"/neutral/02_01.bvh "$data"/neutral/49_01.bvh "$data"/expressive/05_02.bvh "$data"/expressive/49_09.bvh)
rows=""
for c in "${clips[@]}"; do
  [ -f "$c" ] || continue
  name=$(basename "$c" .bvh)
  for p in float32 float16; do "$bin/decouple" split "$run/model-$p.dcm" "$c" --out "$out/$name-$p" > /dev/null; done
  # E* and B' differ by the same angles (E* B' = O in both models), so one layer tells both.
  line=$("$bin/decouple" compare "$out/$name-float32/expression.bvh" "$out/$name-float16/expression.bvh" | grep '^| all joints')
  mean=$(echo "$line" | cut -d'|' -f3 | tr -d ' ')
  max=$(echo "$line" | cut -d'|' -f4 | tr -d ' ')
  rows+="| $name | $mean | $max |"$'\n'
done
field() { jq -r --arg stage "$1" --arg key "$2" '.stages[] | select(.stage == $stage) | .[$key]' "$run/summary.json"; }
size() { stat -c %s "$1"; }
mkdir -p models
cp "$run/model-float16.dcm" models/cmu-neutral-300.dcm.tmp && mv models/cmu-neutral-300.dcm.tmp models/cmu-neutral-300.dcm
{
  echo "# The shipped model: models/cmu-neutral-300.dcm"
  echo
  echo "Made by \`experiments/pretrained/run.sh\` on $(date -u +%Y-%m-%d) from \`experiments/pretrained/config.yaml\`: $(jq -r '.data.neutral_frames' "$run/summary.json") neutral frames at 60 Hz"
  echo "(CMU's 92 neutral ASF/AMC trials of 11 people, each also mirrored) for the body mechanics,"
  echo "$(jq -r '.data.unlabeled_frames' "$run/summary.json") frames at 30 Hz (all 123 trials, mirrored too) for the autoencoder; 70/30 test split by clip; early stopping on"
  echo "people each stage does not train on (data.split.validation_by: subject); scaled conjugate gradient; $(jq -r '.runtime.blas' "$run/summary.json"), $(jq -r '.threads' "$run/summary.json") threads."
  echo
  echo "| stage | iterations | train MSE | test MSE | test angle error (deg) | seconds |"
  echo "|---|---|---|---|---|---|"
  for s in autoencoder correlation finetune; do
    echo "| $s | $(field $s epochs) | $(field $s train_mse) | $(field $s test_mse) | $(field $s test_angle_error_deg) | $(field $s seconds) |"
  done
  echo
  echo "The paper: autoencoder 0.0131, correlation 0.037, fine-tuned 0.0286 (its own split and units)."
  echo
  echo "## float16 storage"
  echo
  echo "float32 $(size "$run/model-float32.dcm") bytes, float16 $(size "$run/model-float16.dcm") bytes. E* of the float16 model against the float32 one (\`decouple compare\`: the mean over joints of each joint's mean angle, and the largest angle of any joint in any frame, in degrees; B' differs by the same angles, since E* B' = O in both):"
  echo
  echo "| clip | mean angle | largest angle |"
  echo "|---|---|---|"
  printf '%s' "$rows"
} > experiments/pretrained/results.md.tmp
mv experiments/pretrained/results.md.tmp experiments/pretrained/results.md
cat experiments/pretrained/results.md
