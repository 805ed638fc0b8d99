#!/usr/bin/env bash
# Marked assets re-processed by tools cagemark did not write, then verified:
#   scripts/independent_tools.sh CAGEMARK_BINARY WORK_DIR
# Writes real assets of tests/data back unmarked (BoxTextured .glb and .gltf, Duck, Box_Draco)
# and marks others (Duck.glb, the two-mesh CesiumMilkTruck .gltf, its legacy-Draco copy, OBJ/OFF
# cages converted to GLB by `cagemark convert`, the Draco car.drc, OBJ cages); glTF-Transform's
# reader checks that only positions of marked meshes changed and seams stayed closed
# (scripts/compare_gltf.mjs); the Khronos glTF-Validator checks every glTF written; then
# re-compresses / rewrites each marked copy with
#   - @gltf-transform/cli: draco --quantize-position 8..14, quantize --quantize-position 8..14,
#     weld, reorder, dedup;
#   - gltfpack: -vp 8..14 (KHR_mesh_quantization, dequantisation in the node transforms), -vpf,
#     -vpn, -noq, -c / -cc / -cc -vpf (EXT_meshopt_compression, with KHR_mesh_quantization),
#     -si 0.75 (simplified: a LOD);
#   - @gltf-transform/cli meshopt, simplify --ratio 0.75, and on multi-mesh assets join,
#     flatten, instance;
#   - Debian's draco_encoder / draco_decoder: -qp 8..14 on the marked .obj / .drc;
# and runs `cagemark verify --json` on every result: each recorded cage must come back with all
# its bits (bits_matched = bits_total) and the verdict must be "detected". The matrix is written
# to WORK_DIR/matrix.tsv (asset, tool, setting, verdict, bits per cage, correspondence).
# A multi-mesh "engine" scene (OBJ cages of many sizes and the Duck, merged by glTF-Transform,
# Draco-compressed at 8 position bits) is marked with the per-mesh policy: the meshes too small
# for the payload must be reported skipped and every other one marked; meshopt inputs (gltfpack
# -cc of the Duck and the truck) are marked and written back compressed. Cases in KNOWN_MISSES
# (below: the 29-mesh engine30 simplified to 75 %, some of whose cages are not read in full) are
# run and listed as "known-miss" (or "pass" once they pass) without failing.
#
# The npm tools are installed on first use into a project-local prefix (never globally):
# $CAGEMARK_TOOLS_PREFIX, default <build>/indep-tools, pinned versions below. The Khronos
# validator goes through scripts/validate_gltf.sh ($CAGEMARK_VALIDATOR_PREFIX).
# CAGEMARK_CASE_TIMEOUT=S (default 300): a verify running longer fails its case (a known miss
# gets S/3 and is listed as such). CAGEMARK_TEST_CASE_STRIDE=K (default 1): verify only every K-th suspect (the first included;
# the others are listed as "skipped" in the matrix; every tool and every refusal still runs).
# ctest sets 4 in the sanitizer build, where each verify takes several seconds.
# Exit status: 0 every case passed, 1 a case failed or the test data are missing, 77 (skip) when
# node/npm or draco_encoder are missing — except in CI (CI set), where a missing tool fails (1):
# scripts/install-deps.sh installs them.
set -uo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
if [ $# -ne 2 ]; then
  echo "usage: $0 CAGEMARK_BINARY WORK_DIR" >&2
  exit 2
fi
cagemark=$(cd "$(dirname "$1")" && pwd)/$(basename "$1")
work=$2
data=${CAGEMARK_TEST_DATA:-$root/tests/data}
prefix=${CAGEMARK_TOOLS_PREFIX:-$(dirname "$(dirname "$cagemark")")/indep-tools}
gltf_transform_version=4.5.1
gltfpack_version=1.3.0

missing_tool() {  # skip outside CI, fail in CI
  echo "independent_tools: $*" >&2
  if [ -n "${CI:-}" ]; then exit 1; fi
  exit 77
}
for tool in node npm draco_encoder draco_decoder; do
  if ! command -v $tool >/dev/null 2>&1; then
    missing_tool "$tool not found (npm for @gltf-transform/cli and gltfpack, Debian package draco for draco_encoder)"
  fi
done
if [ ! -d "$data/draco-testdata" ]; then
  echo "independent_tools: test data not found at $data" >&2
  exit 1
fi
if [ ! -x "$prefix/node_modules/.bin/gltf-transform" ] || [ ! -x "$prefix/node_modules/.bin/gltfpack" ] ||
   ! grep -q "\"version\": \"$gltf_transform_version\"" "$prefix/node_modules/@gltf-transform/cli/package.json" 2>/dev/null ||
   ! grep -q "\"version\": \"$gltfpack_version\"" "$prefix/node_modules/gltfpack/package.json" 2>/dev/null; then
  mkdir -p "$prefix"
  if ! npm install --prefix "$prefix" --no-audit --no-fund --loglevel=error \
      "@gltf-transform/cli@$gltf_transform_version" "gltfpack@$gltfpack_version" >&2; then
    missing_tool "npm install of @gltf-transform/cli and gltfpack failed"
  fi
fi
gt=$prefix/node_modules/.bin/gltf-transform
gp=$prefix/node_modules/.bin/gltfpack

rm -rf "$work"
mkdir -p "$work"
cd "$work" || exit 1
key=$work/test.key
printf 'Y2FnZW1hcmsvaW5kZXBlbmRlbnQtdG9vbHMvdGVzdC1rZXkvMDE=\n' > "$key"
chmod 600 "$key"
printf 'asset\ttool\tsetting\tverdict\tbits (per cage)\tcorrespondence\tnote\tverify s (wall / CPU)\n' > matrix.tsv
failures=0
cases=0
skipped=0
stride=${CAGEMARK_TEST_CASE_STRIDE:-1}
case_timeout=${CAGEMARK_CASE_TIMEOUT:-300}  # seconds per verify: a case never hangs the run
miss_timeout=$((case_timeout / 3))          # a known miss gets less: its verdict is known
case $stride in '' | *[!0-9]* | 0) echo "CAGEMARK_TEST_CASE_STRIDE must be a positive integer, not '$stride'" >&2; exit 2 ;; esac

