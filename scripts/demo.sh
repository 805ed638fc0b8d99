#!/usr/bin/env bash
# Quick start, command 1: install dependencies, build, then the main job on a shipped sample:
# embed a mark, attack the marked cage (paper-style noise + non-uniform scaling + a random
# similarity + vertex reordering), verify the attacked copy and print the verdict.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
scripts/build.sh
mkdir -p out
# A demo key (never do this for real assets: keep keys out of the work tree).
[ -f out/demo.key ] || { head -c 32 /dev/urandom | base64 > out/demo.key; chmod 600 out/demo.key; }
CM=build/tools/cagemark
set -x
$CM inspect samples/vase.obj
$CM embed samples/vase.obj out/vase.marked.obj --message "ACME" --key-file out/demo.key
$CM attack out/vase.marked.obj out/vase.attacked.obj --noise 0.01 --scale 0.2 --similarity --reorder --seed 7
$CM verify out/vase.attacked.obj --record out/vase.marked.obj.cagemark.json --key-file out/demo.key
