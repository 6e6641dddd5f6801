#!/usr/bin/env bash
# Actor calibration (decouple calibrate, --actor) on people the shipped model never saw: per clip
# the mean E* angle over the joints the model splits, without and with the performer's
# calibration, and how well expressive clips separate from neutral ones (AUC of that score).
#  - Bandai Namco (one actor, another rig): calibrated on one neutral walk
#    (bandai/neutral/dataset-1_walk_normal_001.bvh), scored on its other neutral clips (walks in
#    other directions, a run, a dash: other contents), its expressive clips, and each of the 15
#    styles of bandai/styles against its normal clips, pooled and within each content (walk,
#    walk-back, run, dash), with how fast each take travels; the walks again calibrated on the
#    other normal walk.
#  - HDM05 (three actors, CMU's ASF/AMC skeleton): each calibrated on its first jog, scored on its
#    other jogs; CMU's new subject 69 calibrated on one walk, scored on the other.
#  - Bandai again, each neutral clip with a calibration on its six other neutral clips, each
#    expressive one on all seven: several kinds of motion in one calibration, which follows them.
#  - Each Bandai style clip calibrated on itself: what an automatic calibration from the clip's own
#    frames could do at best, and which styles it would erase.
# Writes experiments/calibration/results.md (and runs/calibration/rows.tsv).
#
#   experiments/calibration/run.sh [MODEL]     # from the repository root, after scripts/test.sh built it
set -euo pipefail
cd "$(dirname "$0")/../.."
. experiments/common.sh
bin=build/bin/decouple
model=${1:-models/cmu-neutral-300.dcm}
data=${DECOUPLE_DATA_DIR:-../shared/mocap}
need_built_data bandai hdm05
out=runs/calibration
rm -rf "$out" && mkdir -p "$out"
rows="$out/rows.tsv"
: > "$rows"

# score CLIP [ACTOR]: the clip's mean E* angle (degrees) over the joints the model splits (the hips
# row, which carries O, left out), as experiments/bandai scores it; with ACTOR, then a tab and 1 when
# the split warned that CLIP moves unlike every take of the calibration (0 when it did not).
score() {
  local dir="$out/split"
  rm -rf "$dir"
  if ! "$bin" split "$model" "$1" --out "$dir" ${2:+--actor "$2"} > /dev/null 2> "$out/split.err"; then
    cat "$out/split.err" >&2
    return 1
  fi
  awk -F, 'NR > 2 { n++; s += $4 } END { printf "%.3f", s / n }' "$dir/activity.csv"
  if [ -n "${2:-}" ]; then printf '\t%d' "$(grep -c 'unlike every take' "$out/split.err" || true)"; fi
  echo
}
# row GROUP SET CLIP ACTOR PERSON: one line of rows.tsv: group, set, clip, E* without and with
# ACTOR, whether the calibrated split warned (score), and E* split by PERSON, the model adapted to
# the same takes (decouple adapt) in place of the shipped one.
row() {
  printf '%s\t%s\t%s\t%s\t%s\t%s\n' "$1" "$2" "$(basename "$3")" "$(score "$3")" "$(score "$3" "$4")" "$(model=$5 score "$3")" >> "$rows"
}
# person TAKE... -o OUT: the model adapted to TAKEs (decouple adapt, its default strength).
person() { "$bin" adapt "$model" "$@" > /dev/null; }

# bandai_speed CLIP: how fast a Bandai take travels (m/s): the path of the hips over the floor in
# steps of 5 frames, over the take's length. Bandai's files are in centimetres; joint_Root never
# turns, and it carries the travel in some takes, Hips in the others, so their positions add.
bandai_speed() {
  awk '/^Frame Time/ { dt = $3; m = 1; next }
    m { n++; x[n] = $1 + $7; z[n] = $3 + $9 }
    END { for (i = 6; i <= n; i++) d += sqrt((x[i] - x[i - 5]) ^ 2 + (z[i] - z[i - 5]) ^ 2) / 5; printf "%.2f", d / 100 / (dt * (n - 1)) }' "$1"
}
speeds="$out/speeds.tsv"  # clip, content, speed of every Bandai style clip scored
: > "$speeds"

