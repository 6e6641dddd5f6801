#!/usr/bin/env bash
# Coverage-guided fuzzing of one input reader with clang's libFuzzer, AddressSanitizer and UBSan.
#
#   scripts/fuzz.sh TARGET SECONDS [LIBFUZZER_OPTION...]
#   scripts/fuzz.sh all SECONDS        every target in turn, SECONDS each (what CI runs)
#
# Targets: bvh (the BVH file reader and writer), bvh_stream (the live stream's header and line
# readers), asf_amc (CMU's skeleton and motion files), gltf (the glTF reader and writer), model
# (the .dcm loader), config (YAML configs and --set), user_files (joint maps and
# actor calibrations). Builds build-fuzz/ with
# clang (scripts/setup.sh installs it), seeds a working corpus in build-fuzz/corpus/TARGET from the
# project's own fixtures and ../shared/mocap, runs for SECONDS and prints executions, executions per
# second and coverage. Exits non-zero when a crash, leak or sanitizer report was found; the input
# that caused it is saved as build-fuzz/crash-TARGET-* to replay with
# `build-fuzz/fuzz/fuzz_TARGET FILE`.
set -euo pipefail
cd "$(dirname "$0")/.."

if [ $# -lt 2 ]; then sed -n '2,14p' "$0"; exit 2; fi
target=$1 seconds=$2
shift 2
case "$seconds" in ''|*[!0-9]*) echo "fuzz.sh: error: SECONDS must be a whole number, got '$seconds'" >&2; exit 2 ;; esac
targets=(bvh bvh_stream asf_amc gltf model config user_files)
if [ "$target" = all ]; then
  for t in "${targets[@]}"; do "$0" "$t" "$seconds" "$@"; done
  exit 0
fi
known=0
for t in "${targets[@]}"; do [ "$t" = "$target" ] && known=1; done
if [ $known = 0 ]; then echo "fuzz.sh: error: unknown target '$target' (targets: ${targets[*]}, all)" >&2; exit 2; fi

bash scripts/setup.sh --no-training > /dev/null  # clang and libFuzzer, if missing
build=build-fuzz
if [ ! -f "$build/CMakeCache.txt" ]; then
  mkdir -p "$build"
  CXX=clang++ cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DDECOUPLE_BUILD_FUZZERS=ON \
    -DDECOUPLE_BUILD_TRAINING=OFF -DDECOUPLE_BUILD_TESTS=OFF -DDECOUPLE_BUILD_BENCHMARKS=OFF > "$build/configure.log" || {
    tail -20 "$build/configure.log" >&2; exit 1; }
fi
cmake --build "$build" -j"$(nproc)" --target "fuzz_$target" > "$build/build-$target.log" 2>&1 || {
  tail -20 "$build/build-$target.log" >&2; exit 1; }

