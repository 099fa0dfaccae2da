#!/usr/bin/env bash
# End-to-end tests of the maskle CLI on the bundled examples: exit codes, messages, outputs checked
# by the Khronos glTF-Validator, determinism. Usage: run_e2e.sh MASKLE_BINARY PROJECT_ROOT
set -uo pipefail
source "$(dirname "$0")/lib.sh"
ex=$root/examples/mh_neutral
car=$root/examples/mh_caricature

# --- the main job, default Maskle, .glb and .gltf, report
expect 0 "fit default maskle" "" -- "$bin" fit -i "$ex/face.glb" -m "$ex/markers.json" -o "$tmp/neutral.glb" --report "$tmp/report.json"
expect 0 "fit writes .gltf + .bin" "" -- "$bin" fit -i "$car/face.glb" -m "$car/markers.json" -o "$tmp/car.gltf"
[ -f "$tmp/car.bin" ] && pass "gltf has its .bin" || fail "gltf has its .bin"
expect 0 "fit paper method, paper maskle" "" -- "$bin" fit -i "$car/face.glb" -m "$car/markers.json" --maskle "$root/maskles/paper.glb" --method paper -o "$tmp/paper.glb"
expect 0 "fit envelope baseline" "" -- "$bin" fit -i "$car/face.glb" -m "$car/markers.json" --transfer envelope -o "$tmp/envelope.glb"
if validate "$tmp/neutral.glb" "$tmp/car.gltf" "$tmp/paper.glb" "$tmp/envelope.glb" >"$tmp/val" 2>&1; then pass "validator: 0 errors 0 warnings"; else fail "validator: $(cat "$tmp/val")"; fi
node -e '
const r = JSON.parse(require("fs").readFileSync(process.argv[1]));
const names = r.stages.map((s) => s.name);
for (const s of ["load", "placement", "registration", "bones", "transfer", "smoothing", "write"])
  if (!names.includes(s)) { console.error("report lacks stage " + s); process.exit(1); }
if (!(r.placement.scale > 0)) process.exit(1);' "$tmp/report.json" && pass "report has the stages and the placement" || fail "report"
expect 0 "-v prints one line per stage" "transfer: candidates=" -- "$bin" fit -i "$ex/face.glb" -m "$ex/markers.json" -o "$tmp/v.glb" -v

# --- the weights land where the bones' names say, scored against the gold rig
"$bin" compare --gold "$car/gold.glb" --result "$tmp/car.gltf" --json >"$tmp/score.json" 2>"$tmp/err" && pass "compare runs" || fail "compare: $(cat "$tmp/err")"
node -e '
const r = JSON.parse(require("fs").readFileSync(process.argv[1]));
if (r.n_vertices !== 4491) { console.error("vertex count " + r.n_vertices); process.exit(1); }
if (r.missing_joints.length) { console.error("missing " + r.missing_joints); process.exit(1); }
if (!(r.case_mean < 1.0)) { console.error("case_mean " + r.case_mean); process.exit(1); }' "$tmp/score.json" && pass "caricature scored under 1% with all seven joints" || fail "score $(cat "$tmp/score.json")"
# Re-rigging (docs/robustness.md): a rigged output fitted again, .gltf and the paper method too,
# gets the old rig replaced and the first fit's weights back, to the float.
expect 0 "re-rig the .gltf output" "replaced" -- "$bin" fit -i "$tmp/car.gltf" -m "$car/markers.json" -o "$tmp/car_again.glb"
expect 0 "re-rig the paper output" "replaced" -- "$bin" fit -i "$tmp/paper.glb" -m "$car/markers.json" --maskle "$root/maskles/paper.glb" --method paper -o "$tmp/paper_again.glb"
for pair in "car.gltf car_again.glb" "paper.glb paper_again.glb"; do
  read -r first again <<<"$pair"
  "$bin" compare --gold "$tmp/$first" --result "$tmp/$again" --json >"$tmp/again.json" 2>"$tmp/err" &&
    node -e 'const r = JSON.parse(require("fs").readFileSync(process.argv[1]));