echo "== Bandai: calibrated on one neutral walk"
bandai_actor="$out/bandai.yaml"
calibration_take="$data/bandai/neutral/dataset-1_walk_normal_001.bvh"
"$bin" calibrate "$model" "$calibration_take" -o "$bandai_actor" > "$out/bandai-calibrate.txt" 2>&1
bandai_person="$out/bandai.dcm"
person "$calibration_take" -o "$bandai_person"
for clip in "$data"/bandai/neutral/*.bvh; do
  [ "$clip" = "$calibration_take" ] || row bandai neutral "$clip" "$bandai_actor" "$bandai_person"
done
for clip in "$data"/bandai/expressive/*.bvh; do row bandai expressive "$clip" "$bandai_actor" "$bandai_person"; done
tail -n +2 "$data/bandai/styles/MANIFEST.tsv" | while IFS=$'\t' read -r file content style _; do
  printf '%s\t%s\t%s\n' "$(basename "$file")" "$content" "$(bandai_speed "$data/bandai/styles/$file")" >> "$speeds"
  [ "$(basename "$file")" = "$(basename "$calibration_take")" ] && continue  # normal's are listed as ../neutral/...
  row "bandai-styles" "$style" "$data/bandai/styles/$file" "$bandai_actor" "$bandai_person"
done

echo "== Bandai walks again, calibrated on the other normal walk (the long one is then scored)"
other_walk="$data/bandai/neutral/dataset-1_walk_normal_002.bvh"
"$bin" calibrate "$model" "$other_walk" -o "$out/bandai-walk2.yaml" > /dev/null 2>&1
person "$other_walk" -o "$out/bandai-walk2.dcm"
tail -n +2 "$data/bandai/styles/MANIFEST.tsv" | while IFS=$'\t' read -r file content style _; do
  [ "$content" = walk ] && [ "$(basename "$file")" != "$(basename "$other_walk")" ] || continue
  row "bandai-walks2" "$style" "$data/bandai/styles/$file" "$out/bandai-walk2.yaml" "$out/bandai-walk2.dcm"
done

echo "== Bandai: each neutral clip scored with a calibration on the other six (walks, a run, a dash)"
mkdir -p "$out/loo"  # loo/NAME.yaml: the calibration on every neutral clip but NAME (the styles' normal takes reuse it)
for clip in "$data"/bandai/neutral/*.bvh; do
  others=()
  for c in "$data"/bandai/neutral/*.bvh; do [ "$c" = "$clip" ] || others+=("$c"); done
  "$bin" calibrate "$model" "${others[@]}" -o "$out/loo/$(basename "$clip" .bvh).yaml" > /dev/null 2>&1
  person "${others[@]}" -o "$out/loo/$(basename "$clip" .bvh).dcm"
  row bandai-loo neutral "$clip" "$out/loo/$(basename "$clip" .bvh).yaml" "$out/loo/$(basename "$clip" .bvh).dcm"
done
# ... and each expressive clip with one on all seven: several kinds of motion, which the
# calibration follows frame by frame.
"$bin" calibrate "$model" "$data"/bandai/neutral/*.bvh -o "$out/seven.yaml" > /dev/null 2>&1
person "$data"/bandai/neutral/*.bvh -o "$out/seven.dcm"
for clip in "$data"/bandai/expressive/*.bvh; do row bandai-loo expressive "$clip" "$out/seven.yaml" "$out/seven.dcm"; done
# ... and the styles likewise: each styled clip on all seven, each normal one on the six others.
tail -n +2 "$data/bandai/styles/MANIFEST.tsv" | while IFS=$'\t' read -r file content style _; do
  actor="$out/seven"
  [ "$style" = normal ] && actor="$out/loo/$(basename "$file" .bvh)"  # normal's are ../neutral/...
  row "bandai-styles7" "$style" "$data/bandai/styles/$file" "$actor.yaml" "$actor.dcm"
done

echo "== Bandai styles, each clip calibrated on itself (what an automatic --actor could do at best)"
tail -n +2 "$data/bandai/styles/MANIFEST.tsv" | while IFS=$'\t' read -r file content style _; do
  "$bin" calibrate "$model" "$data/bandai/styles/$file" -o "$out/self.yaml" > /dev/null 2>&1
  person "$data/bandai/styles/$file" -o "$out/self.dcm"
  row "bandai-self" "$style" "$data/bandai/styles/$file" "$out/self.yaml" "$out/self.dcm"
done

echo "== CMU subject 69 (never trained on): calibrated on walk 69_01, scored on walk 69_02"
"$bin" calibrate "$model" "$data/asf-amc/69/69_01.amc" -o "$out/cmu69.yaml" > /dev/null 2>&1
person "$data/asf-amc/69/69_01.amc" -o "$out/cmu69.dcm"
row cmu-69 neutral "$data/asf-amc/69/69_02.amc" "$out/cmu69.yaml" "$out/cmu69.dcm"

echo "== HDM05: each actor calibrated on their first jog"
for dir in "$data"/hdm05/*/; do
  actor=$(basename "$dir")
  takes=("$dir"*.amc)
  "$bin" calibrate "$model" "${takes[0]}" -o "$out/hdm05-$actor.yaml" > "$out/hdm05-$actor-calibrate.txt" 2>&1
  person "${takes[0]}" -o "$out/hdm05-$actor.dcm"
  for clip in "${takes[@]:1}"; do row "hdm05-$actor" neutral "$clip" "$out/hdm05-$actor.yaml" "$out/hdm05-$actor.dcm"; done
