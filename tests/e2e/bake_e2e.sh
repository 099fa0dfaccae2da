#!/usr/bin/env bash
# End-to-end tests of `maskle bake` with several faces (--gold/-m pairs repeated) on the bundled
# examples: one pair is the shipped default Maskle's recipe, byte for byte; two pairs average the
# faces; a fit setting the Maskle carries (--fit-smooth) is used and overridable; unequal counts
# and a face with other joints are refused with one line, nothing written.
# Usage: bake_e2e.sh MASKLE_BINARY PROJECT_ROOT
set -uo pipefail
source "$(dirname "$0")/lib.sh"
ex=$root/examples/mh_neutral
car=$root/examples/mh_caricature
reparent=$(dirname "$bin")/maskle-reparent

# --- one pair: the recipe of maskles/default.glb (maskles/README.md) gives its bytes
expect 0 "bake from one face" "" -- "$bin" bake --gold "$ex/gold.glb" -m "$ex/markers.json" --name makehuman7 -o "$tmp/one.glb"
if [ -x "$reparent" ]; then
  "$reparent" "$tmp/one.glb" "$tmp/one.glb" lower_lip jaw >/dev/null 2>"$tmp/err" || fail "maskle-reparent: $(cat "$tmp/err")"
  cmp -s "$tmp/one.glb" "$root/maskles/default.glb" && pass "one face: maskles/default.glb byte for byte" ||
    fail "one face: differs from maskles/default.glb"
else
  fail "no $reparent for the default.glb recipe (build the maskle-reparent target)"
fi

# --- two pairs: the mask is the first face's, the weights the mean of both faces
expect 0 "bake from two faces" "bake: 2 faces" -- "$bin" bake -v --gold "$ex/gold.glb" -m "$ex/markers.json" \
  --gold "$car/gold.glb" -m "$car/markers.json" -o "$tmp/two.glb"
cmp -s "$tmp/two.glb" "$tmp/one.glb" && fail "two faces: the second face changed nothing" || pass "two faces: the second face is in the bake"
expect 0 "bake from the same two faces again" "" -- "$bin" bake --gold "$ex/gold.glb" -m "$ex/markers.json" \
  --gold "$car/gold.glb" -m "$car/markers.json" -o "$tmp/two_again.glb"
cmp -s "$tmp/two.glb" "$tmp/two_again.glb" && pass "two faces: the same bytes on a second run" || fail "two faces: not deterministic"
if validate "$tmp/two.glb" >"$tmp/val" 2>&1; then pass "validator: the two-face Maskle, 0 errors 0 warnings"; else fail "validator: $(cat "$tmp/val")"; fi
# The second face was baked into the Maskle: it rigs that face closer to its gold than the one-face Maskle.
for n in one two; do
  "$bin" fit -i "$car/face.glb" -m "$car/markers.json" --maskle "$tmp/$n.glb" -o "$tmp/fit_$n.glb" -q 2>"$tmp/err" &&
    "$bin" compare --gold "$car/gold.glb" --result "$tmp/fit_$n.glb" --json >"$tmp/score_$n.json" 2>>"$tmp/err" ||
    fail "fit + compare with the $n-face Maskle: $(cat "$tmp/err")"
done
node -e '
const [one, two] = process.argv.slice(1).map((f) => JSON.parse(require("fs").readFileSync(f)).case_mean);
if (!(two < one)) { console.error("two-face " + two + " % not below one-face " + one + " %"); process.exit(1); }' \
  "$tmp/score_one.json" "$tmp/score_two.json" && pass "the two-face Maskle rigs its second face closer to the gold than the one-face Maskle" ||
  fail "two-face vs one-face on the caricature"

# --- fit settings carried by the Maskle (--fit-smooth -> extras.maskle.fit.smooth): a fit with that
# Maskle smooths as told, a fit's --smooth overrides it, and the report says what was used
expect 0 "bake carrying smoothing 3" "" -- "$bin" bake --gold "$ex/gold.glb" -m "$ex/markers.json" --name makehuman7 \
  --fit-smooth 3 -o "$tmp/smooth3.glb"
expect 0 "the same bake carrying nothing" "" -- "$bin" bake --gold "$ex/gold.glb" -m "$ex/markers.json" --name makehuman7 \
  -o "$tmp/nosetting.glb"