process.exit(r.case_mean === 0 && r.max_abs_diff === 0 && r.missing_joints.length === 0 ? 0 : 1)' "$tmp/again.json" &&
    pass "$again: the weights of $first (compare: case mean 0, max_abs_diff 0)" || fail "$again vs $first: $(head -c 300 "$tmp/again.json") $(cat "$tmp/err")"
done
if validate "$tmp/car_again.glb" "$tmp/paper_again.glb" >"$tmp/val" 2>&1; then pass "validator: the re-rigged outputs, 0 errors 0 warnings"; else fail "validator: $(cat "$tmp/val")"; fi
expect 5 "compare --max-mean gate" "exceeds --max-mean" -- "$bin" compare --gold "$car/gold.glb" --result "$tmp/paper.glb" --max-mean 0.01
node -e '
const d = JSON.parse(require("fs").readFileSync(process.argv[1])).deformation;
const poses = Object.keys(d.poses).join();
if (poses !== "jaw_open,lip_corners_up,brows_raised,lips_apart") { console.error("poses " + poses); process.exit(1); }
if (!(d.mean_mm > 0 && d.p95_mm >= d.mean_mm && d.max_mm >= d.p95_mm)) { console.error(JSON.stringify(d)); process.exit(1); }
if (Math.abs(d.mean_pct - 100 * d.mean_mm / d.face_size_mm) > 1e-9) { console.error("pct " + JSON.stringify(d)); process.exit(1); }' "$tmp/score.json" && pass "compare --json has the deformation error per pose, mm and %" || fail "deformation $(cat "$tmp/score.json")"
cp "$car/gold.glb" "$tmp/gold_alone.glb"  # no gold_weights.f32 beside it: the rig itself on both sides
expect 0 "a gold compared with itself deforms alike (--max-mm 0)" "" -- "$bin" compare --gold "$tmp/gold_alone.glb" --result "$tmp/gold_alone.glb" --max-mm 0
expect 5 "compare --max-mm gate" "exceeds --max-mm" -- "$bin" compare --gold "$car/gold.glb" --result "$tmp/paper.glb" --max-mm 0.01

# --- bake: a Maskle from the example's gold rig, fitted back onto the same face, scored against that gold
expect 0 "bake a Maskle from the gold rig" "" -- "$bin" bake --gold "$ex/gold.glb" -m "$ex/markers.json" -o "$tmp/baked.glb"
expect 0 "fit with the baked Maskle" "" -- "$bin" fit -i "$ex/face.glb" -m "$ex/markers.json" --maskle "$tmp/baked.glb" -o "$tmp/rebaked.glb"
expect 0 "the baked Maskle's fit is within 0.25% of the gold" "" -- "$bin" compare --gold "$ex/gold.glb" --result "$tmp/rebaked.glb" --max-mean 0.25
if validate "$tmp/baked.glb" "$tmp/rebaked.glb" >"$tmp/val" 2>&1; then pass "validator: the baked Maskle and its fit, 0 errors 0 warnings"; else fail "validator: $(cat "$tmp/val")"; fi

# --- determinism: same bytes whatever the thread count
"$bin" fit -i "$car/face.glb" -m "$car/markers.json" -o "$tmp/j1.glb" -j 1 && "$bin" fit -i "$car/face.glb" -m "$car/markers.json" -o "$tmp/j2.glb" -j 2
cmp -s "$tmp/j1.glb" "$tmp/j2.glb" && pass "byte-identical with -j1 and -j2" || fail "outputs differ between -j1 and -j2"

