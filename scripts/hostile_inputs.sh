#!/usr/bin/env bash
# Builds the hostile inputs of the second hardening round and measures how cagemark answers
# them: exit code, the first line of its message, wall time and peak memory (GNU time -v).
# Writes results/hardening/hostile_inputs.csv and .md (the machine and the command in the .md).
#
# Inputs (made here, every byte ours): a 1.2 MB glTF whose extras hold 400,000 empty objects;
# 1.2 MB and 120 MB records of empty objects without a valid MAC; a 100 MB forged record (a
# genuine record padded with 50M numbers, so its MAC no longer matches); the same 120 MB and 100 MB
# records with --max-record-bytes raised over them (so the linear scan, not the size check,
# refuses them); a glTF and a record with duplicate keys; a folder with links out of it.
#
# Usage: scripts/hostile_inputs.sh [CAGEMARK (default build/tools/cagemark)] [OUT (results/hardening)]
set -euo pipefail
cd "$(dirname "$0")/.."
CAGEMARK=$(realpath "${1:-build/tools/cagemark}")
OUT=${2:-results/hardening}
mkdir -p "$OUT"
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
cd "$WORK"
printf 'hostile-inputs-key-0123456789abcdef\n' >key
printf 'hostile-inputs-other-key-0123456789\n' >other.key
chmod 600 key other.key
"$CAGEMARK" embed "$OLDPWD/samples/blob.obj" m.obj -m hex:5eed --key-file key --no-distortion >/dev/null

python3 - <<'EOF'
import json, struct
# The octahedron glTF with 400,000 empty objects in its extras.
v = [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)]
f = [0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4, 2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5]
open("octa.bin", "wb").write(b"".join(struct.pack("<3f", *p) for p in v) + struct.pack("<24H", *f))
doc = {"asset": {"version": "2.0"},
       "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
       "buffers": [{"byteLength": 120, "uri": "octa.bin"}],
       "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 72},
                       {"buffer": 0, "byteOffset": 72, "byteLength": 48}],
       "accessors": [{"bufferView": 0, "componentType": 5126, "count": 6, "type": "VEC3",
                      "min": [-1, -1, -1], "max": [1, 1, 1]},
                     {"bufferView": 1, "componentType": 5123, "count": 24, "type": "SCALAR"}]}
