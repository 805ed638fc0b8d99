# Set-up shared by scripts/sync_experiments.sh and scripts/sync_pose_sweep.sh (sourced, with the
# caller's arguments): CM, DATA and OUT from $1..$3 (defaults build/tools/cagemark,
# tests/data/opensubdiv, results/sync), checked; TMP, a folder removed on exit, holding the
# fixed test key "$TMP/key" (so reruns give the same tables); vertices FILE, a mesh's vertex count;
# timed_verify SUSPECT RECORD, which sets $json (`verify --json`) and $ms (its wall time).
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
CM="${1:-$ROOT/build/tools/cagemark}"
DATA="${2:-$ROOT/tests/data/opensubdiv}"
OUT="${3:-$ROOT/results/sync}"
[ -x "$CM" ] || { echo "no cagemark executable at $CM (build first: scripts/build.sh)" >&2; exit 2; }
[ -d "$DATA" ] || { echo "no data folder $DATA" >&2; exit 2; }
mkdir -p "$OUT"
TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
printf 'cagemark-sync-experiments-key-v1' > "$TMP/key"
chmod 600 "$TMP/key"

vertices() {  # vertex count of a mesh file, from `inspect --json`
  "$CM" inspect "$1" --json | python3 -c 'import json,sys; print(json.load(sys.stdin)["cages"][0]["vertices"])'
}

timed_verify() {  # sets json (the report; empty if verify failed) and ms (wall-clock milliseconds)
  local start end
  start=$(date +%s%N)
  json=$("$CM" verify "$1" --record "$2" --key-file "$TMP/key" --json || true)
  end=$(date +%s%N)
  ms=$(( (end - start) / 1000000 ))
}