# Sums up `cagemark verify --json` on stdin: "detected|bits|correspondence|reason", bits as
# matched/total per recorded cage (space separated), reason the first one given.
summarise='
let s = ""; process.stdin.on("data", d => s += d).on("end", () => {
  let j; try { j = JSON.parse(s); } catch (e) { console.log("error|-|-|no JSON output"); return; }
  const cages = j.cages || [];
  const bits = cages.map(c => `${c.bits_matched}/${c.bits_total}`).join(" ") || `${j.bits_matched}/${j.bits_total}`;
  const corr = [...new Set(cages.map(c => c.correspondence))].join(",") || j.correspondence;
  const full = cages.length > 0 && cages.every(c => c.bits_total > 0 && c.bits_matched === c.bits_total);
  const reason = j.reason || (cages.find(c => c.reason) || {}).reason || "";
  console.log(`${j.detected && full ? "pass" : "fail"}|${bits}|${corr}|${reason.replace(/[|\t\n]/g, " ")}`);
});'

# asset|tool|setting of the cases this version is known not to detect (see the header).
KNOWN_MISSES='
engine30|gltf-transform simplify|--ratio 0.75
'
known_miss() { case "$KNOWN_MISSES" in *"
$1|$2|$3
"*) true ;; *) false ;; esac; }

# ONLY_ASSETS="duck pawn-obj ...": run just the cases of those assets (for a quick look).
want() { [ -z "${ONLY_ASSETS:-}" ] || case " $ONLY_ASSETS " in *" $1 "*) true ;; *) false ;; esac; }

# row ASSET TOOL SETTING VERDICT BITS CORRESPONDENCE NOTE [TIME]
# The 29-mesh engine30 scene (~100k triangles, ~3 minutes more): only when ONLY_ASSETS names it
# or CAGEMARK_HEAVY_SCENES=1.
want_heavy() { [ -n "${CAGEMARK_HEAVY_SCENES:-}" ] || case " ${ONLY_ASSETS:-} " in *" $1 "*) true ;; *) false ;; esac; }

row() { printf '%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\n' "$1" "$2" "$3" "$4" "$5" "$6" "$7" "${8:--}" >> matrix.tsv; }

# timed_verify LIMIT SUSPECT RECORD: `cagemark verify --json` into verify.out under `timeout
# LIMIT`; sets vrc (its exit status) and vtime "WALL / CPU" seconds (CPU: user + system of the
# verify, all its threads).
timed_verify() {
  local limit=$1 suspect=$2 record=$3 w u sy
  TIMEFORMAT='%R %U %S'
  { time {
    timeout "$limit" "$cagemark" verify "$suspect" --record "$record" --key-file "$key" --json \
      > verify.out 2>>verify.log
    echo $? > verify.rc
  }; } 2> verify.time
  vrc=$(cat verify.rc)
  read -r w u sy < verify.time
  vtime=$(awk -v w="$w" -v u="$u" -v s="$sy" 'BEGIN { printf "%.1f / %.1f", w, u + s }')
}

