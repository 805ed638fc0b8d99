#!/usr/bin/env bash
# Reads USD files (crate layers, USDZ packages, USDA) with a reader cagemark did not write:
# TinyUSDZ (npm tinyusdz, WebAssembly, browser-only) in headless Chromium, via
# scripts/usd_independent.mjs. Prints a JSON array on stdout, one entry per file: ok, error,
# meshes (prim name, path, points as TinyUSDZ's render mesh has them) and the layer as TinyUSDZ
# writes it back as USDA (layerToString).
#   scripts/usd_independent.sh WORK_DIR FILE...
# The npm package is installed on first use into a project-local folder, never globally:
# $CAGEMARK_TINYUSDZ_PREFIX, default build/tinyusdz (npm install --prefix), pinned below.
# Exit status: 0 every file reported, 2 Chromium or TinyUSDZ failed, 77 node/npm/chromium
# missing (1 in CI, where scripts/install-deps.sh installs them).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
prefix=${CAGEMARK_TINYUSDZ_PREFIX:-$root/build/tinyusdz}
version=0.9.0-rc10
if [ $# -lt 2 ]; then
  echo "usage: $0 WORK_DIR FILE..." >&2
  exit 2
fi
for tool in node npm "${CAGEMARK_CHROMIUM:-chromium}"; do
  if ! command -v "$tool" >/dev/null 2>&1; then
    echo "usd_independent: $tool not found" >&2
    if [ -n "${CI:-}" ]; then exit 1; fi
    exit 77
  fi
done
if ! grep -q "\"version\": \"$version\"" "$prefix/node_modules/tinyusdz/package.json" 2>/dev/null; then
  mkdir -p "$prefix"
  npm install --prefix "$prefix" --no-audit --no-fund --loglevel=error "tinyusdz@$version" >&2
fi
work=$1
shift
exec node "$root/scripts/usd_independent.mjs" "$prefix" "$work" "$@"
