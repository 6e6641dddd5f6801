#!/usr/bin/env bash
# Styles on the Bandai Namco clips (../shared/mocap/bandai/styles: walk, run, dash and walk-back,
# each in up to 15 styles; MANIFEST.tsv gives content and style), split by two models: the shipped
# CMU model through the skeleton mapping (as it is, calibrated and adapted to the actor on one
# neutral walk), and one trained here on Bandai's own neutral clips
# (experiments/styles/bandai.yaml; the clips are CC BY-NC 4.0, so that model is for evaluation only
# and stays under runs/). Per model and style: the mean E* angle; style recognition accuracy
# (decouple-train style, leave-one-content-out) on O, B', E* and on mixes of walk_normal's
# mechanics with each style's walk expression; foot-skate ratio of O, B' and the mixes; CC and
# SC++ of the mixes (decouple metrics: pose distance to walk_normal and to the style's walk).
# Writes experiments/styles/RESULTS.md and accuracy.png. A few minutes.
#
#   experiments/styles/run.sh      # from the repository root, after scripts/test.sh built it
set -euo pipefail
cd "$(dirname "$0")/../.."
bin=build/bin/decouple
train=build/bin/decouple-train
data=${DECOUPLE_DATA_DIR:-../shared/mocap}
styles=$data/bandai/styles
here=experiments/styles
for b in "$bin" "$train"; do [ -x "$b" ] || { echo "run.sh: error: $b not found; build first (scripts/test.sh)" >&2; exit 1; }; done
[ -f "$styles/MANIFEST.tsv" ] || { echo "run.sh: error: $styles/MANIFEST.tsv not found (set DECOUPLE_DATA_DIR)" >&2; exit 1; }
. experiments/common.sh
need jq gnuplot


