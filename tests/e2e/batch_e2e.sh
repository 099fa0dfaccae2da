#!/usr/bin/env bash
# End-to-end tests of `maskle batch` on the bundled examples with one deliberately broken entry:
# statuses, summary contents, exit codes, the --max-mean gate, byte-identical outputs for -j1, -j2
# and two shards merged with --merge-summaries, --skip-existing, CSV manifests, the fit settings a
# Maskle carries.
# Usage: batch_e2e.sh MASKLE_BINARY PROJECT_ROOT
set -uo pipefail
source "$(dirname "$0")/lib.sh"
ex=$root/examples

# run CODE NAME -- command...: the exit code; stdout in $tmp/out, stderr in $tmp/err.
run() {
  local code=$1 name=$2
  shift 3
  "$@" >"$tmp/out" 2>"$tmp/err"
  local rc=$?
  if [ "$rc" = "$code" ]; then pass "$name"; else fail "$name: exit $rc, expected $code: $(head -c 600 "$tmp/err")"; fi
}
# check NAME FILE 'js using s (the parsed JSON)': a JavaScript assertion over a JSON file; the
# script throws (or prints) what is wrong.
check() {
  local name=$1 file=$2 body=$3
  if node -e "
const s = JSON.parse(require('fs').readFileSync(process.argv[1], 'utf8'));
const assert = (c, m) => { if (!c) throw new Error(m); };
const by = (n) => s.characters.find((c) => c.name === n);
$body" "$file" >"$tmp/js" 2>&1; then pass "$name"; else fail "$name: $(grep -m1 -i error "$tmp/js" || head -3 "$tmp/js")"; fi
}

# One private copy of the neutral face's inputs, so that --skip-existing can see one input change.
mkdir -p "$tmp/inputs"
cp "$ex/mh_neutral/face.glb" "$ex/mh_neutral/markers.json" "$tmp/inputs/"

# The manifest: absolute inputs, outputs relative to the manifest (in out/, which does not exist yet).
# Entry 2 is broken (its face does not exist); entry 3 writes .gltf + .bin and has no gold.
manifest() {  # manifest DIR: writes DIR/manifest.json
  mkdir -p "$1"
  cat >"$1/manifest.json" <<EOF
{"characters": [
  {"name": "neutral", "face": "$ex/mh_neutral/face.glb", "markers": "$ex/mh_neutral/markers.json",
   "output": "out/neutral.glb", "gold": "$ex/mh_neutral/gold.glb"},
  {"name": "caricature", "face": "$ex/mh_caricature/face.glb", "markers": "$ex/mh_caricature/markers.json",
   "maskle": "$root/maskles/default.glb", "output": "out/caricature.glb", "gold": "$ex/mh_caricature/gold.glb"},
  {"name": "broken", "face": "$tmp/no/such/face.glb", "markers": "$ex/mh_neutral/markers.json",
   "output": "out/broken.glb", "gold": "$ex/mh_neutral/gold.glb"},
  {"name": "copy", "face": "$tmp/inputs/face.glb", "markers": "$tmp/inputs/markers.json", "output": "out/copy.gltf"}
]}
EOF
}
outputs="neutral.glb caricature.glb copy.gltf copy.bin"
same_outputs() {  # same_outputs NAME DIR_A DIR_B
  local f bad=""
  for f in $outputs; do cmp -s "$2/out/$f" "$3/out/$f" || bad="$bad $f"; done
  [ -z "$bad" ] && pass "$1" || fail "$1: differ:$bad"
}

# --- -j1: statuses, reasons, scores, exit code 6, no output for the broken entry
manifest "$tmp/j1"
run 6 "-j1: a failed character exits 6" -- "$bin" batch "$tmp/j1/manifest.json" -j 1 --summary "$tmp/j1/summary.json"
cp "$tmp/out" "$tmp/j1/table"
cp "$tmp/err" "$tmp/j1/stderr"
if node "$here/batch_check.js" "$tmp/j1/summary.json" "$tmp/j1" >"$tmp/js" 2>&1; then pass "-j1: summary statuses, reasons and scores"
else fail "-j1: summary statuses, reasons and scores: $(grep -m1 -i error "$tmp/js" || head -3 "$tmp/js")"; fi
[ -f "$tmp/j1/out/neutral.glb" ] && [ -f "$tmp/j1/out/copy.gltf" ] && [ -f "$tmp/j1/out/copy.bin" ] &&
  pass "-j1: outputs written, out/ created, .gltf has its .bin" || fail "-j1: outputs missing: $(ls "$tmp/j1/out" 2>&1)"
