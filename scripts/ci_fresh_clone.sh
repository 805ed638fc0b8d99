#!/usr/bin/env bash
# Times CI as it runs: a fresh clone of this repository's HEAD in an empty folder (no ../shared
# beside it), then .ci/run; the log, with the stage times `.ci/run` and ci-hardening.sh print,
# goes to DIR/ci.log. results/ci/ holds what it measured.
#   scripts/ci_fresh_clone.sh [DIR]   (default /tmp/ci-fresh; DIR is emptied first)
set -euo pipefail
src=$(cd "$(dirname "$0")/.." && pwd)
dir=${1:-/tmp/ci-fresh}
rm -rf "$dir"
mkdir -p "$dir"
git clone -q "$src" "$dir/cagemark"
cd "$dir/cagemark"
start=$(date +%s)
rc=0
.ci/run >"$dir/ci.log" 2>&1 || rc=$?
echo "rc=$rc elapsed=$(($(date +%s) - start)) s" | tee -a "$dir/ci.log"
grep -E "^ci: |^ci-hardening: |tests passed|Total Test time" "$dir/ci.log"
exit $rc
