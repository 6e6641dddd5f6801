#!/usr/bin/env bash
# What reduced precision costs: real CMU clips split with the network in float16 and in bfloat16
# (decouple split --precision), against the same split in float32. Per layer (B = network.bvh,
# B' = mechanics.bvh with the foot fix, E* = expression.bvh), the mean and the largest joint-angle
# change (decouple compare) over every joint and frame of every clip. One table per model: the
# shipped model (float16 weights, so float16 arithmetic loses nothing more) and any others given,
# such as a training run's float32 model. Writes experiments/precision/results.md. About half a
# minute per model.
#
#   experiments/precision/run.sh [MODEL...]   # from the repository root; the shipped model by default
set -euo pipefail
cd "$(dirname "$0")/../.."
bin=build/bin/decouple
data=${DECOUPLE_DATA_DIR:-../shared/mocap}
[ -x "$bin" ] || { echo "run.sh: error: $bin not found; build first (scripts/test.sh)" >&2; exit 1; }
models=("$@")
[ ${#models[@]} -gt 0 ] || models=(models/cmu-neutral-300.dcm)
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
clips=$(ls "$data"/neutral/*.bvh "$data"/expressive/*.bvh | sort)
[ -n "$clips" ] || { echo "run.sh: error: no clips in $data/neutral or $data/expressive" >&2; exit 1; }
# The precisions this CPU runs (a fallback to float32 prints a note).
reduced=""
for p in float16 bfloat16; do
  if "$bin" check "${models[0]}" --precision "$p" 2>&1 | grep -q 'note:'; then
    echo "run.sh: this CPU cannot run $p; it is left out" >&2
  else
    reduced+="$p "
  fi
done
# Frames weigh equally within a clip, clips equally across clips: the mean is over clip-joint means.
summary() {
  cat "$out/$1"/*."$2"."$3".csv | awk -F, '$1 != "joint" && $1 != "all joints" { s += $2; c++; if ($3 > m) m = $3 } END { printf "%.4f | %.3f", s / c, m }'
}
{
  echo "# Reduced precision: how far float16 and bfloat16 move the layers from float32"
  echo
  echo "$(echo "$clips" | wc -l) CMU clips ($(ls "$data"/neutral/*.bvh | wc -l) neutral, $(ls "$data"/expressive/*.bvh | wc -l) expressive), split with \`decouple split --precision\`; each layer compared joint by joint with the float32 split (\`decouple compare\`). B is the network's prediction, B' the body mechanics after the foot fix, E* the expressiveness. Angles in degrees: the mean is over the joints of every clip (each joint's mean over its frames), the largest over every joint and frame."
  echo
  echo "Machine: $(grep -m1 'model name' /proc/cpuinfo | sed 's/.*: //'), the network on $("$bin" check "${models[0]}" | grep '^network' | sed 's/.* on //')."
} > "$out/results.md"
for model in "${models[@]}"; do
  m=$(basename "$(dirname "$model")")-$(basename "$model" .dcm)
  mkdir -p "$out/$m"
  for clip in $clips; do
    name=$(basename "$clip" .bvh)
    for p in float32 $reduced; do "$bin" split "$model" "$clip" --precision "$p" --out "$out/$m/$name.$p" > /dev/null; done
    for p in $reduced; do
      for layer in network mechanics expression; do
        "$bin" compare "$out/$m/$name.float32/$layer.bvh" "$out/$m/$name.$p/$layer.bvh" --csv "$out/$m/$name.$p.$layer.csv" > /dev/null
      done
    done
  done
  {
    echo
    echo "## \`$model\` (weights stored in $("$bin" check "$model" | awk '/^weights/ { print $2 }'))"
    echo
    echo "| precision | B mean | B largest | B' mean | B' largest | E* mean | E* largest |"
    echo "|---|---|---|---|---|---|---|"
    for p in $reduced; do echo "| $p | $(summary "$m" "$p" network) | $(summary "$m" "$p" mechanics) | $(summary "$m" "$p" expression) |"; done
    echo
    echo "Where each layer moves most (clip, joint, degrees):"
    echo
    for p in $reduced; do
      for layer in network mechanics expression; do
        for f in "$out/$m"/*."$p".$layer.csv; do awk -F, -v c="$(basename "$f" ".$p.$layer.csv")" '$1 != "joint" && $1 != "all joints" { print $3, c, $1 }' "$f"; done |
          sort -g | tail -1 | awk -v p="$p" -v l="$layer" '{ printf "- %s, %s: %s %s, %.3f\n", p, l, $2, $3, $1 }'
      done
    done
  } >> "$out/results.md"
done
echo >> "$out/results.md"
echo "Reproduce: \`experiments/precision/run.sh ${models[*]}\`." >> "$out/results.md"
cp "$out/results.md" experiments/precision/results.md
cat experiments/precision/results.md