"$bin" fit -i "$car/face.glb" -m "$car/markers.json" --maskle "$tmp/smooth3.glb" -o "$tmp/carried.glb" -q \
  --report "$tmp/carried.json" 2>"$tmp/err" || fail "fit with the carrying Maskle: $(cat "$tmp/err")"
"$bin" fit -i "$car/face.glb" -m "$car/markers.json" --maskle "$tmp/nosetting.glb" --smooth 3 -o "$tmp/flag3.glb" -q 2>"$tmp/err" ||
  fail "fit --smooth 3: $(cat "$tmp/err")"
"$bin" fit -i "$car/face.glb" -m "$car/markers.json" --maskle "$tmp/smooth3.glb" --smooth 0 -o "$tmp/override0.glb" -q \
  --report "$tmp/override0.json" 2>"$tmp/err" || fail "fit --smooth 0 with the carrying Maskle: $(cat "$tmp/err")"
"$bin" fit -i "$car/face.glb" -m "$car/markers.json" --maskle "$tmp/nosetting.glb" -o "$tmp/plain.glb" -q 2>"$tmp/err" ||
  fail "fit with the plain Maskle: $(cat "$tmp/err")"
cmp -s "$tmp/carried.glb" "$tmp/flag3.glb" && pass "the carried smoothing gives the bytes of --smooth 3" ||
  fail "the carried smoothing differs from --smooth 3"
cmp -s "$tmp/override0.glb" "$tmp/plain.glb" && pass "--smooth 0 overrides the carried setting: the plain Maskle's bytes" ||
  fail "--smooth 0 did not override the carried setting"
cmp -s "$tmp/carried.glb" "$tmp/plain.glb" && fail "the carried smoothing changed nothing" || pass "the carried smoothing changes the rig"
node -e '
const [a, b] = process.argv.slice(1).map((f) => JSON.parse(require("fs").readFileSync(f)).settings.smoothing.iterations);
if (a !== 3 || b !== 0) { console.error("report smoothing iterations " + a + " / " + b + ", expected 3 / 0"); process.exit(1); }' \
  "$tmp/carried.json" "$tmp/override0.json" && pass "--report: smoothing iterations 3 carried, 0 overridden" ||
  fail "--report smoothing iterations"
expect 1 "--fit-smooth out of range" "--fit-smooth" -- "$bin" bake --gold "$ex/gold.glb" -m "$ex/markers.json" \
  --fit-smooth -2 -o "$tmp/x.glb"

# --- a smoothing radius and the one-to-one rule carried (--fit-smooth-radius, --fit-one-to-one): the
# radius becomes iterations on the face's edges (reported by the smoothing stage), --smooth N and
# --reg-one-to-one override them
expect 0 "bake carrying a smoothing radius and one-to-one off" "" -- "$bin" bake --gold "$ex/gold.glb" \
  -m "$ex/markers.json" --name makehuman7 --fit-smooth-radius 0.2 --fit-one-to-one off -o "$tmp/radius.glb"
"$bin" fit -i "$car/face.glb" -m "$car/markers.json" --maskle "$tmp/radius.glb" -o "$tmp/radius_fit.glb" -q \
  --report "$tmp/radius.json" 2>"$tmp/err" || fail "fit with the radius Maskle: $(cat "$tmp/err")"
"$bin" fit -i "$car/face.glb" -m "$car/markers.json" --maskle "$tmp/radius.glb" --smooth 0 --reg-one-to-one on \
  -o "$tmp/radius_over.glb" -q --report "$tmp/radius_over.json" 2>"$tmp/err" ||
  fail "fit overriding the radius Maskle: $(cat "$tmp/err")"
"$bin" fit -i "$car/face.glb" -m "$car/markers.json" --maskle "$tmp/nosetting.glb" --reg-one-to-one off \
  -o "$tmp/off_flag.glb" -q 2>"$tmp/err" || fail "fit --reg-one-to-one off: $(cat "$tmp/err")"
cmp -s "$tmp/radius_over.glb" "$tmp/plain.glb" && pass "--smooth 0 --reg-one-to-one on override both: the plain Maskle's bytes" ||
  fail "--smooth 0 --reg-one-to-one on did not override the carried settings"