# verify_case ASSET TOOL SETTING SUSPECT RECORD: the suspect must verify at 100%.
verify_case() {
  local asset=$1 tool=$2 setting=$3 suspect=$4 record=$5
  cases=$((cases + 1))
  if [ $(((cases - 1) % stride)) -ne 0 ]; then
    row "$asset" "$tool" "$setting" skipped - - "CAGEMARK_TEST_CASE_STRIDE=$stride"
    skipped=$((skipped + 1))
    return
  fi
  if [ ! -s "$suspect" ]; then
    row "$asset" "$tool" "$setting" FAIL - - "the tool wrote no output (see $work/tools.log)"
    echo "FAIL $asset / $tool $setting: the tool wrote no output" >&2
    failures=$((failures + 1))
    return
  fi
  local out rc
  local limit=$case_timeout
  known_miss "$asset" "$tool" "${setting:-defaults}" && limit=$miss_timeout
  timed_verify "$limit" "$suspect" "$record"
  rc=$vrc
  IFS='|' read -r verdict bits corr reason <<<"$(node -e "$summarise" < verify.out)"
  [ $rc -eq 124 ] && reason="verify timed out after ${limit} s"
  if [ "$verdict" = pass ] && [ $rc -eq 0 ]; then
    row "$asset" "$tool" "$setting" pass "$bits" "$corr" "$(known_miss "$asset" "$tool" "${setting:-defaults}" && echo "listed in KNOWN_MISSES, passes now")" "$vtime"
    echo "ok   $asset / $tool $setting: $bits ($corr) [$vtime s]"
  elif known_miss "$asset" "$tool" "${setting:-defaults}"; then
    row "$asset" "$tool" "$setting" known-miss "$bits" "$corr" "exit $rc $reason" "$vtime"
    echo "miss $asset / $tool $setting: $bits ($corr) exit $rc (known: KNOWN_MISSES) [$vtime s]"
  else
    row "$asset" "$tool" "$setting" FAIL "$bits" "$corr" "exit $rc $reason" "$vtime"
    echo "FAIL $asset / $tool $setting: $bits ($corr) exit $rc $reason [$vtime s]" >&2
    failures=$((failures + 1))
  fi
}

# refuse_case ASSET TOOL SETTING SUSPECT RECORD PATTERN: verify must refuse the suspect as bad
# input (exit 3) with a message matching PATTERN.
refuse_case() {
  local asset=$1 tool=$2 setting=$3 suspect=$4 record=$5 pattern=$6 msg rc
  cases=$((cases + 1))
  msg=$("$cagemark" verify "$suspect" --record "$record" --key-file "$key" 2>&1 >/dev/null)
  rc=$?
  msg=$(printf '%s' "$msg" | tr '\n\t' '  ')
  if [ $rc -eq 3 ] && printf '%s' "$msg" | grep -q -- "$pattern"; then
    row "$asset" "$tool" "$setting" refused - - "$msg"
    echo "ok   $asset / $tool $setting: refused: $msg"
  else
    row "$asset" "$tool" "$setting" FAIL - - "expected exit 3 matching '$pattern', got exit $rc: $msg"
    echo "FAIL $asset / $tool $setting: expected a refusal matching '$pattern', got exit $rc: $msg" >&2
    failures=$((failures + 1))
  fi
}

# reject_case ASSET TOOL SETTING SUSPECT RECORD: an unmarked suspect: verify must answer "not
# detected" (exit 1) within the per-case timeout.
reject_case() {
  local asset=$1 tool=$2 setting=$3 suspect=$4 record=$5 verdict bits corr reason
  cases=$((cases + 1))
  timed_verify "$case_timeout" "$suspect" "$record"
  IFS='|' read -r verdict bits corr reason <<<"$(node -e "$summarise" < verify.out)"
  if [ "$vrc" -eq 1 ] && [ "$verdict" = fail ]; then
    row "$asset" "$tool" "$setting" rejected "$bits" "$corr" "not detected (exit 1), as an unmarked suspect must be" "$vtime"
    echo "ok   $asset / $tool $setting: rejected, $bits ($corr) [$vtime s]"
  else
    row "$asset" "$tool" "$setting" FAIL "$bits" "$corr" "expected not detected (exit 1), got exit $vrc $reason" "$vtime"
    echo "FAIL $asset / $tool $setting: expected exit 1 (not detected), got exit $vrc [$vtime s]" >&2
    failures=$((failures + 1))
  fi
}

run_tool() {  # run_tool COMMAND...: the tool's output goes to tools.log
  echo "+ $*" >> tools.log
  "$@" >> tools.log 2>&1 || echo "  (exit $?)" >> tools.log
}

