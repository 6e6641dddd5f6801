#!/usr/bin/env bash
# Builds everything and runs every test. This is the README's test command and what CI runs.
#
#   scripts/test.sh
#
# Installs missing packages (scripts/setup.sh), configures build/ in Release with warnings as
# errors, builds, and runs all GoogleTest suites through CTest. Exits non-zero on any failure.
# Environment: DECOUPLE_DATA_DIR (real clips, default ../shared/mocap); with CI=true a missing data
# folder fails the real-clip tests instead of skipping them.
set -euo pipefail
cd "$(dirname "$0")/.."

bash scripts/setup.sh
jobs=$(nproc 2>/dev/null || echo 2)
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DDECOUPLE_WARNINGS_AS_ERRORS=ON
cmake --build build -j"$jobs"

# Set-up selects OpenBLAS; a test checks that it is what LibTorch really uses.
export DECOUPLE_EXPECT_BLAS=OpenBLAS
if [ "${CI:-}" = true ]; then export DECOUPLE_REQUIRE_DATA=1; fi
ctest --test-dir build --output-on-failure -j"$jobs"