# --- bad input: one line naming the file and the field, documented exit code, no output
expect 1 "usage: no subcommand" "" -- "$bin"
expect 1 "usage: unknown option" "" -- "$bin" fit -i "$ex/face.glb" -m "$ex/markers.json" -o "$tmp/x.glb" --bogus
expect 2 "missing face file" "nope.glb" -- "$bin" fit -i "$tmp/nope.glb" -m "$ex/markers.json" -o "$tmp/x.glb"
printf 'not a gltf' >"$tmp/bad.glb"
expect 2 "not glTF" "bad.glb" -- "$bin" fit -i "$tmp/bad.glb" -m "$ex/markers.json" -o "$tmp/x.glb"
head -c 5000 "$ex/face.glb" >"$tmp/trunc.glb"
expect 2 "truncated GLB" "trunc.glb" -- "$bin" fit -i "$tmp/trunc.glb" -m "$ex/markers.json" -o "$tmp/x.glb"
sed 's/"eye_right_outer": [0-9]*/"eye_right_outer": 999999/' "$ex/markers.json" >"$tmp/range.json"
expect 2 "marker out of range" "markers.eye_right_outer" -- "$bin" fit -i "$ex/face.glb" -m "$tmp/range.json" -o "$tmp/x.glb"
sed 's/"eye_right_outer"/"nose_tip"/' "$ex/markers.json" >"$tmp/extra.json"
expect 2 "unknown marker" "markers.nose_tip" -- "$bin" fit -i "$ex/face.glb" -m "$tmp/extra.json" -o "$tmp/x.glb"
printf '{"markers": {' >"$tmp/syntax.json"
expect 2 "markers JSON syntax" "syntax.json" -- "$bin" fit -i "$ex/face.glb" -m "$tmp/syntax.json" -o "$tmp/x.glb"
node -e '
const m = JSON.parse(require("fs").readFileSync(process.argv[1])).markers;
for (const [a, b] of [["mouth_corner_left", "mouth_corner_right"], ["eye_left_inner", "eye_right_inner"], ["eye_left_outer", "eye_right_outer"]]) [m[a], m[b]] = [m[b], m[a]];
console.log(JSON.stringify({markers: m}));' "$ex/markers.json" >"$tmp/swapped.json"
expect 2 "markers swapped left/right" "swapped" -- "$bin" fit -i "$ex/face.glb" -m "$tmp/swapped.json" -o "$tmp/x.glb"
expect 2 "maskle without skin" "skin" -- "$bin" fit -i "$ex/face.glb" -m "$ex/markers.json" --maskle "$ex/face.glb" -o "$tmp/x.glb"
expect 1 "output is the input" "output" -- "$bin" fit -i "$tmp/neutral.glb" -m "$ex/markers.json" -o "$tmp/neutral.glb"
expect 4 "unwritable output directory" "no/such/dir" -- "$bin" fit -i "$ex/face.glb" -m "$ex/markers.json" -o "$tmp/no/such/dir/x.glb"
# Paths an output must not take, refused before any work: an input (a report over the face, a
# .gltf's .bin over the input's buffer, a bake over its template), another output; and an output
# format or directory that cannot be written.
cp "$ex/face.glb" "$tmp/keep.glb"
expect 1 "report path is the input" "--report" -- "$bin" fit -i "$tmp/keep.glb" -m "$ex/markers.json" -o "$tmp/x.glb" --report "$tmp/keep.glb"
expect 1 "report path is the output" "also written for --output" -- "$bin" fit -i "$ex/face.glb" -m "$ex/markers.json" -o "$tmp/x.glb" --report "$tmp/x.glb"
expect 1 "report path is the output's .bin, spelled another way" "also written for --output" -- "$bin" fit -i "$ex/face.glb" -m "$ex/markers.json" -o "$tmp/x.gltf" --report "$tmp/./sub/../x.bin"
expect 0 "a report inside the --preview directory fit creates" "" -- "$bin" fit -i "$ex/face.glb" -m "$ex/markers.json" -o "$tmp/pv.glb" --preview "$tmp/pvdir" --report "$tmp/pvdir/report.json"
[ -s "$tmp/pvdir/report.json" ] && pass "the report is written into the new preview directory" || fail "no report in $tmp/pvdir"
expect 1 "markers report path is the input" "--report" -- "$bin" markers -i "$tmp/keep.glb" -o "$tmp/x.json" --report "$tmp/keep.glb"
cmp -s "$tmp/keep.glb" "$ex/face.glb" && pass "refused reports left the input as it was" || fail "a refused run modified its input"
cp "$tmp/car.bin" "$tmp/shared.bin"
sed 's/"car\.bin"/"shared.bin"/' "$tmp/car.gltf" >"$tmp/in_shared.gltf"
expect 1 "a .gltf output's .bin is the input's buffer" "the .gltf's buffer" -- "$bin" fit -i "$tmp/in_shared.gltf" -m "$car/markers.json" -o "$tmp/shared.gltf"
cmp -s "$tmp/shared.bin" "$tmp/car.bin" && [ ! -e "$tmp/shared.gltf" ] && pass "the input's buffer was left as it was" || fail "the input's buffer was overwritten"
cp "$root/maskles/default.glb" "$tmp/template.glb"
expect 1 "bake output is its template" "one of the inputs" -- "$bin" bake --gold "$car/gold.glb" -m "$car/markers.json" --maskle "$tmp/template.glb" -o "$tmp/template.glb"
cmp -s "$tmp/template.glb" "$root/maskles/default.glb" && pass "the template was left as it was" || fail "bake overwrote its template"
expect 1 "output format checked before the fit" "must end in .glb or .gltf" -- "$bin" fit -i "$ex/face.glb" -m "$ex/markers.json" -o "$tmp/x.obj"
expect 4 "report directory checked before the fit" "does not exist" -- "$bin" fit -i "$ex/face.glb" -m "$ex/markers.json" -o "$tmp/x.glb" --report "$tmp/no/such/r.json"
[ ! -e "$tmp/x.glb" ] && pass "no output after failures" || fail "a failed run left $tmp/x.glb"
ls -a "$tmp" | grep -q '\.tmp-' && fail "a temporary file was left behind" || pass "no temporary files left"

