#!/usr/bin/env bash
# End-to-end checks of the `decouple` command line: exit codes and one-line errors.
#   tests/cli_test.sh BIN_DIR SOURCE_DIR
set -u
bin=$1/decouple
src=$2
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
check synth-bad-option 1 'synth: error: --fps must be' "$bin" synth --out "$tmp/c2" --fps 5
clip=$(ls "$tmp"/corpus/neutral/*walk*.bvh | head -1)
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
check dataset-quickstart 0 '\| neutral \| 40 \| 24000 \|' "$bin" dataset "$src/configs/quickstart.yaml" --no-cache
check dataset-bad-glob 1 "data.neutral.clips: 'nope/\*.bvh' matches no file" "$bin" dataset "$src/configs/quickstart.yaml" --set 'data.neutral.clips=nope/*.bvh'

model="$src/tests/data/golden_v1.dcm"
check model-check 0 'largest difference from LibTorch .*: ok' "$bin" check "$model"
head -c 200 "$model" > "$tmp/truncated.dcm"
check model-truncated 1 'truncated.dcm: error: file is 200 bytes' "$bin" check "$tmp/truncated.dcm"
check split 0 'mechanics.bvh, expression.bvh, network.bvh' "$bin" split "$model" "$clip" --out "$tmp/split"
check split-readback 0 'frames +120' "$bin" info "$tmp/split/expression.bvh"
check modulate 0 'expressiveness x0.5' "$bin" modulate "$model" "$clip" --gain 0.5 -o "$tmp/m.bvh"
check modulate-nan-gain 105 "--gain: must be a number from 0 to 4, got 'nan'" "$bin" modulate "$model" "$clip" --gain nan -o "$tmp/m2.bvh"
check split-infinite-activity-gain 105 "--activity-gain: must be a finite number above 0, got 'inf'" "$bin" split "$model" "$clip" --activity-gain inf --out "$tmp/s2"
check blend-infinite-window 1 "--mechanics-window must be T0:T1 seconds" "$bin" blend "$model" "$clip" "$clip" --mechanics-window 0:inf -o "$tmp/b2.bvh"
other=$(ls "$tmp"/corpus/neutral/*.bvh | tail -1)
check mix 0 'body mechanics of' "$bin" mix "$model" --mechanics "$clip" --expression "$other" --length loop -o "$tmp/mix.bvh"
check blend 0 'asynchronous blend' "$bin" blend "$model" "$clip" "$other" --mechanics-window 0.5:1 --expression-window 1:1.5 -o "$tmp/b.bvh"
check blend-bad-window 1 'blend: error: --mechanics-window must be T0:T1' "$bin" blend "$model" "$clip" "$other" --mechanics-window 2 -o "$tmp/b.bvh"
check blend-window-after-the-end 1 'blend: error: --mechanics-window opens at 100.000 s, after the last frame' "$bin" blend "$model" "$clip" "$other" --mechanics-window 100:200 --expression-window 0:1 -o "$tmp/b3.bvh"
sed 's/JOINT Head$/JOINT Skull/' "$clip" > "$tmp/skull.bvh"
check split-other-skeleton 1 "skull.bvh: error: the clip's skeleton is not the model's: 'Skull' where the model has 'Head'" "$bin" split "$model" "$tmp/skull.bvh" --out "$tmp/s2"
"$bin" stream "$model" < "$clip" > "$tmp/stream.bvh" 2> "$tmp/stream.err"
check stream-readback 0 'frames +120' "$bin" info "$tmp/stream.bvh"
check stream-expression 0 'frames +120' sh -c "\"$bin\" stream \"$model\" --layer expression < \"$clip\" > \"$tmp/se.bvh\" && \"$bin\" info \"$tmp/se.bvh\""
check stream-no-header 1 "stdin: error: the stream ended before its header did" sh -c "\"$bin\" stream \"$model\" < /dev/null"
check render 0 'r.png: 640x420 pixels' "$bin" render "$clip" "$other" --frames 0,10000 --labels a,b --height 210 -o "$tmp/r.png"
check render-video 0 'v.mp4: written' "$bin" render "$clip" "$other" --video "$tmp/v.mp4" --width 160 --height 200
check render-video-frames 0 '^320,200,120$' ffprobe -v error -show_entries stream=width,height,nb_frames -of csv=p=0 "$tmp/v.mp4"
check render-needs-one-output 1 'render: error: give -o out.png or --video' "$bin" render "$clip"
check split-render 0 'mechanics.bvh' "$bin" split "$model" "$clip" --out "$tmp/split2" --render
check split-render-png 0 'split.png' ls "$tmp/split2"
check evaluate 0 '\| left arm \|' "$bin" evaluate "$model" "$tmp/corpus"

echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
