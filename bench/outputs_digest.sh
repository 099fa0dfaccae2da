#!/usr/bin/env bash
# Every output maskle writes on the benchmark cases and the bundled examples, and their SHA-256:
# the check that a change meant to keep behaviour keeps every byte.
#
#   bash bench/outputs_digest.sh BUILD_DIR OUT_DIR [dense]
#
# For each case (MASKLE_BENCH_DIR/cases/*, default ../shared/bench beside the checkout, and
# examples/*): fit with the default method, --method paper with the default and the paper Maskle,
# --transfer envelope, --smooth 2 written as .gltf + .bin, compare --json, bake, preview PNG.
# `dense` adds the example split to about 2M vertices (make_dense_face) and its fit. Writes
# OUT_DIR/SHA256; compare two runs with `diff A/SHA256 B/SHA256`.
set -uo pipefail
b=$(cd "$1" && pwd)
mkdir -p "$2"
out=$(cd "$2" && pwd)
root=$(cd "$(dirname "$0")/.." && pwd)
bin=$b/maskle
cases=${MASKLE_BENCH_DIR:-$root/../shared/bench}/cases
for c in "$cases"/* "$root"/examples/*; do
  [ -d "$c" ] || continue
  n=$(basename "$c")
  case $c in "$root"/examples/*) n=ex_$n ;; esac
  "$bin" fit -q -i "$c/face.glb" -m "$c/markers.json" -o "$out/$n.glb" 2>"$out/$n.err"
  "$bin" fit -q -i "$c/face.glb" -m "$c/markers.json" -o "$out/$n.paper.glb" --method paper 2>>"$out/$n.err"
  "$bin" fit -q -i "$c/face.glb" -m "$c/markers.json" -o "$out/$n.paperm.glb" --method paper \
    --maskle "$root/maskles/paper.glb" 2>>"$out/$n.err"
  "$bin" fit -q -i "$c/face.glb" -m "$c/markers.json" -o "$out/$n.env.glb" --transfer envelope 2>>"$out/$n.err"
  "$bin" fit -q -i "$c/face.glb" -m "$c/markers.json" -o "$out/$n.s2.gltf" --smooth 2 2>>"$out/$n.err"
  (cd "$out" && "$bin" compare --gold "$c/gold.glb" --result "$n.glb" --json >"$n.cmp.json" 2>>"$n.err")
  "$bin" bake --gold "$c/gold.glb" -m "$c/markers.json" -o "$out/$n.bake.glb" 2>>"$out/$n.err"
  "$bin" preview -i "$out/$n.glb" -o "$out/$n.png" --gold "$c/gold.glb" 2>>"$out/$n.err"
done
if [ "${3:-}" = dense ]; then
  mkdir -p "$out/dense"
  "$b/bench/maskle_make_dense_face" -i "$root/examples/mh_neutral/face.glb" -m "$root/examples/mh_neutral/markers.json" \
    -o "$out/dense" --target-vertices 2000000 >/dev/null
  "$bin" fit -q -j2 -i "$out/dense/face.glb" -m "$out/dense/markers.json" -o "$out/dense_fit.glb"
  rm -f "$out/dense/face.glb"
fi
(cd "$out" && find . -type f ! -name '*.err' ! -name SHA256 | sort | xargs sha256sum) >"$out/SHA256"
echo "outputs_digest: $(wc -l <"$out/SHA256") files in $out/SHA256"
