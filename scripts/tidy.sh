#!/usr/bin/env bash
# clang-tidy (.clang-tidy's checks, warnings as errors) on the C++ sources changed since BASE
# (default: the previous commit), using build/compile_commands.json. CI runs it after the build.
#   scripts/tidy.sh [BASE]        e.g. scripts/tidy.sh v0.1.0   (every file changed since the tag)
#   scripts/tidy.sh --all         every source file (slow: ~20 s a file with Eigen/CGAL headers)
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${BUILD:-build}
[ -f "$BUILD/compile_commands.json" ] || { echo "tidy: no $BUILD/compile_commands.json; run scripts/build.sh first" >&2; exit 2; }
command -v clang-tidy >/dev/null || { echo "tidy: clang-tidy not found (apt-get install clang-tidy)" >&2; exit 2; }
if [ "${1:-}" = "--all" ]; then
  files=$(git ls-files 'src/*.cpp' 'formats/*.cpp' 'tools/*.cpp')
else
  base=${1:-HEAD~1}
  if ! git rev-parse -q --verify "$base^{commit}" >/dev/null; then
    echo "tidy: no commit '$base' (shallow clone?); nothing to compare with"; exit 0
  fi
  files=$(git diff --name-only --diff-filter=d "$base" -- 'src/*.cpp' 'formats/*.cpp' 'tools/*.cpp')
fi
# Only files the build compiles (the database lists them).
list=()
for f in $files; do grep -q "\"file\": \".*/$f\"" "$BUILD/compile_commands.json" && list+=("$f"); done
if [ ${#list[@]} -eq 0 ]; then echo "tidy: no changed C++ source"; exit 0; fi
echo "tidy: ${#list[@]} file(s)"
# The database without GCC's precompiled-header flags (clang cannot read GCC's .gch).
db=$(mktemp -d)
trap 'rm -rf "$db"' EXIT
sed -E 's# -Winvalid-pch##g; s# -include [^ ]*cmake_pch\.hxx##g' "$BUILD/compile_commands.json" > "$db/compile_commands.json"
printf '%s\n' "${list[@]}" | xargs -P "$(nproc)" -n 1 clang-tidy -p "$db" --quiet
echo "tidy: clean"