embed() {  # embed IN OUT MESSAGE_HEX ARGS... (the payload is as long as the message)
  local in=$1 out=$2 msg=$3
  shift 3
  if ! "$cagemark" embed "$in" "$out" -m "hex:$msg" --bits $((4 * ${#msg})) --key-file "$key" "$@" >> embed.log 2>&1; then
    echo "FAIL: cagemark embed $in $out $* failed (see $work/embed.log)" >&2
    tail -5 embed.log >&2
    failures=$((failures + 1))
    return 1
  fi
}

# compare_case ASSET ORIGINAL OUTPUT RECORD|-: glTF-Transform reads both; only positions of
# marked meshes may differ and seams must stay closed (scripts/compare_gltf.mjs).
compare_case() {
  local asset=$1 orig=$2 out=$3 record=$4 log
  cases=$((cases + 1))
  log=$(node "$root/scripts/compare_gltf.mjs" "$prefix/node_modules" "$orig" "$out" "$record" 2>>compare.log)
  local rc=$?
  printf '%s\n' "$log"
  if [ $rc -eq 0 ]; then
    row "$asset" "glTF-Transform read (compare_gltf.mjs)" "$([ "$record" = - ] && echo "unmarked write-back" || echo "marked vs original")" pass - - "$(printf '%s' "$log" | sed 's/^ok   [^:]*: //' | paste -sd ';' -)"
  else
    row "$asset" "glTF-Transform read (compare_gltf.mjs)" "$([ "$record" = - ] && echo "unmarked write-back" || echo "marked vs original")" FAIL - - "$(printf '%s' "$log" | grep FAIL | paste -sd ';' -)"
    echo "FAIL $asset: compare_gltf.mjs $orig $out" >&2
    failures=$((failures + 1))
  fi
}

# ---- unmarked write-back (cagemark convert to the same format) -------------------------------
# BoxTextured has 8 cage vertices: too few for any useful payload (embed refuses it with a
# capacity error), so it serves here, with the others, as an unmarked read -> write.
mkdir -p marked/unmarked/boxtextured-gltf
for entry in boxtextured:assimp-gltf2/BoxTextured-glTF-Binary/BoxTextured.glb \
             boxtextured-gltf:assimp-gltf2/BoxTextured-glTF/BoxTextured.gltf \
             duck:draco-testdata/KhronosSampleModels/Duck/glTF_Binary/Duck.glb \
             box-draco:draco-testdata/Box/glTF_Binary/Box_Draco.glb; do
  name=${entry%%:*}
  src=$data/${entry#*:}
  want "$name" || continue
  case $src in *.gltf) o=marked/unmarked/$name/$(basename "$src") ;; *) o=marked/unmarked/$name.$(basename "$src") ;; esac
  if "$cagemark" convert "$src" "$o" >> embed.log 2>&1; then
    compare_case "$name" "$src" "$o" -
  else
    echo "FAIL: cagemark convert $src $o" >&2
    failures=$((failures + 1))
  fi
done

# ---- the marked assets ----------------------------------------------------------------------
mkdir -p marked
gltf_assets=()
mark_gltf() {  # mark_gltf NAME ORIGINAL OUTPUT
  want "$1" || return 0
  if embed "$2" "$3" c0ffee42; then
    gltf_assets+=("$1:$3")
    compare_case "$1" "$2" "$3" "$3.cagemark.json"
  fi
}
mark_gltf duck "$data/draco-testdata/KhronosSampleModels/Duck/glTF_Binary/Duck.glb" marked/duck.glb
mkdir -p marked/truck
mark_gltf truck "$data/draco-testdata/CesiumMilkTruck/glTF/CesiumMilkTruck.gltf" marked/truck/CesiumMilkTruck.gltf
mark_gltf truck-draco "$data/gltf-test-2017-draco/CesiumMilkTruck/glTF-Draco/CesiumMilkTruck.gltf" marked/truck_draco.glb
"$cagemark" convert "$data/opensubdiv/catmark_pawn.obj" pawn.glb >> embed.log 2>&1
mark_gltf pawn pawn.glb marked/pawn.glb
"$cagemark" convert "$data/libigl-tutorial-data/decimated-knight.off" knight.glb >> embed.log 2>&1
mark_gltf knight knight.glb marked/knight.glb

echo "== Khronos glTF-Validator on the marked and unmarked glTF outputs"
if [ -z "$(find marked -name '*.gl[tb]*' -print -quit)" ]; then
  vrc=-1  # ONLY_ASSETS left no glTF output
  echo "(no glTF output to validate)"
else
  CAGEMARK_VALIDATOR_PREFIX=${CAGEMARK_VALIDATOR_PREFIX:-$(dirname "$prefix")/validator} \
    "$root/scripts/validate_gltf.sh" marked > validator.log 2>&1
  vrc=$?
  cat validator.log
fi
if [ $vrc -eq -1 ]; then
  :
elif [ $vrc -eq 77 ]; then
  echo "(validator skipped: node/npm missing)"
elif [ $vrc -ne 0 ]; then
  echo "FAIL: the Khronos validator found errors in the marked outputs" >&2
  failures=$((failures + 1))
fi

# ---- glTF tools -------------------------------------------------------------------------------
mkdir -p out
for entry in "${gltf_assets[@]}"; do
  name=${entry%%:*}
  marked=${entry#*:}
  record=$marked.cagemark.json
  for q in 8 10 12 14; do
    o=out/$name.gt-draco$q.glb
    run_tool "$gt" draco "$marked" "$o" --quantize-position $q
    verify_case "$name" "gltf-transform draco" "--quantize-position $q" "$o" "$record"
  done
  for q in 8 10 12 14; do
    o=out/$name.gt-quantize$q.glb
    run_tool "$gt" quantize "$marked" "$o" --quantize-position $q
    verify_case "$name" "gltf-transform quantize" "--quantize-position $q" "$o" "$record"
  done
  for op in weld reorder dedup meshopt join flatten instance; do
    case $op in join | flatten | instance) [ "$name" = truck ] || [ "$name" = truck-draco ] || continue ;; esac
    o=out/$name.gt-$op.glb
    run_tool "$gt" $op "$marked" "$o"
    verify_case "$name" "gltf-transform $op" "" "$o" "$record"
  done
  o=out/$name.gt-simplify.glb
  run_tool "$gt" simplify "$marked" "$o" --ratio 0.75 --error 0.01
  verify_case "$name" "gltf-transform simplify" "--ratio 0.75" "$o" "$record"
  if grep -q KHR_draco_mesh_compression "$marked"; then
    # gltfpack cannot read Draco ("file requires Draco mesh compression support").
    row "$name" "gltfpack" "(all settings)" "n/a" - - "gltfpack cannot read KHR_draco_mesh_compression input"
    echo "n/a  $name / gltfpack: cannot read Draco input"
    continue
  fi
  for q in 8 10 12 14; do
    o=out/$name.gp-vp$q.glb
    run_tool "$gp" -i "$marked" -o "$o" -vp $q
    verify_case "$name" "gltfpack" "-vp $q" "$o" "$record"
  done
  for flag in -vpf -vpn -noq; do
    o=out/$name.gp$flag.glb
    run_tool "$gp" -i "$marked" -o "$o" $flag
    verify_case "$name" "gltfpack" "$flag" "$o" "$record"
  done
  # EXT_meshopt_compression (with KHR_mesh_quantization, gltfpack's default), read directly.
  for flags in "-c" "-cc" "-cc -vpf"; do
    o=out/$name.gp$(echo "$flags" | tr -d ' ').glb
    run_tool "$gp" -i "$marked" -o "$o" $flags
    verify_case "$name" "gltfpack" "$flags" "$o" "$record"
  done
  o=out/$name.gp-si.glb
  run_tool "$gp" -i "$marked" -o "$o" -si 0.75
  verify_case "$name" "gltfpack" "-si 0.75" "$o" "$record"
done

# ---- meshopt inputs: marked and written back compressed --------------------------------------
mkdir -p meshopt
meshopt_assets=()
for entry in duck:draco-testdata/KhronosSampleModels/Duck/glTF_Binary/Duck.glb \
             truck:draco-testdata/CesiumMilkTruck/glTF/CesiumMilkTruck.gltf; do
  name=${entry%%:*}-meshopt
  want "$name" || continue
  run_tool "$gp" -i "$data/${entry#*:}" -o "meshopt/$name.glb" -cc
  if embed "meshopt/$name.glb" "marked/$name.glb" c0ffee42; then
    if grep -q EXT_meshopt_compression "marked/$name.glb"; then
      meshopt_assets+=("$name:marked/$name.glb")
      row "$name" "cagemark embed" "gltfpack -cc input" pass - - "written back with EXT_meshopt_compression"
    else
      row "$name" "cagemark embed" "gltfpack -cc input" FAIL - - "output lost EXT_meshopt_compression"
      failures=$((failures + 1))
    fi
  fi
done
for entry in "${meshopt_assets[@]}"; do
  name=${entry%%:*}
  marked=${entry#*:}
  verify_case "$name" "cagemark (marked meshopt output)" "" "$marked" "$marked.cagemark.json"
  run_tool "$gt" copy "$marked" "out/$name.gt-copy.glb"
  verify_case "$name" "gltf-transform copy" "" "out/$name.gt-copy.glb" "$marked.cagemark.json"
  run_tool "$gp" -i "$marked" -o "out/$name.gp-noq.glb" -noq
  verify_case "$name" "gltfpack" "-noq" "out/$name.gp-noq.glb" "$marked.cagemark.json"
done

# ---- a multi-mesh Draco scene: the per-mesh policy ----------------------------------------------
# OBJ cages of many sizes and the Duck merged into one scene by glTF-Transform and Draco-compressed
# at 8 position bits (at 6 the Duck's vertices collapse into a non-manifold mesh: skipped too); catmark_torus (32 vertices) and loop_icosahedron (12) are too small for a
# 32-bit payload and must be reported skipped, every other mesh marked.
if want engine; then
  mkdir -p engine
  parts=()
  for c in catmark_pawn catmark_bishop catmark_rook catmark_helmet catmark_torus loop_icosahedron; do
    "$cagemark" convert "$data/opensubdiv/$c.obj" "engine/$c.glb" >> embed.log 2>&1
    parts+=("engine/$c.glb")
  done
  run_tool "$gt" merge "${parts[@]}" "$data/draco-testdata/KhronosSampleModels/Duck/glTF_Binary/Duck.glb" engine/merged.glb --merge-scenes
  run_tool "$gt" draco engine/merged.glb engine/engine.glb --quantize-position 8
  cases=$((cases + 1))
  ejson=$("$cagemark" embed engine/engine.glb marked/engine.glb -m hex:c0ffee42 --bits 32 --key-file "$key" --json 2>>embed.log)
  erc=$?
  outcome=$(printf '%s' "$ejson" | node -e '
let s = ""; process.stdin.on("data", d => s += d).on("end", () => {
  let j; try { j = JSON.parse(s); } catch (e) { console.log("no JSON"); return; }
  const marked = j.cages.map(c => c.label.replace(/^mesh \d+ /, "")).sort().join(",");
  const skipped = j.skipped.map(c => c.label.replace(/^mesh \d+ /, "") + ":" + c.reason).sort().join(",");
  const raised = j.cages.filter(c => c.draco_bits_attempts).map(c => c.label.replace(/^mesh \d+ /, "") + "@" + c.draco.position_bits).join(",");
  console.log(`marked ${marked} | skipped ${skipped} | bits raised ${raised || "none"}`);
});')
  if [ $erc -eq 0 ] && printf '%s' "$outcome" | grep -q "skipped 'catmark_torus':capacity,'loop_icosahedron':capacity |" &&
     printf '%s' "$outcome" | grep -q "marked 'LOD3spShape','catmark_bishop','catmark_helmet','catmark_pawn','catmark_rook' |"; then
    row engine "cagemark embed (per-mesh policy)" "Draco 8 bits, 7 meshes" pass - - "$outcome"
    echo "ok   engine / per-mesh policy: $outcome"
    gltf_engine=1
  else
    row engine "cagemark embed (per-mesh policy)" "Draco 8 bits, 7 meshes" FAIL - - "exit $erc: $outcome"
    echo "FAIL engine / per-mesh policy: exit $erc: $outcome" >&2
    failures=$((failures + 1))
    gltf_engine=0
  fi
  if [ "$gltf_engine" = 1 ]; then
    record=marked/engine.glb.cagemark.json
    embed engine/engine.glb marked/engine_plain.glb c0ffee42 --no-draco
    verify_case engine "cagemark (marked output)" "" marked/engine.glb "$record"
    for q in 8 14; do
      run_tool "$gt" draco marked/engine.glb "out/engine.gt-draco$q.glb" --quantize-position $q
      verify_case engine "gltf-transform draco" "--quantize-position $q" "out/engine.gt-draco$q.glb" "$record"
    done
    for op in reorder flatten instance join; do
      run_tool "$gt" $op marked/engine.glb "out/engine.gt-$op.glb"
      verify_case engine "gltf-transform $op" "" "out/engine.gt-$op.glb" "$record"
    done
    run_tool "$gt" simplify marked/engine.glb out/engine.gt-simplify.glb --ratio 0.75 --error 0.01
    verify_case engine "gltf-transform simplify" "--ratio 0.75" out/engine.gt-simplify.glb "$record"
    plain_record=marked/engine_plain.glb.cagemark.json
    for flags in "-c" "-cc"; do
      o=out/engine.gp$(echo "$flags" | tr -d ' ').glb
      run_tool "$gp" -i marked/engine_plain.glb -o "$o" $flags
      verify_case engine "gltfpack (on the --no-draco output)" "$flags" "$o" "$plain_record"
    done
  fi
fi

# ---- a 29-mesh, ~100k-triangle scene through real tools: verify time and detection -----------
# OpenSubdiv cages refined 1-2 levels by `cagemark subdivide`, copies placed and sized by
# `cagemark attack --similarity` (scale 0.5-2 on cages of their own sizes), six 8-vertex bolts,
# two Ducks and the two-mesh truck, merged into one scene by `gltf-transform merge`. Marked,
# then re-processed: every verify's wall and CPU seconds are in the matrix; the unmarked
# original, as it is and after gltfpack -c, must be rejected.
if want_heavy engine30; then
  mkdir -p engine30
  parts=()
  seed=0
  for slot in pawn:1:3 rook:1:3 bishop:1:2 car:1:2 helmet:2:2 torus:2:2 xord_interior:1:1 \
              tent:2:1 pyramid:2:1 righthanded:1:1 single_crease:2:1 cube:0:6; do
    IFS=: read -r c l n <<<"$slot"
    if [ "$l" = 0 ]; then
      "$cagemark" convert "$data/opensubdiv/catmark_$c.obj" "engine30/$c.glb" >> embed.log 2>&1
    else
      "$cagemark" subdivide -l "$l" "$data/opensubdiv/catmark_$c.obj" "engine30/$c.glb" >> embed.log 2>&1
    fi
    for k in $(seq 1 "$n"); do
      seed=$((seed + 1))
      "$cagemark" attack "engine30/$c.glb" "engine30/${c}_$k.glb" --similarity --seed $seed >> embed.log 2>&1
      parts+=("engine30/${c}_$k.glb")
    done
  done
  for k in 1 2; do
    seed=$((seed + 1))
    "$cagemark" attack "$data/draco-testdata/KhronosSampleModels/Duck/glTF_Binary/Duck.glb" "engine30/duck_$k.glb" --similarity --seed $seed >> embed.log 2>&1
    parts+=("engine30/duck_$k.glb")
  done
  run_tool "$gt" merge "${parts[@]}" "$data/draco-testdata/CesiumMilkTruck/glTF/CesiumMilkTruck.gltf" engine30/engine30.glb --merge-scenes
  if embed engine30/engine30.glb marked/engine30.glb c0ffee42; then
    record=marked/engine30.glb.cagemark.json
    verify_case engine30 "cagemark (marked output)" "" marked/engine30.glb "$record"
    reject_case engine30 "unmarked original" "" engine30/engine30.glb "$record"
    for op in join flatten reorder; do
      run_tool "$gt" $op marked/engine30.glb "out/engine30.gt-$op.glb"
      verify_case engine30 "gltf-transform $op" "" "out/engine30.gt-$op.glb" "$record"
    done
    for q in 8 14; do
      run_tool "$gt" draco marked/engine30.glb "out/engine30.gt-draco$q.glb" --quantize-position $q
      verify_case engine30 "gltf-transform draco" "--quantize-position $q" "out/engine30.gt-draco$q.glb" "$record"
    done
    run_tool "$gt" simplify marked/engine30.glb out/engine30.gt-simplify.glb --ratio 0.75 --error 0.01
    verify_case engine30 "gltf-transform simplify" "--ratio 0.75" out/engine30.gt-simplify.glb "$record"
    for flags in "-c" "-cc" "-vp 12"; do
      o=out/engine30.gp$(echo "$flags" | tr -d ' ').glb
      run_tool "$gp" -i marked/engine30.glb -o "$o" $flags
      verify_case engine30 "gltfpack" "$flags" "$o" "$record"
    done
    run_tool "$gp" -i engine30/engine30.glb -o out/engine30.original.gp-c.glb -c
    reject_case engine30 "unmarked original + gltfpack" "-c" out/engine30.original.gp-c.glb "$record"
  fi
fi

echo "== Khronos glTF-Validator on the marked meshopt, engine and --no-draco outputs"
if [ -n "$(find marked -maxdepth 1 \( -name '*meshopt*.glb' -o -name 'engine*.glb' \) -print -quit)" ]; then
  CAGEMARK_VALIDATOR_PREFIX=${CAGEMARK_VALIDATOR_PREFIX:-$(dirname "$prefix")/validator} \
    "$root/scripts/validate_gltf.sh" $(find marked -maxdepth 1 \( -name '*meshopt*.glb' -o -name 'engine*.glb' \)) > validator2.log 2>&1
  vrc=$?
  cat validator2.log
  if [ $vrc -ne 0 ] && [ $vrc -ne 77 ]; then
    echo "FAIL: the Khronos validator found errors in the meshopt / engine outputs" >&2
    failures=$((failures + 1))
  fi
fi

# ---- Debian's draco_encoder / draco_decoder ---------------------------------------------------
obj_assets=()
if want pawn-obj && embed "$data/opensubdiv/catmark_pawn.obj" marked/pawn.obj c0ffee42; then obj_assets+=(pawn-obj:marked/pawn.obj); fi
"$cagemark" convert "$data/libigl-tutorial-data/decimated-knight.off" knight.obj >> embed.log 2>&1
if want knight-obj && embed knight.obj marked/knight.obj c0ffee42; then obj_assets+=(knight-obj:marked/knight.obj); fi
if want car-drc && embed "$data/draco-testdata/car.drc" marked/car.drc c0ffee42; then
  run_tool draco_decoder -i marked/car.drc -o marked/car.decoded.obj
  cp marked/car.drc.cagemark.json marked/car.decoded.obj.cagemark.json
  verify_case car-drc "draco_decoder" "(marked .drc -> .obj)" marked/car.decoded.obj marked/car.drc.cagemark.json
  obj_assets+=(car-drc:marked/car.decoded.obj)
fi
for entry in "${obj_assets[@]}"; do
  name=${entry%%:*}
  marked=${entry#*:}
  record=$marked.cagemark.json
  for q in 8 10 12 14; do
    o=out/$name.qp$q.drc
    run_tool draco_encoder -i "$marked" -o "$o" -qp $q -cl 7
    verify_case "$name" "draco_encoder" "-qp $q (.drc)" "$o" "$record"
    run_tool draco_decoder -i "$o" -o "out/$name.qp$q.obj"
    verify_case "$name" "draco_encoder+draco_decoder" "-qp $q (.obj)" "out/$name.qp$q.obj" "$record"
  done
done

# ---- Blender (optional: scripts/install-deps.sh --blender) ----------------------------------
# Headless import -> export by scripts/blender_roundtrip.py: glTF -> GLB (defaults; "Apply
# Modifiers" with a Triangulate modifier on every mesh; Draco asked for), glTF -> OBJ, OBJ -> OBJ,
# on the single-mesh Duck and pawn, the two-mesh truck and the 7-mesh engine (its --no-draco
# output). Debian's Blender has no libextern_draco.so (Blender's Draco wrapper), so it can
# neither write nor read Draco: those rows say so (n/a) and check that it really cannot.
blender_rt() {  # blender_rt IN OUT [OPTION...]: Blender's printout goes to tools.log
  echo "+ blender -b --factory-startup --python blender_roundtrip.py -- $*" >> tools.log
  blender -b --factory-startup --python "$root/scripts/blender_roundtrip.py" -- "$@" > blender.out 2>&1
  local rc=$?
  cat blender.out >> tools.log
  return $rc
}
bl_case() {  # bl_case ASSET TOOL SETTING IN OUT RECORD [OPTION...]: round trip, then verify
  local asset=$1 tool=$2 setting=$3 in=$4 out=$5 record=$6
  shift 6
  if blender_rt "$in" "$out" "$@"; then
    verify_case "$asset" "$tool" "$setting" "$out" "$record"
  else
    cases=$((cases + 1))
    row "$asset" "$tool" "$setting" FAIL - - "blender failed: $(grep '^roundtrip' blender.out | tail -1)"
    echo "FAIL $asset / $tool $setting: blender failed (see $work/tools.log)" >&2
    failures=$((failures + 1))
  fi
}
if ! command -v blender >/dev/null 2>&1; then
  row blender "blender" "(all settings)" "n/a" - - "blender not installed (scripts/install-deps.sh --blender)"
  echo "n/a  blender: not installed (scripts/install-deps.sh --blender)"
  if [ -n "${CAGEMARK_REQUIRE_BLENDER:-}" ]; then
    echo "FAIL: CAGEMARK_REQUIRE_BLENDER is set and blender is missing" >&2
    failures=$((failures + 1))
  fi
else
  mkdir -p blender
  bl_gltf=()
  for entry in "${gltf_assets[@]}"; do
    case ${entry%%:*} in duck | truck) bl_gltf+=("$entry") ;; esac
  done
  [ "${gltf_engine:-0}" = 1 ] && bl_gltf+=("engine:marked/engine_plain.glb")
  for entry in "${bl_gltf[@]}"; do
    name=${entry%%:*}
    marked=${entry#*:}
    record=$marked.cagemark.json
    bl_case "$name" "blender glTF import -> export" "defaults" "$marked" "blender/$name.glb" "$record"
    bl_case "$name" "blender glTF import -> export" "Apply Modifiers (Triangulate)" "$marked" "blender/$name.apply.glb" "$record" apply
    cases=$((cases + 1))
    if blender_rt "$marked" "blender/$name.draco.glb" draco && grep -q "^roundtrip: no Draco" blender.out; then
      row "$name" "blender glTF import -> export" "Draco compression" "n/a" - - "$(grep '^roundtrip: no Draco' blender.out | sed 's/^roundtrip: no Draco: //'); the file is written uncompressed"
      echo "n/a  $name / blender Draco export: no libextern_draco.so in Debian's blender"
    elif grep -q KHR_draco_mesh_compression "blender/$name.draco.glb" 2>/dev/null; then
      cases=$((cases - 1))  # a Blender with Draco: verified like any other
      verify_case "$name" "blender glTF import -> export" "Draco compression" "blender/$name.draco.glb" "$record"
    else
      row "$name" "blender glTF import -> export" "Draco compression" FAIL - - "blender failed: $(grep '^roundtrip' blender.out | tail -1)"
      failures=$((failures + 1))
    fi
    bl_case "$name" "blender glTF import -> OBJ export" "defaults" "$marked" "blender/$name.obj" "$record"
  done
  for entry in "${obj_assets[@]}"; do
    name=${entry%%:*}
    case $name in pawn-obj | knight-obj) ;; *) continue ;; esac
    marked=${entry#*:}
    bl_case "$name" "blender OBJ import -> export" "defaults" "$marked" "blender/$name.obj" "$marked.cagemark.json"
  done
  # A multi-object OBJ (Blender's own export of the truck) through Blender's OBJ importer.
  if [ -s blender/truck.obj ]; then
    bl_case truck "blender OBJ import -> export" "(of its glTF -> OBJ export)" blender/truck.obj blender/truck.obj2.obj marked/truck/CesiumMilkTruck.gltf.cagemark.json
  fi
  if want engine && [ -s marked/engine.glb ]; then
    cases=$((cases + 1))
    if ! blender_rt marked/engine.glb blender/engine.fromdraco.glb && grep -q "libextern_draco" blender.out; then
      row engine "blender glTF import -> export" "Draco input" "n/a" - - "Blender cannot import KHR_draco_mesh_compression either: $(grep -o 'OSError: [^|]*libextern_draco.so[^|]*' blender.out | head -1)"
      echo "n/a  engine / blender Draco import: no libextern_draco.so"
    elif [ -s blender/engine.fromdraco.glb ]; then
      cases=$((cases - 1))
      verify_case engine "blender glTF import -> export" "Draco input" blender/engine.fromdraco.glb marked/engine.glb.cagemark.json
    else
      row engine "blender glTF import -> export" "Draco input" FAIL - - "blender failed: $(grep '^roundtrip' blender.out | tail -1)"
      failures=$((failures + 1))
    fi
  fi
fi

note=""
[ "$stride" -gt 1 ] && note=" ($skipped not verified: CAGEMARK_TEST_CASE_STRIDE=$stride)"
echo "== $cases cases$note, $failures failure(s); matrix: $work/matrix.tsv"
[ $failures -eq 0 ] && exit 0
echo "independent_tools: $failures failure(s)" >&2
exit 1
