#!/usr/bin/env bash
# The activity filter A = clamp((tanh(angle) g)^b, 0, 1) against ground truth: a model trained with
# configs/quickstart.yaml (synthetic corpus, seed 1) decouples a held-out synthetic corpus (seed 2:
# other actors, programs and gestures), and `decouple evaluate` scores the recovered expressiveness
# per joint group for a grid of gains g and exponents b. Writes experiments/activity_filter/results.md
# (Markdown) and results.csv (every number).
#
#   experiments/activity_filter/run.sh        # from the repository root, after scripts/test.sh built it
#
# The model is runs/train/activity-filter (trained once, about 10 s; kept when it exists); the
# corpus is runs/activity-filter/corpus.
set -euo pipefail
cd "$(dirname "$0")/../.."
decouple=build/bin/decouple
train=build/bin/decouple-train
for b in "$decouple" "$train"; do
  [ -x "$b" ] || { echo "run.sh: error: $b not found; build first (scripts/test.sh)" >&2; exit 1; }
done

run=runs/train/activity-filter
if [ ! -f "$run/model.dcm" ]; then
  if [ -f "$run/config.yaml" ]; then
    echo "== resuming $run"
    "$train" --resume "$run"
  else
    echo "== training $run"
    "$train" configs/quickstart.yaml --set run.name=activity-filter
  fi
fi
corpus=runs/activity-filter/corpus
if [ ! -f "$corpus/MANIFEST.tsv" ]; then
  echo "== held-out corpus (seed 2)"
  "$decouple" synth --out "$corpus" --seed 2
fi

gains=(1 1.5 2 3 4 6)
exponents=(1 2 4 8)
dir=experiments/activity_filter
csv="$dir/results.csv.tmp"
echo "gain,exponent,group,joint_frames,true_deg,raw_error_deg,filtered_error_deg" > "$csv"
for g in "${gains[@]}"; do
  for b in "${exponents[@]}"; do
    "$decouple" evaluate "$run/model.dcm" "$corpus" --activity-gain "$g" --activity-exponent "$b" --csv "$csv.one" > /dev/null
    tail -n +2 "$csv.one" | sed "s/^/$g,$b,/" >> "$csv"
  done
done
rm -f "$csv.one"

# One number from the CSV, to 2 decimals: column $3 of the row for gain $1, exponent $2, group $4.
value() { awk -F, -v g="$1" -v b="$2" -v c="$3" -v grp="$4" '$1 == g && $2 == b && $3 == grp { printf "%.2f", $c }' "$csv"; }
groups=("neck and head" "left arm" "right arm" "spine" "legs" "all joints")
row() {  # row LABEL GAIN EXPONENT COLUMN
  printf '| %s |' "$1"
  for grp in "${groups[@]}"; do printf ' %s |' "$(value "$2" "$3" "$4" "$grp")"; done
  echo
}
md="$dir/results.md.tmp"
{
  echo "# The activity filter on held-out synthetic clips"
  echo
  echo "Made by \`experiments/activity_filter/run.sh\` on $(date -u +%Y-%m-%d): a model trained with"
  echo "\`configs/quickstart.yaml\` (corpus seed 1) decouples the 20 expressive clips of a corpus made with"
  echo "seed 2, and \`decouple evaluate\` compares the recovered expressiveness with the true E. Mean angles"
  echo "in degrees over frames and joints; every number, to 4 decimals, is in \`results.csv\`."
  echo
  printf '| | '; printf '%s | ' "${groups[@]}"; echo
  printf '|---|'; for grp in "${groups[@]}"; do printf -- '---|'; done; echo
  row "true E (mean angle of E_true)" 2 4 5
  row "error of the raw E = O B^-1 (no filter, A = 1)" 2 4 6
  row "error of E* with g = 2, b = 4 (the paper's, the default)" 2 4 7
  echo
  echo "Error of E* for each gain g and exponent b:"
  echo
  printf '| g | b | '; printf '%s | ' "${groups[@]}"; echo
  printf '|---|---|'; for grp in "${groups[@]}"; do printf -- '---|'; done; echo
  for g in "${gains[@]}"; do
    for b in "${exponents[@]}"; do
      printf '| %s | %s |' "$g" "$b"
      for grp in "${groups[@]}"; do printf ' %s |' "$(value "$g" "$b" 7 "$grp")"; done
      echo
    done
  done
} > "$md"
mv "$csv" "$dir/results.csv"
mv "$md" "$dir/results.md"
cat "$dir/results.md"