[ ! -e "$tmp/j1/out/broken.glb" ] && pass "-j1: no output for the broken entry" || fail "-j1: broken.glb exists"
ls -a "$tmp/j1/out" | grep -q '\.tmp-' && fail "-j1: temporary files left" || pass "-j1: no temporary files left"
grep -q "broken *failed" "$tmp/j1/table" && grep -q "caricature *ok" "$tmp/j1/table" && grep -q "3 ok, 1 failed, 0 skipped" "$tmp/j1/table" &&
  pass "-j1: the table on stdout" || fail "-j1: table: $(cat "$tmp/j1/table")"
[ "$(grep -c '^maskle batch: \[[0-9]/4\]' "$tmp/j1/stderr")" = 4 ] && ! grep -q $'\033' "$tmp/j1/stderr" &&
  pass "-j1: plain progress lines when stderr is not a terminal" || fail "-j1: progress: $(cat "$tmp/j1/stderr")"
grep -q "maskle batch: \[[0-9]/4\] broken: failed: .*no/such/face.glb" "$tmp/j1/stderr" &&
  pass "-j1: the failure's one-line reason on stderr" || fail "-j1: failure line: $(cat "$tmp/j1/stderr")"
if [ -d "$here/node_modules/gltf-validator" ]; then
  node "$here/validate.js" "$tmp/j1/out/neutral.glb" "$tmp/j1/out/copy.gltf" >"$tmp/val" 2>&1 &&
    pass "-j1: validator: 0 errors 0 warnings" || fail "-j1: validator: $(cat "$tmp/val")"
else
  fail "gltf-validator not installed in tests/e2e (npm install)"
fi

# --- -j2: the same bytes and the same summary (but timings, jobs and paths)
manifest "$tmp/j2"
run 6 "-j2: exits 6 too" -- "$bin" batch "$tmp/j2/manifest.json" -j 2 --summary "$tmp/j2/summary.json" -q
[ ! -s "$tmp/err" ] && pass "-q: nothing on stderr" || fail "-q: $(cat "$tmp/err")"
same_outputs "-j1 and -j2: byte-identical outputs" "$tmp/j1" "$tmp/j2"
# The deterministic part of a summary: everything but timings, jobs, shard and the run's directory.
strip='const strip = (s, dir) => JSON.stringify(s.characters.map((c) => ({...c, output: c.output.replace(dir, ""),
  total_seconds: 0, stages: c.stages.map((x) => x.name)})));'
check "-j1 and -j2: same statuses, reasons, stats and scores" "$tmp/j2/summary.json" "$strip
const one = JSON.parse(require('fs').readFileSync('$tmp/j1/summary.json', 'utf8'));
assert(s.jobs === 2, 'jobs ' + s.jobs);
assert(strip(s, '$tmp/j2') === strip(one, '$tmp/j1'), 'summaries differ');"

# --- without -j: one job per core the process may use (its affinity mask: taskset, a Slurm
# allocation), not per core of the machine
if command -v taskset >/dev/null 2>&1; then
  manifest "$tmp/aff"
  run 6 "taskset -c 0, no -j: exits 6" -- taskset -c 0 "$bin" batch "$tmp/aff/manifest.json" --summary "$tmp/aff/summary.json" -q
  check "taskset -c 0, no -j: one job (the affinity mask's one core)" "$tmp/aff/summary.json" "assert(s.jobs === 1, 'jobs ' + s.jobs);"
fi

