#!/usr/bin/env bash
# A ~100-mesh suspect against the 29-mesh engine30 record: verify times of suspects that carry
# no mark (results/scene/scene100.md).
#
#   scripts/bench_scene100.sh CAGEMARK WORK TOOLS OUT
#
# WORK: the folder `CAGEMARK_HEAVY_SCENES=1 scripts/independent_tools.sh CAGEMARK WORK` made
# (engine30/*.glb parts, engine30/engine30.glb, marked/engine30.glb.cagemark.json, test.key).
# TOOLS: the npm prefix holding node_modules/.bin/gltf-transform and gltfpack (the same script's
# build/indep-tools). OUT: a new folder for the suspects and the reports.
#
# The suspect: the unmarked engine30 scene (29 meshes) plus 73 moved copies (`cagemark attack
# --similarity`, seeds 101-...) of its light parts (cubes, pyramid, tent, xord_interior, torus,
# helmet): 102 meshes, ~125k triangles. Verified as it is (every cage found by identity), after
# `gltfpack -c -kn` (vertices reordered and quantised: no identity) and after `gltf-transform
# simplify --ratio 0.75 --error 0.01`. Each run: wall and CPU seconds of /usr/bin/time.
set -u
cm=${1:?cagemark}
work=${2:?work folder of independent_tools.sh}
tools=${3:?npm prefix with gltf-transform and gltfpack}
out=${4:?output folder}
gt=$tools/node_modules/.bin/gltf-transform
gp=$tools/node_modules/.bin/gltfpack
mkdir -p "$out"
cd "$out" || exit 1
parts=()
seed=100
add_copies() {  # part file, copies
  local b
  b=$(basename "$1" .glb)
  for k in $(seq 1 "$2"); do
    seed=$((seed + 1))
    "$cm" attack "$1" "${b}_m$k.glb" --similarity --seed $seed >> attack.log 2>&1 && parts+=("${b}_m$k.glb")
  done
}
for p in "$work"/engine30/{cube_[1-6],pyramid_1,tent_1,xord_interior_1,torus_[12],helmet_[12]}.glb; do
  case "$(basename "$p")" in
    cube_*) add_copies "$p" 7 ;;
    torus_2.glb | helmet_2.glb) add_copies "$p" 3 ;;
    *) add_copies "$p" 5 ;;
  esac
done
"$gt" merge "${parts[@]}" "$work/engine30/engine30.glb" s100.glb --merge-scenes > merge.log 2>&1 || exit 1
"$gp" -i s100.glb -o s100.gp-ckn.glb -c -kn > gltfpack.log 2>&1 || exit 1
"$gt" simplify s100.glb s100.simplify.glb --ratio 0.75 --error 0.01 > simplify.log 2>&1 || exit 1
echo "| suspect | meshes | triangles | verdict | wall s | CPU s |"
echo "|---|---|---|---|---|---|"
for s in s100 s100.gp-ckn s100.simplify; do
  stats=$("$cm" inspect "$s.glb" --json 2>/dev/null | python3 -c '
import json, sys
c = json.load(sys.stdin)["cages"]
print(len(c), sum(x["face_types"]["triangles"] + 2 * x["face_types"]["quads"] for x in c))')
  /usr/bin/time -f "%e %U %S" -o "$s.time" "$cm" verify "$s.glb" --record "$work/marked/engine30.glb.cagemark.json" \
    --key-file "$work/test.key" --json > "$s.json" 2> "$s.err"
  rc=$?
  read -r wall user sys < <(tail -1 "$s.time")
  verdict=$([ $rc = 0 ] && echo detected || echo "not detected (exit $rc)")
  echo "| $s | ${stats% *} | ${stats#* } | $verdict | $wall | $(python3 -c "print(round($user + $sys, 2))") |"
done