# analyse MODEL OUT [ACTOR]: every style clip split by MODEL (with the actor calibration ACTOR
# when given), the mixes, the classifier; OUT/section.md holds the model's tables and
# OUT/style.json the accuracies.
analyse() {
  local model=$1 out=$2 actor=()
  [ -n "${3:-}" ] && actor=(--actor "$3")
  local table=$out/style.tsv rows=$out/rows.tsv mixes=$out/mixes.tsv
  local neutral_walk="" file content style clip name dir f angle entry nf cc sc apart
  local walk_of_style=()
  rm -rf "$out" && mkdir -p "$out/split" "$out/mix"
  printf 'file\tcontent\tstyle\tlayer\n' > "$table"
  : > "$rows"  # style, content, O skate, B' skate, mean E* angle: one line per clip
  while IFS=$'\t' read -r file content style _; do
    [ "$file" = file ] && continue
    clip=$styles/$file
    name=$(basename "$file" .bvh)
    dir=$out/split/$name
    "$bin" split "$model" "$clip" "${actor[@]}" --out "$dir" > /dev/null
    printf '%s\t%s\t%s\tO\n%s\t%s\t%s\tB'"'"'\n%s\t%s\t%s\tE*\n' "$(realpath "$clip")" "$content" "$style" \
      "$(realpath "$dir/mechanics.bvh")" "$content" "$style" "$(realpath "$dir/expression.bvh")" "$content" "$style" >> "$table"
    f=$(floor_of "$clip")
    # Mean E* angle over the joints the model splits (the hips row, which carries O, left out).
    angle=$(awk -F, 'NR > 2 { n++; a += $4 } END { printf "%.3f", a / n }' "$dir/activity.csv")
    printf '%s\t%s\t%s\t%s\t%s\n' "$style" "$content" "$(skate "$clip" "$f")" "$(skate "$dir/mechanics.bvh" "$f")" "$angle" >> "$rows"
    if [ "$content" = walk ] && [[ "$file" == *_001.bvh ]]; then
      if [ "$style" = normal ]; then neutral_walk=$clip; else walk_of_style+=("$style=$clip"); fi
    fi
  done < "$styles/MANIFEST.tsv"
  [ -n "$neutral_walk" ] || { echo "run.sh: error: no walk_normal clip in $styles/MANIFEST.tsv" >&2; exit 1; }
  # Mixes: walk_normal's mechanics with each style's walk expression, looped to its length.
  : > "$mixes"  # style, skate, CC, SC++, the style walk's own distance to walk_normal
  nf=$(floor_of "$neutral_walk")
  for entry in "${walk_of_style[@]}"; do
    style=${entry%%=*} clip=${entry#*=}
    "$bin" mix "$model" --mechanics "$neutral_walk" --expression "$clip" --length loop "${actor[@]}" \
      ${3:+--expression-actor "$3"} -o "$out/mix/$style.bvh" > /dev/null
    printf '%s\twalk\t%s\tmix\n' "$(realpath "$out/mix/$style.bvh")" "$style" >> "$table"
    cc=$("$bin" metrics --json "$out/mix/$style.bvh" --against "$neutral_walk" | jq -r '.against.pose_distance_m')
    sc=$("$bin" metrics --json "$out/mix/$style.bvh" --against "$clip" | jq -r '.against.pose_distance_m')
    apart=$("$bin" metrics --json "$clip" --against "$neutral_walk" | jq -r '.against.pose_distance_m')
    printf '%s\t%s\t%s\t%s\t%s\n' "$style" "$(skate "$out/mix/$style.bvh" "$nf")" "$cc" "$sc" "$apart" >> "$mixes"
  done
  "$train" style "$table" --json "$out/style.json" > "$out/style.md"
  {
    echo "#### Style recognition"
    echo
    cat "$out/style.md"
    echo
    echo "#### Per style"
    echo
    echo "Mean E* angle over the split joints and frames (degrees); foot-skate ratio of the originals and of B' (each clip on its"
    echo "own floor, B' on its input's), means over the style's clips; then the mix of walk_normal's mechanics with the style's"
    echo "walk expression: its foot-skate ratio (on walk_normal's floor; walk_normal's own is $(num "$(skate "$neutral_walk" "$nf")")), CC (pose distance to"
    echo "walk_normal, metres summed over the joints), SC++ (to the style's walk), and for scale the distance between the style's"
    echo "walk and walk_normal themselves."
    echo
    echo "| style | clips | mean E* (deg) | skate O | skate B' | mix skate | mix CC (m) | mix SC++ (m) | style walk to walk_normal (m) |"
    echo "|---|---|---|---|---|---|---|---|---|"
    for style in $(cut -f1 "$rows" | sort -u); do
      IFS=$'\t' read -r n e o b <<< "$(awk -F'\t' -v s="$style" '$1 == s { n++; o += $3; b += $4; e += $5 } END { printf "%d\t%.2f\t%.4f\t%.4f", n, e / n, o / n, b / n }' "$rows")"
      m=$(awk -F'\t' -v s="$style" '$1 == s { printf "%.4f\t%.3f\t%.3f\t%.3f", $2, $3, $4, $5 }' "$mixes")
      if [ -n "$m" ]; then IFS=$'\t' read -r ms cc sc apart <<< "$m"; else ms=- cc=- sc=- apart=-; fi
      echo "| $style | $n | $e | $o | $b | $ms | $cc | $sc | $apart |"
    done
    echo
    awk -F'\t' '{ o += $3; b += $4; e += $5; n++ } END { printf "Over all %d clips: mean E* %.2f degrees; foot-skate ratio %.4f for O, %.4f for B'"'"'.", n, e / n, o / n, b / n }' "$rows"
    awk -F'\t' '{ s += $2; c += $3; t += $4; n++ } END { printf " The %d mixes: foot-skate %.4f, CC %.3f m, SC++ %.3f m.\n", n, s / n, c / n, t / n }' "$mixes"
  } > "$out/section.md"
}

analyse models/cmu-neutral-300.dcm runs/styles/cmu
# The same, calibrated to the Bandai actor on one neutral walk (experiments/calibration's take).
mkdir -p runs/styles
"$bin" calibrate models/cmu-neutral-300.dcm "$data/bandai/neutral/dataset-1_walk_normal_001.bvh" -o runs/styles/bandai_actor.yaml > /dev/null
analyse models/cmu-neutral-300.dcm runs/styles/cmu-calibrated runs/styles/bandai_actor.yaml
# And the model adapted to the actor on the same walk (decouple adapt), split without --actor.
"$bin" adapt models/cmu-neutral-300.dcm "$data/bandai/neutral/dataset-1_walk_normal_001.bvh" -o runs/styles/bandai_person.dcm > /dev/null
analyse runs/styles/bandai_person.dcm runs/styles/cmu-adapted
# The Bandai model: trained once (kept when its run is finished, resumed when interrupted).
bandai_run=runs/train/bandai-styles
if [ ! -f "$bandai_run/model.dcm" ]; then
  if [ -f "$bandai_run/config.yaml" ]; then "$train" --resume "$bandai_run"; else "$train" "$here/bandai.yaml"; fi
fi
analyse "$bandai_run/model.dcm" runs/styles/bandai

s=$bandai_run/summary.json
{
  echo "# Styles on the Bandai Namco clips: where the style goes, and what mixing it costs the feet"
  echo
  echo "Made by \`experiments/styles/run.sh\` on $(date -u +%Y-%m-%d) on the $(($(wc -l < "$styles/MANIFEST.tsv") - 1)) clips of \`bandai/styles\` (CC BY-NC 4.0: evaluation"
  echo "only), split by two models: the shipped CMU model through the skeleton mapping, and one trained on Bandai's 7 neutral"
  echo "clips ($(jq .data.neutral_frames "$s") frames at 30 Hz; \`experiments/styles/bandai.yaml\`, never shipped; fine-tuned test MSE"
  echo "$(num "$(field "$s" finetune test_mse)") on its held-out neutral clips). $(machine "$s") The classifier runs on one LibTorch thread."
  echo
  echo "Style recognition: a classifier over 0.5 s windows of per-joint rotation statistics (mean and spread of each joint's"
  echo "quaternion, its angular speed), trained and tested leave-one-content-out: trained on three of walk, run, dash and"
  echo "walk-back, tested on the fourth, so it recognises a style in a motion it never saw in that style. \"Trained on the"
  echo "layer\" learns from that layer's own windows, \"trained on O\" from the originals' (the mixes are all walks, so they"
  echo "have only that). Chance is one in $(jq -r '.layers[0].styles' runs/styles/cmu/style.json)."
  echo
  echo "![Style recognition accuracy per layer and model, beside chance](accuracy.png)"
  echo
  echo "## The shipped CMU model (\`models/cmu-neutral-300.dcm\`), through the skeleton mapping"
  echo
  cat runs/styles/cmu/section.md
  echo
  echo "## The shipped CMU model calibrated to the Bandai actor"
  echo
  echo "\`decouple calibrate\` on one neutral walk (\`bandai/neutral/dataset-1_walk_normal_001.bvh\`), then every split and mix"
  echo "with \`--actor\` (and \`--expression-actor\`): the actor's constant posture removed before the activity filter."
  echo
  cat runs/styles/cmu-calibrated/section.md
  echo
  echo "## The shipped CMU model adapted to the Bandai actor"
  echo
  echo "\`decouple adapt\` on the same walk (the model's output layer refitted to it, runtime/adapt.h), then every split and"
  echo "mix with that model and no \`--actor\`."
  echo
  cat runs/styles/cmu-adapted/section.md
  echo
  echo "## A model of Bandai's own neutral clips (\`experiments/styles/bandai.yaml\`)"
  echo
  cat runs/styles/bandai/section.md
} > runs/styles/RESULTS.md

# Per layer: accuracy within (CMU, Bandai), trained on O (CMU, Bandai), chance.
for m in cmu bandai; do
  jq -r '.layers[] | "\"\(.layer)\" \(.accuracy_within // "NaN") \(.accuracy_from_original // "NaN") \(.chance)"' "runs/styles/$m/style.json" > "runs/styles/$m.dat"
done
paste -d' ' runs/styles/cmu.dat runs/styles/bandai.dat | awk '{ print $1, $2, $6, $3, $7, $4 }' > runs/styles/accuracy.dat
gnuplot <<PLOT
set terminal pngcairo size 820,460 font 'sans,11'
set output 'runs/styles/accuracy.png'
set title 'Style recognition, leave-one-content-out (Bandai styles)'
set style data histograms
set style histogram clustered gap 1
set style fill solid 0.8 border -1
set yrange [0:1]
set ylabel 'accuracy'
set grid ytics
set key top right
plot 'runs/styles/accuracy.dat' using 2:xtic(1) title 'CMU model, trained on the layer', '' using 3 title 'Bandai model, trained on the layer', \
     '' using 4 title 'CMU model, trained on O', '' using 5 title 'Bandai model, trained on O', '' using 6 with lines lw 2 dt 2 title 'chance'
PLOT
mv runs/styles/accuracy.png "$here/accuracy.png"
cp runs/styles/RESULTS.md "$here/RESULTS.md"
cat "$here/RESULTS.md"