# --- shards 1/2 + 2/2, merged
manifest "$tmp/sh"
run 6 "--shard 1/2 (entries 0, 2: the broken one) exits 6" -- "$bin" batch "$tmp/sh/manifest.json" --shard 1/2 -j 2 --summary "$tmp/sh/s1.json"
run 0 "--shard 2/2 (entries 1, 3) exits 0" -- "$bin" batch "$tmp/sh/manifest.json" --shard 2/2 -j 1 --summary "$tmp/sh/s2.json"
check "shard summaries are disjoint and cover the manifest" "$tmp/sh/s1.json" "
const two = JSON.parse(require('fs').readFileSync('$tmp/sh/s2.json', 'utf8'));
assert(s.shard === '1/2' && two.shard === '2/2', 'shard names');
assert(s.characters.map((c) => c.index).join() === '0,2', 'shard 1: ' + s.characters.map((c) => c.index));
assert(two.characters.map((c) => c.index).join() === '1,3', 'shard 2: ' + two.characters.map((c) => c.index));"
run 6 "--merge-summaries: exits 6 (the broken entry)" -- "$bin" batch --merge-summaries "$tmp/sh/s2.json" "$tmp/sh/s1.json" --summary "$tmp/sh/merged.json"
check "merged summary equals the -j1 summary" "$tmp/sh/merged.json" "$strip
const one = JSON.parse(require('fs').readFileSync('$tmp/j1/summary.json', 'utf8'));
assert(s.shard === 'merged' && s.missing.length === 0 && s.exit_code === 6, 'header ' + s.shard + ' ' + s.missing);
assert(s.totals.ok === 3 && s.totals.failed === 1, 'totals ' + JSON.stringify(s.totals));
assert(strip(s, '$tmp/sh') === strip(one, '$tmp/j1'), 'merged differs from -j1');"
same_outputs "shards 1/2 + 2/2: byte-identical outputs to -j1" "$tmp/j1" "$tmp/sh"
run 6 "merge of one shard: the other's entries are missing, exit 6" -- "$bin" batch --merge-summaries "$tmp/sh/s2.json" --summary "$tmp/sh/partial.json"
check "merge of one shard lists the missing entries" "$tmp/sh/partial.json" "
assert(s.missing.join() === '0,2' && s.totals.missing === 2, 'missing ' + s.missing);"
run 2 "merge: a summary given twice is an input error" -- "$bin" batch --merge-summaries "$tmp/sh/s1.json" "$tmp/sh/s2.json" "$tmp/sh/s1.json" --summary "$tmp/sh/dup.json"
grep -q "s1.json" "$tmp/err" && [ "$(grep -c . "$tmp/err")" = 1 ] && pass "merge: one line naming the file" || fail "merge error: $(cat "$tmp/err")"
run 2 "merge: not a summary" -- "$bin" batch --merge-summaries "$tmp/j1/manifest.json" --summary "$tmp/sh/x.json"

# --- the gate: a manifest without the broken entry, scored from the existing outputs
node -e '
const fs = require("fs");
const m = JSON.parse(fs.readFileSync(process.argv[1], "utf8"));
m.characters = m.characters.filter((c) => c.name !== "broken");
fs.writeFileSync(process.argv[2], JSON.stringify(m));' "$tmp/j1/manifest.json" "$tmp/j1/good.json"
run 5 "--max-mean 0.01: the gate exits 5" -- "$bin" batch "$tmp/j1/good.json" --skip-existing --max-mean 0.01 --summary "$tmp/j1/gate.json"
check "gate: every scored character exceeds, the summary says so" "$tmp/j1/gate.json" "
assert(s.max_mean === 0.01 && s.exit_code === 5, 'header ' + s.max_mean + ' ' + s.exit_code);
assert(s.totals.gate_exceeded === 2 && s.totals.skipped === 3, 'totals ' + JSON.stringify(s.totals));
for (const n of ['neutral', 'caricature'])
  assert(by(n).gate_exceeded && by(n).reason.includes('exceeds --max-mean'), n + ': ' + by(n).reason);
