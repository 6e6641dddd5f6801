#!/usr/bin/env bash
# A 20-minute take split in bounded memory. The take is made from the real CMU clips (120 Hz,
# neutral and expressive): their motion lines one after another, over and over, to 144,000 frames
# under the first clip's header. It is split by the shipped model twice, by the streaming split
# (the default for a BVH file on the model's skeleton) and by the whole clip in memory
# (--in-memory), each timed by /usr/bin/time; then every number of the two sets of files is
# compared. Writes experiments/long-take/results.md. About a minute; the take is 50 MB in a
# temporary folder.
#
#   experiments/long-take/run.sh [PRECISION]   # from the repository root; float32 by default
set -euo pipefail
cd "$(dirname "$0")/../.."
bin=build/bin/decouple
model=models/cmu-neutral-300.dcm
data=${DECOUPLE_DATA_DIR:-../shared/mocap}
precision=${1:-float32}
frames=144000
[ -x "$bin" ] || { echo "run.sh: error: $bin not found; build first (scripts/test.sh)" >&2; exit 1; }
. experiments/common.sh
need /usr/bin/time awk
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
clips=$(ls "$data"/neutral/*.bvh "$data"/expressive/*.bvh | sort)
first=$(echo "$clips" | head -1)
# The take: the first clip's hierarchy, then motion lines cycled from every clip.
{
  sed -n '1,/^MOTION/p' "$first"
  echo "Frames: $frames"
  echo "Frame Time: 0.0083333"
  # Enough rounds of every clip, read by one awk that stops at the frame count (no pipe to cut).
  rounds=$(for c in $clips; do awk '/^Frames:/ { print $2; exit }' "$c"; done | awk -v n="$frames" '{ s += $1 } END { print int(n / s) + 1 }')
  # shellcheck disable=SC2086
  awk -v n="$frames" 'FNR == 1 { f = 0 } f && NF { print; if (++k == n) exit } /^Frame Time/ { f = 1 }' $(for _ in $(seq "$rounds"); do echo $clips; done)
} > "$out/take.bvh"
echo "take: $(du -h "$out/take.bvh" | cut -f1), $frames frames"
# run NAME ARGS...: split the take, keeping wall seconds and peak memory (MB) in $out/NAME.time.
run() {
  local name=$1
  shift
  /usr/bin/time -v "$bin" split "$model" "$out/take.bvh" --precision "$precision" --out "$out/$name" "$@" > /dev/null 2> "$out/$name.time"
  awk -F': ' '/Elapsed \(wall clock\)/ { n = split($2, t, ":"); s = t[n] + (n > 1 ? 60 * t[n - 1] : 0) } /Maximum resident/ { m = $2 / 1024 }
    END { printf "%.2f %.0f\n", s, m }' "$out/$name.time"
}
read -r stream_s stream_mb < <(run stream)
read -r whole_s whole_mb < <(run whole --in-memory)
echo "streaming: $stream_s s, $stream_mb MB; whole clip: $whole_s s, $whole_mb MB"
# The largest difference between the two splits' numbers, over every value of a file.
largest() {
  paste -d' ' <(awk 'f { print } /^Frame Time/ { f = 1 }' "$out/stream/$1") <(awk 'f { print } /^Frame Time/ { f = 1 }' "$out/whole/$1") |
    awk '{ n = NF / 2; for (i = 1; i <= n; i++) { d = $i - $(i + n); if (d < 0) d = -d; if (d > m) m = d } } END { printf "%.2g\n", m }'
}
largest_csv() {
  paste -d, "$out/stream/$1" "$out/whole/$1" | awk -F, 'NR > 1 { n = NF / 2; for (i = 1; i <= n; i++) { d = $i - $(i + n); if (d < 0) d = -d; if (d > m) m = d } } END { printf "%.2g\n", m }'
}
{
  echo "# A 20-minute take in bounded memory"
  echo
  echo "A $frames-frame take at 120 Hz (20 minutes, $(du -h "$out/take.bvh" | cut -f1)), made from the $(echo "$clips" | wc -l) CMU clips of \`$data/neutral\` and \`expressive\` cycled, split by \`$model\` in $precision (\`decouple split\`, with the foot fix). Wall time and peak resident memory from \`/usr/bin/time -v\`."
  echo
  echo "| split | wall time (s) | peak memory (MB) |"
  echo "|---|---|---|"
  echo "| streaming (default) | $stream_s | $stream_mb |"
  echo "| whole clip (\`--in-memory\`) | $whole_s | $whole_mb |"
  echo
  echo "Largest difference between the two, over every number of each file (BVH values have 6 decimals, the per-frame activity 3):"
  echo
  echo "| mechanics.bvh | expression.bvh | network.bvh | expression.activity.csv | activity.csv |"
  echo "|---|---|---|---|---|"
  echo "| $(largest mechanics.bvh) | $(largest expression.bvh) | $(largest network.bvh) | $(largest_csv expression.activity.csv) | $(largest_csv activity.csv) |"
  echo
  echo "Machine: $(nproc) cores ($(grep -m1 'model name' /proc/cpuinfo | sed 's/.*: //')); network $("$bin" check "$model" --precision "$precision" 2>/dev/null | grep '^network' | sed 's/network *//')."
  echo "Reproduce: \`experiments/long-take/run.sh $precision\`."
} > experiments/long-take/results.md
cat experiments/long-take/results.md
