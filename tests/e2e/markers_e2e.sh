#!/usr/bin/env bash
# End-to-end tests of the automatic markers: `maskle markers` on the bundled examples, a rotated
# face in centimetres and (with the benchmark cases) a full body, each within 5% of the outer-eye
# distance of the given markers; the Bento head (with the benchmark cases) gets the Bento Maskle as
# template, within 10%; faces that are not faces refused with exit 3 and one line;
# `fit` without -m and a batch manifest without markers. Usage: markers_e2e.sh MASKLE_BINARY PROJECT_ROOT
set -uo pipefail
source "$(dirname "$0")/lib.sh"
ex=$root/examples/mh_neutral
car=$root/examples/mh_caricature
node "$here/markers_inputs.js" "$ex/face.glb" "$tmp" || fail "markers_inputs.js"

# --- found markers near the given ones
for c in "$ex" "$car"; do
  n=$(basename "$c")
  expect 0 "markers on $n" "" -- "$bin" markers -i "$c/face.glb" -o "$tmp/$n.json"
  node "$here/markers_check.js" "$c/face.glb" "$c/markers.json" "$tmp/$n.json" 5 >"$tmp/check" 2>&1 &&
    pass "$n: $(cat "$tmp/check")" || fail "$n: $(cat "$tmp/check")"
done
expect 0 "markers on a rotated face in cm" "" -- "$bin" markers -i "$tmp/rotated_cm.glb" -o "$tmp/rotated.json"
node "$here/markers_check.js" "$tmp/rotated_cm.glb" "$ex/markers.json" "$tmp/rotated.json" 5 >"$tmp/check" 2>&1 &&
  pass "rotated 15/10 degrees, cm: $(cat "$tmp/check")" || fail "rotated: $(cat "$tmp/check")"
if [ -d "$bench/cases/mh_fullbody" ]; then
  fb=$bench/cases/mh_fullbody
  expect 0 "markers on a full body" "" -- "$bin" markers -i "$fb/face.glb" -o "$tmp/fullbody.json"
  node "$here/markers_check.js" "$fb/face.glb" "$fb/markers.json" "$tmp/fullbody.json" 5 >"$tmp/check" 2>&1 &&
    pass "full body: $(cat "$tmp/check")" || fail "full body: $(cat "$tmp/check")"
else
  echo "skip full body: no benchmark cases at $bench (MASKLE_BENCH_DIR)"
fi

# --- the same bytes whatever the thread count; report and preview
"$bin" markers -i "$car/face.glb" -o "$tmp/j1.json" -j 1 && "$bin" markers -i "$car/face.glb" -o "$tmp/j2.json" -j 2
cmp -s "$tmp/j1.json" "$tmp/j2.json" && cmp -s "$tmp/j1.json" "$tmp/mh_caricature.json" &&
  pass "markers byte-identical with -j1 and -j2" || fail "markers differ between thread counts"
expect 0 "markers --preview --report -v" "markers found:" -- "$bin" markers -i "$ex/face.glb" -o "$tmp/p.json" \
  --preview "$tmp/markers.png" --report "$tmp/markers_report.json" -v
[ "$(head -c 8 "$tmp/markers.png" | od -An -tx1 | tr -d ' \n')" = 89504e470d0a1a0a ] &&
  pass "preview is a PNG" || fail "preview is not a PNG"
node -e '
const r = JSON.parse(require("fs").readFileSync(process.argv[1]));
const m = r.marker_search.markers, names = Object.keys(m);
if (names.length !== 10) { console.error("markers: " + names); process.exit(1); }
for (const k of names) if (!(m[k].confidence > 0 && m[k].confidence <= 1)) { console.error(k); process.exit(1); }
if (!r.stages.some((s) => s.name === "markers")) process.exit(1);' "$tmp/markers_report.json" &&
  pass "report: ten markers with confidences, the markers stage" || fail "report $(head -c 400 "$tmp/markers_report.json")"

node -e '
const r = JSON.parse(require("fs").readFileSync(process.argv[1]));
if (!r.marker_search.template.endsWith("maskles/default.glb") || !(r.marker_search.coincidence > 0.9)) process.exit(1);' \
  "$tmp/markers_report.json" && pass "report: the default template, the face shares its mesh" ||
  fail "report template $(head -c 400 "$tmp/markers_report.json")"

# --- the template chosen among the bundled Maskles: the Bento head shares maskles/bento_ruth2.glb's mesh
if [ -d "$bench/cases/bento_ruth2" ]; then
  bt=$bench/cases/bento_ruth2
  expect 0 "markers on the Bento head, template chosen" "template .*bento_ruth2.glb" -- "$bin" markers -i "$bt/face.glb" \
    -o "$tmp/bento.json" --report "$tmp/bento_report.json" -v
  node "$here/markers_check.js" "$bt/face.glb" "$bt/markers.json" "$tmp/bento.json" 10 >"$tmp/check" 2>&1 &&
    pass "Bento head within 10%: $(cat "$tmp/check")" || fail "Bento head: $(cat "$tmp/check")"
  node -e '
const r = JSON.parse(require("fs").readFileSync(process.argv[1]));
if (!r.marker_search.template.endsWith("maskles/bento_ruth2.glb")) process.exit(1);' "$tmp/bento_report.json" &&
    pass "report: the Bento template" || fail "Bento report $(head -c 400 "$tmp/bento_report.json")"
  expect 0 "markers on the Bento head with --maskle: no choice" "template .*default.glb" -- "$bin" markers \
    -i "$bt/face.glb" -o "$tmp/bento_default.json" --maskle "$root/maskles/default.glb" -v
  expect 0 "fit without -m on the Bento head warns of its Maskle" "maskles/bento_ruth2.glb" -- "$bin" fit \
    -i "$bt/face.glb" -o "$tmp/bento.glb" --report "$tmp/bento_fit.json"
  node -e '
