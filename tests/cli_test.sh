#!/usr/bin/env bash
# End-to-end checks of the `decouple` command line: exit codes and one-line errors.
#   tests/cli_test.sh BIN_DIR SOURCE_DIR [DATA_DIR]
# DATA_DIR (or DECOUPLE_DATA_DIR): the real clips; without them their checks are skipped, unless
# DECOUPLE_REQUIRE_DATA is set (CI), which fails instead.
set -u
bin=$1/decouple
src=$2
data=${DECOUPLE_DATA_DIR:-${3:-}}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
passed=0
failed=0

# check NAME EXPECTED_EXIT PATTERN COMMAND...: runs the command, checks its exit code and that its
# output (stdout and stderr) matches the extended regex PATTERN.
check() {
  local name=$1 want=$2 pattern=$3
  shift 3
  local out rc
  out=$("$@" 2>&1)
  rc=$?
  if [ "$rc" -eq "$want" ] && printf '%s\n' "$out" | grep -Eq -- "$pattern"; then
    passed=$((passed + 1))
  else
    failed=$((failed + 1))
    printf 'FAILED %s: exit %s (wanted %s), output:\n%s\n' "$name" "$rc" "$want" "$out"
  fi
}

printf 'HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  OFSET 1 2 3\n}\n' > "$tmp/bad.bvh"
check info-missing-file 1 '^/nonexistent/walk.bvh: error: cannot open' "$bin" info /nonexistent/walk.bvh
check info-parse-error 1 "bad.bvh:5: error: expected CHANNELS, found 'OFSET'" "$bin" info "$tmp/bad.bvh"
check usage-error 106 'clip is required' "$bin" info
check synth 0 '4 neutral \+ 2 expressive' "$bin" synth --out "$tmp/corpus" --neutral 4 --expressive 2 --seconds 2
check synth-bad-option 1 'synth: error: --fps: must be in \[10, 480\] Hz, found 5' "$bin" synth --out "$tmp/c2" --fps 5
clip=$(ls "$tmp"/corpus/neutral/*walk*.bvh | head -1)
# CMU's ASF/AMC: the skeleton found beside the motion (SS.asf for SS_TT.amc) or given.
mkdir -p "$tmp/amc"
printf ':units\n  length 0.45\n  angle deg\n:root\n  order TX TY TZ RX RY RZ\n  axis XYZ\n  position 0 0 0\n  orientation 0 0 0\n:bonedata\n  begin\n    name lfemur\n    direction 0 -1 0\n    length 7\n    axis 0 0 20 XYZ\n    dof rx ry rz\n  end\n:hierarchy\n  begin\n    root lfemur\n  end\n' > "$tmp/amc/07.asf"
printf '1\nroot 0 17 0 0 0 0\nlfemur 10 0 0\n2\nroot 0 17 1 0 0 0\nlfemur 20 0 0\n' > "$tmp/amc/07_01.amc"
check map-cmu 0 '\| LeftUpLeg \| left upper leg \| LeftUpLeg \|' "$bin" map "$src/models/cmu-neutral-300.dcm" "$clip"
check map-no-legs 1 "bad-rig.bvh: error: cannot map this rig onto the model: no joint found for left upper leg" sh -c "printf 'HIERARCHY\nROOT pelvis\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n  End Site\n  {\n    OFFSET 0 1 0\n  }\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0 0 0 0\n' > '$tmp/bad-rig.bvh' && '$bin' map '$src/models/cmu-neutral-300.dcm' '$tmp/bad-rig.bvh'"
check amc-convert 0 '07_01.bvh: 2 joints, 2 frames at 120.000 Hz' "$bin" convert "$tmp/amc/07_01.amc" -o "$tmp/amc/07_01.bvh"
check amc-convert-readback 0 'frames +2' "$bin" info "$tmp/amc/07_01.bvh"
check amc-info-fps 0 'frame rate +60.000 Hz' "$bin" info "$tmp/amc/07_01.amc" --amc-fps 60
cp "$tmp/amc/07_01.amc" "$tmp/lone.amc"
check amc-no-asf 1 "lone.amc: error: no ASF skeleton found: looked for .*/07.asf|lone.asf" "$bin" info "$tmp/lone.amc"
check amc-given-asf 0 'joints +2' "$bin" info "$tmp/lone.amc" --asf "$tmp/amc/07.asf"
printf '1\nroot 0 17 0 0 0 0\nlfemur 10 0\n' > "$tmp/amc/07_02.amc"
check amc-bad-values 1 "07_02.amc:3: error: 'lfemur' has 2 values, expected 3" "$bin" convert "$tmp/amc/07_02.amc" -o "$tmp/amc/07_02.bvh"
check info 0 'frames +120' "$bin" info "$clip"
check info-json 0 '"joints": 31' "$bin" info "$clip" --json
check resample 0 '60 frames at 30.000 Hz' "$bin" resample "$clip" --fps 30 -o "$tmp/r.bvh"
check resample-readback 0 'frames +60' "$bin" info "$tmp/r.bvh"
check resample-tiny-rate 105 "--fps: must be a frame rate from 1 to 1000 Hz, got '1e-9'" "$bin" resample "$clip" --fps 1e-9 -o "$tmp/r2.bvh"
check resample-infinite-rate 105 "--fps: must be a frame rate from 1 to 1000 Hz, got 'inf'" "$bin" resample "$clip" --fps inf -o "$tmp/r2.bvh"
check features-csv 0 'wrote .*f.csv' "$bin" features "$clip" --csv "$tmp/f.csv"
check features-csv-header 0 '^frame,time_s,hips_velocity.x' head -1 "$tmp/f.csv"
check features-config 0 '19 features' "$bin" features "$clip" --config "$src/configs/paper.yaml"
check features-typo 1 "features.contact_sped: unknown key \(did you mean 'contact_speed'\?\)" "$bin" features "$clip" --set features.contact_sped=1
# --model: the features the model's network reads, the clip on any rig mapped onto its skeleton
# first. The same motion with its joints renamed (an FBX namespace) gives the same numbers.
sed -E 's/^(\s*(ROOT|JOINT)) (\S+)/\1 Actor:\3/' "$clip" > "$tmp/renamed.bvh"
check features-model 0 "19 features, .*the model's units" "$bin" features "$clip" --model "$src/models/cmu-neutral-300.dcm" --csv "$tmp/fm.csv"
check features-model-renamed-rig 0 '^same$' sh -c "\"$bin\" features \"$tmp/renamed.bvh\" --model \"$src/models/cmu-neutral-300.dcm\" --csv \"$tmp/fm2.csv\" > /dev/null && cmp \"$tmp/fm.csv\" \"$tmp/fm2.csv\" && echo same"
check features-renamed-rig-without-model 1 "renamed.bvh: error: features: joint 'Hips' \(features.joints.hips\) is not in the skeleton \(a clip on another rig: --model MODEL maps it" "$bin" features "$tmp/renamed.bvh"
check features-joint-map-needs-model 1 "features: error: --joint-map maps a clip onto a model's skeleton: give --model too" "$bin" features "$clip" --joint-map "$tmp/none.yaml"
check features-model-excludes-config 108 "excludes" "$bin" features "$clip" --model "$src/models/cmu-neutral-300.dcm" --config "$src/configs/paper.yaml"
check dataset-quickstart 0 '\| neutral \| 40 \| 24000 \|' "$bin" dataset "$src/configs/quickstart.yaml" --no-cache
# Unknown keys first: a misspelled section is named, not what it would have held.
printf 'dat:\n  neutral:\n    synthetic: {neutral: 2}\n' > "$tmp/typo.yaml"
check dataset-section-typo 1 "typo.yaml:1: error: dat: unknown key \(did you mean 'data'\?\)" "$bin" dataset "$tmp/typo.yaml"
printf 'data:\n  neutral:\n    synthetic: {neutral: 2}\n  unlabeled:\n    synthetic: {neutral: 2}\nexport: {}\n' > "$tmp/placeholder.yaml"
check dataset-placeholder-section 1 "placeholder.yaml:6: error: export: unknown key" "$bin" dataset "$tmp/placeholder.yaml"
check dataset-checks-every-section 1 "stages.autoencoder.optimiser: unknown key \(did you mean 'optimizer'\?\)" "$bin" dataset "$src/configs/quickstart.yaml" --set stages.autoencoder.optimiser=adam
check features-range-and-line 1 "^--set:1: error: features.toe_height: must be in \(0, 0.5\) actor heights, found 0.5" "$bin" features "$clip" --set features.toe_height=0.5
check dataset-bad-glob 1 "data.neutral.clips: 'nope/\*.bvh' matches no file" "$bin" dataset "$src/configs/quickstart.yaml" --set 'data.neutral.clips=nope/*.bvh'

model="$src/tests/data/golden_v1.dcm"
check model-check 0 'largest difference from LibTorch .*: ok' "$bin" check "$model"
head -c 200 "$model" > "$tmp/truncated.dcm"
check model-truncated 1 'truncated.dcm: error: file is 200 bytes' "$bin" check "$tmp/truncated.dcm"
check split 0 'mechanics.bvh, expression.bvh, network.bvh' "$bin" split "$model" "$clip" --out "$tmp/split"
check split-readback 0 'frames +120' "$bin" info "$tmp/split/expression.bvh"
check modulate 0 'expressiveness x0.5' "$bin" modulate "$model" "$clip" --gain 0.5 -o "$tmp/m.bvh"
check modulate-nan-gain 1 "^--gain: error: must be a number from 0 to 4, got 'nan'" "$bin" modulate "$model" "$clip" --gain nan -o "$tmp/m2.bvh"
check modulate-parts 0 'expressiveness by arms=1.5,head=0.5 on left_arm,head' "$bin" modulate "$model" "$clip" --gain arms=1.5,head=0.5 --joints left_arm,head -o "$tmp/mp.bvh"
check modulate-unknown-part 1 "^--joints: error: unknown part or joint 'left_arn' \(parts: legs, left_leg" "$bin" modulate "$model" "$clip" --gain 2 --joints left_arn -o "$tmp/mp.bvh"
check modulate-no-foot-fix 0 'expressiveness x1.5' "$bin" modulate "$model" "$clip" --gain 1.5 --no-foot-fix -o "$tmp/mnf.bvh"
check split-infinite-activity-gain 105 "--activity-gain: must be a finite number above 0, got 'inf'" "$bin" split "$model" "$clip" --activity-gain inf --out "$tmp/s2"
check blend-infinite-window 1 "--mechanics-window must be T0:T1 seconds" "$bin" blend "$model" "$clip" "$clip" --mechanics-window 0:inf -o "$tmp/b2.bvh"
other=$(ls "$tmp"/corpus/neutral/*.bvh | tail -1)
check mix 0 'body mechanics of' "$bin" mix "$model" --mechanics "$clip" --expression "$other" --length loop -o "$tmp/mix.bvh"
check mix-two-sources 0 "expressiveness of .*:0.7|expressiveness of .* x0.7, .* x0.3" "$bin" mix "$model" --mechanics "$clip" --expression "$other:0.7" --expression "$clip:0.3" -o "$tmp/mix2.bvh"
check mix-weights-sum 1 '^mix: error: the --expression weights sum to 1.1, not 1' "$bin" mix "$model" --mechanics "$clip" --expression "$other:0.5" --expression "$clip:0.6" -o "$tmp/mix3.bvh"
# Issue 29: thirds to four decimals sum to 1 within a thousandth; a weight that is no number is named.
check mix-thirds 0 'x0.3333' "$bin" mix "$model" --mechanics "$clip" --expression "$other:0.3333" --expression "$clip:0.3333" --expression "$other:0.3333" -o "$tmp/mix5.bvh"
check mix-weight-nan 1 "^--expression: error: .*: the weight after ':' must be a number from 0 to 1, found 'nan'" "$bin" mix "$model" --mechanics "$clip" --expression "$other:nan" -o "$tmp/mix6.bvh"
check mix-weight-empty 1 "the weight after ':' must be a number from 0 to 1, found nothing" "$bin" mix "$model" --mechanics "$clip" --expression "$other:" -o "$tmp/mix6.bvh"
head -c 20 "$model" > "$tmp/tiny.dcm"
check model-tiny 1 'tiny.dcm: error: file is 20 bytes, shorter than a model file' "$bin" check "$tmp/tiny.dcm"
check blend-naive-with-window 1 '^blend: error: --naive blends whole poses over --mechanics-window alone' "$bin" blend "$model" "$clip" "$other" --mechanics-window 0.5:1 --expression-window 1:1.5 --naive -o "$tmp/bn.bvh"
check render-labels-count 1 '^--labels: error: gives 2 labels for 1 clips' "$bin" render "$clip" --labels a,b -o "$tmp/labels.png"
ln -s loop-b.bvh "$tmp/loop-a.bvh" && ln -s loop-a.bvh "$tmp/loop-b.bvh"
check output-symlink-loop 1 'loop-a.bvh: error: is a loop of symbolic links' "$bin" resample "$clip" --fps 30 -o "$tmp/loop-a.bvh"
check output-symlink-loop-kept 0 'loop-b.bvh' readlink "$tmp/loop-a.bvh"
check stream-asf-refused 105 '^--asf: no input is an .amc clip' sh -c "\"$bin\" stream \"$model\" --asf x.asf < \"$clip\""
check stream-amc-refused 1 '^--asf: error: stream reads BVH' "$bin" stream "$model" --asf "$tmp/amc/07.asf" "$tmp/lone.amc"
check asf-with-bvh-refused 105 '^--asf: no input is an .amc clip' "$bin" info "$clip" --asf x.asf
check asf-with-bvh-mix-refused 105 '^--asf: no input is an .amc clip' "$bin" mix "$model" --mechanics "$clip" --expression "$clip:1" --asf x.asf -o "$tmp/m.bvh"
# Issue 29: out of memory is one line naming the input. Under the smallest address-space limit
# the program starts with, a 50 MB take cannot be held (sanitizer builds reserve far more: skipped).
if ! ldd "$bin" 2>/dev/null | grep -q -e libasan -e libtsan; then
  { sed -n '1,/^Frames:/p' "$clip" | sed '$d'; echo "Frames: 60000"; grep -m1 '^Frame Time' "$clip";
    body=$(sed '1,/^Frame Time/d' "$clip"); for i in $(seq 500); do printf '%s\n' "$body"; done; } > "$tmp/big.bvh"
  limit=""
  for v in 40000 60000 80000 100000 150000 200000; do
    if (ulimit -v $v; "$bin" --version > /dev/null 2>&1); then limit=$v; break; fi
  done
  check out-of-memory-names-the-input 1 "^decouple: error: out of memory \(info on .*big.bvh\)$" sh -c "ulimit -v ${limit:-0}; \"$bin\" info \"$tmp/big.bvh\""
fi
check mix-weights-needed 1 '^mix: error: with several --expression clips give each its weight' "$bin" mix "$model" --mechanics "$clip" --expression "$other" --expression "$clip" -o "$tmp/mix3.bvh"
check mix-joints 0 'on right_arm' "$bin" mix "$model" --mechanics "$clip" --expression "$other" --joints right_arm -o "$tmp/mix4.bvh"
# Per expression clip: its own model (the same skeleton), and an option given neither once nor once per clip.
check mix-expression-model 0 'body mechanics of' "$bin" mix "$model" --mechanics "$clip" --expression "$other:0.5" --expression "$clip:0.5" --expression-model none --expression-model "$model" -o "$tmp/mix7.bvh"
check mix-expression-model-missing 1 "nope.dcm: error: cannot open" "$bin" mix "$model" --mechanics "$clip" --expression "$other" --expression-model "$tmp/nope.dcm" -o "$tmp/mix8.bvh"
check blend-model-b-missing 1 "nope.dcm: error: cannot open" "$bin" blend "$model" "$clip" "$other" --mechanics-window 0.5:1 --expression-window 1:1.5 --model-b "$tmp/nope.dcm" -o "$tmp/b3.bvh"
check mix-expression-option-count 1 "^mix: error: give --expression-actor once for every --expression clip or once for each of the 2, in order; got 3" "$bin" mix "$model" --mechanics "$clip" --expression "$other:0.5" --expression "$clip:0.5" --expression-actor none --expression-actor none --expression-actor none -o "$tmp/mix9.bvh"
check metrics 0 'foot skate +[0-9.]+ of 119 frame pairs' "$bin" metrics "$clip"
check metrics-against 0 'contact F1 1.0000' "$bin" metrics "$clip" --against "$clip"
check metrics-pose-distance 0 'pose distance 0.0000 m summed over 30 joints' "$bin" metrics "$clip" --against "$clip"
check metrics-json 0 '"ratio":' "$bin" metrics "$tmp/mix.bvh" --json
check metrics-frames 0 '^120$' sh -c "'$bin' metrics '$clip' --frames '$tmp/skate.csv' > /dev/null && head -1 '$tmp/skate.csv' | grep -q '^pair,time_s,left_height_m,left_speed_m_s,left_mean_speed_m_s,left_skates,right_height_m' && wc -l < '$tmp/skate.csv'"
check metrics-floor 0 'floor at -1000.00' "$bin" metrics "$clip" --floor -1000
check metrics-frames-unwritable 1 "^/nonexistent/skate.csv: error: cannot create \\(No such file" "$bin" metrics "$clip" --frames /nonexistent/skate.csv
check metrics-bad-height 105 "--contact-height: must be a number from" "$bin" metrics "$clip" --contact-height 0
check blend 0 'asynchronous blend' "$bin" blend "$model" "$clip" "$other" --mechanics-window 0.5:1 --expression-window 1:1.5 -o "$tmp/b.bvh"
check blend-bad-window 1 'blend: error: --mechanics-window must be T0:T1' "$bin" blend "$model" "$clip" "$other" --mechanics-window 2 -o "$tmp/b.bvh"
check blend-window-after-the-end 1 'blend: error: --mechanics-window opens at 100.000 s, after the last frame' "$bin" blend "$model" "$clip" "$other" --mechanics-window 100:200 --expression-window 0:1 -o "$tmp/b3.bvh"
sed 's/JOINT Head$/JOINT Skull/' "$clip" > "$tmp/skull.bvh"
check split-other-skeleton-format-1 1 "skull.bvh: error: the clip is not on the model's skeleton, and this model file .format 1. has no rest pose" "$bin" split "$model" "$tmp/skull.bvh" --out "$tmp/s2"
# Another rig under a format 2 model (the shipped one): mapped onto its skeleton and back.
shipped="$src/models/cmu-neutral-300.dcm"
sed -e 's/JOINT LeftUpLeg$/JOINT thigh_l/' -e 's/JOINT RightUpLeg$/JOINT thigh_r/' -e 's/JOINT LeftLeg$/JOINT calf_l/' -e 's/JOINT RightLeg$/JOINT calf_r/' \
    -e 's/JOINT Head$/JOINT Skull/' "$clip" > "$tmp/rig.bvh"
check map-other-rig 0 '\| LeftUpLeg \| left upper leg \| thigh_l \|' "$bin" map "$shipped" "$tmp/rig.bvh"
check map-leaves-the-unknown-head 0 '\| Head \| head \| \(none: stays at rest\) \|' "$bin" map "$shipped" "$tmp/rig.bvh"
printf 'joints:\n  Head: Skull\n' > "$tmp/map.yaml"
check map-with-a-joint-map 0 '\| Head \| head \| Skull \|' "$bin" map "$shipped" "$tmp/rig.bvh" --joint-map "$tmp/map.yaml"
check map-writes-the-mapped-clip 0 "the clip on the model's skeleton" "$bin" map "$shipped" "$tmp/rig.bvh" --joint-map "$tmp/map.yaml" -o "$tmp/mapped.bvh"
check mapped-clip-is-on-the-model 0 "Hips" "$bin" info "$tmp/mapped.bvh"
printf 'joints:\n  Head: Cranium\n' > "$tmp/badmap.yaml"
check joint-map-names-a-missing-joint 1 "badmap.yaml:2: error: the joint map names 'Cranium', which is not a joint of the clip's rig" "$bin" map "$shipped" "$tmp/rig.bvh" --joint-map "$tmp/badmap.yaml"
printf 'joints:\n  Head: Skull\nrest: sideways\n' > "$tmp/badrest.yaml"
check joint-map-bad-rest 1 "badrest.yaml:3: error: rest: must be one of auto, zero-pose, from-motion" "$bin" map "$shipped" "$tmp/rig.bvh" --joint-map "$tmp/badrest.yaml"
# Issue 29: a bad line in a mapped stream's first second lets the frames before it through.
awk '/^Frame Time/ { print; body = 1; next } body { n++; if (n == 11) { print "1 2 3"; next } } { print }' "$tmp/rig.bvh" > "$tmp/rig-bad.bvh"
check stream-first-second-error 1 'rig-bad.bvh:[0-9]+: error: ' sh -c "\"$bin\" stream \"$shipped\" --joint-map \"$tmp/map.yaml\" \"$tmp/rig-bad.bvh\" > \"$tmp/rig-bad-out.bvh\""
check stream-first-second-frames-out 0 'frames +10$' "$bin" info "$tmp/rig-bad-out.bvh"
printf 'joints:\n  Head: Skull\nup: z\n' > "$tmp/upz.yaml"
check joint-map-up-contradicts-the-motion 1 "rig.bvh: error: the joint map's up axis contradicts the motion: the hips-to-head direction is mostly .y" "$bin" map "$shipped" "$tmp/rig.bvh" --joint-map "$tmp/upz.yaml"
check split-other-rig 0 'most expressive joints' "$bin" split "$shipped" "$tmp/rig.bvh" --joint-map "$tmp/map.yaml" --out "$tmp/rigsplit"
check split-other-rig-writes-its-rig 0 'thigh_l' grep -m1 thigh_l "$tmp/rigsplit/mechanics.bvh"
check modulate-other-rig 0 'expressiveness x0.5' "$bin" modulate "$shipped" "$tmp/rig.bvh" --gain 0.5 -o "$tmp/rigmod.bvh"
check mix-across-rigs 0 'body mechanics of' "$bin" mix "$shipped" --mechanics "$tmp/rig.bvh" --expression "$other" --length loop -o "$tmp/rigmix.bvh"
check mix-across-rigs-is-on-the-mechanics-rig 0 'calf_r' grep -m1 calf_r "$tmp/rigmix.bvh"
"$bin" stream "$shipped" --joint-map "$tmp/map.yaml" < "$tmp/rig.bvh" > "$tmp/rigstream.bvh" 2> "$tmp/rigstream.err"
check stream-other-rig 0 'frames +120' "$bin" info "$tmp/rigstream.bvh"
check stream-other-rig-is-on-its-rig 0 'thigh_l' grep -m1 thigh_l "$tmp/rigstream.bvh"
check blend-across-rigs 0 'asynchronous blend' "$bin" blend "$shipped" "$other" "$tmp/rig.bvh" --mechanics-window 0.5:1 --expression-window 1:1.5 -o "$tmp/rigblend.bvh"
printf 'ROOT pelvis\n' > /dev/null
"$bin" stream "$model" < "$clip" > "$tmp/stream.bvh" 2> "$tmp/stream.err"
check stream-readback 0 'frames +120' "$bin" info "$tmp/stream.bvh"
check stream-expression 0 'frames +120' sh -c "\"$bin\" stream \"$model\" --layer expression < \"$clip\" > \"$tmp/se.bvh\" && \"$bin\" info \"$tmp/se.bvh\""
check stream-no-header 1 "stdin: error: the stream ended before its header did" sh -c "\"$bin\" stream \"$model\" < /dev/null"
# Issue 29: `stream -` is stdin and `stream FILE` a file; a stream cut short still reads back (the
# header's frame count is made the frames written, in a file).
check stream-dash 0 'frames +120' sh -c "\"$bin\" stream \"$model\" - < \"$clip\" > \"$tmp/sd.bvh\" 2>/dev/null && \"$bin\" info \"$tmp/sd.bvh\""
check stream-file 0 'frames +120' sh -c "\"$bin\" stream \"$model\" \"$clip\" > \"$tmp/sf.bvh\" 2>/dev/null && \"$bin\" info \"$tmp/sf.bvh\""
head -c -300 "$clip" > "$tmp/cut.bvh"
check stream-cut-short-fails 1 'cut.bvh:[0-9]+: error: motion line has' sh -c "\"$bin\" stream \"$model\" \"$tmp/cut.bvh\" > /dev/null"
check stream-cut-short-reads-back 0 'frames +11[0-9]' sh -c "\"$bin\" stream \"$model\" \"$tmp/cut.bvh\" > \"$tmp/cut-out.bvh\" 2>/dev/null; \"$bin\" info \"$tmp/cut-out.bvh\""
check render 0 'r.png: 640x420 pixels' "$bin" render "$clip" "$other" --frames 0,119 --labels a,b --height 210 -o "$tmp/r.png"
check render-video 0 'v.mp4: written' "$bin" render "$clip" "$other" --video "$tmp/v.mp4" --width 160 --height 200
check render-video-frames 0 '^320,200,120$' ffprobe -v error -show_entries stream=width,height,nb_frames -of csv=p=0 "$tmp/v.mp4"
check render-needs-one-output 1 'render: error: give -o out.png or --video' "$bin" render "$clip"
check split-render 0 'mechanics.bvh' "$bin" split "$model" "$clip" --out "$tmp/split2" --render
check split-render-png 0 'split.png' ls "$tmp/split2"
check split-render-activity-png 0 'activity.png' ls "$tmp/split2"
check split-additive 0 'expression.additive.bvh' sh -c "\"$bin\" split \"$model\" \"$clip\" --out \"$tmp/split3\" --additive > /dev/null && ls \"$tmp/split3\""
check evaluate 0 '\| left arm \|' "$bin" evaluate "$model" "$tmp/corpus"

# ---- hardening: what a hostile but realistic user tried (issue 14) ------------------------------
# Special files are written in place, never replaced; write errors are reported.
check out-disk-full 1 '^/dev/full: error: cannot write \(No space left on device\)' "$bin" resample "$clip" --fps 30 -o /dev/full
check out-dev-null 0 '/dev/null: 60 frames' "$bin" resample "$clip" --fps 30 -o /dev/null
check out-dev-null-still-a-device 0 '^c' stat -c '%A' /dev/null
ln -s "$tmp/linked-target.bvh" "$tmp/link.bvh"
check out-symlink-followed 0 'link.bvh: 60 frames' "$bin" resample "$clip" --fps 30 -o "$tmp/link.bvh"
check out-symlink-kept 0 'symbolic link' stat -c '%F' "$tmp/link.bvh"
check out-symlink-target-written 0 'frames +60' "$bin" info "$tmp/linked-target.bvh"
check stdout-full-info 1 '^stdout: error: cannot write' sh -c "\"$bin\" info \"$clip\" > /dev/full"
check stdout-full-stream 1 '^stdout: error: cannot write \(No space left on device\)' sh -c "\"$bin\" stream \"$model\" < \"$clip\" > /dev/full"
check stdout-full-stream-says-it-once 0 '^1$' sh -c "\"$bin\" stream \"$model\" < \"$clip\" 2>&1 > /dev/full | grep -c 'cannot write'"
check stdout-full-help 1 '^stdout: error: cannot write' sh -c "\"$bin\" split --help > /dev/full"
check stdout-full-evaluate 1 '^stdout: error: cannot write' sh -c "\"$bin\" evaluate \"$model\" \"$tmp/corpus\" > /dev/full"
check stdout-full-dataset 1 '^stdout: error: cannot write' sh -c "\"$bin\" dataset \"$src/configs/quickstart.yaml\" > /dev/full"
# A failed stdin read is an error, not the end of the stream (perl gives stdin a folder).
check stream-stdin-read-error 1 '^stdin:1: error: cannot read \(Is a directory\)' perl -e 'open(STDIN, "<", "/") or die "$!"; exec @ARGV' -- "$bin" stream "$model"
check stream-header-without-frame-time 1 '^stdin:[0-9]+: error: header longer than 4 MiB' sh -c "yes HIERARCHY | head -c 6000000 | \"$bin\" stream \"$model\""
check stream-endless-line 1 '^stdin:1: error: line longer than 1048576 bytes' sh -c "head -c 3000000 /dev/zero | tr '\\0' x | \"$bin\" stream \"$model\""
# A folder where a file is expected is named as such.
check folder-as-clip 1 "^$tmp: error: is a folder, not a file" "$bin" info "$tmp"
check folder-as-model 1 "^$tmp: error: is a folder, not a file" "$bin" check "$tmp"
check folder-as-config 1 "^$tmp: error: is a folder, not a file" "$bin" dataset "$tmp"
check folder-as-corpus-manifest 1 "is a folder, not a file" sh -c "mkdir -p \"$tmp/badcorpus/MANIFEST.tsv\" && \"$bin\" evaluate \"$model\" \"$tmp/badcorpus\""
check endless-input 1 '^/dev/zero: error: more than 1024 MiB to read' "$bin" info /dev/zero
# Damaged frame times are refused at the file's line; resampled lengths are bounded.
sed 's/^Frame Time:.*/Frame Time: 1000/' "$clip" > "$tmp/slow.bvh"
check frame-time-1000 1 "slow.bvh:[0-9]+: error: Frame Time '1000' s is outside 0.00001 to 60 s" "$bin" resample "$tmp/slow.bvh" --fps 30 -o "$tmp/x.bvh"
sed 's/^Frame Time:.*/Frame Time: 1e308/' "$clip" > "$tmp/inf.bvh"
check frame-time-1e308 1 "Frame Time '1e308' s is outside" "$bin" info "$tmp/inf.bvh"
sed 's/^Frame Time:.*/Frame Time: 60/' "$clip" > "$tmp/minute.bvh"
check resample-length-cap 1 'would be 7.14e\+06 frames of 31 joints, more than the limit of 67108864 joint-frames' "$bin" resample "$tmp/minute.bvh" --fps 1000 -o "$tmp/x.bvh"
check features-fps-length-cap 1 'more than the limit of 67108864 joint-frames' "$bin" features "$tmp/minute.bvh" --fps 1000
# split replaces its folder as a unit, refuses a folder holding the user's own files, and clears
# the temporaries of killed runs.
check split-first 0 'mechanics.bvh' "$bin" split "$model" "$clip" --out "$tmp/unit"
mkdir -p "$tmp/unit.decouple-tmp.999999999" && : > "$tmp/unit/../mechanics.bvh.decouple-tmp.999999999"
check split-again 0 'mechanics.bvh' "$bin" split "$model" "$other" --out "$tmp/unit"
check split-stale-temporaries-removed 1 '' test -e "$tmp/unit.decouple-tmp.999999999" -o -e "$tmp/mechanics.bvh.decouple-tmp.999999999"
check split-set-is-new 0 '^5$' sh -c "ls \"$tmp/unit\" | wc -l"
: > "$tmp/unit/notes.txt"
check split-keeps-users-files 1 "unit: error: the folder holds 'notes.txt', which this command did not write" "$bin" split "$model" "$clip" --out "$tmp/unit"
check split-keeps-users-files-intact 0 'notes.txt' ls "$tmp/unit"
# Text from files is cut in messages: a CR-only file reads as one 60 KB line.
tr '\n' '\r' < "$clip" > "$tmp/cr.bvh"
check cr-only-message-cut 1 "^$tmp/cr.bvh:1: error: ROOT name 'Hips.{1,200}' is longer than 256 characters" "$bin" info "$tmp/cr.bvh"
check cr-only-message-short 0 '^[0-9]{2,3}$' sh -c "\"$bin\" info \"$tmp/cr.bvh\" 2>&1 | wc -c"
# Wording and ranges.
# Issue 29: output paths as shells write them. A trailing slash and "." name their folder; "-" and
# /dev/stdout are standard output, a pipe or a file opened for appending (>>), with the command's
# report on stderr.
check split-trailing-slash 0 'mechanics.bvh' "$bin" split "$model" "$clip" --out "$tmp/slash/"
check split-trailing-slash-again 0 'mechanics.bvh' "$bin" split "$model" "$clip" --out "$tmp/slash/"
check split-trailing-slash-files 0 '^5$' sh -c "ls \"$tmp/slash\" | wc -l"
mkdir -p "$tmp/here"
check split-dot 0 'mechanics.bvh' sh -c "cd \"$tmp/here\" && \"$bin\" split \"$model\" \"$clip\" --out . && \"$bin\" split \"$model\" \"$clip\" --out . && ls"
check modulate-dash 0 '^MOTION$' sh -c "\"$bin\" modulate \"$model\" \"$clip\" --gain 0.5 -o - 2>/dev/null | grep -x MOTION"
check modulate-dash-report-on-stderr 0 '^-: expressiveness x0.5' sh -c "\"$bin\" modulate \"$model\" \"$clip\" --gain 0.5 -o - 2>&1 >/dev/null"
check modulate-dev-stdout-pipe 0 '^Frames: 120' sh -c "\"$bin\" modulate \"$model\" \"$clip\" --gain 0.5 -o /dev/stdout 2>/dev/null | cat | grep Frames"
printf 'kept\n' > "$tmp/appended.bvh"
check modulate-dev-stdout-appends 0 '^kept$' sh -c "\"$bin\" modulate \"$model\" \"$clip\" --gain 0.5 -o /dev/stdout >> \"$tmp/appended.bvh\" 2>/dev/null && head -1 \"$tmp/appended.bvh\" && grep -c HIERARCHY \"$tmp/appended.bvh\""
# Issue 29: a stream on another rig maps with the mapping made offline (map --save-map, reused by
# --joint-map, with the offline split's floor) and then equals split; from its first second alone a
# Mixamo dance's arms differed by up to 36 degrees.
mixamo="$data/other-rigs/mixamo/Gangnam-Style.bvh"
if [ -n "$data" ] && [ -f "$mixamo" ]; then
  shipped_model="$src/models/cmu-neutral-300.dcm"
  check map-save-map 0 'the mapping, for --joint-map' "$bin" map "$shipped_model" "$mixamo" --save-map "$tmp/gangnam.yaml"
  # A saved mapping whose joints are not the model's, in its order, is refused (it would turn the wrong joints).
  sed 's/^    Hips: \[/    Pelvis: [/' "$tmp/gangnam.yaml" > "$tmp/gangnam-renamed.yaml"
  check saved-map-other-joints 1 "error: the saved mapping lists 'Pelvis' where the model has 'Hips'" "$bin" split "$shipped_model" "$mixamo" --out "$tmp/gr" --joint-map "$tmp/gangnam-renamed.yaml"
  check split-gangnam 0 'expression.bvh' "$bin" split "$shipped_model" "$mixamo" --out "$tmp/gangnam" --joint-map "$tmp/gangnam.yaml"
  check stream-saved-map-says-so 0 "stream: mapping from the joint map's saved mapping" sh -c "\"$bin\" stream \"$shipped_model\" --layer expression --joint-map \"$tmp/gangnam.yaml\" < \"$mixamo\" 2>&1 > \"$tmp/gangnam-stream.bvh\""
  check stream-saved-map-equals-split 0 '^\| all joints \| [0-9.e+-]+ \| ([0-9.]+e-[0-9]+|0) \|' "$bin" compare "$tmp/gangnam/expression.bvh" "$tmp/gangnam-stream.bvh"
  check split-saved-map-equals-split 0 '^\| all joints \| [0-9.e+-]+ \| ([0-9.]+e-[0-9]+|0) \|' sh -c "\"$bin\" split \"$shipped_model\" \"$mixamo\" --out \"$tmp/gangnam2\" > /dev/null && \"$bin\" compare \"$tmp/gangnam/expression.bvh\" \"$tmp/gangnam2/expression.bvh\""
  # Issue 29: --gain 1 gives the clip back; the foot fix moved its legs by 1.6 degrees.
  check modulate-gain-one-keeps-the-clip 0 '^\| all joints \| ([0-9.]+e-1[0-9]|0) \| ([0-9.]+e-1[0-9]|0) \| ([0-9.]+e-1[0-9]|0) \|' sh -c "\"$bin\" modulate \"$shipped_model\" \"$data/expressive/05_02.bvh\" --gain 1 -o \"$tmp/g1.bvh\" > /dev/null && \"$bin\" compare \"$data/expressive/05_02.bvh\" \"$tmp/g1.bvh\""
  # --latency at the foot fix's look-ahead (its 0.1 s ease): the stream's body mechanics is split's,
  # on the model's skeleton (with split's floor) and on a Mixamo rig (with the saved mapping).
  # Without it the Mixamo dance's feet were up to 120 cm from split's.
  cmu="$data/neutral/02_01.bvh"
  floor=$("$bin" split "$shipped_model" "$cmu" --out "$tmp/cmu-split" | sed -n 's/.*floor at \([-0-9.]*\) model units.*/\1/p')
  check stream-latency-equals-split 0 '^ok$' sh -c "\"$bin\" stream \"$shipped_model\" --latency 0.1 --floor $floor < \"$cmu\" 2>/dev/null > \"$tmp/cmu-stream.bvh\" && \"$bin\" compare \"$tmp/cmu-split/mechanics.bvh\" \"$tmp/cmu-stream.bvh\" | awk -F'|' '/all joints/ { print (\$4 + 0 < 0.01 && \$5 + 0 < 0.01) ? \"ok\" : \$0 }'"
  # The fingers' posture, the take's so far (the default) or the model's, is the same live as offline.
  check stream-expression-equals-split 0 '^ok$' sh -c "\"$bin\" stream \"$shipped_model\" --layer expression --latency 0.1 --floor $floor < \"$cmu\" 2>/dev/null > \"$tmp/cmu-stream-e.bvh\" && \"$bin\" compare \"$tmp/cmu-split/expression.bvh\" \"$tmp/cmu-stream-e.bvh\" | awk -F'|' '/all joints/ { print (\$4 + 0 < 0.01 && \$5 + 0 < 0.01) ? \"ok\" : \$0 }'"
  check stream-finger-posture-model-equals-split 0 '^ok$' sh -c "\"$bin\" split \"$shipped_model\" \"$cmu\" --finger-posture model --out \"$tmp/cmu-split-model\" > /dev/null && \"$bin\" stream \"$shipped_model\" --finger-posture model --layer expression --latency 0.1 --floor $floor < \"$cmu\" 2>/dev/null > \"$tmp/cmu-stream-m.bvh\" && \"$bin\" compare \"$tmp/cmu-split-model/expression.bvh\" \"$tmp/cmu-stream-m.bvh\" | awk -F'|' '/all joints/ { print (\$4 + 0 < 0.01 && \$5 + 0 < 0.01) ? \"ok\" : \$0 }' && ! cmp -s \"$tmp/cmu-stream-e.bvh\" \"$tmp/cmu-stream-m.bvh\""
  check stream-latency-saved-map-equals-split 0 '^ok$' sh -c "\"$bin\" stream \"$shipped_model\" --latency 0.1 --joint-map \"$tmp/gangnam.yaml\" < \"$mixamo\" 2>/dev/null > \"$tmp/gangnam-mech.bvh\" && \"$bin\" compare \"$tmp/gangnam/mechanics.bvh\" \"$tmp/gangnam-mech.bvh\" | awk -F'|' '/all joints/ { print (\$4 + 0 < 1e-6 && \$5 + 0 < 1e-6) ? \"ok\" : \$0 }'"
elif [ -n "${DECOUPLE_REQUIRE_DATA:-}" ]; then
  failed=$((failed + 1))
  echo "FAILED stream-saved-map: DECOUPLE_REQUIRE_DATA is set but $mixamo is missing"
fi
# Issue 26: an actor calibration from neutral takes, used by every command that decouples, and
# refused for another model or rig.
bandai_walk="$data/bandai/neutral/dataset-1_walk_normal_001.bvh"
if [ -n "$data" ] && [ -f "$bandai_walk" ] && [ -f "$mixamo" ]; then
  shipped_model="$src/models/cmu-neutral-300.dcm"
  other_walk="$data/bandai/neutral/dataset-1_walk_normal_002.bvh"
  check calibrate-table 0 '^\| RightForeArm \| [0-9.]+ \| [0-9.]+ \|$' "$bin" calibrate "$shipped_model" "$bandai_walk" -o "$tmp/actor.yaml"
  check calibrate-file 0 '^rig: "22 joints, [0-9a-f]{16}"$' grep '^rig:' "$tmp/actor.yaml"
  # The other walk of the same person: E* falls (5 to 2 degrees in experiments/calibration).
  check split-with-actor 0 '^lower$' sh -c "\"$bin\" split \"$shipped_model\" \"$other_walk\" --out \"$tmp/w0\" > /dev/null && \"$bin\" split \"$shipped_model\" \"$other_walk\" --out \"$tmp/w1\" --actor \"$tmp/actor.yaml\" > /dev/null && awk -F, 'FNR > 2 { s[FILENAME] += \$4 } END { print (s[ARGV[2]] < 0.6 * s[ARGV[1]]) ? \"lower\" : \"not lower\" }' \"$tmp/w0/activity.csv\" \"$tmp/w1/activity.csv\""
  check stream-with-actor 0 'HIERARCHY' sh -c "\"$bin\" stream \"$shipped_model\" --actor \"$tmp/actor.yaml\" < \"$other_walk\" 2>/dev/null | head -1"
  check modulate-with-actor 0 'expressiveness x1.5' "$bin" modulate "$shipped_model" "$other_walk" --gain 1.5 --actor "$tmp/actor.yaml" -o "$tmp/w2.bvh"
  check mix-with-actors 0 'expressiveness of' "$bin" mix "$shipped_model" --mechanics "$other_walk" --actor "$tmp/actor.yaml" --expression "$mixamo" -o "$tmp/w3.bvh"
  check actor-other-rig 1 "actor.yaml: error: was made for another rig \(22 joints, [0-9a-f]+\) than .*Gangnam-Style.bvh's" "$bin" split "$shipped_model" "$mixamo" --out "$tmp/w4" --actor "$tmp/actor.yaml"
  check actor-mix-expression-rig 1 "was made for another rig" "$bin" mix "$shipped_model" --mechanics "$other_walk" --expression "$mixamo" --expression-actor "$tmp/actor.yaml" -o "$tmp/w5.bvh"
  # Each expression clip with its own performer: the Mixamo clip uncalibrated, the Bandai walk calibrated.
  check mix-per-clip-actors 0 'expressiveness of' "$bin" mix "$shipped_model" --mechanics "$other_walk" --actor "$tmp/actor.yaml" --expression "$mixamo:0.5" --expression "$bandai_walk:0.5" --expression-actor none --expression-actor "$tmp/actor.yaml" -o "$tmp/w5b.bvh"
  check actor-other-model 1 "actor.yaml: error: was made with another model file" "$bin" split "$model" "$other_walk" --out "$tmp/w6" --actor "$tmp/actor.yaml"
  sed 's/^\(  "Neck": {offset_deg: \)[0-9.]*/\190.000/' "$tmp/actor.yaml" > "$tmp/edited.yaml"
  check actor-edited-angle 1 "edited.yaml:[0-9]+: error: joints.Neck.offset_deg: 90.000 is not the quaternion's angle" "$bin" split "$shipped_model" "$other_walk" --out "$tmp/w7" --actor "$tmp/edited.yaml"
  check actor-not-a-calibration 1 "gangnam.yaml: error: not an actor calibration" "$bin" split "$shipped_model" "$other_walk" --out "$tmp/w8" --actor "$tmp/gangnam.yaml"
  # A take that is not neutral among neutral ones is named.
  check calibrate-warns-styled-take 0 "calibrate: warning: .*dataset-1_dance-short_normal_001.bvh does not look neutral" "$bin" calibrate "$shipped_model" "$bandai_walk" "$other_walk" "$data/bandai/neutral/dataset-1_walk-left_normal_001.bvh" "$data/bandai/expressive/dataset-1_dance-short_normal_001.bvh" -o "$tmp/actor2.yaml"
  # The styled take pulls the offsets its way, but only it is named: the neutral ones are judged
  # about their own offsets.
  check calibrate-names-only-the-styled-take 0 '^1$' sh -c "\"$bin\" calibrate \"$shipped_model\" \"$bandai_walk\" \"$other_walk\" \"$data/bandai/neutral/dataset-1_walk-left_normal_001.bvh\" \"$data/bandai/expressive/dataset-1_dance-short_normal_001.bvh\" -o \"$tmp/actor2b.yaml\" 2>&1 >/dev/null | grep -c warning"
  # One take alone that is far too active for a neutral one is named too; a neutral walk is not.
  check calibrate-warns-one-busy-take 0 "calibrate: warning: .*dataset-1_dance-short_normal_001.bvh does not look neutral \(activity 0.[0-9]+ once the offsets are removed" "$bin" calibrate "$shipped_model" "$data/bandai/expressive/dataset-1_dance-short_normal_001.bvh" -o "$tmp/actor4.yaml"
  check calibrate-one-neutral-take-no-warning 0 '^none$' sh -c "\"$bin\" calibrate \"$shipped_model\" \"$bandai_walk\" -o \"$tmp/actor5.yaml\" 2>&1 >/dev/null | grep -c warning | sed 's/^0$/none/'"
  # Several takes: the file keeps each take's motion and constants, which the split follows; a
  # file edited out of shape is refused naming the key.
  check calibrate-motion-keys 0 '^motion_features: \["hips_velocity.x"' grep '^motion_features:' "$tmp/actor2b.yaml"
  check split-follows-motion 0 'mechanics.bvh' "$bin" split "$shipped_model" "$data/bandai/neutral/dataset-1_run_normal_001.bvh" --actor "$tmp/actor2b.yaml" --out "$tmp/w9"
  sed 's/^motion_scale: \[[0-9.e-]*/motion_scale: [0/' "$tmp/actor2b.yaml" > "$tmp/scale0.yaml"
  check actor-motion-scale-zero 1 "scale0.yaml:[0-9]+: error: motion_scale: every standard deviation must be above 0" "$bin" split "$shipped_model" "$other_walk" --out "$tmp/w10" --actor "$tmp/scale0.yaml"
  awk '/^takes:/ { t = 1 } !(t && /^      "Head": \[/ && !done++)' "$tmp/actor2b.yaml" > "$tmp/nohead.yaml"
  check actor-motion-offset-missing 1 "nohead.yaml:[0-9]+: error: takes.*offsets: has no offset for joint 'Head'" "$bin" split "$shipped_model" "$other_walk" --out "$tmp/w11" --actor "$tmp/nohead.yaml"
  # The streamed split (a BVH on the model's skeleton) removes the calibration as the whole-clip split does.
  check calibrate-cmu 0 'the actor.s offsets on 30 joints' "$bin" calibrate "$shipped_model" "$data/neutral/02_01.bvh" -o "$tmp/s2.yaml"
  check split-actor-streamed-equals-in-memory 0 '^\| all joints \| [0-9.e+-]+ \| ([0-9.]+e-1[0-9]|0) \|' sh -c "\"$bin\" split \"$shipped_model\" \"$data/neutral/02_02.bvh\" --actor \"$tmp/s2.yaml\" --out \"$tmp/st1\" > /dev/null && \"$bin\" split \"$shipped_model\" \"$data/neutral/02_02.bvh\" --actor \"$tmp/s2.yaml\" --in-memory --out \"$tmp/st2\" > /dev/null && \"$bin\" compare \"$tmp/st1/expression.bvh\" \"$tmp/st2/expression.bvh\""
  # ... and one that follows the motion (two takes: a walk and a run of subject 16) the same way.
  check calibrate-cmu-two-kinds 0 'Each frame will remove the takes. own offsets' "$bin" calibrate "$shipped_model" "$data/neutral/16_15.bvh" "$data/neutral/16_36.bvh" -o "$tmp/s3.yaml"
  check split-motion-actor-streamed-equals-in-memory 0 '^\| all joints \| [0-9.e+-]+ \| ([0-9.]+e-1[0-9]|0) \|' sh -c "\"$bin\" split \"$shipped_model\" \"$data/neutral/16_45.bvh\" --actor \"$tmp/s3.yaml\" --out \"$tmp/st3\" > /dev/null && \"$bin\" split \"$shipped_model\" \"$data/neutral/16_45.bvh\" --actor \"$tmp/s3.yaml\" --in-memory --out \"$tmp/st4\" > /dev/null && \"$bin\" compare \"$tmp/st3/expression.bvh\" \"$tmp/st4/expression.bvh\""
  # A clip unlike every calibration take is told, in every way of splitting it: subject 16's run on
  # a calibration from its walk; not its other walk, nor the run on the walk-and-run calibration.
  check calibrate-keeps-speed 0 '16_15.bvh": \{frames: [0-9]+, .*speed: 0\.[0-9]+' sh -c "\"$bin\" calibrate \"$shipped_model\" \"$data/neutral/16_15.bvh\" -o \"$tmp/walk16.yaml\" > /dev/null 2>&1 && cat \"$tmp/walk16.yaml\""
  check calibrate-one-take-speed 0 'The take moves at 0\.[0-9]+ actor heights a second' "$bin" calibrate "$shipped_model" "$data/neutral/16_15.bvh" -o "$tmp/walk16b.yaml"
  check split-unlike-every-take 0 "warning: .*16_45.bvh moves at [0-9.]+ actor heights a second, unlike every take the actor was calibrated on \(0\.[0-9]+\)" "$bin" split "$shipped_model" "$data/neutral/16_45.bvh" --actor "$tmp/walk16.yaml" --out "$tmp/u1"
  check split-in-memory-unlike-every-take 0 "warning: .*16_45.bvh moves at [0-9.]+ actor heights a second, unlike every take" "$bin" split "$shipped_model" "$data/neutral/16_45.bvh" --actor "$tmp/walk16.yaml" --in-memory --out "$tmp/u2"
  check stream-unlike-every-take 0 "stream: warning: .*16_45.bvh moves at [0-9.]+ actor heights a second, unlike every take" sh -c "\"$bin\" stream \"$shipped_model\" \"$data/neutral/16_45.bvh\" --actor \"$tmp/walk16.yaml\" > /dev/null"
  check split-like-a-take-no-warning 0 '^none$' sh -c "\"$bin\" split \"$shipped_model\" \"$data/neutral/16_21.bvh\" --actor \"$tmp/walk16.yaml\" --out \"$tmp/u3\" 2>&1 >/dev/null | grep -c warning | sed 's/^0$/none/'"
  check split-like-one-of-the-takes-no-warning 0 '^none$' sh -c "\"$bin\" split \"$shipped_model\" \"$data/neutral/16_45.bvh\" --actor \"$tmp/s3.yaml\" --out \"$tmp/u4\" 2>&1 >/dev/null | grep -c warning | sed 's/^0$/none/'"
  # HDM_bd's first jog holds its left hand half a turn off for the whole take: named, and left out.
  hdm_bd="$data/hdm05/bd"
  check calibrate-leaves-out-a-flipped-segment 0 "calibrate: warning: .*HDM_bd_jogLeftCircle4StepsRstart_001_120.amc: LeftHand is more than 90 degrees" "$bin" calibrate "$shipped_model" "$hdm_bd/HDM_bd_jogLeftCircle4StepsRstart_001_120.amc" --asf "$hdm_bd/HDM_bd.asf" -o "$tmp/bd.yaml"
  check calibrate-left-out-in-the-file 0 'left_out: \["LeftHand"\]' cat "$tmp/bd.yaml"
  check calibrate-left-out-reads-back 0 "bd1: mechanics.bvh" "$bin" split "$shipped_model" "$hdm_bd/HDM_bd_jogLeftCircle4StepsRstart_002_120.amc" --asf "$hdm_bd/HDM_bd.asf" --actor "$tmp/bd.yaml" --out "$tmp/bd1"
  check calibrate-two-rigs 1 "Gangnam-Style.bvh: error: is on another rig than" "$bin" calibrate "$shipped_model" "$bandai_walk" "$mixamo" -o "$tmp/actor3.yaml"
  # A person's model (decouple adapt): the output layer refitted to the walk, a model file every
  # command reads; the person's other walk splits nearer neutral than with the shipped model.
  check adapt-report 0 'person.dcm: the output layer refitted to [0-9]+ frames of 1 take: B from O [0-9.]+ -> [0-9.]+ degrees' "$bin" adapt "$shipped_model" "$bandai_walk" -o "$tmp/person.dcm"
  check adapt-description 0 'adapted to dataset-1_walk_normal_001.bvh \(decouple adapt, strength 0.03\)' "$bin" check "$tmp/person.dcm"
  check adapt-speeds-shown 0 '^adapted to   1 take moving at [0-9]+\.[0-9]{2} actor heights a second' "$bin" check "$tmp/person.dcm"
  check split-with-adapted-model 0 '^lower$' sh -c "\"$bin\" split \"$tmp/person.dcm\" \"$other_walk\" --out \"$tmp/w2\" > /dev/null && awk -F, 'FNR > 2 { s[FILENAME] += \$4 } END { print (s[ARGV[2]] < 0.6 * s[ARGV[1]]) ? \"lower\" : \"not lower\" }' \"$tmp/w0/activity.csv\" \"$tmp/w2/activity.csv\""
  # The walk's model on the person's dash: a warning that it moves unlike every adaptation take (the
  # streamed split, the whole-clip one and stream alike); the other walk splits without one.
  dash="$data/bandai/neutral/dataset-1_dash_normal_001.bvh"
  check adapted-split-warns-unlike-the-takes 0 "warning: .*dataset-1_dash_normal_001.bvh moves at [0-9.]+ actor heights a second, unlike every take the model was adapted to \([0-9.]+\)" "$bin" split "$tmp/person.dcm" "$dash" --out "$tmp/w9"
  check adapted-in-memory-split-warns 0 "unlike every take the model was adapted to" "$bin" split "$tmp/person.dcm" "$dash" --in-memory --out "$tmp/w9"
  check adapted-stream-warns 0 "stream: warning: stdin moves at .*unlike every take the model was adapted to" sh -c "\"$bin\" stream \"$tmp/person.dcm\" < \"$dash\" 2>&1 > /dev/null"
  check adapted-split-like-the-takes 0 '^quiet$' sh -c "\"$bin\" split \"$tmp/person.dcm\" \"$other_walk\" --out \"$tmp/w9\" 2>&1 | grep -q warning && echo warned || echo quiet"
  check adapt-bad-strength 105 "^--strength: must be a finite number above 0, got '0'" "$bin" adapt "$shipped_model" "$bandai_walk" -o "$tmp/person2.dcm" --strength 0
  check adapt-warns-styled-take 0 "adapt: warning: .*dataset-1_dance-short_normal_001.bvh does not look neutral" "$bin" adapt "$shipped_model" "$data/bandai/expressive/dataset-1_dance-short_normal_001.bvh" -o "$tmp/dancer.dcm"
  check adapt-leaves-out-a-flipped-segment 0 "adapt: warning: .*HDM_bd_jogLeftCircle4StepsRstart_001_120.amc: LeftHand is more than 90 degrees" "$bin" adapt "$shipped_model" "$data/hdm05/bd/HDM_bd_jogLeftCircle4StepsRstart_001_120.amc" -o "$tmp/bd.dcm"
  check adapt-kept-nothing-on-error 0 '^absent$' sh -c "[ -e \"$tmp/person2.dcm\" ] && echo present || echo absent"
  # A take that cannot be read: one line naming it, and the model file already there is kept as it was.
  cp "$tmp/person.dcm" "$tmp/person-kept.dcm"
  check adapt-missing-take 1 '^/nonexistent/walk.bvh: error: cannot open' "$bin" adapt "$shipped_model" /nonexistent/walk.bvh -o "$tmp/person.dcm"
  check adapt-keeps-the-file-on-error 0 '^kept$' sh -c "cmp -s \"$tmp/person.dcm\" \"$tmp/person-kept.dcm\" && echo kept"
elif [ -n "${DECOUPLE_REQUIRE_DATA:-}" ]; then
  failed=$((failed + 1))
  echo "FAILED calibrate: DECOUPLE_REQUIRE_DATA is set but $bandai_walk is missing"
fi
# Issue 28: an output named for a format the command cannot write is refused (it wrote BVH text into out.glb).
check convert-to-glb 0 "out.glb: [0-9]+ joints" "$bin" convert "$clip" -o "$tmp/out.glb"
check convert-from-glb 0 "back.bvh: [0-9]+ joints" "$bin" convert "$tmp/out.glb" -o "$tmp/back.bvh"
check convert-glb-round-trip 0 '^\| all joints \| [0-9.e+-]+ \| ([0-9.]+e-0[5-9]|0) \|' "$bin" compare "$clip" "$tmp/back.bvh"
check split-glb 0 'layers.glb \(original, mechanics, expression, network\)' "$bin" split "$model" "$clip" --format glb --out "$tmp/sg"
check split-glb-mechanics-as-bvh 0 '^\| all joints \| [0-9.e+-]+ \| ([0-9.]+e-(0[5-9]|[1-9][0-9])|0) \|' sh -c "\"$bin\" split \"$model\" \"$clip\" --out \"$tmp/sb\" > /dev/null && \"$bin\" convert \"$tmp/sg/layers.glb\" --animation mechanics -o \"$tmp/sgm.bvh\" > /dev/null && \"$bin\" compare \"$tmp/sb/mechanics.bvh\" \"$tmp/sgm.bvh\""
check split-finger-posture 0 "sfp: mechanics.bvh" "$bin" split "$model" "$clip" --finger-posture take --out "$tmp/sfp"
check split-finger-posture-unknown 105 "--finger-posture: hands not in" "$bin" split "$model" "$clip" --finger-posture hands --out "$tmp/sfx"
check split-glb-input 0 "sgg: mechanics.bvh" "$bin" split "$model" "$tmp/out.glb" --out "$tmp/sgg"
check split-format-unknown 105 "--format: fbx not in" "$bin" split "$model" "$clip" --format fbx --out "$tmp/sx"
printf 'Kaydara FBX Binary  \0\x1a\0broken' > "$tmp/broken.fbx"
check fbx-broken 1 "broken.fbx: error: not a readable FBX file" "$bin" info "$tmp/broken.fbx"
check rest-frame-glb-refused 1 "out.glb: error: --rest-frame: a glTF file's rest pose is its nodes'" "$bin" convert "$tmp/out.glb" --rest-frame 0 -o "$tmp/rf.bvh"
check rest-frame-past-the-end 1 "error: --rest-frame 99999: the clip has frames 0 to [0-9]+" "$bin" convert "$clip" --rest-frame 99999 -o "$tmp/rf.bvh"
check rest-frame-bvh 0 "rf.bvh: [0-9]+ joints" "$bin" convert "$clip" --rest-frame 10 -o "$tmp/rf.bvh"
check glb-missing-animation 1 "out.glb: error: has no animation 'run'" "$bin" info "$tmp/out.glb" --animation run
check modulate-to-fbx-refused 1 "out.FBX: error: clips are written as BVH \\(\\.bvh\\) or glTF \\(\\.glb, \\.gltf\\), and '.fbx' names another format" "$bin" modulate "$model" "$clip" --gain 0.5 -o "$tmp/out.FBX"
check convert-refused-writes-nothing 1 '^absent$' sh -c "test -e \"$tmp/out.FBX\" && echo present || echo absent; exit 1"
check unknown-command 2 "^decouple: error: unknown command 'spilt' \(did you mean 'split'\?\); commands: info, resample" "$bin" spilt
check unknown-command-far 2 "^decouple: error: unknown command 'nosuchcmd'; commands:" "$bin" nosuchcmd
check synth-negative-seed 105 "--seed: must be a whole number \(digits only, no sign\), got '-1'" "$bin" synth --out "$tmp/c3" --seed -1
check render-frame-past-the-end 1 'render: error: --frames 99999 is not a frame of the clips \(0 to 119\)' "$bin" render "$clip" --frames 99999 -o "$tmp/r3.png"
check render-negative-frame 1 'render: error: --frames -1 is not a frame of the clips' "$bin" render "$clip" --frames=-1 -o "$tmp/r3.png"
check render-video-avi 1 'x.avi: error: a video.s name must end in .mp4 \(H.264\) or .gif' "$bin" render "$clip" --video "$tmp/x.avi"
check render-video-quote-in-name 0 "it's.gif: written" "$bin" render "$clip" --video "$tmp/it's.gif" --width 64 --height 64
check features-missing-contacts 1 "^$tmp/missing.csv: error: cannot open \(No such file or directory\)" "$bin" features "$clip" --contacts "$tmp/missing.csv"
check set-empty-value 1 "^--set: error: network.hidden: no value after '='" "$bin" dataset "$src/configs/quickstart.yaml" --set network.hidden=
check set-empty-string-allowed 0 '\| neutral \|' "$bin" dataset "$src/configs/quickstart.yaml" --set 'data.cache_dir=""'
check dataset-memory-estimate 1 '^data.neutral: error: needs about [0-9.]+ GiB of memory, more than the [0-9.]+ [GM]iB this machine has available' "$bin" dataset "$src/configs/quickstart.yaml" --set data.neutral.synthetic.neutral=100000 --no-cache
mkdir -p "$tmp/globbed/sub.bvh" && cp "$clip" "$tmp/globbed/a.bvh" && ln -s nowhere.bvh "$tmp/globbed/dangling.bvh"
check glob-matches-folder 1 "matches '$tmp/globbed/sub.bvh', which is a folder, not a clip" "$bin" dataset "$src/configs/quickstart.yaml" --set "data.neutral.clips=$tmp/globbed/s*.bvh"
check glob-matches-dangling-link 1 "matches '$tmp/globbed/dangling.bvh', which is a symbolic link to nothing" "$bin" dataset "$src/configs/quickstart.yaml" --set "data.neutral.clips=$tmp/globbed/d*.bvh"

train=$(dirname "$bin")/decouple-train
if [ -x "$train" ]; then
  check train-env-json-disk-full 1 '^stdout: error: cannot write' sh -c "\"$train\" env --json > /dev/full"
  check train-env-threads-capped 0 '^decouple-train: note: --threads 100000 capped at the [0-9]+ cores this process may use' "$train" env --threads 100000
  check train-env-threads-zero 105 '^--threads: Value 0 not in range 1 to 1048576' "$train" env --threads 0
fi

echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
