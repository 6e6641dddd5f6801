#!/usr/bin/env bash
# Generalisation across people (issue 26): subject-wise cross-validation of people.yaml (every
# person in ../shared/mocap on CMU's skeleton) with decouple-train cv, 4 folds, each lever of
# train-time generalisation off (the baseline) or on, one at a time. Writes
# experiments/generalisation/results.md from the cv.json files, and copies the baseline's cv.png.
#
#   experiments/generalisation/run.sh                    # the baseline (about 3 minutes on 2 cores)
#   experiments/generalisation/run.sh baseline mirror    # the baseline and the mirroring lever
#   experiments/generalisation/run.sh --report           # results.md from the runs made so far
#   experiments/generalisation/run.sh --folds 7 mirror   # 7 folds (two people each), run "mirror-7folds"
#
# Levers: mirror (data.*.mirror), proportions (data.*.proportion_copies), balance
# (data.balance_subjects); clip-validation and frame-validation (data.split.validation_by: early
# stopping judged on unseen clips of the people trained on, or on their frames, instead of unseen
# people); noise-LEVEL (network.corruption.level, the autoencoder's denoising mask, 0.1 in the
# recipe); correlation-UNITS (network.correlation_hidden, 300 in the recipe); tempo-CHANGE
# (data.neutral.tempo_change: each neutral clip also 1 + CHANGE times faster and slower); seed-N (the seed that
# deals the people into folds and starts training, data.split.seed and run.seed, 1 in the recipe:
# how much the figures move with the folds' draw, not a lever). network.dropout and weight_decay need a mini-batch optimiser in the correlation and
# fine-tuning stages, so they are not levers of this SCG recipe. Runs go to
# runs/generalisation/<lever>-cv; a finished fold is kept, an interrupted one resumed. Three studies
# beside it, read in results.md: posture.py (how much of each joint is the person's own posture)
# and feature_offsets.py (calibration by an offset that follows the dynamics features; after
# run.sh mirror) and carry.py (which body parts' constants carry to another kind of motion; after
# run.sh mirror mirror+seed-N), each run with PYTHONPATH=build/python; contents.py (calibration
# within and across kinds of motion) enters results.md.
set -euo pipefail
cd "$(dirname "$0")/../.."
source experiments/common.sh
need jq
bin=build/bin
[ -x "$bin/decouple-train" ] || { echo "run.sh: error: $bin/decouple-train not found; build first (scripts/test.sh)" >&2; exit 1; }
config=experiments/generalisation/people.yaml
out=experiments/generalisation
report_only=false
folds=4
levers=()
while [ $# -gt 0 ]; do
  case "$1" in
    --report) report_only=true ;;
    --folds) folds=${2:?run.sh: error: --folds needs a number}; shift ;;
    *) levers+=("$1") ;;
  esac
  shift
done
[ ${#levers[@]} -gt 0 ] || levers=(baseline)

# The --set options of one lever, without the run's name.
lever_sets() {
  case "$1" in
    baseline) ;;
    mirror) echo "--set data.neutral.mirror=true --set data.unlabeled.mirror=true" ;;
    proportions) echo "--set data.neutral.proportion_copies=2 --set data.unlabeled.proportion_copies=1" ;;
    balance) echo "--set data.balance_subjects=true" ;;
    clip-validation) echo "--set data.split.validation_by=clip" ;;
    frame-validation) echo "--set data.split.validation_by=frame" ;;
    validation-*) for s in autoencoder correlation finetune; do echo "--set stages.$s.validation_fraction=${1#validation-}"; done ;;
    noise-*) echo "--set network.corruption.level=${1#noise-}" ;;
    correlation-*) echo "--set network.correlation_hidden=${1#correlation-}" ;;
    tempo-*) echo "--set data.neutral.tempo_change=${1#tempo-}" ;;
    seed-*) echo "--set data.split.seed=${1#seed-} --set run.seed=${1#seed-}" ;;
    *) echo "run.sh: error: unknown lever '$1' (baseline, mirror, proportions, balance, clip-validation, frame-validation, validation-SHARE, noise-LEVEL, correlation-UNITS, tempo-CHANGE, seed-N)" >&2; return 1 ;;
  esac
}

