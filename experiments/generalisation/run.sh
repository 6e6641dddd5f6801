#!/usr/bin/env bash
# Generalisation across people (issue 26): subject-wise cross-validation of people.yaml (every
# person in ../shared/mocap on CMU's skeleton) with decouple-train cv, 4 folds, each lever of
# train-time generalisation off (the baseline) or on, one at a time. Writes
# experiments/generalisation/results.md from the cv.json files, and copies the baseline's cv.png.
#
#   experiments/generalisation/run.sh                    # the baseline (about 75 minutes on 2 cores)
#   experiments/generalisation/run.sh baseline mirror    # the baseline and the mirroring lever
#   experiments/generalisation/run.sh --report           # results.md from the runs made so far
#
# Levers: mirror (data.*.mirror), proportions (data.*.proportion_copies), balance
# (data.balance_subjects). network.dropout needs a mini-batch optimiser in the correlation and
# fine-tuning stages, so it is not a lever of this SCG recipe. Runs go to
# runs/generalisation/<lever>-cv; a finished fold is kept, an interrupted one resumed.
set -euo pipefail
cd "$(dirname "$0")/../.."
source experiments/common.sh
need jq
bin=build/bin
[ -x "$bin/decouple-train" ] || { echo "run.sh: error: $bin/decouple-train not found; build first (scripts/test.sh)" >&2; exit 1; }
config=experiments/generalisation/people.yaml
out=experiments/generalisation
report_only=false
levers=()
for a in "$@"; do
  case "$a" in --report) report_only=true ;; *) levers+=("$a") ;; esac
done
[ ${#levers[@]} -gt 0 ] || levers=(baseline)

sets_of() {
  case "$1" in
    baseline) echo "--set run.name=people" ;;
    mirror) echo "--set run.name=mirror --set data.neutral.mirror=true --set data.unlabeled.mirror=true" ;;
    proportions) echo "--set run.name=proportions --set data.neutral.proportion_copies=2 --set data.unlabeled.proportion_copies=1" ;;
    balance) echo "--set run.name=balance --set data.balance_subjects=true" ;;
    *) echo "run.sh: error: unknown lever '$1' (baseline, mirror, proportions, balance)" >&2; exit 1 ;;
  esac
}

if ! $report_only; then
  for lever in "${levers[@]}"; do
    # shellcheck disable=SC2046
    "$bin/decouple-train" cv "$config" --folds 4 $(sets_of "$lever")
  done
fi

{
  echo "# Generalisation across people: subject-wise folds of every person in ../shared/mocap"
  echo
  echo "Made by \`experiments/generalisation/run.sh\` on $(date -u +%Y-%m-%d) from \`decouple-train cv $config --folds 4\`:"
  echo "14 people (CMU's 11 in their ASF/AMC trials, HDM05's 3), each held out in exactly one fold, the shipped"
  echo "model's recipe otherwise. Mean E* in degrees over the held-out people's neutral clips (lower is better:"
  echo "they have no expression), as they are and calibrated on another neutral clip of the same person; AUC of"
  echo "their expressive clips against their neutral ones (1 is perfect, 0.5 chance), within each fold's model"
  echo "and pooled over the folds. Every number is in each run's cv.md and cv.json."
  echo
  echo "| lever | neutral clips | mean E* | calibrated | AUC within folds | calibrated | AUC pooled | training minutes |"
  echo "|---|---|---|---|---|---|---|---|"
  for cv in runs/generalisation/*-cv/cv.json; do
    [ -f "$cv" ] || continue
    name=$(basename "$(dirname "$cv")" -cv)
    [ "$name" = people ] && name=baseline
    jq -r --arg name "$name" '.pooled as $p | ([.per_fold[].train_seconds] | add / 60) as $m |
      "| \($name) | \($p.neutral_clips) | \($p.neutral_e_deg * 100 | round / 100) | \($p.neutral_e_calibrated_deg * 100 | round / 100) | \($p.auc_within_folds // "-" | if type == "number" then (. * 1000 | round / 1000) else . end) | \($p.auc_within_folds_calibrated // "-" | if type == "number" then (. * 1000 | round / 1000) else . end) | \($p.auc * 1000 | round / 1000) | \($m | round) |"' "$cv"
  done
  base=runs/generalisation/people-cv/cv.json
  if [ -f "$base" ]; then
    echo
    echo "The baseline per person (neutral clips: count, mean E*, calibrated; expressive clips: count, mean E*):"
    echo
    echo "| person | fold | neutral | mean E* | calibrated | expressive | mean E* |"
    echo "|---|---|---|---|---|---|---|"
    jq -r '.per_fold[] | .fold as $f | .clips | group_by(.subject)[] |
      (map(select(.expressive | not))) as $n | (map(select(.expressive))) as $e |
      ($n | map(.e_calibrated_deg | select(. != null))) as $c |
      "| \(.[0].subject) | \($f) | \($n | length) | \(if ($n | length) > 0 then ($n | map(.e_deg) | add / length * 100 | round / 100) else "-" end) | \(if ($c | length) > 0 then ($c | add / length * 100 | round / 100) else "-" end) | \($e | length) | \(if ($e | length) > 0 then ($e | map(.e_deg) | add / length * 100 | round / 100) else "-" end) |"' "$base"
    cp runs/generalisation/people-cv/cv.png "$out/baseline.png"
  fi
  echo
  echo "Reading (the baseline, 2026-12-20). Against the issue's targets (neutral E* at most 3.5 degrees"
  echo "uncalibrated and 2.0 calibrated, AUC at least 0.97): 8.95 and 7.63 degrees, AUC 0.957 within folds. Three"
  echo "folds of four are far better than the 7.41 of the older three-fold study (experiments/subject-folds), but"
  echo "the fold that holds subject 16 out loses 53 of the 92 neutral trials, and its people score 10.6 degrees;"
  echo "49 (a dancer, 19.5 degrees neutral) and 09 (14.2) lead the rest. Calibration on one other neutral clip"
  echo "helps most people (HDM_bk 6.87 to 2.34, HDM_dg 5.26 to 2.48, 07 4.48 to 1.91) and hurts three whose"
  echo "two clips differ in content (09, 13, HDM_bd): one take of a kind does not carry to another, as the issue"
  echo "warned. 05 and 06 have a single neutral clip, so no calibrated score."
  echo
  echo "![Mean E* of the baseline's held-out people per fold](baseline.png)"
  echo
  echo "$(machine runs/generalisation/people-cv/fold0/summary.json)"
} > "$out/results.md.part"
mv "$out/results.md.part" "$out/results.md"
echo "wrote $out/results.md"
