#!/usr/bin/env bash
# The README's picture of the Blender add-on, taken of a real Blender window on a virtual X
# display (Debian's xvfb; scripts/setup.sh does not install it, this script does when missing):
#   scripts/blender_screenshot.sh [OUT.png]   (default experiments/figures/blender_panel.png)
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
out="${1:-$here/experiments/figures/blender_panel.png}"
data="${DECOUPLE_DATA_DIR:-$here/../shared/mocap}"
if ! command -v Xvfb >/dev/null; then
  sudo=""; [ "$(id -u)" = 0 ] || sudo=sudo
  $sudo apt-get install -y -qq xvfb
fi
display=":$((90 + RANDOM % 9))"
Xvfb "$display" -screen 0 1600x900x24 >/dev/null 2>&1 &
xvfb=$!
trap 'kill $xvfb 2>/dev/null || true' EXIT
sleep 1
DISPLAY="$display" PYTHONPATH="$here/build/python" timeout 120 blender --factory-startup --enable-event-simulate \
  --python "$here/scripts/blender_screenshot.py" -- "$data/expressive/05_02.bvh" "$out.part.png"
mv "$out.part.png" "$out"
echo "wrote $out"
