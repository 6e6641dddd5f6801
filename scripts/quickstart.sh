#!/usr/bin/env bash
# The main job end to end on the embedded default (no downloads, no data on disk needed):
# set-up, build, the training environment check, then a synthetic corpus with ground truth, the
# quickstart experiment's data sets, the three training stages on them, the exported model checked,
# a clip split into its two layers and its expressiveness exaggerated, the recovered layers scored
# against the corpus's ground truth, footsteps scored against the planned contacts, and the clip
# inspected, resampled to 30 Hz, written and read back, and the split again from Python; with
# ../shared/mocap beside the checkout,
# real CMU clips (BVH and ASF/AMC) and a Bandai Namco clip (another rig, mapped) split by the
# shipped model.
#
#   scripts/quickstart.sh [clip.bvh]
#
# With a clip argument, that clip is inspected and resampled too. Outputs go to runs/quickstart/
# (ignored by git). Later stages (training, export, decoupling) extend this script as they land.
set -euo pipefail
cd "$(dirname "$0")/.."

bash scripts/setup.sh
jobs=$(nproc 2>/dev/null || echo 2)
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j"$jobs" --target decouple decouple-train decouple_python

out=runs/quickstart
mkdir -p "$out"
echo "== training environment (recorded in $out/runtime.json)"
build/bin/decouple-train env
build/bin/decouple-train env --json > "$out/runtime.json.tmp" && mv "$out/runtime.json.tmp" "$out/runtime.json"

