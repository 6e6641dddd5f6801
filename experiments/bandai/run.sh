#!/usr/bin/env bash
# The shipped CMU model on another rig: every Bandai Namco clip in ../shared/mocap/bandai (neutral
# and expressive, a rig whose zero pose lies folded along X) split through skeleton mapping, with
# the mean angle of E* per clip. On neutral motion E* is what the method would wrongly call
# expressiveness, so lower is better there; expressive clips should come out higher. The CMU clips
# in ../shared/mocap are split the same way for reference (the model saw them in training).
# Writes experiments/bandai/results.md.
#
#   experiments/bandai/run.sh [MODEL]     # from the repository root, after scripts/test.sh built it
set -euo pipefail
cd "$(dirname "$0")/../.."
. experiments/common.sh
bin=build/bin/decouple
model=${1:-models/cmu-neutral-300.dcm}
data=${DECOUPLE_DATA_DIR:-../shared/mocap}
need_built_data bandai
out=runs/bandai
rm -rf "$out" && mkdir -p "$out"
rows="$out/rows.tsv"
: > "$rows"
# One clip: its mean E* angle over the joints the model splits (the hips row, which carries O, left
# out) and frames, its mean activity, and its three joints of largest E*.
split_one() {
  local set=$1 clip=$2 name
  name=$(basename "$clip" .bvh)
  "$bin" split "$model" "$clip" --out "$out/$set/$name" > /dev/null
  awk -F, -v set="$set" -v name="$name" -v frames="$("$bin" info "$clip" | awk '/^frames/ {print $2}')" '
    NR == 1 || NR == 2 { next }
    { n++; angle += $4; act += $2; deg[$1] = $4 }
    END {
      top = ""
      for (k = 0; k < 3; k++) { best = ""; for (j in deg) if (best == "" || deg[j] > deg[best]) best = j; top = top (k ? ", " : "") best " " sprintf("%.1f", deg[best]); delete deg[best] }
      printf "%s\t%s\t%d\t%.2f\t%.3f\t%s\n", set, name, frames, angle / n, act / n, top
    }' "$out/$set/$name/activity.csv" >> "$rows"
}
for set in neutral expressive; do
  for clip in "$data"/bandai/$set/*.bvh; do split_one "bandai-$set" "$clip"; done
  for clip in "$data"/$set/*.bvh; do split_one "cmu-$set" "$clip"; done
done
{
  echo "# The shipped model on Bandai Namco clips (skeleton mapping)"
  echo
  echo "Made by \`experiments/bandai/run.sh\` with \`$model\` on $(date -u +%Y-%m-%d). Mean E* angle: the angle of E*"
  echo "per joint and frame, averaged over the joints the model splits (the hips, which carry O, left"
  echo "out). On neutral clips lower is better: it is residual the method would call expressiveness."
  echo "The CMU rows are clips the model was trained on (neutral ones for its body mechanics), for reference."
  echo
  echo "| clips | count | mean E* angle (degrees) | mean activity |"
  echo "|---|---|---|---|"
  awk -F'\t' '{ n[$1]++; a[$1] += $4; b[$1] += $5 } END { for (s in n) printf "| %s | %d | %.2f | %.3f |\n", s, n[s], a[s] / n[s], b[s] / n[s] }' "$rows" | sort
  echo
  echo "| clips | clip | frames | mean E* angle (degrees) | mean activity | largest E* (joint, degrees) |"
  echo "|---|---|---|---|---|---|"
  grep '^bandai' "$rows" | awk -F'\t' '{ printf "| %s | %s | %d | %s | %s | %s |\n", $1, $2, $3, $4, $5, $6 }'
} > experiments/bandai/results.md
echo "experiments/bandai/results.md: $(grep -c '^bandai' "$rows") Bandai clips, $(grep -c '^cmu' "$rows") CMU clips"
