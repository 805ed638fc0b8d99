#!/usr/bin/env bash
# Validates glTF/GLB files with the Khronos glTF-Validator and fails on any error:
#   scripts/validate_gltf.sh FILE_OR_FOLDER...
# (folders: every .gltf/.glb inside, recursively). The npm package gltf-validator is installed
# on first use into a project-local folder, never globally: $CAGEMARK_VALIDATOR_PREFIX, default
# build/validator (npm install --prefix). Exit status: 0 no errors, 1 errors found, 77 node or
# npm missing (ctest reports the test as skipped).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
prefix=${CAGEMARK_VALIDATOR_PREFIX:-$root/build/validator}
version=2.0.0-dev.3.10
if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
  echo "validate_gltf: node/npm not found; cannot run the Khronos glTF-Validator" >&2
  if [ -n "${CI:-}" ]; then exit 1; fi  # CI installs node (scripts/install-deps.sh): fail there
  exit 77
fi
pkg=$prefix/node_modules/gltf-validator
if [ ! -f "$pkg/package.json" ]; then
  mkdir -p "$prefix"
  npm install --prefix "$prefix" --no-audit --no-fund --loglevel=error "gltf-validator@$version" >&2
fi
exec node "$root/scripts/validate_gltf.mjs" "$pkg" "$@"
