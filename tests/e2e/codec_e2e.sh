#!/usr/bin/env bash
# End-to-end tests of compressed input (docs/robustness.md "Compressed input"): the bundled example
# face re-encoded by @gltf-transform/cli (pinned in package.json) with Draco and with meshopt, fitted
# by the CLI and compared with the fit of the uncompressed face; outputs checked by the Khronos
# validator; corrupt compressed data refused on one line. Both codecs reorder the vertices, so the
# markers are moved to the same positions first and the weights are compared by position.
# Usage: codec_e2e.sh MASKLE_BINARY PROJECT_ROOT
set -uo pipefail
source "$(dirname "$0")/lib.sh"
ex=$root/examples/mh_neutral
gt=$here/node_modules/.bin/gltf-transform
check() { node "$here/codec_check.js" "$@"; }

# Missing npm packages fail the test (as in clients_e2e.sh), never skip it.
if [ ! -x "$gt" ] || [ ! -d "$here/node_modules/gltf-validator" ]; then
  fail "@gltf-transform/cli or gltf-validator is not installed in tests/e2e/node_modules (run tools/install-deps.sh)"
  echo "codec e2e: $fails failure(s)"
  exit 1
fi

"$bin" fit -q -i "$ex/face.glb" -m "$ex/markers.json" -o "$tmp/ref.glb" 2>"$tmp/err" && pass "uncompressed face: fit" ||
  fail "uncompressed face: fit: $(cat "$tmp/err")"
outputs=()
for codec in draco meshopt; do
  ext=$([ $codec = draco ] && echo KHR_draco_mesh_compression || echo EXT_meshopt_compression)
  if ! "$gt" $codec "$ex/face.glb" "$tmp/$codec.glb" >"$tmp/gt.log" 2>&1; then
    fail "$codec: gltf-transform $codec: $(tail -n 3 "$tmp/gt.log")"
    continue
  fi
  grep -aq "\"extensionsRequired\":\[[^]]*\"$ext\"" "$tmp/$codec.glb" && pass "$codec: gltf-transform wrote $ext ($(stat -c %s "$tmp/$codec.glb") bytes)" ||
    fail "$codec: $ext not required in gltf-transform's output"
  # gltf-transform's own decoders (draco3dgltf, meshoptimizer.js) write the uncompressed reference.
  "$gt" copy "$tmp/$codec.glb" "$tmp/${codec}_plain.glb" >"$tmp/gt.log" 2>&1 || fail "$codec: gltf-transform copy: $(tail -n 3 "$tmp/gt.log")"
  check remap "$ex/face.glb" "$ex/markers.json" "$tmp/${codec}_plain.glb" "$tmp/${codec}_markers.json" >"$tmp/out" 2>&1 &&
    pass "$codec: $(cat "$tmp/out")" || fail "$codec: remap: $(cat "$tmp/out")"
  if ! "$bin" fit -q -i "$tmp/$codec.glb" -m "$tmp/${codec}_markers.json" -o "$tmp/${codec}_out.glb" 2>"$tmp/err"; then
    fail "$codec: fit: $(cat "$tmp/err")"
    continue
  fi
  pass "$codec: fit"
  grep -q "warning: decoded $ext; compressors usually renumber vertices" "$tmp/err" && pass "$codec: warns about the vertex order" ||
    fail "$codec: no warning about the vertex order: $(cat "$tmp/err")"
  outputs+=("$tmp/${codec}_out.glb")
  grep -aq -e "$ext" -e meshopt -e draco "$tmp/${codec}_out.glb" && fail "$codec: the output still names a compression extension" ||
    pass "$codec: output written uncompressed"
  check same-order "$tmp/${codec}_plain.glb" "$tmp/${codec}_out.glb" 1e-6 >"$tmp/out" 2>&1 &&
    pass "$codec: decoded as gltf-transform decodes it: $(cat "$tmp/out")" || fail "$codec: decoded differently: $(cat "$tmp/out")"
  check weights "$tmp/ref.glb" "$tmp/${codec}_out.glb" 0.5 >"$tmp/out" 2>&1 &&
    pass "$codec: weights as in the uncompressed fit: $(cat "$tmp/out")" || fail "$codec: weights: $(cat "$tmp/out")"
  # compare matches vertices by index: the reordered result is refused, not silently misread.
  "$bin" compare --gold "$tmp/ref.glb" --result "$tmp/${codec}_out.glb" >"$tmp/out" 2>"$tmp/err"
  rc=$?
  [ "$rc" = 2 ] && grep -q "vertices" "$tmp/err" && pass "$codec: compare against the uncompressed rig refuses the reordered vertices (exit 2)" ||
    fail "$codec: compare against the uncompressed rig: exit $rc: $(cat "$tmp/err")"
done
"$bin" fit -q -i "$tmp/draco.glb" -m "$tmp/draco_markers.json" -o "$tmp/draco_out.gltf" 2>"$tmp/err" && pass "draco: fit to .gltf" ||
  fail "draco: fit to .gltf: $(cat "$tmp/err")"
if validate "${outputs[@]}" "$tmp/draco_out.gltf" >"$tmp/val" 2>&1; then
  pass "validator: 0 errors 0 warnings ($(grep -c infos "$tmp/val") outputs)"
else
  fail "validator: $(cat "$tmp/val")"
fi

# Corrupt compressed data: bytes of the compressed streams overwritten.
if [ -e "$tmp/draco.glb" ]; then
  node "$here/corrupt_compressed.js" "$tmp/draco.glb" "$tmp/draco_bad.glb" 0
  expect 2 "corrupt Draco data" "draco_bad.glb: meshes\[0\].primitives\[0\].extensions.KHR_draco_mesh_compression: corrupt Draco data" \
    -- "$bin" fit -q -i "$tmp/draco_bad.glb" -m "$tmp/draco_markers.json" -o "$tmp/x.glb"
fi
if [ -e "$tmp/meshopt.glb" ]; then
  view=$(node -e 'const b=require("fs").readFileSync(process.argv[1]),d=JSON.parse(b.subarray(20,20+b.readUInt32LE(12)));
    console.log(d.bufferViews.findIndex((v)=>v.extensions&&v.extensions.EXT_meshopt_compression.mode==="ATTRIBUTES"))' "$tmp/meshopt.glb")
  node "$here/corrupt_compressed.js" "$tmp/meshopt.glb" "$tmp/meshopt_bad.glb" "$view"
  expect 2 "corrupt meshopt data" "meshopt_bad.glb: bufferViews\[$view\].extensions.EXT_meshopt_compression: corrupt meshopt data" \
    -- "$bin" fit -q -i "$tmp/meshopt_bad.glb" -m "$tmp/meshopt_markers.json" -o "$tmp/x.glb"
fi

echo "codec e2e: $fails failure(s)"
[ "$fails" = 0 ]