done

# auc GROUP POSITIVE NEGATIVE COLUMN [unwarned]: the AUC of rows of set POSITIVE (or of every set
# but NEGATIVE, for "others") against rows of set NEGATIVE in GROUP by the score in COLUMN (4
# uncalibrated, 5 calibrated, 7 adapted): the chance a positive scores higher. With "unwarned", only the clips
# whose calibrated split did not warn that they move unlike the calibration.
auc() {
  awk -F'\t' -v g="$1" -v p="$2" -v n="$3" -v c="$4" -v only="${5:-}" '
    only == "unwarned" && $6 != 0 { next }
    $1 == g && ($2 == p || (p == "others" && $2 != n)) { pos[++np] = $c } $1 == g && $2 == n { neg[++nn] = $c }
    END { for (i = 1; i <= np; i++) for (j = 1; j <= nn; j++) s += (pos[i] > neg[j]) + 0.5 * (pos[i] == neg[j]); printf "%.3f", s / (np * nn) }' "$rows"
}
mean() { awk -F'\t' -v g="$1" -v p="$2" -v c="$3" '$1 ~ g && $2 == p { n++; s += $c } END { printf "%.2f", s / n }' "$rows"; }
count() { awk -F'\t' -v g="$1" -v p="$2" '$1 ~ g && $2 == p { n++ } END { print n + 0 }' "$rows"; }
# warned GROUP SET FLAG: how many rows of set SET (every set but normal for "others") in GROUP have the
# warning flag FLAG (1: the calibrated split warned the clip moves unlike the calibration).
warned() {
  awk -F'\t' -v g="$1" -v p="$2" -v w="$3" '$1 == g && ($2 == p || (p == "others" && $2 != "normal")) && $6 == w { n++ } END { print n + 0 }' "$rows"
}
# The styles against the normal take of the same content (walk, walk-back, run, dash): whether a
# style lifts E* where the motion is the same, and whether the score follows how fast a take goes.
# content_table GROUP [COLUMN NAME]: GROUP's styled clips against the normal clip(s) of the same
# content, uncalibrated and by COLUMN (5, calibrated, by default; 7 adapted) named NAME.
content_table() {
  local column=${2:-5} name=${3:-calibrated}
  echo "| content | styled clips | normal speed (m/s) | styled faster | normal E* uncalibrated / $name | styled above normal, uncalibrated | $name | AUC uncalibrated / $name |"
  echo "|---|---|---|---|---|---|---|---|"
  awk -F'\t' -v group="$1" -v column="$column" 'FNR == NR { speed[$1] = $3; next }
    $1 == group { split($3, p, "_"); c = p[2]; k = ++n[c]; st[c, k] = $2; u[c, k] = $4; v[c, k] = $column; sp[c, k] = speed[$3] }
    END {
      for (c in n) {
        line = ""; styled = faster = 0; pu = pv = 0; pairs = 0; nu = nv = ns = ""; nn = 0
        for (i = 1; i <= n[c]; i++) if (st[c, i] == "normal") { nn++; nu = nu (nn > 1 ? ", " : "") u[c, i]; nv = nv (nn > 1 ? ", " : "") v[c, i]; ns = ns (nn > 1 ? ", " : "") sp[c, i] }
        for (i = 1; i <= n[c]; i++) {
          if (st[c, i] == "normal") continue
          styled++
          for (j = 1; j <= n[c]; j++) {
            if (st[c, j] != "normal") continue
            pairs++; faster += sp[c, i] > sp[c, j]
            pu += (u[c, i] > u[c, j]) + 0.5 * (u[c, i] == u[c, j]); pv += (v[c, i] > v[c, j]) + 0.5 * (v[c, i] == v[c, j])
          }
        }
        all_pairs += pairs; all_u += pu; all_v += pv
        printf "| %s | %d | %s | %d of %d | %s / %s | %d of %d | %d of %d | %.3f / %.3f |\n", c, styled, ns, faster, pairs, nu, nv, pu, pairs, pv, pairs, pu / pairs, pv / pairs
      }
      printf "| every content | | | | | %d of %d | %d of %d | %.3f / %.3f |\n", all_u, all_pairs, all_v, all_pairs, all_u / all_pairs, all_v / all_pairs
    }' "$speeds" "$rows" | sort -t'|' -k2,2 | awk '/every content/ { last = $0; next } { print } END { print last }'
}
content_section() {
  echo "Styles against the normal take of the same content (each styled clip against the normal clip(s)"
  echo "of its content; speed: how fast the take travels, from the hips' path). The pooled figures above mix"
  echo "contents, and a normal dash scores above most styled walks."
  echo
  content_table bandai-styles
  echo
  echo "The same with the model adapted to the walk instead (\`decouple adapt\`):"
  echo
  content_table bandai-styles 7 adapted
  echo
  echo "The walks once more with the roles of the two normal walks swapped (calibrated on the short"
  echo "\`dataset-1_walk_normal_002\`, 31 frames, against the long \`_001\`, 195 frames): styled walks above the"
  echo "normal one (AUC against one take: the share of the $(awk -F'\t' '$1 == "bandai-walks2" && $2 != "normal"' "$rows" | wc -l) styled walks above it): $(auc bandai-walks2 others normal 4) uncalibrated, $(auc bandai-walks2 others normal 5) calibrated, $(auc bandai-walks2 others normal 7) adapted."
}

