#!/usr/bin/env bash
# Proof in real clients: rigs the bundled examples with the maskle CLI, then loads the outputs in
# three.js (GLTFLoader in Node: the jaw moves the lower lip, not the upper lip) and in Blender's glTF
# importer (armature, vertex groups, rest pose, jaw and brows posed); also renders the preview sheet
# and checks it is deterministic. Usage: clients_e2e.sh MASKLE_BINARY PROJECT_ROOT
set -uo pipefail
bin=$1
root=$2
here=$(cd "$(dirname "$0")" && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fails=0
passes=0
skips=0
pass() { echo "ok   $1"; passes=$((passes + 1)); }
fail() { echo "FAIL $1"; fails=$((fails + 1)); }
skip() { echo "skip $1"; skips=$((skips + 1)); }

if [ ! -d "$here/node_modules/three" ]; then
  fail "three.js is not installed in tests/e2e/node_modules (run tools/install-deps.sh)"
fi

for case in mh_neutral mh_caricature; do
  ex=$root/examples/$case
  if "$bin" fit -i "$ex/face.glb" -m "$ex/markers.json" -o "$tmp/$case.glb" -q 2>"$tmp/err"; then
    pass "$case: fit"
  else
    fail "$case: fit: $(cat "$tmp/err")"
    continue
  fi
  if node "$here/threejs_check.mjs" "$tmp/$case.glb" "$ex/markers.json" >"$tmp/three.out" 2>&1; then
    pass "$case: three.js GLTFLoader: $(head -n 1 "$tmp/three.out")"
  else
    fail "$case: three.js: $(cat "$tmp/three.out")"
  fi
done

# The three.js check can fail: an unrigged face has no jaw to pose.
ex=$root/examples/mh_neutral
if node "$here/threejs_check.mjs" "$ex/face.glb" "$ex/markers.json" >"$tmp/three.out" 2>&1; then
  fail "three.js check accepted an unrigged face"
else
  grep -q "no skinned mesh with a joint named jaw" "$tmp/three.out" && pass "three.js check rejects an unrigged face" \
    || fail "three.js check on an unrigged face: $(cat "$tmp/three.out")"
fi

# ... and a rig whose jaw weights the upper lip (the jaw and upper_lip joints' names swapped).
if [ -f "$tmp/mh_neutral.glb" ]; then
  node "$here/swap_joint_names.js" "$tmp/mh_neutral.glb" "$tmp/swapped.glb" jaw upper_lip
  if node "$here/threejs_check.mjs" "$tmp/swapped.glb" "$ex/markers.json" >"$tmp/three.out" 2>&1; then
    fail "three.js check accepted a rig whose jaw moves the upper lip"
  else
    grep -q "FAIL" "$tmp/three.out" && pass "three.js check rejects a rig whose jaw moves the upper lip" \
      || fail "three.js check on a swapped rig: $(cat "$tmp/three.out")"
  fi
fi

# The preview: a PNG, byte-identical across runs and thread counts, errors as documented.
if "$bin" preview -i "$tmp/mh_neutral.glb" --gold "$ex/gold.glb" -o "$tmp/p1.png" -q -j 1 2>"$tmp/err" &&
   "$bin" preview -i "$tmp/mh_neutral.glb" --gold "$ex/gold.glb" -o "$tmp/p2.png" -q -j 2 2>>"$tmp/err"; then
  if [ "$(head -c 8 "$tmp/p1.png" | od -An -tx1 | tr -d ' \n')" = "89504e470d0a1a0a" ]; then pass "preview writes a PNG"; else fail "preview: not a PNG"; fi
  cmp -s "$tmp/p1.png" "$tmp/p2.png" && pass "preview byte-identical with -j1 and -j2" || fail "preview differs between -j1 and -j2"
else
  fail "preview: $(cat "$tmp/err")"
fi
"$bin" preview -i "$tmp/mh_neutral.glb" --gold "$root/examples/mh_caricature/face.glb" -o "$tmp/x.png" -q 2>"$tmp/err"
rc=$?
[ "$rc" = 2 ] && grep -q "face.glb" "$tmp/err" && pass "preview: a gold without a skin is exit 2 naming the file" \
  || fail "preview with an unskinned gold: exit $rc: $(cat "$tmp/err")"
"$bin" preview -i "$tmp/mh_neutral.glb" -o "$tmp/no/such/dir/x.png" -q 2>"$tmp/err"
rc=$?
[ "$rc" = 4 ] && [ ! -e "$tmp/no/such/dir/x.png" ] && pass "preview: unwritable output is exit 4" || fail "preview unwritable output: exit $rc: $(cat "$tmp/err")"
"$bin" preview -i "$tmp/mh_neutral.glb" -o "$tmp/mh_neutral.glb" -q 2>"$tmp/err"
rc=$?
[ "$rc" = 1 ] && pass "preview: output is the input is exit 1" || fail "preview output = input: exit $rc: $(cat "$tmp/err")"
"$bin" fit -q -i "$ex/face.glb" -m "$ex/markers.json" -o "$tmp/pv_in.gltf" && cp "$tmp/pv_in.bin" "$tmp/pv_keep.bin"
"$bin" preview -i "$tmp/pv_in.gltf" -o "$tmp/pv_in.bin" -q 2>"$tmp/err"
rc=$?
[ "$rc" = 1 ] && cmp -s "$tmp/pv_in.bin" "$tmp/pv_keep.bin" && pass "preview: output over the input's .bin is exit 1, the buffer kept" ||
  fail "preview output = the input's buffer: exit $rc: $(cat "$tmp/err")"

# Blender: its glTF importer on both outputs (bones, groups, rest pose, the jaw opens the mouth,
# the brows move the brows only). Installed by tools/install-deps.sh; a missing Blender fails.
if command -v blender >/dev/null 2>&1; then
  blender_check() {  # RIGGED.glb CASE
    blender --background --factory-startup --python-exit-code 1 --python "$here/blender_check.py" -- "$1" \
      "$root/examples/$2/face.glb" "$root/examples/$2/markers.json" >"$tmp/blender.out" 2>&1 &&
      grep -q "blender_check: ok" "$tmp/blender.out"
  }
  for case in mh_neutral mh_caricature; do
    [ -f "$tmp/$case.glb" ] || continue
    if blender_check "$tmp/$case.glb" "$case"; then
      pass "$case: Blender glTF importer: $(grep 'blender_check: Blender' "$tmp/blender.out")"
    else
      fail "$case: Blender: $(grep -E 'blender_check|Error|Traceback' "$tmp/blender.out" | head -n 20)"
    fi
  done
  # The Blender check can fail: a rig whose jaw weights the upper lip.
  if [ -f "$tmp/swapped.glb" ]; then
    if blender_check "$tmp/swapped.glb" mh_neutral; then
      fail "Blender check accepted a rig whose jaw moves the upper lip"
    else
      grep -q "blender_check: FAIL" "$tmp/blender.out" &&
        pass "Blender check rejects a rig whose jaw moves the upper lip: $(grep 'blender_check: FAIL' "$tmp/blender.out")" ||
        fail "Blender check on a swapped rig: $(grep -E 'blender_check|Error|Traceback' "$tmp/blender.out" | head -n 20)"
    fi
  fi
else
  fail "Blender glTF import check: blender is not installed (run tools/install-deps.sh as root)"
fi

echo "$passes passed, $fails failed, $skips skipped"
[ "$fails" = 0 ]