echo "== synthetic corpus with ground truth (src/synth/README.md)"
build/bin/decouple synth --out "$out/corpus" --seed 1
clip=$(awk -F'\t' '$2 == "expressive" && ($6 == "walk" || $6 == "turn" || $6 == "run") { print $1; exit }' "$out/corpus/MANIFEST.tsv")
clips=("$out/corpus/$clip")
if [ $# -gt 0 ]; then clips+=("$@"); fi

echo "== data sets of configs/quickstart.yaml (poses, dynamics features, 70/30 split)"
build/bin/decouple dataset configs/quickstart.yaml

echo "== training configs/quickstart.yaml (autoencoder, correlation, fine-tuning)"
run_name="quickstart-$(date +%Y%m%d-%H%M%S)"
build/bin/decouple-train configs/quickstart.yaml --set run.name="$run_name"
echo "   run folder: runs/train/$run_name (config.yaml, metrics.jsonl, summary.json, weights)"

model="runs/train/$run_name/model.dcm"
echo "== the exported model ($model), checked against LibTorch"
build/bin/decouple check "$model"
echo "== split $clip into body mechanics and expressiveness"
build/bin/decouple split "$model" "$out/corpus/$clip" --out "$out/split"
build/bin/decouple modulate "$model" "$out/corpus/$clip" --gain 1.5 -o "$out/split/expressive_x1.5.bvh"
echo "== the same split from Python (the decouple module in build/python; README.md, \"Python\")"
# The interpreter the module was built for (the system python3).
python=$(sed -n 's/^DECOUPLE_PYTHON_EXECUTABLE:INTERNAL=//p' build/CMakeCache.txt)
build/bin/decouple split "$model" "$out/corpus/$clip" --in-memory --out "$out/split-in-memory" > /dev/null
PYTHONPATH=build/python "${python:-python3}" - "$model" "$out/corpus/$clip" "$out/split-in-memory/mechanics.bvh" "$out/mechanics_from_python.bvh" <<'PY'
import sys
import decouple
model = decouple.load_model(sys.argv[1])
layers = model.split(decouple.read_clip(sys.argv[2]))
decouple.write_bvh(layers.mechanics, sys.argv[4])
same = open(sys.argv[4], "rb").read() == open(sys.argv[3], "rb").read()
print(f"   {layers.mechanics.frames} frames; mechanics.bvh from Python {'equals' if same else 'differs from'} split --in-memory's, byte for byte")
sys.exit(0 if same else 1)
PY
echo "== recovered expressiveness against the ground truth of unseen clips (a corpus made with seed 2)"
build/bin/decouple synth --out "$out/heldout" --seed 2
build/bin/decouple evaluate "$model" "$out/heldout" --csv "$out/evaluation.csv"

echo "== footsteps detected on $clip against the planned contacts"
name=$(basename "$clip" .bvh)
build/bin/decouple features "$out/corpus/$clip" --contacts "$out/corpus/contacts/$name.csv" --csv "$out/${name}_features.csv"

# Real motion capture, when ../shared/mocap (or $DECOUPLE_DATA_DIR) is beside the checkout: a CMU
# dance split by the shipped model, from its BVH conversion and from CMU's own ASF/AMC files, and a
# Bandai Namco wave, on another rig, mapped onto the model's skeleton and back.
data=${DECOUPLE_DATA_DIR:-../shared/mocap}
if [ -f "$data/expressive/05_02.bvh" ]; then
  echo "== a real CMU clip split by the shipped model (models/README.md)"
  build/bin/decouple split models/cmu-neutral-300.dcm "$data/expressive/05_02.bvh" --out "$out/cmu_05_02"
  if [ -f "$data/asf-amc/05/05_05.amc" ]; then
    build/bin/decouple split models/cmu-neutral-300.dcm "$data/asf-amc/05/05_05.amc" --out "$out/cmu_05_05"
  fi
  bandai="$data/bandai/expressive/dataset-1_bye_normal_001.bvh"
  if [ -f "$bandai" ]; then
    echo "== a Bandai Namco clip (another rig) split by the shipped model through skeleton mapping"
    build/bin/decouple map models/cmu-neutral-300.dcm "$bandai" | tail -2
    build/bin/decouple split models/cmu-neutral-300.dcm "$bandai" --out "$out/bandai_bye"
    # A person the model never saw: calibrated on one of their neutral walks, so their own posture
    # leaves E* on their other walks, neutral or styled (README.md, "Calibrating to a person": a
    # calibration serves takes like its own, and a split warns for one unlike them, such as the wave).
    walk="$data/bandai/neutral/dataset-1_walk_normal_001.bvh"
    other_walk="$data/bandai/neutral/dataset-1_walk_normal_002.bvh"
    musical_walk="$data/bandai/styles/dataset-1_walk_musical_001.bvh"
    if [ -f "$walk" ] && [ -f "$other_walk" ] && [ -f "$musical_walk" ]; then
      echo "== the Bandai actor calibrated on one neutral walk, then their other neutral walk and a musical walk split with it"
      build/bin/decouple calibrate models/cmu-neutral-300.dcm "$walk" -o "$out/bandai_actor.yaml" 2>/dev/null | head -6
      build/bin/decouple split models/cmu-neutral-300.dcm "$other_walk" --actor "$out/bandai_actor.yaml" --out "$out/bandai_walk_calibrated"
      build/bin/decouple split models/cmu-neutral-300.dcm "$musical_walk" --actor "$out/bandai_actor.yaml" --out "$out/bandai_musical_walk_calibrated"
      # Or a model of the person: the output layer refitted to the same walk (README.md, "A person's model").
      echo "== the shipped model adapted to the Bandai actor on the same walk, then their other neutral walk split by it"
      build/bin/decouple adapt models/cmu-neutral-300.dcm "$walk" -o "$out/bandai_person.dcm"
      build/bin/decouple split "$out/bandai_person.dcm" "$other_walk" --out "$out/bandai_walk_adapted"
    fi
  fi
else
  echo "== no real clips in $data: the shipped model's example is skipped"
fi

for c in "${clips[@]}"; do
  name=$(basename "$c" .bvh)
  echo "== $c"
  build/bin/decouple info "$c"
  echo "== $name resampled to 30 Hz"
  build/bin/decouple resample "$c" --fps 30 -o "$out/${name}_30hz.bvh"
  build/bin/decouple info "$out/${name}_30hz.bvh" | grep -E '^(frames|frame rate|duration)'
done
echo "quickstart: done; outputs in $out/"