const r = JSON.parse(require("fs").readFileSync(process.argv[1]));
if (!r.marker_search.template.endsWith("maskles/bento_ruth2.glb") || !r.maskle.endsWith("default.glb")) process.exit(1);
if (!r.warnings.some((w) => w.includes("maskles/bento_ruth2.glb"))) process.exit(1);' "$tmp/bento_fit.json" &&
    pass "fit report: Bento template, default Maskle, the warning" || fail "Bento fit report $(head -c 600 "$tmp/bento_fit.json")"
  # batch without --maskle: an entry without markers chooses its template as fit does
  printf '{"characters": [{"name": "bento", "face": "%s", "output": "%s"}]}\n' "$bt/face.glb" "$tmp/b_bento.glb" \
    >"$tmp/bento_manifest.json"
  expect 0 "batch: the Bento head without markers" "" -- "$bin" batch "$tmp/bento_manifest.json" --summary "$tmp/bento_summary.json" -q
  node -e '
const fs = require("fs");
const c = JSON.parse(fs.readFileSync(process.argv[1])).characters[0];
if (c.status !== "ok" || !c.warnings.some((w) => w.includes("maskles/bento_ruth2.glb"))) process.exit(1);
fs.writeFileSync(process.argv[2], JSON.stringify({markers: c.markers_found}));' "$tmp/bento_summary.json" "$tmp/b_bento.json" &&
    node "$here/markers_check.js" "$bt/face.glb" "$bt/markers.json" "$tmp/b_bento.json" 10 >"$tmp/check" 2>&1 &&
    pass "batch summary: the Bento template's warning, markers within 10%: $(cat "$tmp/check")" ||
    fail "batch Bento: $(cat "$tmp/check" 2>/dev/null) $(head -c 600 "$tmp/bento_summary.json")"
  cmp -s "$tmp/b_bento.glb" "$tmp/bento.glb" && pass "batch and fit agree on the Bento head without markers" ||
    fail "batch Bento output differs from fit's"
else
  echo "skip Bento template: no benchmark cases at $bench (MASKLE_BENCH_DIR)"
fi

# --- not a face: exit 3, one line naming the file, nothing written
expect 3 "face seen from behind refused" "no face found" -- "$bin" markers -i "$tmp/from_behind.glb" -o "$tmp/x.glb"
grep -q "from_behind.glb" "$tmp/err" && pass "the refusal names the file" || fail "refusal: $(cat "$tmp/err")"
expect 3 "sphere refused" "no face found" -- "$bin" markers -i "$tmp/sphere.glb" -o "$tmp/x.glb"
expect 3 "two spheres refused with one line (no warning before it)" "no face found" -- "$bin" markers -i "$tmp/two_spheres.glb" -o "$tmp/x.glb"
expect 3 "fit without -m on a sphere refused" "no face found" -- "$bin" fit -i "$tmp/sphere.glb" -o "$tmp/x.glb"

# --- fit without -m: the markers it used in the report, scored against the gold rig
expect 0 "fit without -m" "" -- "$bin" fit -i "$car/face.glb" -o "$tmp/auto.glb" --report "$tmp/auto.json"
validate "$tmp/auto.glb" >"$tmp/val" 2>&1 && pass "validator: automatic-marker fit" || fail "validator: $(cat "$tmp/val")"
node -e '
const r = JSON.parse(require("fs").readFileSync(process.argv[1]));
if (r.markers !== null || Object.keys(r.marker_search.markers).length !== 10) process.exit(1);' "$tmp/auto.json" &&
  pass "fit report records the markers found" || fail "fit report"
expect 0 "automatic-marker fit scores under 1% against the gold" "" -- "$bin" compare --gold "$car/gold.glb" \
  --result "$tmp/auto.glb" --max-mean 1.0

# --- batch: an entry without markers (JSON key left out, CSV cell empty)
cat >"$tmp/manifest.json" <<JSON
{"characters": [{"name": "auto", "face": "$car/face.glb", "output": "$tmp/b_auto.glb", "gold": "$car/gold.glb"},
                {"name": "given", "face": "$car/face.glb", "markers": "$car/markers.json", "output": "$tmp/b_given.glb"}]}
JSON
expect 0 "batch with an entry without markers" "" -- "$bin" batch "$tmp/manifest.json" -j 2 --summary "$tmp/summary.json" --max-mean 1.0
node -e '
const s = JSON.parse(require("fs").readFileSync(process.argv[1]));
const a = s.characters.find((c) => c.name === "auto"), g = s.characters.find((c) => c.name === "given");
if (a.status !== "ok" || !a.markers_found || Object.keys(a.markers_found).length !== 10) process.exit(1);
if (g.markers_found !== undefined) process.exit(1);' "$tmp/summary.json" &&
  pass "summary: markers_found for the entry without markers only" || fail "summary $(head -c 600 "$tmp/summary.json")"
cmp -s "$tmp/b_auto.glb" "$tmp/auto.glb" && pass "batch and fit agree without markers" || fail "batch output differs from fit"
printf 'name,face,markers,output\ncsv_auto,%s,,%s\n' "$car/face.glb" "$tmp/c_auto.glb" >"$tmp/manifest.csv"
expect 0 "CSV batch with an empty markers cell" "" -- "$bin" batch "$tmp/manifest.csv" --summary "$tmp/csv.json"
cmp -s "$tmp/c_auto.glb" "$tmp/auto.glb" && pass "CSV entry without markers rigged the same" || fail "CSV output differs"

echo "markers e2e: $fails failed"
exit $((fails > 0))