cmp -s "$tmp/off_flag.glb" "$tmp/plain.glb" && fail "--reg-one-to-one off changed nothing" ||
  pass "--reg-one-to-one off changes the rig"
node -e '
const fs = require("fs");
const [r, o] = process.argv.slice(1).map((f) => JSON.parse(fs.readFileSync(f)));
const stage = (j) => j.stages.find((s) => s.name === "smoothing").counts;
const ok = r.settings.smoothing.radius === 0.2 && r.settings.smoothing.iterations === undefined && stage(r).iterations > 0 &&
  r.settings.registration_one_to_one === false && o.settings.smoothing.radius === undefined &&
  stage(o).iterations === 0 && o.settings.registration_one_to_one === true;
if (!ok) { console.error(JSON.stringify([r.settings, stage(r), o.settings, stage(o)])); process.exit(1); }' \
  "$tmp/radius.json" "$tmp/radius_over.json" && pass "--report: radius 0.2 resolved to iterations, one-to-one off; both overridden" ||
  fail "--report smoothing radius / one-to-one"
expect 1 "--fit-smooth with --fit-smooth-radius" "excludes" -- "$bin" bake --gold "$ex/gold.glb" -m "$ex/markers.json" \
  --fit-smooth 3 --fit-smooth-radius 0.2 -o "$tmp/x.glb"
expect 1 "--fit-smooth-radius 0" "--fit-smooth-radius" -- "$bin" bake --gold "$ex/gold.glb" -m "$ex/markers.json" \
  --fit-smooth-radius 0 -o "$tmp/x.glb"
# the radius is the iterations it resolves to: the bytes of --smooth N --reg-one-to-one off, N from the report
n=$(node -e 'console.log(JSON.parse(require("fs").readFileSync(process.argv[1])).stages.find((s) => s.name === "smoothing").counts.iterations)' "$tmp/radius.json")
"$bin" fit -i "$car/face.glb" -m "$car/markers.json" --maskle "$tmp/nosetting.glb" --smooth "$n" --reg-one-to-one off \
  -o "$tmp/radius_as_n.glb" -q 2>"$tmp/err" || fail "fit --smooth $n: $(cat "$tmp/err")"
cmp -s "$tmp/radius_fit.glb" "$tmp/radius_as_n.glb" && pass "the carried radius gives the bytes of --smooth $n --reg-one-to-one off" ||
  fail "the carried radius differs from --smooth $n --reg-one-to-one off"

# --- refusals: exit 1 naming the option, exit 2 naming the file and field; no output
expect 1 "two --gold, one --markers" "error: --markers: --gold and -m/--markers come in pairs: 2 --gold, 1 --markers" -- \
  "$bin" bake --gold "$ex/gold.glb" --gold "$car/gold.glb" -m "$ex/markers.json" -o "$tmp/x.glb"
expect 1 "one --gold, two --markers" "error: --gold: --gold and -m/--markers come in pairs: 1 --gold, 2 --markers" -- \
  "$bin" bake --gold "$ex/gold.glb" -m "$ex/markers.json" -m "$car/markers.json" -o "$tmp/x.glb"
expect 1 "usage: --gold takes one file per occurrence" "not expected" -- \
  "$bin" bake --gold "$ex/gold.glb" "$car/gold.glb" -m "$ex/markers.json" -m "$car/markers.json" -o "$tmp/x.glb"
expect 1 "the output is the second face" "--output" -- \
  "$bin" bake --gold "$ex/gold.glb" -m "$ex/markers.json" --gold "$tmp/two.glb" -m "$car/markers.json" -o "$tmp/two.glb"
node "$here/swap_joint_names.js" "$car/gold.glb" "$tmp/other_joints.glb" jaw chin
expect 2 "a second face with other joints" "other_joints.glb: skins: the skin has no joint 'jaw'" -- \
  "$bin" bake --gold "$ex/gold.glb" -m "$ex/markers.json" --gold "$tmp/other_joints.glb" -m "$car/markers.json" -o "$tmp/x.glb"

[ "$fails" = 0 ] && echo "bake e2e: all passed" || echo "bake e2e: $fails failed"
exit $((fails > 0))