# The options of a run: levers joined by '+' (mirror+noise-0.2) all on, named after them; the
# baseline's run is "people".
sets_of() {
  local name=$1 part
  [ "$name" = baseline ] && name=people
  [ "$folds" = 4 ] || name="$name-${folds}folds"
  echo "--set run.name=$name"
  IFS=+ read -ra parts <<< "$1"
  for part in "${parts[@]}"; do lever_sets "$part" || return 1; done
}

if ! $report_only; then
  for lever in "${levers[@]}"; do sets_of "$lever" > /dev/null || exit 1; done
  for lever in "${levers[@]}"; do
    # shellcheck disable=SC2046
    "$bin/decouple-train" cv "$config" --folds "$folds" $(sets_of "$lever")
  done
fi

{
  echo "# Generalisation across people: subject-wise folds of every person in ../shared/mocap"
  echo
  echo "Made by \`experiments/generalisation/run.sh\` on $(date -u +%Y-%m-%d) from \`decouple-train cv $config --folds 4\`"
  echo "(a row named LEVER-Nfolds: \`--folds N\`, \`run.sh --folds N LEVER\`):"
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
    case "$name" in *seed-*) continue ;; esac  # draws of the folds: their own table below
    [ "$name" = people ] && name=baseline
    jq -r --arg name "$name" '.pooled as $p | ([.per_fold[].train_seconds] | add / 60) as $m |
      "| \($name) | \($p.neutral_clips) | \($p.neutral_e_deg * 100 | round / 100) | \($p.neutral_e_calibrated_deg * 100 | round / 100) | \($p.auc_within_folds // "-" | if type == "number" then (. * 1000 | round / 1000) else . end) | \($p.auc_within_folds_calibrated // "-" | if type == "number" then (. * 1000 | round / 1000) else . end) | \($p.auc * 1000 | round / 1000) | \($m | round) |"' "$cv"
  done
  base=runs/generalisation/mirror-cv/cv.json  # the shipped recipe: the baseline with mirroring
  # draws RECIPE DECIMALS JQ: one row per finished draw of the folds of RECIPE (seed 1: its own run,
  # seed N: RECIPE+seed-N), then their mean and range. JQ gives the row's figures from cv.json as
  # an array, DECIMALS how many decimals each gets (2 for degrees, 3 for AUCs, 0 for counts).
  draws() {
    local cv seed
    for cv in "runs/generalisation/$1-cv/cv.json" runs/generalisation/"$1"+seed-*-cv/cv.json; do
      [ -f "$cv" ] || continue
      jq -e '.folds == (.folds_planned // .folds)' "$cv" > /dev/null || continue  # a draw still running
      seed=$(basename "$(dirname "$cv")" -cv)
      seed=${seed#"$1"}
      seed=${seed#+seed-}
      jq -r --arg seed "${seed:-1}" "[\$seed] + ($3) | @tsv" "$cv"
    done | awk -F'\t' -v recipe="$1" -v decimals="$2" '
      BEGIN { columns = split(decimals, d, " ") + 1 }
      # Columns 2 on with their decimals; "-" for a figure the draw did not measure (-1: cv.json from before it).
      function cell(v, i) { return v < 0 ? "-" : sprintf("%." d[i - 1] "f", v) }
      { row = "| " recipe " | " $1; for (i = 2; i <= columns; i++) row = row " | " cell($i, i); print row " |"; n++
        for (i = 2; i <= columns; i++) { if ($i < 0) missing[i] = 1; s[i] += $i; if (n == 1 || $i < lo[i]) lo[i] = $i; if (n == 1 || $i > hi[i]) hi[i] = $i } }
      END { if (n < 2) exit
        mean = "| " recipe " | **mean of " n "**"; range = "| " recipe " | range"
        for (i = 2; i <= columns; i++) {
          if (d[i - 1] == 0) { mean = mean " |"; range = range " |"; continue }  # counts: no mean
          mean = mean " | " (missing[i] ? "-" : "**" cell(s[i] / n, i) "**")
          range = range " | " (missing[i] ? "-" : cell(lo[i], i) "-" cell(hi[i], i)) }
        print mean " |"; print range " |" }'
  }
  # The draws table's figures.
  calibrations='[([.per_fold[] | select(.score.auc != null and .score.auc >= 0)] | length),
    .pooled.neutral_e_deg, .pooled.neutral_e_calibrated_deg, .pooled.auc_within_folds, .pooled.auc_within_folds_calibrated, .pooled.auc,
    (.calibrated_on_the_most_alike_take.neutral_e_calibrated_deg // -1), (.calibrated_on_the_most_alike_take.auc_within_folds_calibrated // -1),
    .calibrated_on_every_other_take.neutral_e_calibrated_deg, .calibrated_on_every_other_take.auc_within_folds_calibrated]'
  # The adapted table's: each calibration on one take beside the model adapted to that take.
  adaptations='[.pooled.neutral_e_calibrated_deg, .pooled.auc_within_folds_calibrated,
    (.adapted_to_the_next_take.neutral_e_calibrated_deg // -1), (.adapted_to_the_next_take.auc_within_folds_calibrated // -1),
    .calibrated_on_the_most_alike_take.neutral_e_calibrated_deg, .calibrated_on_the_most_alike_take.auc_within_folds_calibrated,
    (.adapted_to_the_most_alike_take.neutral_e_calibrated_deg // -1), (.adapted_to_the_most_alike_take.auc_within_folds_calibrated // -1)]'
  if compgen -G "runs/generalisation/mirror+seed-*-cv/cv.json" > /dev/null; then
    echo
    echo "Draws of the folds (\`run.sh RECIPE+seed-N\`: the seed that deals the 14 people into 4 folds and starts"
    echo "training; seed 1 is the rows above). Only 05, 06 and 49 have expressive clips, so which folds hold both kinds,"
    echo "and with it the AUC within folds, changes with the draw. Calibrated: on one other neutral clip of the person"
    echo "(the next in order; the first for an expressive clip); on the most alike: on the other neutral clip whose mean"
    echo "hips' velocity features are nearest the scored clip's (one take, chosen as the README tells a user: like the"
    echo "takes they split); on every other: all their other neutral clips, the calibration following the motion (each"
    echo "frame the constants of the takes it moves like, \`decouple calibrate\` on several takes), all of them for an"
    echo "expressive clip. \"-\": a draw scored before that column existed:"
    echo
    echo "| recipe | seed | folds with both kinds | mean E* | calibrated | AUC within folds | calibrated | AUC pooled | calibrated on the most alike | AUC within folds | calibrated on every other | AUC within folds |"
    echo "|---|---|---|---|---|---|---|---|---|---|---|---|"
    for recipe in mirror mirror+correlation-100 mirror+tempo-0.25; do draws "$recipe" "0 2 2 3 3 3 2 3 2 3" "$calibrations"; done
  fi
  if [ -f "$base" ] && jq -e '.adapted_to_the_next_take' "$base" > /dev/null; then
    echo
    echo "Adapted instead of calibrated (\`decouple adapt\`, runtime/adapt.h: the fold's model with its output layer refitted"
    echo "to the one take, B toward its O, the weights held to the model's at strength 0.03, chosen on seed 1 in"
    echo "[adapt.md](adapt.md); no constant), on the takes of the draws table's calibrations, the next clip in order and"
    echo "the most alike:"
    echo
    echo "| recipe | seed | calibrated on the next clip | AUC within folds | adapted to it | AUC within folds | calibrated on the most alike | AUC within folds | adapted to it | AUC within folds |"
    echo "|---|---|---|---|---|---|---|---|---|---|"
    draws mirror "2 3 2 3 2 3 2 3" "$adaptations"
  fi
  if [ -f "$base" ] && jq -e '.finger_posture_model' "$base" > /dev/null; then
    echo
    echo "The shipped recipe (mirror) with the fingers' and thumbs' posture from each clip itself (the default,"
    echo "\`--finger-posture take\`, as above) and from the model (\`--finger-posture model\`):"
    echo
    echo "| fingers' posture | mean E* | calibrated | AUC within folds | calibrated | AUC pooled | calibrated |"
    echo "|---|---|---|---|---|---|---|"
    jq -r 'def r(d): if type == "number" then (. * d | round / d) else "-" end;
      (.pooled, .finger_posture_model) as $s | "| \(if $s == .pooled then "take (default)" else "model" end) | \($s.neutral_e_deg | r(100)) | \($s.neutral_e_calibrated_deg | r(100)) | \($s.auc_within_folds | r(1000)) | \($s.auc_within_folds_calibrated | r(1000)) | \($s.auc | r(1000)) | \($s.auc_calibrated | r(1000)) |"' "$base"
  fi
  if [ -f "$base" ] && jq -e '.calibrated_on_every_other_take' "$base" > /dev/null; then
    echo
    echo "The shipped recipe (mirror) calibrated on one other neutral clip of the person (the next in order, as above),"
    echo "on the one that moves most like the clip scored, and on every other one (all of them for an expressive clip;"
    echo "\`decouple calibrate\` takes several takes):"
    echo
    echo "| calibrated on | neutral clips | mean E* | AUC within folds | AUC pooled |"
    echo "|---|---|---|---|---|"
    jq -r 'def r(d): if type == "number" then (. * d | round / d) else "-" end;
      "| one other clip | \(.pooled.calibrated_neutral_clips) | \(.pooled.neutral_e_calibrated_deg | r(100)) | \(.pooled.auc_within_folds_calibrated | r(1000)) | \(.pooled.auc_calibrated | r(1000)) |",
      (.calibrated_on_the_most_alike_take // empty | "| the most alike other clip | \(.calibrated_neutral_clips) | \(.neutral_e_calibrated_deg | r(100)) | \(.auc_within_folds_calibrated | r(1000)) | \(.auc_calibrated | r(1000)) |"),
      "| every other clip | \(.calibrated_on_every_other_take.calibrated_neutral_clips) | \(.calibrated_on_every_other_take.neutral_e_calibrated_deg | r(100)) | \(.calibrated_on_every_other_take.auc_within_folds_calibrated | r(1000)) | \(.calibrated_on_every_other_take.auc_calibrated | r(1000)) |"' "$base"
  fi
  if [ -f "$base" ]; then
    echo
    echo "The shipped recipe (mirror) per person (neutral clips: count, mean E*, calibrated; expressive clips: count, mean E*):"
    echo
    echo "| person | fold | neutral | mean E* | calibrated | expressive | mean E* |"
    echo "|---|---|---|---|---|---|---|"
    jq -r '.per_fold[] | .fold as $f | .clips | group_by(.subject)[] |
      (map(select(.expressive | not))) as $n | (map(select(.expressive))) as $e |
      ($n | map(.e_calibrated_deg | select(. != null))) as $c |
      "| \(.[0].subject) | \($f) | \($n | length) | \(if ($n | length) > 0 then ($n | map(.e_deg) | add / length * 100 | round / 100) else "-" end) | \(if ($c | length) > 0 then ($c | add / length * 100 | round / 100) else "-" end) | \($e | length) | \(if ($e | length) > 0 then ($e | map(.e_deg) | add / length * 100 | round / 100) else "-" end) |"' "$base"
    cp runs/generalisation/mirror-cv/cv.png "$out/recipe.png"
    if jq -e '.pooled.neutral_joints' "$base" > /dev/null; then
      echo
      echo "Where the shipped recipe's held-out neutral E* is (every fold pooled; the 10 joints of largest mean E*, degrees):"
      echo
      echo "| joint | mean E* | calibrated |"
      echo "|---|---|---|"
      jq -r '.pooled.neutral_joints[:10][] | "| \(.joint) | \(.e_deg * 100 | round / 100) | \(.e_calibrated_deg // "-" | if type == "number" then (. * 100 | round / 100) else . end) |"' "$base"
    fi
    echo
    echo "Calibration within and across kinds of motion (\`contents.py\`): the shipped recipe's held-out neutral clips by"
    echo "their kind and that of the clip they were calibrated on (from asf-amc's MANIFEST; HDM05's are jogs):"
    echo
    python3 experiments/generalisation/contents.py "$base"
  fi
  echo
  echo "Reading (2026-12-21, scored with the fingers' and thumbs' posture from each clip, the split's default since"
  echo "then; frame-validation's folds were trained by older code, which the cv run refuses to rescore, so its row is"
  echo "the model's fingers). The baseline is the shipped model's former recipe with early stopping judged on people the"
  echo "stage does not train on (data.split.validation_by: subject, what a split by subject now does). Judged on random"
  echo "frames of the people it trains on (frame-validation, the code before 2026-12-21), the correlation and fine-tuning"
  echo "stages ran all 1000 epochs while the held-out people's error rose after 50-130 and 1-9: with the model's fingers"
  echo "8.95 degrees against 5.40, 7.63 against 3.38 calibrated, in 72 minutes against 2. Unseen clips of the trained"
  echo "people (clip-validation) stop early too but keep more people in training, and generalise worse (3.85 against"
  echo "3.23). Of the levers, mirroring every clip helps every fold (2.74, 1.99 calibrated, AUC 0.972 within folds);"
  echo "body-proportion copies and subject-balanced weights do not (3.21, 3.51); the denoising mask (0 or 0.2 against"
  echo "0.1) and one validation person instead of two neither. A smaller correlation network (100 units) with mirroring"
  echo "separates better (AUC 0.989, 0.980 calibrated) at a slightly higher E* (2.84, 2.00), and with the 0.2 mask too"
  echo "2.81, 2.01, AUC 0.991 and 0.983: differences of 0.1 degree and, over the two folds that hold expressive clips"
  echo "(31 clips), of 0.01-0.02 in AUC, inside what these folds resolve, so the shipped recipe stays the baseline with"
  echo "mirroring. Against the issue's targets (3.5 and 2.0 degrees, AUC 0.97 calibrated and not) it meets three:"
  echo "2.74, 1.99 and 0.972; calibrated AUC is 0.966. With 7 folds of two people each (\`run.sh --folds 7 mirror\`:"
  echo "every person still held out once, each fold trains on 12 people instead of 10 or 11, and three folds hold"
  echo "expressive clips instead of two) the same recipe scores 2.85, 1.99, AUC 0.974 and 0.979 calibrated, every"
  echo "target; that run was made after the 4-fold figures, so it shows how far the fold count moves them, not a"
  echo "choice made on it. Calibrated on every other neutral clip of the person instead of one (the table above), the"
  echo "neutral clips score higher (2.20 degrees: the offset is a mean over contents, and the next clip is often the"
  echo "same content) and the expressive ones stand further apart (AUC 0.986 within folds). Calibration on one other"
  echo "neutral clip helps most people and hurts"
  echo "those whose two clips differ in content (09, 13's squats, 49's leaps), as the issue warned: by kind of motion"
  echo "(the table above) a walk calibrated on a walk goes from 1.64 to 0.75 degrees and a run on a run from 4.16 to"
  echo "2.45, but a walk calibrated on a run from 1.13 to 4.35 and a run on a walk only from 6.54 to 6.32. Training minutes"
  echo "other than the baseline's were measured while other work ran on the machine."
  echo
  echo "Draws of the folds and a calibration that follows the motion (2026-12-21, the draws table). The recipe's own draw"
  echo "(seed 1) is one of five: over five, the shipped recipe scores 2.92 degrees uncalibrated (2.72-3.43), 1.92"
  echo "calibrated on every other neutral clip of the person (1.77-2.35), AUC 0.982 and 0.984 within folds: every target"
  echo "on average (3.5, 2.0, 0.97, 0.97), and per draw all but seed 1's calibrated AUC (0.969) and seed 4's calibrated"
  echo "E* (2.35: it holds subject 16, 53 of the 100 calibrated clips, out with 02 and 09). Calibrated on one other clip"
  echo "instead, the mean is 2.17 degrees and AUC 0.976: one take of another kind carries its constant to the wrong frames."
  echo "The every-other calibration follows the motion: \`decouple calibrate\` on several takes keeps each take's own"
  echo "constants and its mean of the hips' velocity features, and each frame removes the takes' constants weighted by a"
  echo "Gaussian of how far its motion is from each take's (one standard deviation of those features over the takes'"
  echo "frames, fixed before measuring). With one constant over every other clip the seed-1 figures were 2.20 degrees and"
  echo "AUC 0.986; following the motion 1.77 and 0.969. The smaller correlation network (mirror+correlation-100) scores the"
  echo "same over five draws (1.92 degrees, AUC 0.989, uncalibrated 2.98 against 2.92): the shipped recipe stays."
  echo
  echo "One take of the clip's kind, and a warning when there is none (2026-12-21, later). The next clip in order is"
  echo "often of another kind. Calibrated instead on the other neutral clip of the person whose mean hips' velocity"
  echo "features are nearest the clip's (one take still, chosen as the README tells a user to: like the takes they"
  echo "split), the five draws score 1.96 degrees (1.77-2.43) and AUC 0.989 within folds (0.978-0.999): both targets on"
  echo "average, and on every draw but seed 4 (2.43, subject 16 held out with 02 and 09 again). The draws retrained"
  echo "for it reproduce every earlier figure to the digit. By speed (the table above, seed 1): 13 of the 100 clips"
  echo "were calibrated on a clip that moves more than twice as fast or as slow (and by more than 0.25 actor heights a"
  echo "second) and lost by it, 4.16 to 5.04 degrees, 9 of them worse; the other 87 gained, 2.58 to 1.53, 4 worse. The"
  echo "rule was read off seed 1 and holds on the other draws (seed 2: 13 clips 3.86 to 4.52, 87 clips 2.59 to 1.49;"
  echo "seed 3: 4.26 to 5.18 and 2.62 to 1.70). So every split now warns when its clip moves unlike every take of its"
  echo "calibration (\`split\`, streamed or not, \`modulate\`, \`mix\`, \`blend\`, \`stream\`, Python, Blender). On"
  echo "Bandai's actor a calibration on its walk (0.93 heights a second) warns for its run (1.95) and dash (3.08), the two"
  echo "it cannot serve, and not for its forward and sideways walks; its backward walk (the same speed, the other way)"
  echo "is not told, though its constant does not carry either."
  echo ""
  echo "What of the constant carries across kinds of motion ([carry.md](carry.md), \`carry.py\`: the five draws'"
  echo "held-out clips calibrated on the next clip, and Bandai's actor on its walk). On the 65 clips whose split warns, a"
  echo "calibration moves the mean E* from 4.48 to 5.41 degrees, and the loss is in the arms (6.85 to 9.11) and hands"
  echo "(3.98 to 4.74), while the legs, spine and head still gain (2.97 to 2.84, 0.59 to 0.25, 2.31 to 1.86). On"
  echo "Bandai's run and dash the arms' constant carries in part instead (29.65 to 25.40: its actor runs as it walks,"
  echo "with straighter elbows than CMU's people), and its spine's does not (0.44 to 1.04). No rule by body part holds"
  echo "for both, so a split keeps every constant and warns. What the runs lack is runners in training (the last table"
  echo "above, over the draws): the runs of 09 and 16 held out score 3.64-5.61 degrees uncalibrated with a model trained"
  echo "on 12-14 runs and jogs of other people, and 8.71 with seed 4's, trained on 7 (02, 09, 16 and HDM_bk held out"
  echo "together), the draw that misses the calibrated target. Bandai's dash (3.08 heights a second) is faster than any"
  echo "CMU clip (at most 2.62)."
  echo ""
  echo "Each neutral clip also played faster and slower (2026-12-21, later; \`tempo-0.25\`: \`data.neutral.tempo_change\`,"
  echo "each clip also 1.25 times faster and slower, the same poses at speeds and step rates its people did not move"
  echo "at). Over the five draws it scores 2.87 degrees uncalibrated against the shipped recipe's 2.92, 2.17 calibrated"
  echo "on the next clip (2.17), 1.97 on the most alike (1.96) and 1.95 on every other (1.92), AUC within folds 0.979,"
  echo "0.978, 0.989 and 0.984 (0.982, 0.976, 0.989, 0.984): the same within the draws' spread. It helps the draw that"
  echo "trains on the fewest runs (seed 4: 3.43 to 3.28 uncalibrated, 2.80 to 2.65 calibrated) and costs seed 2 (1.88 to"
  echo "1.96). With the shipped model's recipe and it (trained for this, not shipped), \`experiments/calibration\` on"
  echo "Bandai's actor gives 0.729 for its expressive clips against its neutral ones calibrated on one walk (0.701"
  echo "with the shipped model), its dash 14.2 degrees calibrated (15.8) and its run 6.2 (7.4). The recipe is chosen on"
  echo "the folds, where it is a wash, and never on Bandai's clips, so it stays off."
  echo
  echo "Where the error is (2026-12-21). With the fingers' posture from the model, the four finger and thumb joints held"
  echo "15-16 degrees of held-out neutral E* each, 2.06 of the 4.64 mean over 30 joints. They are posture, not motion:"
  echo "in the neutral takes they stray 4 degrees from their mean within a take, 5-9 between a person's takes, and"
  echo "20-23 between people ([posture.md](posture.md), \`posture.py\`), so no model of motion can predict them for"
  echo "someone it never saw. So a split now takes their constant from the clip itself: at each frame the mean of"
  echo "their residual over the take so far, which a stream has too (\`--finger-posture take\`, the default; the table"
  echo "above compares it with \`--finger-posture model\`). The arms (upper arm, forearm, hand: 8-11 degrees, 6-9"
  echo "calibrated) are the rest of the excess: posture too (13-20 degrees between people) and arm swing that"
  echo "calibration by a constant cannot take out. A calibration now leaves out a joint that its take holds more than 90"
  echo "degrees off throughout: of 109 neutral takes of 15 people every joint's take mean is under 60 degrees but three"
  echo "(130-168: HDM_bd's first jog turns its left hand half a turn about the bone, and fingers of 08_10 and 49_05),"
  echo "which took HDM_bd's other jog from 1.9 to 8.5 degrees calibrated and now to 1.2. With the model's fingers, an"
  echo "offset that follows the dynamics features (per joint, log E = c + W f by ridge regression on the calibration"
  echo "take, [feature_offsets.md](feature_offsets.md)) calibrates to 2.33 degrees at lambda 1000 against 2.57 for the"
  echo "constant, with the same AUC (0.935 against 0.934), and worse at lambda 100 (2.85); lambda was chosen on these"
  echo "same folds, so the gain is at most that, and it is not in the product. What \`--actor auto\` would do, calibrate"
  echo "each clip on its own quietest quarter of 1 s windows with no calibration take, brings neutral clips to 1.37"
  echo "degrees but expressive ones from 18.8 to 11.0, and the AUC within folds from 0.979 to 0.886: it erases held"
  echo "styles, as the issue feared, so there is no \`--actor auto\`. On Bandai's actor (another lab and rig,"
  echo "[feature_offsets_bandai.md](feature_offsets_bandai.md), \`feature_offsets.py --bandai\`) an offset that follows"
  echo "the hips' velocity or every feature does not separate the styles better either: AUC 0.694-0.701 against 0.701"
  echo "for the constant from one walk, 0.750 against 0.738 from several contents. Its actor runs with straighter elbows"
  echo "than CMU's people (47-61 degrees against 87-121 at the same speed), which the model's B does not follow. From"
  echo "several contents, giving each frame the constants of the takes whose hips' velocity is nearest its own (a"
  echo "Gaussian of one standard deviation, fixed before measuring) does better: neutral clips 3.24 to 2.30 degrees, the"
  echo "dash 10.8 to 5.9, expressive ones kept (6.00), AUC 0.738 to 0.810. It is a study, not yet in \`calibrate\`."
  echo
  echo "![Mean E* of the shipped recipe's held-out people per fold](recipe.png)"
  echo
  echo "$(machine runs/generalisation/people-cv/fold0/summary.json)"
} > "$out/results.md.part"
mv "$out/results.md.part" "$out/results.md"
echo "wrote $out/results.md"
