#!/usr/bin/env bash
# A fuzzing campaign: libFuzzer targets (scripts/fuzz.sh) for SECONDS each or until each has run
# MAX_RUNS inputs, whichever comes first, then experiments/fuzzing/RESULTS.md with executions,
# executions per second, coverage, corpus size and crashes, beside the machine, compiler and date.
#
#   experiments/fuzzing/run.sh [SECONDS] [MAX_RUNS] [PARALLEL] [TARGET...]
#                                       # defaults 1800, 10000000, 1, every target
#
# PARALLEL targets run at once (one core each); the corpora in build-fuzz/corpus/ grow from run to
# run. A crash stops that target and is listed with the input that caused it. Each target's latest
# result is kept in runs/fuzzing/, so rerunning some targets (after a fix) rewrites their rows and
# keeps the others'.
set -euo pipefail
cd "$(dirname "$0")/../.."
seconds=${1:-1800} max_runs=${2:-10000000} parallel=${3:-1}
shift $(( $# < 3 ? $# : 3 ))
out=experiments/fuzzing/RESULTS.md
targets=(bvh bvh_stream model config)
run_targets=("$@")
[ ${#run_targets[@]} -gt 0 ] || run_targets=("${targets[@]}")
logs=runs/fuzzing
mkdir -p "$logs"

start=$(date -u +"%Y-%m-%d %H:%M UTC")
# Build every target first (one configure, then the targets share the sanitized libraries).
scripts/fuzz.sh bvh 1 > /dev/null
running=0
for t in "${run_targets[@]}"; do
  ( scripts/fuzz.sh "$t" "$seconds" -runs="$max_runs" > "$logs/$t.out" 2>&1; echo $? > "$logs/$t.status"
    echo "$(date -u +"%Y-%m-%d %H:%M UTC"), $seconds s or $max_runs inputs" > "$logs/$t.when" ) &
  running=$((running + 1))
  if [ "$running" -ge "$parallel" ]; then wait -n || true; running=$((running - 1)); fi
done
wait

{
  echo "# Fuzzing campaign"
  echo
  echo "Made by \`experiments/fuzzing/run.sh SECONDS MAX_RUNS PARALLEL [TARGET...]\` (last run started $start): each target"
  echo "for SECONDS or MAX_RUNS inputs, whichever came first, PARALLEL at a time (one core each, so the rates are"
  echo "per core), with clang's libFuzzer, AddressSanitizer and UndefinedBehaviorSanitizer (\`scripts/fuzz.sh\`),"
  echo "every library instrumented for coverage; \"finished\" is when and with which limits each target's row was made."
  echo "Seeds: the project's synthetic clips, real clips of five rigs cut to 10 frames, \`tests/data/*.dcm\`, \`configs/*.yaml\`."
  echo
  echo "Machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), $(nproc) cores;"
  echo "$(clang++ --version | head -1); $(date -u +%Y-%m-%d)."
  echo
  echo "| target | what it reads | finished | executions | executions/s | coverage (edges) | features | corpus | result |"
  echo "|---|---|---|---|---|---|---|---|---|"
  for t in "${targets[@]}"; do
    case $t in
      bvh) what="BVH files: reader, then writer and reader again" ;;
      bvh_stream) what="live stream: header, then frame lines" ;;
      model) what="model files (.dcm), checksum fixed up, then verified and run" ;;
      config) what="YAML configs and --set assignments" ;;
    esac
    line=$(grep "^fuzz_$t:" "$logs/$t.out" 2>/dev/null | tail -1 || true)
    runs=$(sed -n 's/.*: \([0-9]*\) executions.*/\1/p' <<< "$line")
    rate=$(sed -n 's/.*(\([0-9]*\)\/s).*/\1/p' <<< "$line")
    cov=$(sed -n 's/.*coverage \([0-9?]*\) edges.*/\1/p' <<< "$line")
    ft=$(sed -n 's/.*edges, \([0-9?]*\) features.*/\1/p' <<< "$line")
    corpus=$(sed -n 's/.*corpus \([0-9]*\) inputs.*/\1/p' <<< "$line")
    status=$(cat "$logs/$t.status" 2>/dev/null || echo 1)
    if [ "$status" = 0 ]; then result="no crash"; else result="**crash**: $(grep -m1 -E 'ERROR|runtime error' "$logs/$t.out" | cut -c1-120)"; fi
    echo "| \`fuzz_$t\` | $what | $(cat "$logs/$t.when" 2>/dev/null || echo "not run") | ${runs:-?} | ${rate:-?} | ${cov:-?} | ${ft:-?} | ${corpus:-?} | $result |"
  done
  echo
  if [ -f experiments/fuzzing/findings.md ]; then cat experiments/fuzzing/findings.md; echo; fi
  echo "Replay an input with \`build-fuzz/fuzz/fuzz_TARGET FILE\`; crashes are saved as \`build-fuzz/crash-TARGET-*\`."
} > "$out.tmp"
mv "$out.tmp" "$out"
cat "$out"
for t in "${run_targets[@]}"; do [ "$(cat "$logs/$t.status")" = 0 ] || exit 1; done