{
  echo "# Actor calibration on people the model never saw"
  echo
  echo "Made by \`experiments/calibration/run.sh\` with \`$model\` on $(date -u +%Y-%m-%d). Score per clip: the mean"
  echo "angle of E* over the joints the model splits and the frames (degrees; on neutral clips lower is better)."
  echo "Calibrated: \`decouple calibrate\` on one neutral take of the same person, then \`split --actor\`; the"
  echo "calibration take itself is never scored."
  echo
  echo "Adapted: \`decouple adapt\` on the same takes (the model's output layer refitted to them, a model of"
  echo "that person), then \`split\` with that model and no \`--actor\`."
  echo
  echo "| clips | count | mean E* uncalibrated | mean E* calibrated | mean E* adapted |"
  echo "|---|---|---|---|---|"
  for set in neutral expressive; do echo "| Bandai $set | $(count '^bandai$' $set) | $(mean '^bandai$' $set 4) | $(mean '^bandai$' $set 5) | $(mean '^bandai$' $set 7) |"; done
  styled_mean() { awk -F'\t' -v c="$1" '$1 == "bandai-styles" && $2 != "normal" { n++; s += $c } END { printf "%.2f", s / n }' "$rows"; }
  echo "| Bandai styles (all 15, every content) | $(awk -F'\t' '$1 == "bandai-styles" && $2 != "normal"' "$rows" | wc -l) | $(styled_mean 4) | $(styled_mean 5) | $(styled_mean 7) |"
  three() { echo "$(mean "$1" "$2" 4) | $(mean "$1" "$2" 5) | $(mean "$1" "$2" 7)"; }
  echo "| Bandai styles: normal | $(count '^bandai-styles$' normal) | $(three '^bandai-styles$' normal) |"
  echo "| Bandai neutral, each calibrated on the six others | $(count '^bandai-loo$' neutral) | $(three '^bandai-loo$' neutral) |"
  echo "| Bandai expressive, calibrated on all seven neutral clips | $(count '^bandai-loo$' expressive) | $(three '^bandai-loo$' expressive) |"
  echo "| CMU subject 69's walk 69_02 (calibrated on 69_01) | $(count '^cmu-69$' neutral) | $(three '^cmu-69$' neutral) |"
  echo "| HDM05 neutral jogs (3 actors) | $(count '^hdm05' neutral) | $(three '^hdm05' neutral) |"
  echo
  echo "Separation (AUC of the clip score; 0.5 is chance, 1 every styled clip above every neutral one):"
  echo
  echo "| positives against negatives | uncalibrated | calibrated | adapted |"
  echo "|---|---|---|---|"
  echo "| Bandai expressive against Bandai neutral | $(auc bandai expressive neutral 4) | $(auc bandai expressive neutral 5) | $(auc bandai expressive neutral 7) |"
  echo "| the same, only the clips the walk's calibration serves (no warning that they move unlike it: $(warned bandai neutral 0) of $(count '^bandai$' neutral) neutral, $(warned bandai expressive 0) of $(count '^bandai$' expressive) expressive) | $(auc bandai expressive neutral 4 unwarned) | $(auc bandai expressive neutral 5 unwarned) | $(auc bandai expressive neutral 7 unwarned) |"
  echo "| Bandai styles against normal, every style pooled, one walk | $(auc bandai-styles others normal 4) | $(auc bandai-styles others normal 5) | $(auc bandai-styles others normal 7) |"
  echo "| the same, only the clips the walk's calibration serves ($(warned bandai-styles others 0) of $(awk -F'\t' '$1 == "bandai-styles" && $2 != "normal"' "$rows" | wc -l) styled, $(warned bandai-styles normal 0) of $(count '^bandai-styles$' normal) normal) | $(auc bandai-styles others normal 4 unwarned) | $(auc bandai-styles others normal 5 unwarned) | $(auc bandai-styles others normal 7 unwarned) |"
  echo "| the same, calibrated on several contents (expressive on all seven neutral clips, neutral on the six others) | $(auc bandai-loo expressive neutral 4) | $(auc bandai-loo expressive neutral 5) | $(auc bandai-loo expressive neutral 7) |"
  echo "| Bandai styles against normal, calibrated on several contents (styled on all seven, normal on the six others) | $(auc bandai-styles7 others normal 4) | $(auc bandai-styles7 others normal 5) | $(auc bandai-styles7 others normal 7) |"
  for style in $(awk -F'\t' '$1 == "bandai-styles" && $2 != "normal" { print $2 }' "$rows" | sort -u); do
    echo "| Bandai $style against normal | $(auc bandai-styles "$style" normal 4) | $(auc bandai-styles "$style" normal 5) | $(auc bandai-styles "$style" normal 7) |"
  done
  echo
  content_section
  echo
  echo "The same calibrated on several contents (each styled clip on all seven neutral clips, each normal"
  echo "one on the six others): the calibration follows the motion, so a dash takes the normal dash's constant."
  echo
  content_table bandai-styles7
  echo
  echo "The same adapted to several contents (\`decouple adapt\` on the same takes):"
  echo
  content_table bandai-styles7 7 adapted
  echo
  echo "Each Bandai style clip calibrated on itself (an upper bound for an automatic calibration from the"
  echo "clip's own frames): the constant part of every style goes with the person's."
  echo
  echo "| style | clips | mean E* uncalibrated | calibrated on itself | adapted to itself |"
  echo "|---|---|---|---|---|"
  awk -F'\t' '$1 == "bandai-self" { n[$2]++; u[$2] += $4; c[$2] += $5; a[$2] += $7 } END { for (s in n) printf "| %s | %d | %.2f | %.2f | %.2f |\n", s, n[s], u[s] / n[s], c[s] / n[s], a[s] / n[s] }' "$rows" | sort
  echo
  echo "Styles against normal, calibrated on itself: AUC $(auc bandai-self others normal 5) (uncalibrated $(auc bandai-self others normal 4), adapted to itself $(auc bandai-self others normal 7))."
  echo
  echo "Per clip (Bandai neutral and expressive, Bandai neutral calibrated on the others (bandai-loo), HDM05):"
  echo
  echo "| group | set | clip | E* uncalibrated | E* calibrated | E* adapted |"
  echo "|---|---|---|---|---|---|"
  awk -F'\t' '$1 != "bandai-styles" && $1 != "bandai-self" && $1 != "bandai-walks2" { printf "| %s | %s | %s | %s | %s | %s |\n", $1, $2, $3, $4, $5, $7 }' "$rows"
  echo
  echo "The Bandai calibration (\`decouple calibrate\`'s table):"
  echo
  grep '^|' "$out/bandai-calibrate.txt"
} > experiments/calibration/results.md
echo "experiments/calibration/results.md: $(wc -l < "$rows") clips scored"