text = json.dumps(doc)
open("empties.gltf", "w").write(text[:-1] + ', "extras": {"x": [' + ",".join(["{}"] * 400000) + "]}}")
open("duplicate.gltf", "w").write('{"asset": {"version": "2.0"}, ' + text[1:-1] + ', "asset": {"version": "2.0"}}')
rec = json.load(open("m.obj.cagemark.json"))
kid = rec["key_id"]
def empties(name, n):
    with open(name, "w") as out:
        out.write('{"format": "cagemark-record", "format_version": 1, "key_id": "%s", "cages": [{}' % kid)
        chunk = ",{}" * 100000
        for _ in range(n // 100000):
            out.write(chunk)
        out.write('], "mac": {"algorithm": "HMAC-SHA256", "value": "00"}}')
empties("record_1.2MB.json", 400000)
empties("record_16MB.json", 5500000)  # just under the default --max-record-bytes (16 MiB)
empties("record_120MB.json", 40000000)
# A genuine record padded with 50M numbers: its MAC no longer matches.
body = open("m.obj.cagemark.json").read().rstrip()
with open("record_forged_100MB.json", "w") as out:
    out.write(body[:-1] + ', "pad": [0')
    chunk = ",0" * 100000
    for _ in range(500):
        out.write(chunk)
    out.write("]}")
dup = open("m.obj.cagemark.json").read().replace('"message_hex"', '"message_hex": "0000",\n "message_hex"', 1)
open("record_duplicate.json", "w").write(dup)
EOF
mkdir -p tree/textures outside
printf 'OUTSIDE-SECRET' >outside/secret.txt
printf 'wood' >tree/textures/wood.txt
ln -s ../../outside/secret.txt tree/textures/stolen.png
ln -s /etc/passwd tree/textures/passwd.png
ln -s "$WORK/key" tree/textures/key.png
ln -s wood.txt tree/textures/alias.txt

CSV="$OLDPWD/$OUT/hostile_inputs.csv"
echo "case,bytes,exit,seconds,max_rss_mb,message" >"$CSV"
run() {  # name, input file (for its size), cagemark arguments...
  local name=$1 input=$2
  shift 2
  local bytes
  bytes=$(stat -c %s "$input" 2>/dev/null || du -sb "$input" | cut -f1)
  set +e
  /usr/bin/time -v -o time.txt "$CAGEMARK" "$@" >out.txt 2>err.txt
  local code=$?
  set -e
  local secs rss msg
  secs=$(awk -F': ' '/Elapsed \(wall clock\)/ {n=split($2,a,":"); s=0; for(i=1;i<=n;i++) s=s*60+a[i]; print s}' time.txt)
  rss=$(awk -F': ' '/Maximum resident set size/ {printf "%.0f", $2/1024}' time.txt)
  msg=$(grep -m1 -o 'error: .*' err.txt | cut -c8-130 | tr ',"' ';'"'" || true)
  [ -n "$msg" ] || msg=$(tail -1 err.txt | cut -c1-130 | tr ',"' ';'"'")
  [ -n "$msg" ] || msg=$(head -1 out.txt | cut -c1-120 | tr ',"' ';'"'")
  echo "$name,$bytes,$code,$secs,$rss,\"$msg\"" >>"$CSV"
  printf '%-34s %10s B  exit %s  %6ss  %5s MB  %s\n' "$name" "$bytes" "$code" "$secs" "$rss" "$msg"
}
run gltf_400k_empty_objects empties.gltf inspect empties.gltf
run gltf_duplicate_key duplicate.gltf inspect duplicate.gltf
run record_1.2MB_empty_objects record_1.2MB.json verify m.obj --record record_1.2MB.json --key-file key
run record_16MB_empty_objects record_16MB.json verify m.obj --record record_16MB.json --key-file key
run record_120MB_empty_objects record_120MB.json verify m.obj --record record_120MB.json --key-file key
run record_120MB_limit_raised record_120MB.json verify m.obj --record record_120MB.json --key-file key --max-record-bytes 200000000
run record_forged_100MB record_forged_100MB.json verify m.obj --record record_forged_100MB.json --key-file key
run record_forged_100MB_limit_raised record_forged_100MB.json verify m.obj --record record_forged_100MB.json --key-file key --max-record-bytes 200000000
run record_duplicate_key record_duplicate.json verify m.obj --record record_duplicate.json --key-file key
run record_other_key m.obj.cagemark.json verify m.obj --record m.obj.cagemark.json --key-file other.key
run folder_links_out_of_tree tree embed tree out -m x --sidecars --key-file key
echo "outputs of the folder embed: $(cd out && find . -type f | sort | tr '\n' ' ')"
echo "record permissions under umask $(umask): $(stat -c %a m.obj.cagemark.json)"

cat >"$OLDPWD/$OUT/hostile_inputs.md" <<EOF
# Hostile inputs of the second hardening round

Made and measured by \`scripts/hostile_inputs.sh\` (every input generated there) on $(date -u +%Y-%m-%d),
$(nproc) cores shared with other jobs ($(uname -m), $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')),
commit $(git -C "$OLDPWD" rev-parse --short HEAD) (Release build). One run each: wall time and peak RSS from GNU
time -v; the machine was shared (load average $(cut -d' ' -f1 /proc/loadavg) on $(nproc) cores at the end), so times are
indicative only. The issue's inputs are the 1.2 MB glTF, the 1.2 MB and 120 MB records and the
100 MB forged record at the default limits; the "limit raised" rows show the linear scan alone.

| case | bytes | exit | s | max RSS MB | message |
|---|---:|---:|---:|---:|---|
$(tail -n +2 "$CSV" | awk -F, '{m=$6; for(i=7;i<=NF;i++) m=m","$i; gsub(/"/,"",m); printf "| %s | %s | %s | %s | %s | %s |\n", $1,$2,$3,$4,$5,m}')

Outputs of the folder embed (links to ../outside, /etc/passwd and the key, one inside link):
$(cd out && find . -type f | sort | sed 's/^/- /')
EOF
echo "wrote $OUT/hostile_inputs.csv and $OUT/hostile_inputs.md"