assert(!by('copy').gate_exceeded, 'copy has no gold');"
run 0 "--max-mean 50: under the gate, exit 0" -- "$bin" batch "$tmp/j1/good.json" --skip-existing --max-mean 50
run 5 "--merge-summaries keeps the shards' gate: exit 5" -- "$bin" batch --merge-summaries "$tmp/j1/gate.json" --summary "$tmp/j1/gate_merged.json"
run 0 "--merge-summaries --max-mean 50: judged by the merge's gate, exit 0" -- "$bin" batch --merge-summaries "$tmp/j1/gate.json" --max-mean 50 --summary "$tmp/j1/regated.json"
check "--merge-summaries --max-mean: the new gate in the summary, the old one's words gone" "$tmp/j1/regated.json" "
assert(s.max_mean === 50 && s.exit_code === 0 && s.totals.gate_exceeded === 0, JSON.stringify(s.totals));
assert(s.characters.every((c) => !c.gate_exceeded && !c.reason.includes('max-mean')), 'reasons');
assert(by('neutral').reason === 'output newer than its inputs', by('neutral').reason);"
run 5 "--max-mm 0.001: the deformation gate exits 5" -- "$bin" batch "$tmp/j1/good.json" --skip-existing --max-mm 0.001 --summary "$tmp/j1/gate_mm.json"
check "mm gate: the caricature exceeds, the summary has the deformation" "$tmp/j1/gate_mm.json" "
assert(s.max_mm === 0.001 && s.max_mean === null && s.exit_code === 5, 'header ' + s.max_mm + ' ' + s.exit_code);
const d = by('caricature').score.deformation;
assert(d.mean_mm > 0.001 && d.p95_mm >= d.mean_mm && d.max_mm >= d.p95_mm && d.mean_pct > 0, JSON.stringify(d));
assert(by('caricature').gate_exceeded && by('caricature').reason.includes('exceeds --max-mm'), by('caricature').reason);"
run 0 "--max-mm 1000: under the gate, exit 0" -- "$bin" batch "$tmp/j1/good.json" --skip-existing --max-mm 1000
run 6 "a failure outranks the gate: exit 6" -- "$bin" batch "$tmp/j1/manifest.json" --skip-existing --max-mean 0.01

# --- --skip-existing: only what changed runs again; skipped outputs are untouched
for f in $outputs; do cp -p "$tmp/j1/out/$f" "$tmp/before_$f"; done
sleep 1
touch "$tmp/inputs/markers.json"  # the copy's input changed
run 6 "--skip-existing: exits 6 (broken still fails)" -- "$bin" batch "$tmp/j1/manifest.json" --skip-existing -j 2 --summary "$tmp/j1/skip.json"
check "--skip-existing: up-to-date skipped, changed re-run, broken failed" "$tmp/j1/skip.json" "
assert(by('neutral').status === 'skipped' && by('caricature').status === 'skipped', 'skipped');
assert(by('neutral').score && by('neutral').score.case_mean >= 0, 'a skipped character is still scored');
assert(by('copy').status === 'ok', 'copy re-ran: ' + by('copy').status);
assert(by('broken').status === 'failed', 'broken');"
[ "$tmp/j1/out/neutral.glb" -ot "$tmp/inputs/markers.json" ] && [ ! "$tmp/j1/out/copy.gltf" -ot "$tmp/inputs/markers.json" ] &&
  cmp -s "$tmp/j1/out/copy.bin" "$tmp/before_copy.bin" &&
  pass "--skip-existing: skipped outputs untouched, the re-run one rewritten with the same bytes" ||
  fail "--skip-existing: output times or bytes"
rm "$tmp/j1/out/copy.bin"
run 6 "--skip-existing: a .gltf whose .bin is gone runs again" -- "$bin" batch "$tmp/j1/manifest.json" --skip-existing --summary "$tmp/j1/skip2.json"
check "--skip-existing: .gltf without .bin re-ran" "$tmp/j1/skip2.json" "assert(by('copy').status === 'ok', by('copy').status);"