# --- every benchmark case, where the benchmark's folder is present (lib.sh: MASKLE_BENCH_DIR)
cases=$bench/cases
if [ -d "$cases" ]; then
  for c in "$cases"/*/; do
    n=$(basename "$c")
    m=""
    case $n in bento*) [ -f "$root/maskles/bento_ruth2.glb" ] && m="--maskle $root/maskles/bento_ruth2.glb" ;; esac
    if "$bin" fit -i "$c/face.glb" -m "$c/markers.json" $m -o "$tmp/case_$n.glb" 2>"$tmp/err"; then
      # The per-face targets: MakeHuman faces at most 1.6%, Bento heads at most 3.0%.
      gate=1.6; case $n in bento*) gate=3.0 ;; esac
      if validate "$tmp/case_$n.glb" >"$tmp/val" 2>&1 &&
         "$bin" compare --gold "$c/gold.glb" --result "$tmp/case_$n.glb" --max-mean $gate --json >"$tmp/case_$n.json" 2>"$tmp/val"; then
        pass "bench case $n: fits, validates, same vertices, seven joints, under $gate%"
      else
        fail "bench case $n: $(cat "$tmp/val")"
      fi
    else
      fail "bench case $n: $(cat "$tmp/err")"
    fi
  done
  # The MakeHuman average target (at most 0.8%) over every mh_* case.
  node -e '
let s = 0, n = 0;
for (const f of process.argv.slice(1)) { s += JSON.parse(require("fs").readFileSync(f)).case_mean; n++; }
console.log("MakeHuman mean " + (s / n).toFixed(3) + "% over " + n + " faces");
process.exit(n > 0 && s / n <= 0.8 ? 0 : 1);' "$tmp"/case_mh_*.json && pass "MakeHuman mean at most 0.8%" || fail "MakeHuman mean above 0.8%"
else
  echo "skip bench cases: $cases not present"
fi

echo "e2e: $fails failure(s)"
[ "$fails" = 0 ]