# The seed corpus: small valid inputs of each kind, made or kept by the project itself, plus a few
# real clips (read in place, never copied into the tree).
corpus="$build/corpus/$target"
mkdir -p "$corpus"
data=${DECOUPLE_DATA_DIR:-../shared/mocap}
case "$target" in
  bvh|bvh_stream)
    if [ ! -d "$build/seed-clips" ]; then
      build_bin=$(ls build/bin/decouple 2>/dev/null || true)
      if [ -n "$build_bin" ]; then
        "$build_bin" synth --out "$build/seed-clips" --neutral 2 --expressive 1 --seconds 1 --fps 30 > /dev/null
      else
        mkdir -p "$build/seed-clips"
      fi
    fi
    find "$build/seed-clips" -name '*.bvh' -size -64k -exec cp {} "$corpus/" \;
    # Real rigs cut to their first 10 frames (Frames: rewritten), so the seeds stay small and fast:
    # CMU, Bandai (6 channels on every joint), Mixamo (prefixed names), SFU, MocapBank (CRLF).
    for f in "$data"/neutral/02_01.bvh "$data"/bandai/neutral/dataset-1_dash_normal_001.bvh "$data"/other-rigs/*/*.bvh; do
      [ -f "$f" ] || continue
      awk 'BEGIN { m = 0 } /^Frames:/ { print "Frames: 10"; next } { print } /^Frame Time/ { m = 1; n = 0; next } m { if (++n >= 10) exit }' \
        "$f" > "$corpus/seed-$(basename "$f")"
    done ;;
  asf_amc)
    # Real CMU pairs, the motion cut to its first 5 frames.
    for asf in "$data"/asf-amc/02/02.asf "$data"/asf-amc/49/49.asf; do
      [ -f "$asf" ] || continue
      amc=$(ls "$(dirname "$asf")"/*.amc | head -1)
      { cat "$asf"; echo "%%AMC%%"; awk '/^[0-9]+$/ { if (++n > 5) exit } { print }' "$amc"; } > "$corpus/seed-$(basename "$amc" .amc)"
    done ;;
  gltf)
    # Real clips cut to 10 frames, written as .glb and .gltf by the tool itself.
    build_bin=$(ls build/bin/decouple 2>/dev/null || true)
    for f in "$data"/neutral/02_01.bvh "$data"/bandai/neutral/dataset-1_dash_normal_001.bvh; do
      [ -n "$build_bin" ] && [ -f "$f" ] || continue
      awk 'BEGIN { m = 0 } /^Frames:/ { print "Frames: 10"; next } { print } /^Frame Time/ { m = 1; n = 0; next } m { if (++n >= 10) exit }' \
        "$f" > "$build/seed-gltf.bvh"
      "$build_bin" convert "$build/seed-gltf.bvh" -o "$corpus/seed-$(basename "$f" .bvh).glb" > /dev/null
      "$build_bin" convert "$build/seed-gltf.bvh" -o "$corpus/seed-$(basename "$f" .bvh).gltf" > /dev/null
    done ;;
  model) cp tests/data/*.dcm "$corpus/" ;;
  user_files)
    # A saved mapping of a Mixamo rig, actor calibrations of one take and of two, and a hand-written joint map.
    build_bin=$(ls build/bin/decouple 2>/dev/null || true)
    if [ -n "$build_bin" ] && [ -f "$data/other-rigs/mixamo/Gangnam-Style.bvh" ]; then
      "$build_bin" map models/cmu-neutral-300.dcm "$data/other-rigs/mixamo/Gangnam-Style.bvh" --save-map "$build/seed-map.yaml" > /dev/null
      { printf 'm'; cat "$build/seed-map.yaml"; } > "$corpus/seed-map"
    fi
    if [ -n "$build_bin" ] && [ -f "$data/neutral/02_01.bvh" ]; then
      "$build_bin" calibrate models/cmu-neutral-300.dcm "$data/neutral/02_01.bvh" -o "$build/seed-actor.yaml" > /dev/null 2>&1
      { printf 'a'; cat "$build/seed-actor.yaml"; } > "$corpus/seed-actor"
      # Two takes: the format that follows the motion (motion_features, each take's motion and offsets).
      "$build_bin" calibrate models/cmu-neutral-300.dcm "$data/neutral/02_01.bvh" "$data/neutral/02_02.bvh" -o "$build/seed-actor2.yaml" > /dev/null 2>&1
      { printf 'a'; cat "$build/seed-actor2.yaml"; } > "$corpus/seed-actor2"
    fi
    printf 'mjoints:\n  LeftUpLeg: thigh_l\nrest: auto\nunits: 0\nup: auto\n' > "$corpus/seed-joints" ;;
  config)
    for f in configs/*.yaml experiments/*/config*.yaml; do
      [ -f "$f" ] && { echo "network.hidden=50;run.seed=3"; cat "$f"; } > "$corpus/$(basename "$f")"
    done ;;
esac

log="$build/fuzz-$target.log"
status=0
started=$(date +%s)
"$build/fuzz/fuzz_$target" "$corpus" -max_total_time="$seconds" -max_len=65536 -timeout=10 -rss_limit_mb=4096 \
  -artifact_prefix="$build/crash-$target-" -print_final_stats=1 "$@" > "$log" 2>&1 || status=$?
runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | cut -d' ' -f2)
features=$(grep -o 'ft: [0-9]*' "$log" | tail -1 | cut -d' ' -f2)
elapsed=$(( $(date +%s) - started ))
echo "fuzz_$target: ${runs:-0} executions in ${elapsed} s (${rate:-0}/s), coverage ${cov:-?} edges, ${features:-?} features, corpus $(ls "$corpus" | wc -l) inputs"
if [ $status -ne 0 ]; then
  echo "fuzz_$target: FAILED (exit $status); the report:" >&2
  grep -E "ERROR|SUMMARY|runtime error|Test unit written" "$log" | head -10 >&2
  exit 1
fi