# --- CSV: the same manifest as CSV (columns in another order, empty optional cells)
{
  echo "name,output,face,markers,gold,maskle"
  echo "neutral,out/neutral.glb,$ex/mh_neutral/face.glb,$ex/mh_neutral/markers.json,$ex/mh_neutral/gold.glb,"
  echo "\"copy\",out/copy.gltf,$tmp/inputs/face.glb,$tmp/inputs/markers.json,,"
} >"$tmp/j1/manifest.csv"
run 0 "CSV manifest" -- "$bin" batch "$tmp/j1/manifest.csv" --skip-existing --summary "$tmp/j1/csv.json"
check "CSV manifest: entries, paths relative to it, skipped" "$tmp/j1/csv.json" "
assert(s.characters.length === 2 && by('copy').status === 'skipped' && by('neutral').status === 'skipped', JSON.stringify(s.totals));
assert(by('copy').output === '$tmp/j1/out/copy.gltf', by('copy').output);"

# --- SIGINT: running characters finish, the rest are recorded as not run, the summary is written
manifest "$tmp/int"
"$bin" batch "$tmp/int/manifest.json" -j 1 --summary "$tmp/int/summary.json" >"$tmp/int/table" 2>"$tmp/int/err" &
pid=$!
for _ in $(seq 600); do grep -q '\[1/4\]' "$tmp/int/err" && break; sleep 0.1; done  # neutral done, caricature running
kill -INT "$pid"
wait "$pid"
rc=$?
[ "$rc" = 6 ] && pass "SIGINT: exit 6" || fail "SIGINT: exit $rc: $(cat "$tmp/int/err")"
check "SIGINT: the running character finished, the others not run" "$tmp/int/summary.json" "
assert(by('neutral').status === 'ok' && by('caricature').status === 'ok', 'finished: ' + by('caricature').status);
assert(by('copy').status === 'failed' && by('copy').reason === 'not run: the batch was interrupted', 'copy: ' + by('copy').reason);"
[ ! -e "$tmp/int/out/copy.gltf" ] && ! ls -a "$tmp/int/out" | grep -q '\.tmp-' && cmp -s "$tmp/int/out/caricature.glb" "$tmp/j1/out/caricature.glb" &&
  pass "SIGINT: no half files, the finished output complete" || fail "SIGINT: outputs: $(ls -a "$tmp/int/out")"

# --- SIGKILL mid-way (a lost node, the OOM killer, scancel's last word): the finished outputs are
# complete, the one in flight is absent, no summary is half-written; --skip-existing does the rest.
# A killed write can leave only a hidden `.NAME.tmp-XXXXXX` beside its output, which later runs
# ignore: one is planted to check that.
manifest "$tmp/kill"
"$bin" batch "$tmp/kill/manifest.json" --shard 1/1 -j 1 --summary "$tmp/kill/summary.json" >/dev/null 2>"$tmp/kill/err" &
pid=$!
for _ in $(seq 1200); do [ -e "$tmp/kill/out/neutral.glb" ] && break; sleep 0.05; done  # caricature starts
kill -KILL "$pid"
wait "$pid" 2>/dev/null
left=$(ls -A "$tmp/kill/out" | tr '\n' ' ')
[ ! -e "$tmp/kill/out/caricature.glb" ] && [ ! -e "$tmp/kill/out/copy.gltf" ] && [ ! -e "$tmp/kill/out/copy.bin" ] &&
  [ ! -e "$tmp/kill/summary.json" ] && pass "SIGKILL: no output of an unfinished character, no summary: $left" ||
  fail "SIGKILL: unfinished outputs or a summary exist: $left $(ls "$tmp/kill")"
bad=""
for f in $(ls -A "$tmp/kill/out"); do
  [ "$f" = neutral.glb ] || [[ "$f" == .*.tmp-* ]] || bad="$bad $f"
done
[ -z "$bad" ] && cmp -s "$tmp/kill/out/neutral.glb" "$tmp/j1/out/neutral.glb" &&
  pass "SIGKILL: the finished output is complete (the -j1 bytes), anything else is a hidden temporary" ||
  fail "SIGKILL: outputs:$bad"
if [ -d "$here/node_modules/gltf-validator" ]; then
  validate "$tmp/kill/out/neutral.glb" >"$tmp/val" 2>&1 && pass "SIGKILL: the finished output validates" ||
    fail "SIGKILL: validator: $(cat "$tmp/val")"
