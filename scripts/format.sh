#!/usr/bin/env bash
# Applies .clang-format to every tracked C++ file, or with --check lists the files that differ
# from it and exits 1 (the format.check test).
#
#   scripts/format.sh [--check]
set -euo pipefail
cd "$(dirname "$0")/.."
formatter=${CLANG_FORMAT:-clang-format}
command -v "$formatter" >/dev/null || { echo "format.sh: error: $formatter not found (scripts/setup.sh installs clang-format)" >&2; exit 2; }
# Tracked files and new ones not yet added (so a file is formatted before its first commit). An
# empty list is an error: a check of no files would pass whatever the tree holds.
list=$(git ls-files --cached --others --exclude-standard '*.cpp' '*.h') || { echo "format.sh: error: git cannot list the files" >&2; exit 2; }
mapfile -t files <<< "$list"
[ -n "$list" ] && [ "${#files[@]}" -gt 0 ] || { echo "format.sh: error: no C++ files found (not a git checkout?)" >&2; exit 2; }
if [ "${1:-}" = --check ]; then
  bad=0
  for f in "${files[@]}"; do
    if ! "$formatter" --dry-run --Werror "$f" >/dev/null 2>&1; then
      echo "$f: error: not formatted as .clang-format says (run scripts/format.sh)"
      bad=1
    fi
  done
  [ "$bad" = 0 ] && echo "format.sh: ${#files[@]} files follow .clang-format"
  exit "$bad"
fi
"$formatter" -i "${files[@]}"
echo "format.sh: formatted ${#files[@]} files"
