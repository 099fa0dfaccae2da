#!/usr/bin/env bash
# End-to-end robustness tests of `maskle fit` (docs/robustness.md): real-world glTF
# variety made here from the bundled example face (external .bin + image, data URIs, centimetres,
# millimetres with a rotation, an eyeball mesh, a body skin, re-rigging), bad input (one line naming the file
# and the field, the documented exit code, no output; compressed input: codec_e2e.sh) and faults
# (disk full, inputs never modified, byte-identical outputs). Usage: robust_e2e.sh MASKLE_BINARY PROJECT_ROOT
set -uo pipefail
source "$(dirname "$0")/lib.sh"
ex=$root/examples/mh_neutral
fit() { "$bin" fit -q "$@"; }
check() { node "$here/robust_check.js" "$@"; }

# --- the crafted inputs (robust_inputs.js: read the example GLB, write variants) ------------------
if node "$here/robust_inputs.js" "$ex/face.glb" "$root/maskles/default.glb" "$tmp" 2>"$tmp/craft.err"; then pass "inputs crafted"; else fail "craft: $(cat "$tmp/craft.err")"; exit 1; fi
cp "$ex/markers.json" "$tmp/markers.json"
(cd "$tmp" && md5sum ./*.glb ./*.gltf ./*.bin ./*.png ./*.json "$root/maskles/default.glb" >"$tmp/inputs.md5")

# --- real-world variety ---------------------------------------------------------------------------
expect 0 "metres (reference)" "" -- fit -i "$ex/face.glb" -m "$tmp/markers.json" -o "$tmp/ref.glb"
expect 0 ".gltf with external .bin and image" "" -- fit -i "$tmp/external.gltf" -m "$tmp/markers.json" -o "$tmp/external_out.gltf"
expect 0 ".gltf with data URIs" "" -- fit -i "$tmp/datauri.gltf" -m "$tmp/markers.json" -o "$tmp/datauri_out.glb"
expect 0 "centimetres (node scale 100)" "" -- fit -i "$tmp/cm.glb" -m "$tmp/markers.json" -o "$tmp/cm_out.glb"
expect 0 "millimetres, rotated 30 degrees" "" -- fit -i "$tmp/mm.glb" -m "$tmp/markers.json" -o "$tmp/mm_out.glb"
# Weights by joint name per vertex, compared regardless of units (compare itself also checks
# that the vertices are where the gold's are, which they are not in cm or mm).
for v in external_out.gltf cm_out.glb mm_out.glb datauri_out.glb; do
  check weights "$tmp/ref.glb" "$tmp/$v" 0.5 >"$tmp/cmp" 2>&1 &&
    pass "$v: same weights as in metres ($(cat "$tmp/cmp"), under 0.5%)" || fail "$v: $(tail -n 3 "$tmp/cmp")"
done
grep -q '"images"' "$tmp/external_out.gltf" && grep -q '"bufferView"' "$tmp/external_out.gltf" &&
  pass "the external image is embedded in the output" || fail "the external image is not in the output"
expect 0 "eyeball mesh: picked the face with a warning" "several triangle meshes" -- fit -i "$tmp/eye.glb" -m "$tmp/markers.json" -o "$tmp/eye_out.glb" --method paper --maskle "$root/maskles/paper.glb"
fit -i "$ex/face.glb" -m "$tmp/markers.json" -o "$tmp/noeye_out.glb" --method paper --maskle "$root/maskles/paper.glb" 2>/dev/null
check weights "$tmp/noeye_out.glb" "$tmp/eye_out.glb" 1e-9 >"$tmp/cmp" 2>&1 &&
  pass "the eyeball, teeth and tongue do not change the shrinking (identical weights)" || fail "the extra meshes change the weights: $(head -c 300 "$tmp/cmp")"
fit -i "$tmp/eye.glb" -m "$tmp/markers.json" -o "$tmp/eye_default_out.glb" 2>/dev/null
fit -i "$ex/face.glb" -m "$tmp/markers.json" -o "$tmp/noeye_default_out.glb" 2>/dev/null
check weights "$tmp/noeye_default_out.glb" "$tmp/eye_default_out.glb" 1e-9 >"$tmp/cmp" 2>&1 &&
  pass "default method: the extra meshes do not change the weights" || fail "default method: the extra meshes change the weights: $(head -c 300 "$tmp/cmp")"
expect 0 "--bind eye_L=brow_L --bind teeth=jaw --bind tongue=jaw" "" -- fit -i "$tmp/eye.glb" -m "$tmp/markers.json" -o "$tmp/bind_out.glb" --bind eye_L=brow_L --bind teeth=jaw --bind tongue=jaw
check bound "$tmp/bind_out.glb" eye_L=brow_L teeth=jaw tongue=jaw && pass "eye_L under brow_L, teeth and tongue under jaw, none a scene root" || fail "meshes not bound"
expect 1 "--bind unknown joint" "no joint named 'nose'" -- fit -i "$tmp/eye.glb" -m "$tmp/markers.json" -o "$tmp/x.glb" --bind eye_L=nose
expect 1 "--bind without =" "MESH=JOINT" -- fit -i "$tmp/eye.glb" -m "$tmp/markers.json" -o "$tmp/x.glb" --bind eye_L
expect 0 "--node face" "" -- fit -i "$tmp/eye.glb" -m "$tmp/markers.json" -o "$tmp/node_out.glb" --node face
grep -q "several" "$tmp/err" && fail "--node still warns about the choice" || pass "--node: no warning"
expect 2 "--node unknown" "no node named 'head'" -- fit -i "$tmp/eye.glb" -m "$tmp/markers.json" -o "$tmp/x.glb" --node head
expect 0 "face with a body skin" "under 'head'" -- fit -i "$tmp/skinned.glb" -m "$tmp/markers.json" -o "$tmp/skinned_out.glb"
check joints "$tmp/skinned_out.glb" spine head upper_lip lower_lip mouth_corner_L mouth_corner_R brow_L brow_R jaw &&
  pass "body joints kept, facial joints added under head" || fail "merged skin joints"
"$bin" compare --gold "$tmp/ref.glb" --result "$tmp/skinned_out.glb" --json >"$tmp/cmp" 2>&1 &&
  pass "compare reads the merged rig" || fail "compare on merged rig: $(head -c 300 "$tmp/cmp")"
# The facial weights are the unskinned fit's times head's 0.8: head = 0.8 x rest, spine stays 0.2.
check kept-weight "$tmp/skinned_out.glb" 0 0.2 &&
  pass "merged rig: spine keeps 0.2 on every vertex, rows sum to 1" || fail "merged rig weights"
expect 0 "--parent-joint spine" "" -- fit -i "$tmp/skinned.glb" -m "$tmp/markers.json" -o "$tmp/spine_out.glb" --parent-joint spine
expect 1 "--parent-joint unknown" "no joint named 'neck'" -- fit -i "$tmp/skinned.glb" -m "$tmp/markers.json" -o "$tmp/x.glb" --parent-joint neck
expect 1 "--parent-joint on an unskinned face" "no skin" -- fit -i "$ex/face.glb" -m "$tmp/markers.json" -o "$tmp/x.glb" --parent-joint head
# Re-rigging: a face maskle rigged before gets the new rig in place of the old one, with the weights
# of fitting the unrigged face, to the float.
maskle_joints="rest upper_lip lower_lip mouth_corner_L mouth_corner_R brow_L brow_R jaw"
expect 0 "a rigged output rigged again" "the Maskle's joints 'rest', 'upper_lip', 'lower_lip', 'mouth_corner_L', 'mouth_corner_R', 'brow_L', 'brow_R', 'jaw' (a face rigged before?): replaced" -- fit -i "$tmp/ref.glb" -m "$tmp/markers.json" -o "$tmp/refit.glb"
check joints "$tmp/refit.glb" $maskle_joints && pass "re-rigged: the Maskle's joints once" || fail "re-rigged skin joints"
check same-weights "$tmp/ref.glb" "$tmp/refit.glb" 0 >"$tmp/cmp" 2>&1 &&
  pass "re-rigged: the weights of the first fit ($(cat "$tmp/cmp"))" || fail "re-rigged weights: $(cat "$tmp/cmp")"
"$bin" compare --gold "$tmp/ref.glb" --result "$tmp/refit.glb" --json >"$tmp/cmp" 2>&1 &&
  node -e 'const r = JSON.parse(require("fs").readFileSync(process.argv[1])); process.exit(r.case_mean === 0 && r.max_abs_diff === 0 ? 0 : 1)' "$tmp/cmp" &&
  pass "maskle compare: re-rigged vs first fit, case mean 0 %, max_abs_diff 0" || fail "compare re-rigged: $(head -c 300 "$tmp/cmp")"
expect 0 "a rigged output with bound meshes rigged again" "replaced" -- fit -i "$tmp/bind_out.glb" -m "$tmp/markers.json" -o "$tmp/rebind_out.glb" --bind eye_L=brow_L --bind teeth=jaw --bind tongue=jaw
check bound "$tmp/rebind_out.glb" eye_L=brow_L teeth=jaw tongue=jaw && check same-weights "$tmp/bind_out.glb" "$tmp/rebind_out.glb" 0 >/dev/null &&
  pass "re-rigged with --bind: same weights, meshes bound to the new joints" || fail "re-rigged with --bind"
expect 2 "--existing-joints error" "ref.glb: nodes\[[0-9]*\]: the face's skin already has a joint named 'rest'" -- fit -i "$tmp/ref.glb" -m "$tmp/markers.json" -o "$tmp/x.glb" --existing-joints error
[ -e "$tmp/x.glb" ] && fail "--existing-joints error wrote an output" || pass "--existing-joints error: no output"
# A body skin with its own jaw: replaced, its weight returned to head; the same rig as the body without it.
expect 0 "a body skin with its own jaw" "the Maskle's joints 'jaw' (a face rigged before?): replaced, their weights returned to 'head'" -- fit -i "$tmp/skinned_jaw.glb" -m "$tmp/markers.json" -o "$tmp/skinned_jaw_out.glb"
check joints "$tmp/skinned_jaw_out.glb" spine head upper_lip lower_lip mouth_corner_L mouth_corner_R brow_L brow_R jaw &&
  check same-weights "$tmp/skinned_out.glb" "$tmp/skinned_jaw_out.glb" 0 >"$tmp/cmp" 2>&1 &&
  pass "body jaw replaced: the rig of the body without it ($(cat "$tmp/cmp"))" || fail "body jaw: $(cat "$tmp/cmp")"
# The merged body rig rigged again: head gets its weight back (the split's pieces sum back to it).
expect 0 "a merged body rig rigged again" "returned to 'head'" -- fit -i "$tmp/skinned_out.glb" -m "$tmp/markers.json" -o "$tmp/skinned_refit.glb"
check joints "$tmp/skinned_refit.glb" spine head upper_lip lower_lip mouth_corner_L mouth_corner_R brow_L brow_R jaw &&
  check same-weights "$tmp/skinned_out.glb" "$tmp/skinned_refit.glb" 0 >"$tmp/cmp" 2>&1 &&
  pass "merged body re-rigged: same joints, the first merge's weights ($(cat "$tmp/cmp"))" || fail "merged body re-rigged: $(cat "$tmp/cmp")"
expect 1 "--parent-joint naming a Maskle joint" "'jaw' is one of the Maskle's joints" -- fit -i "$tmp/skinned.glb" -m "$tmp/markers.json" -o "$tmp/x.glb" --parent-joint jaw
if validate "$tmp/external_out.gltf" "$tmp/datauri_out.glb" "$tmp/cm_out.glb" "$tmp/mm_out.glb" "$tmp/eye_out.glb" "$tmp/bind_out.glb" \
  "$tmp/skinned_out.glb" "$tmp/spine_out.glb" "$tmp/refit.glb" "$tmp/rebind_out.glb" "$tmp/skinned_jaw_out.glb" \
  "$tmp/skinned_refit.glb" >"$tmp/val" 2>&1; then pass "validator: 0 errors 0 warnings on every output"; else fail "validator: $(cat "$tmp/val")"; fi

# --- bad input ----------------------------------------------------------------------------------
expect 2 "Draco extension over plain data" "KHR_draco_mesh_compression: corrupt Draco data" -- fit -i "$tmp/draco.glb" -m "$tmp/markers.json" -o "$tmp/x.glb"
expect 2 "NaN position" "nan.glb: accessors\[0\]: non-finite POSITION at vertex 100" -- fit -i "$tmp/nan.glb" -m "$tmp/markers.json" -o "$tmp/x.glb"
expect 2 "accessor out of its bufferView" "oob.glb: accessors\[1\]" -- fit -i "$tmp/oob.glb" -m "$tmp/markers.json" -o "$tmp/x.glb"
expect 2 "glTF JSON syntax error" "syntax.gltf" -- fit -i "$tmp/syntax.gltf" -m "$tmp/markers.json" -o "$tmp/x.glb"
expect 2 "corrupt GLB" "corrupt.glb" -- fit -i "$tmp/corrupt.glb" -m "$tmp/markers.json" -o "$tmp/x.glb"
head -c 100000 "$ex/face.glb" >"$tmp/trunc.glb"
expect 2 "truncated GLB" "trunc.glb: glb.length: truncated" -- fit -i "$tmp/trunc.glb" -m "$tmp/markers.json" -o "$tmp/x.glb"
expect 2 "collinear markers" "all ten markers lie on one line" -- fit -i "$tmp/grid.glb" -m "$tmp/collinear.json" -o "$tmp/x.glb"
expect 2 "Maskle without a landmark" "extras.maskle.landmarks.eye_left_inner" -- fit -i "$ex/face.glb" -m "$tmp/markers.json" --maskle "$tmp/maskle_nolandmark.glb" -o "$tmp/x.glb"
expect 2 "Maskle skin with a bad joint" "joint 200 out of range" -- fit -i "$ex/face.glb" -m "$tmp/markers.json" --maskle "$tmp/maskle_badjoint.glb" -o "$tmp/x.glb"
expect 1 "output is the markers file" "--output" -- fit -i "$ex/face.glb" -m "$tmp/markers.json" -o "$tmp/markers.json"

# --- faults ---------------------------------------------------------------------------------------
printf 'previous' >"$tmp/full.glb"
( trap '' XFSZ; ulimit -f 64; "$bin" fit -q -i "$ex/face.glb" -m "$tmp/markers.json" -o "$tmp/full.glb" ) >"$tmp/out" 2>"$tmp/err"
rc=$?
if [ "$rc" = 4 ] && grep -q "full.glb" "$tmp/err" && [ "$(cat "$tmp/full.glb")" = previous ]; then
  pass "disk full (file size limit): exit 4, previous output intact"
else
  fail "disk full: exit $rc, $(cat "$tmp/err"), output now $(head -c 20 "$tmp/full.glb")"
fi
ls -a "$tmp" | grep -q '\.tmp-' && fail "a temporary file was left behind" || pass "no temporary files left"
# A Maskle that never touches the face (a hole where it goes) ends at the iteration bound, says so
# and exits 3 (nothing could be weighted) with no output: no hang, no fly-through weights.
expect 3 "a Maskle that never touches the face: iteration bound, exit 3" "shrink: stopped at the iteration bound (2000)" -- fit -i "$tmp/hole.glb" -m "$tmp/markers.json" -o "$tmp/x.glb" --method paper --maskle "$root/maskles/paper.glb"
expect 0 "shrinking stops at the iteration bound with a warning" "stopped at the iteration bound" -- fit -i "$ex/face.glb" -m "$tmp/markers.json" -o "$tmp/bound.glb" --method paper --max-iterations 3
fit -i "$tmp/skinned.glb" -m "$tmp/markers.json" -o "$tmp/again.glb" 2>/dev/null
cmp -s "$tmp/skinned_out.glb" "$tmp/again.glb" && pass "byte-identical outputs on a second run" || fail "a second run differs"
(cd "$tmp" && md5sum -c --quiet "$tmp/inputs.md5") && pass "no input was modified" || fail "an input was modified"

echo "robust e2e: $fails failure(s)"
[ "$fails" = 0 ]