else
  fail "gltf-validator not installed in tests/e2e (npm install)"
fi
cp -p "$tmp/kill/out/neutral.glb" "$tmp/kill/neutral_before.glb"
tmps=$(ls -A "$tmp/kill/out" | grep -c '\.tmp-')
head -c 1000 "$tmp/j1/out/caricature.glb" >"$tmp/kill/out/.caricature.glb.tmp-Xk1LLd"  # as a killed write leaves it
run 6 "SIGKILL, then --skip-existing: exits 6 (broken still fails)" -- "$bin" batch "$tmp/kill/manifest.json" --skip-existing --shard 1/1 -j 2 --summary "$tmp/kill/summary.json"
check "SIGKILL, then --skip-existing: the finished one skipped, the rest run" "$tmp/kill/summary.json" "
assert(by('neutral').status === 'skipped', 'neutral: ' + by('neutral').status);
assert(by('caricature').status === 'ok' && by('copy').status === 'ok', 'caricature ' + by('caricature').status + ', copy ' + by('copy').status);"
same_outputs "SIGKILL, then --skip-existing: the set is complete and equal to a clean run" "$tmp/j1" "$tmp/kill"
cmp -s "$tmp/kill/out/neutral.glb" "$tmp/kill/neutral_before.glb" && [ ! "$tmp/kill/out/neutral.glb" -nt "$tmp/kill/neutral_before.glb" ] &&
  pass "SIGKILL, then --skip-existing: the finished output untouched" || fail "SIGKILL: neutral.glb rewritten"
[ -e "$tmp/kill/out/.caricature.glb.tmp-Xk1LLd" ] && [ "$(ls -A "$tmp/kill/out" | grep -c '\.tmp-')" = $((tmps + 1)) ] &&
  pass "SIGKILL, then --skip-existing: a stale temporary is ignored (left as it was), no new ones" ||
  fail "SIGKILL: temporaries: $(ls -A "$tmp/kill/out")"

# --- the manifest's folder: relative paths are relative to it, whatever the working directory; a
# CSV without a name column names each character after its output's file stem
mkdir -p "$tmp/rel/chars/faces" "$tmp/rel/chars/gold" "$tmp/rel/elsewhere"
cp "$ex/mh_neutral/face.glb" "$tmp/rel/chars/faces/neutral.glb"
cp "$ex/mh_neutral/markers.json" "$tmp/rel/chars/faces/neutral.markers.json"
cp "$ex/mh_neutral/gold.glb" "$ex/mh_neutral/gold_weights.f32" "$tmp/rel/chars/gold/"
printf 'face,markers,output,gold\nfaces/neutral.glb,faces/neutral.markers.json,out/neutral_rigged.glb,gold/gold.glb\n' >"$tmp/rel/chars/manifest.csv"
abs_bin=$(cd "$(dirname "$bin")" && pwd)/$(basename "$bin")
run 0 "relative paths, run from another folder: exit 0" -- bash -c "cd '$tmp/rel/elsewhere' && exec '$abs_bin' batch ../chars/manifest.csv --summary s.json"
check "relative paths: resolved against the manifest's folder; the name is the output's stem" "$tmp/rel/elsewhere/s.json" "
const c = s.characters[0];
assert(c.name === 'neutral_rigged', 'name ' + c.name);
assert(c.face === '../chars/faces/neutral.glb' && c.gold === '../chars/gold/gold.glb', c.face + ' ' + c.gold);
assert(c.status === 'ok' && c.score && c.score.scored_vertices > 0, c.status + ' ' + c.reason);"
cmp -s "$tmp/rel/chars/out/neutral_rigged.glb" "$tmp/j1/out/neutral.glb" && [ ! -e "$tmp/rel/elsewhere/out" ] &&
  pass "relative paths: the output in the manifest's folder, the same bytes" || fail "relative paths: $(ls -R "$tmp/rel")"

