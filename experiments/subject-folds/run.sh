#!/usr/bin/env bash
# Subject-wise cross-validation of the shipped model's recipe (experiments/pretrained/config.yaml)
# and of configs/paper.yaml: three folds of CMU subjects (data.split.by: subject), each trained with
# its subjects held out of both data sets, then every held-out neutral clip split by that fold's
# model. The mean angle of E* on those clips is noise the method would call expressiveness on
# subjects it never saw (lower is better). Writes experiments/subject-folds/results.md.
#
#   experiments/subject-folds/run.sh            # from the repository root, after scripts/test.sh built it
#   experiments/subject-folds/run.sh --report   # results.md from the folds measured so far
#
# A fold trains for 10 to 16 minutes on 2 cores (its correlation and fine-tuning stages run their
# 1000 epochs), so all six take one to two hours. Runs go to runs/folds/<config>-fold<k>; an
# existing run is kept (an interrupted one resumed), and each measured fold is a line of
# runs/folds/rows.tsv.
set -euo pipefail
cd "$(dirname "$0")/../.."
bin=build/bin
[ -x "$bin/decouple-train" ] || { echo "run.sh: error: $bin/decouple-train not found; build first (scripts/test.sh)" >&2; exit 1; }
command -v jq >/dev/null || { echo "run.sh: error: jq not found (scripts/setup.sh installs it)" >&2; exit 1; }
folds=3
rows=runs/folds/rows.tsv
mkdir -p runs/folds
report_only=false
[ "${1:-}" = --report ] && report_only=true
$report_only || : > "$rows"
for config in experiments/pretrained/config.yaml configs/paper.yaml; do
  $report_only && break
  name=$(basename "$(dirname "$config")")
  [ "$name" = configs ] && name=$(basename "$config" .yaml)
  for ((fold = 0; fold < folds; fold++)); do
    run=runs/folds/$name-fold$fold
    if [ -f "$run/summary.json" ] && [ -f "$run/model.dcm" ]; then
      echo "== $run exists, kept"
    elif [ -f "$run/config.yaml" ]; then
      "$bin/decouple-train" --resume "$run"
    else
      "$bin/decouple-train" "$config" --set data.split.by=subject --set data.split.folds=$folds --set data.split.fold=$fold \
        --set run.output=runs/folds --set run.name="$name-fold$fold"
    fi
    ae=$(jq '.stages[] | select(.stage == "autoencoder") | .test_mse' "$run/summary.json")
    ft=$(jq '.stages[] | select(.stage == "finetune") | .test_mse' "$run/summary.json")
    # Held-out neutral clips: each split by this fold's model; E* averaged over joints (the hips,
    # which carry O, left out) and frames, then over clips.
    sum=0
    n=0
    subjects=""
    while IFS= read -r clip; do
      [ -n "$clip" ] || continue
      out=runs/folds/$name-fold$fold/split/$(basename "$clip")
      "$bin/decouple" split "$run/model.dcm" "$clip" --out "$out" > /dev/null
      e=$(awk -F, 'NR > 2 { s += $4; k++ } END { printf "%.4f", s / k }' "$out/activity.csv")
      sum=$(awk -v a="$sum" -v b="$e" 'BEGIN { print a + b }')
      n=$((n + 1))
      subjects="$subjects $(basename "$clip" | cut -d_ -f1)"
    done < <(jq -r '.data.neutral_test_clips[]' "$run/summary.json")
    subjects=$(echo "$subjects" | tr ' ' '\n' | sort -u | tr '\n' ' ')
    mean=$(awk -v a="$sum" -v n="$n" 'BEGIN { printf "%.2f", n ? a / n : 0 }')
    printf '%s\t%d\t%s\t%d\t%s\t%s\t%s\n' "$name" "$fold" "$subjects" "$n" "$ae" "$ft" "$mean" >> "$rows"
  done
done
{
  echo "# Subject-wise folds: E* on neutral clips of subjects left out of training"
  echo
  echo "Made by \`experiments/subject-folds/run.sh\` on $(date -u +%Y-%m-%d): $folds folds of CMU subjects (a subject's fold"
  echo "drawn from its name, \`data.split.by: subject\`), each fold's subjects held out of both data sets."
  echo "Test MSE is over the held-out subjects' frames (the paper's 0.0131 for the autoencoder and 0.0286"
  echo "fine-tuned were on random frames of seen subjects). Mean E* angle: over the joints the model splits"
  echo "and the frames of each held-out neutral clip, then over clips; lower is better (neutral motion)."
  echo
  echo "| config | fold | held-out subjects | neutral clips | autoencoder test MSE | fine-tuned test MSE | mean E* angle (degrees) |"
  echo "|---|---|---|---|---|---|---|"
  awk -F'\t' '{ printf "| %s | %s | %s | %s | %.4f | %.4f | %s |\n", $1, $2, $3, $4, $5, $6, $7 }' "$rows"
  echo
  echo "| config | folds measured | mean over them: autoencoder test MSE | fine-tuned test MSE | mean E* angle (degrees, weighted by clips) |"
  echo "|---|---|---|---|---|"
  awk -F'\t' -v folds="$folds" '{ n[$1]++; a[$1] += $5; f[$1] += $6; e[$1] += $7 * $4; c[$1] += $4 }
    END { for (k in n) printf "| %s | %d of %d | %.4f | %.4f | %.2f |\n", k, n[k], folds, a[k] / n[k], f[k] / n[k], c[k] ? e[k] / c[k] : 0 }' "$rows" | sort
} > experiments/subject-folds/results.md
echo "experiments/subject-folds/results.md written"
