#!/usr/bin/env bash
# Installs the Debian packages Decouple needs, only those that are missing (Node.js and Chromium
# serve the web viewer's build and its browser test; ffmpeg encodes `decouple render --video`;
# clang and its runtime libraries build the libFuzzer targets, scripts/fuzz.sh; clang-format (with
# git, which lists the files) checks
# the layout, scripts/format.sh; jq reads run summaries in experiments/; python3-dev and
# pybind11-dev build the Python module, python3-numpy and python3-pytest test it, and Debian's
# blender runs the add-on's tests and checks that the module imports there).
#
#   scripts/setup.sh              everything (training needs LibTorch)
#   scripts/setup.sh --no-training  runtime, tools and tests only (no LibTorch)
#   scripts/setup.sh --no-blender   without Blender (its two packages are 54 MB to download, plus its libraries;
#                                   its test is then left out, except in CI, which needs it)
#
# Idempotent: when everything is installed it only queries dpkg (well under a second).
# Why OpenBLAS (the OpenMP build): Debian's LibTorch does its matrix products through whatever
# libblas.so.3 the system selects; the reference BLAS is about 8x slower for training, and the
# OpenMP flavour shares LibTorch's thread pool instead of starting a competing one.
set -euo pipefail

with_training=1
with_blender=1
for arg in "$@"; do
  case "$arg" in
    --no-training) with_training=0 ;;
    --no-blender) with_blender=0 ;;
    -h|--help) sed -n '2,14p' "$0"; exit 0 ;;
    *) echo "setup.sh: error: unknown argument '$arg' (try --help)" >&2; exit 2 ;;
  esac
done

packages=(
  cmake g++ make pkg-config git
  libeigen3-dev libyaml-cpp-dev libcli11-dev nlohmann-json3-dev
  libtinygltf-dev  # glTF 2.0 in and out (src/formats): keeps a character's meshes, skins and textures as they are
  libassimp-dev    # FBX in (src/formats/fbx.cpp): read by assimp, handed to the glTF reader
  libgtest-dev libgmock-dev libbenchmark-dev
  libopenblas0-openmp
  libcairo2-dev
  nodejs chromium
  ffmpeg jq gnuplot-nox
  clang libclang-rt-14-dev clang-format
  python3-dev pybind11-dev python3-numpy python3-pytest  # the Python module (infer/python) and its tests
)
if [ "$with_blender" = 1 ]; then
  packages+=(blender)  # Debian's Blender 3.4: the module imports in it, the add-on's tests run in it (ctest -R blender)
fi
if [ "$with_training" = 1 ]; then
  packages+=(libtorch-dev libgloo-dev)  # Gloo's headers: LibTorch's distributed layer (train/distributed.cpp)
fi

missing=()
for p in "${packages[@]}"; do
  status=$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null || true)
  [ "$status" = "install ok installed" ] || missing+=("$p")
done

if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  if [ "$(id -u)" = 0 ]; then
    sudo=()
  elif command -v sudo >/dev/null 2>&1; then
    sudo=(sudo)
  else
    echo "setup: error: missing packages (${missing[*]}) and not root; install them or rerun as root" >&2
    exit 1
  fi
  export DEBIAN_FRONTEND=noninteractive
  "${sudo[@]}" apt-get update -qq
  "${sudo[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# npm ships inside some nodejs builds (this machine's) and separately in Debian's; the web viewer's
# build needs it either way.
if ! command -v npm >/dev/null 2>&1; then
  echo "setup: installing npm"
  if [ "$(id -u)" = 0 ]; then apt-get install -y -qq --no-install-recommends npm; else sudo apt-get install -y -qq --no-install-recommends npm; fi
fi

# Make sure the OpenMP OpenBLAS is the selected libblas.so.3 (another flavour or the reference
# BLAS may have been selected by hand or installed later with a higher priority).
arch=$(dpkg --print-architecture 2>/dev/null || echo amd64)
triplet=$(gcc -print-multiarch 2>/dev/null || echo x86_64-linux-gnu)
want="/usr/lib/${triplet}/openblas-openmp/libblas.so.3"
alt="libblas.so.3-${triplet}"
if [ -e "$want" ]; then
  current=$(update-alternatives --query "$alt" 2>/dev/null | sed -n 's/^Value: //p')
  if [ "$current" != "$want" ]; then
    if [ "$(id -u)" = 0 ]; then
      update-alternatives --set "$alt" "$want" >/dev/null
      echo "setup: selected OpenBLAS (OpenMP) as libblas.so.3"
    else
      echo "setup: warning: libblas.so.3 is '$current', not OpenBLAS-OpenMP; training will be slow" >&2
    fi
  fi
fi
: "$arch"
echo "setup: all packages present"