# --- usage and manifest errors: documented codes, one line naming the file and the field
one_line() { [ "$(grep -c . "$tmp/err")" = 1 ] && grep -q -- "$2" "$tmp/err" && pass "$1: one line with '$2'" || fail "$1: $(cat "$tmp/err")"; }
run 1 "usage: --shard 3/2" -- "$bin" batch "$tmp/j1/manifest.json" --shard 3/2
one_line "usage: --shard 3/2" "--shard"
run 1 "usage: --shard x" -- "$bin" batch "$tmp/j1/manifest.json" --shard x
run 1 "usage: no manifest" -- "$bin" batch
run 1 "usage: unknown option" -- "$bin" batch "$tmp/j1/manifest.json" --bogus
run 1 "usage: --merge-summaries without --summary" -- "$bin" batch --merge-summaries "$tmp/sh/s1.json"
run 1 "usage: --merge-summaries with --shard" -- "$bin" batch --merge-summaries "$tmp/sh/s1.json" --summary "$tmp/x.json" --shard 1/2
run 1 "usage: the summary would overwrite an input" -- "$bin" batch "$tmp/j1/manifest.json" --summary "$tmp/inputs/markers.json"
run 2 "a missing manifest" -- "$bin" batch "$tmp/nope.json"
one_line "a missing manifest" "nope.json"
printf '{"characters": [{"name": "a", "face": "f.glb", "markers": "m.json"}]}' >"$tmp/nooutput.json"
run 2 "a manifest entry without output" -- "$bin" batch "$tmp/nooutput.json"
one_line "a manifest entry without output" "characters\[0\].output"
printf 'name,face,markers,output\na,f.glb,m.json,o.glb\nb,f.glb,m.json,o.glb\n' >"$tmp/dup.csv"
run 2 "a CSV manifest with a duplicate output" -- "$bin" batch "$tmp/dup.csv"
one_line "a CSV manifest with a duplicate output" "line 3: output"
printf 'face,output\nfaces/neutral.glb,a/x.glb\nfaces/neutral.glb,b/x.gltf\n' >"$tmp/rel/chars/dup.csv"
run 2 "a CSV without names whose outputs share a stem" -- "$bin" batch "$tmp/rel/chars/dup.csv"
one_line "a CSV without names whose outputs share a stem" "line 3: name"
run 4 "an unwritable summary" -- "$bin" batch "$tmp/j1/good.json" --skip-existing --summary "$tmp/no/such/dir/s.json"

# --- the fit settings a Maskle carries (extras.maskle.fit.smooth) are used by batch as by fit
"$bin" bake --gold "$ex/mh_neutral/gold.glb" -m "$ex/mh_neutral/markers.json" --fit-smooth 3 -o "$tmp/smooth3.glb" 2>"$tmp/err" ||
  fail "bake --fit-smooth 3: $(cat "$tmp/err")"
"$bin" bake --gold "$ex/mh_neutral/gold.glb" -m "$ex/mh_neutral/markers.json" -o "$tmp/plain.glb" 2>"$tmp/err" ||
  fail "bake: $(cat "$tmp/err")"
mkdir -p "$tmp/carried"
printf '{"characters": [{"name": "car", "face": "%s", "markers": "%s", "maskle": "%s", "output": "car.glb"}]}' \
  "$ex/mh_caricature/face.glb" "$ex/mh_caricature/markers.json" "$tmp/smooth3.glb" >"$tmp/carried/manifest.json"
run 0 "batch with a Maskle carrying smoothing 3" -- "$bin" batch "$tmp/carried/manifest.json" -q
"$bin" fit -i "$ex/mh_caricature/face.glb" -m "$ex/mh_caricature/markers.json" --maskle "$tmp/plain.glb" --smooth 3 \
  -o "$tmp/carried/flag.glb" -q 2>"$tmp/err" || fail "fit --smooth 3: $(cat "$tmp/err")"
cmp -s "$tmp/carried/car.glb" "$tmp/carried/flag.glb" && pass "batch uses the carried smoothing: the bytes of fit --smooth 3" ||
  fail "batch output differs from fit --smooth 3 with the same weights"

echo "batch e2e: $fails failure(s)"
[ "$fails" = 0 ]
