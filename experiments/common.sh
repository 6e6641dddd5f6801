# Helpers the study scripts share (sourced from the repository root by experiments/*/run.sh).

# field SUMMARY STAGE KEY: one stage's field from a run's summary.json ("null" when absent).
field() { jq -r --arg stage "$2" --arg key "$3" '.stages[] | select(.stage == $stage) | .[$key]' "$1"; }
# num X [DIGITS]: X to DIGITS significant digits (4 by default), "-" for null or empty.
num() { awk -v x="$1" -v d="${2:-4}" 'BEGIN { if (x == "null" || x == "") print "-"; else printf "%.*g\n", d, x }'; }
# secs X: seconds to one decimal.
secs() { awk -v x="$1" 'BEGIN { printf "%.1f\n", x }'; }
# machine SUMMARY: the machine line of a results note, from a run's summary.json: cores, CPU,
# training threads, BLAS and its threads, LibTorch.
machine() {
  local cpu
  cpu=$(grep -m1 'model name' /proc/cpuinfo | sed 's/.*: //')
  echo "Machine: $(nproc) cores ($cpu), $(jq -r .threads "$1") training threads, $(jq -r .runtime.blas "$1") ($(jq -r .runtime.blas_threads "$1") threads), LibTorch $(jq -r .runtime.torch_version "$1")."
}
# need TOOL...: stops the study with one line when a tool is missing.
need() {
  for tool in "$@"; do
    command -v "$tool" >/dev/null || { echo "run.sh: error: $tool not found (scripts/setup.sh installs it)" >&2; exit 1; }
  done
}
# skate CLIP [FLOOR]: CLIP's foot-skate ratio (decouple metrics, $bin), on FLOOR (file units) when
# given: an edit is measured on its source's floor, so lifting or sinking its feet cannot move it.
skate() { "$bin" metrics --json "$1" ${2:+--floor "$2"} | jq -r '.foot_skate.ratio'; }
# floor_of CLIP: the floor decouple metrics finds for CLIP (file units).
floor_of() { "$bin" metrics --json "$1" | jq -r '.floor_height'; }
# need_built_data DIR...: stops the study with one line unless build/bin/decouple is built and each
# DIR is below $data (DECOUPLE_DATA_DIR, default ../shared/mocap).
need_built_data() {
  [ -x build/bin/decouple ] || { echo "run.sh: error: build/bin/decouple not found; build first (scripts/test.sh)" >&2; exit 1; }
  for dir in "$@"; do
    [ -d "$data/$dir" ] || { echo "run.sh: error: $data/$dir not found (set DECOUPLE_DATA_DIR)" >&2; exit 1; }
  done
}
