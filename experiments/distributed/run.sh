#!/usr/bin/env bash
# Training on two processes against one, on this machine: the autoencoder stage of
# configs/paper.yaml (all 66 CMU clips) for a fixed number of epochs, with its own SCG and with
# Adam at batches of 128 and 1024, run by one process with 1 and with 2 threads and by
# `--nproc 2` (one thread each, the same global batch). Reports epochs per second, the speed-up and how far the final
# metrics are from the one-process run's. Each run is repeated and the median time taken, the
# three settings of a repeat one after another, so that a slow spell of this shared machine
# falls on all of them. Writes experiments/distributed/results.md. About 1 minute per repeat.
#
#   experiments/distributed/run.sh [EPOCHS [REPEATS]]    # from the repository root; 40 and 3 by default
set -euo pipefail
cd "$(dirname "$0")/../.."
bin=build/bin/decouple-train
epochs=${1:-40}
repeats=${2:-3}
[[ "$repeats" =~ ^[1-9][0-9]?$ ]] || { echo "run.sh: error: REPEATS '$repeats' is not a count from 1 to 99" >&2; exit 1; }
[ -x "$bin" ] || { echo "run.sh: error: $bin not found; build first (scripts/test.sh)" >&2; exit 1; }
. experiments/common.sh
need jq
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
# run NAME OPTIMIZER ARGS...: the autoencoder stage alone, patience off, into $out/NAME.
run() {
  local name=$1 optimizer=$2
  shift 2
  "$bin" configs/paper.yaml --stages autoencoder --set stages.autoencoder.optimizer="${optimizer%-*}" \
    --set stages.autoencoder.epochs="$epochs" --set stages.autoencoder.patience=100000 --set stages.autoencoder.batch_size="$batch" \
    --set run.output="$out" --set run.name="$name" "$@" > /dev/null 2> "$out/$name.log"
}
rows=""
# "adam-1024": Adam at batch 1024 (SCG is full batch; its batch size is unused).
for optimizer in scg adam adam-1024; do
  batch=128
  [ "$optimizer" = adam-1024 ] && batch=1024
  for r in $(seq "$repeats"); do
    run "$optimizer-1-$r" "$optimizer" --set run.threads=1
    run "$optimizer-2t-$r" "$optimizer" --set run.threads=2
    run "$optimizer-np2-$r" "$optimizer" --set run.threads=2 --nproc 2
  done
  # median NAME: the median of the repeats' training seconds.
  median() {
    for r in $(seq "$repeats"); do jq '.stages[0].seconds' "$out/$1-$r/summary.json"; done | sort -g | awk '{ v[NR] = $1 } END { print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'
  }
  s1=$(median "$optimizer-1")
  s2=$(median "$optimizer-2t")
  sn=$(median "$optimizer-np2")
  # The largest difference of the final train and test MSE from each one-process run.
  diff_of() {
    jq -s '[.[0].stages[0], .[1].stages[0]] | [(.[0].train_mse - .[1].train_mse), (.[0].test_mse - .[1].test_mse)] | map(if . < 0 then -. else . end) | max' \
      "$out/$optimizer-np2-1/summary.json" "$out/$1-1/summary.json"
  }
  rows+="| $optimizer | $(awk -v e="$epochs" -v s="$s1" 'BEGIN { printf "%.2f", e / s }') | $(awk -v e="$epochs" -v s="$s2" 'BEGIN { printf "%.2f", e / s }') | $(awk -v e="$epochs" -v s="$sn" 'BEGIN { printf "%.2f", e / s }') | $(awk -v a="$s1" -v b="$sn" 'BEGIN { printf "%.2fx", a / b }') | $(awk -v a="$s2" -v b="$sn" 'BEGIN { printf "%.2fx", a / b }') | $(num "$(diff_of "$optimizer-1")" 2) / $(num "$(diff_of "$optimizer-2t")" 2) |"$'\n'
done
{
  echo "# Training on two processes"
  echo
  echo "The autoencoder stage of \`configs/paper.yaml\` ($(jq '.data.unlabeled_frames' "$out/scg-1-1/summary.json") poses, $(jq '.data.unlabeled_test_frames' "$out/scg-1-1/summary.json") of them held out), $epochs epochs, patience off; Adam at batch 128 and (adam-1024) 1024. \`--nproc 2\`: two ranks on loopback (c10d for the rendezvous, Gloo's chunked ring for every sum), one thread each, the same global batch. Epochs per second from the stage's training time in \`summary.json\`, the median of $repeats runs of each."
  echo
  echo "| optimizer | epochs/s, 1 process, 1 thread | 1 process, 2 threads | --nproc 2 | speed-up over 1 thread | over 2 threads | largest final MSE difference (from 1 thread / 2 threads) |"
  echo "|---|---|---|---|---|---|---|"
  printf '%s' "$rows"
  echo
  echo "SCG sums whole pieces of the set in double, so two ranks end exactly where one thread does; one process with another thread count sums in another order inside LibTorch and ends elsewhere. Adam's gradients are float32 sums per rank and then across the ranks, which match one process to rounding."
  echo
  machine "$out/scg-1-1/summary.json"
  echo "Reproduce: \`experiments/distributed/run.sh $epochs $repeats\`."
} > experiments/distributed/results.md
cat experiments/distributed/results.md
