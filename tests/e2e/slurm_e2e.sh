#!/usr/bin/env bash
# End-to-end test of the Slurm path of docs/batch.md on a real single-node Slurm: munged, slurmctld
# and slurmd started from a temporary folder (key, socket, slurm.conf, state, spool, logs and pid
# files all in it; nothing under /etc or /var), then the ready scripts docs/slurm/maskle-array.sbatch
# and docs/slurm/maskle-merge.sbatch submitted as a TD would:
#   A. a job array over the examples, a few benchmark cases and one broken entry, and the merge as a
#      dependent job: every good character rigged, byte-identical to a local `maskle batch -j 2` of
#      the same manifest, the broken one failed with its reason, the merge job exiting with the
#      batch's status;
#   B. a job array whose first task is cancelled (scancel) after its first output: finished outputs
#      complete and valid, none half-written; resubmitting that index with --skip-existing does only
#      the rest, and merges judged by two gates exit 5 and 0.
# The daemons are stopped by the PIDs recorded when they were started, and the folder removed, on
# any exit. A daemon that does not start is a failure, with its log. Needs root (SlurmUser and
# SlurmdUser are the running user) and Debian's slurm-wlm and munge (tools/install-deps.sh).
# Usage: slurm_e2e.sh MASKLE_BINARY PROJECT_ROOT
set -uo pipefail
source "$(dirname "$0")/lib.sh"
ex=$root/examples
t_start=$SECONDS

# ---- the cluster ---------------------------------------------------------------------------------

daemons=()  # "name:pid", in start order
jobs_submitted=()
stop_all() {
  if [ ${#jobs_submitted[@]} -gt 0 ] && [ -n "$(squeue -h -j "$(IFS=,; echo "${jobs_submitted[*]}")" 2>/dev/null)" ]; then
    scancel "${jobs_submitted[@]}" 2>/dev/null
    for _ in $(seq 60); do [ -z "$(squeue -h 2>/dev/null)" ] && break; sleep 0.5; done
  fi
  local k name pid
  for ((k = ${#daemons[@]} - 1; k >= 0; k--)); do
    name=${daemons[k]%%:*}
    pid=${daemons[k]#*:}
    kill -TERM "$pid" 2>/dev/null || continue
    for _ in $(seq 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    if kill -0 "$pid" 2>/dev/null; then
      echo "slurm e2e: $name (pid $pid) ignored SIGTERM: SIGKILL"
      kill -KILL "$pid" 2>/dev/null
    fi
    wait "$pid" 2>/dev/null
  done
  rm -rf "$tmp"
}
trap stop_all EXIT

missing=""
for c in munge munged slurmctld slurmd sbatch squeue scontrol scancel sinfo; do
  command -v "$c" >/dev/null 2>&1 || missing="$missing $c"
done
if [ -n "$missing" ]; then
  fail "Slurm and munge are installed (missing:$missing; tools/install-deps.sh installs slurm-wlm and munge)"
  exit 1
fi
if [ "$(id -u)" != 0 ]; then
  fail "the single-node Slurm runs as root (slurmd starts jobs as their user)"
  exit 1
fi

# munged checks that every folder above its socket is searchable by all.
chmod 755 "$tmp"
touch "$tmp/started"  # the system's Slurm and munge folders must not change after this
s=$tmp/slurm
mkdir -p "$s/state" "$s/spool" "$s/log"
chmod 755 "$s"

# Two free TCP ports (a connection that fails means nobody listens there).
free_port() {
  local p
  for p in $(shuf -i 20000-60000 -n 200); do
    [ "$p" = "${1:-}" ] && continue
    (exec 3<>"/dev/tcp/127.0.0.1/$p") 2>/dev/null || { echo "$p"; return; }
  done
}
ctld_port=$(free_port)
slurmd_port=$(free_port "$ctld_port")
node=$(hostname -s)
hardware=$(slurmd -C | grep '^NodeName=')  # NodeName=<host> CPUs=... RealMemory=...
cores=$(nproc)

# daemon_failed NAME LOG...: the daemon did not start: fail with its log.
daemon_failed() {
  local name=$1 f
  shift
  fail "$name started"
  for f in "$@"; do
    [ -e "$f" ] || continue
    echo "---- $f"
    tail -n 60 "$f"
  done
  exit 1
}

head -c 1024 /dev/urandom >"$s/munge.key"
chmod 0400 "$s/munge.key"
munged -F --key-file="$s/munge.key" --socket="$s/munge.socket" --pid-file="$s/munged.pid" \
  --log-file="$s/log/munged.log" --seed-file="$s/munged.seed" >"$s/log/munged.out" 2>&1 &
daemons+=("munged:$!")
for _ in $(seq 100); do [ -S "$s/munge.socket" ] && break; sleep 0.1; done
munge -S "$s/munge.socket" -n 2>/dev/null | unmunge -S "$s/munge.socket" >/dev/null 2>&1 ||
  daemon_failed munged "$s/log/munged.out" "$s/log/munged.log"
pass "munged: credentials encode and decode on its own socket"

cat >"$s/slurm.conf" <<EOF
ClusterName=maskle-e2e
SlurmctldHost=$node(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=$(id -un)
SlurmdUser=$(id -un)
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$s/munge.socket
StateSaveLocation=$s/state
SlurmdSpoolDir=$s/spool
SlurmctldPidFile=$s/slurmctld.pid
SlurmdPidFile=$s/slurmd.pid
SlurmctldLogFile=$s/log/slurmctld.log
SlurmdLogFile=$s/log/slurmd.log
MailProg=/bin/true
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
ReturnToService=2
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
MpiDefault=none
JobCompType=jobcomp/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
$hardware NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=maskle Nodes=$node Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF=$s/slurm.conf

slurmctld -D >"$s/log/slurmctld.out" 2>&1 &
ctld_pid=$!
daemons+=("slurmctld:$ctld_pid")
up=""
for _ in $(seq 150); do
  kill -0 "$ctld_pid" 2>/dev/null || break
  scontrol ping 2>/dev/null | grep -q 'is UP' && { up=1; break; }
  sleep 0.2
done
[ -n "$up" ] || daemon_failed slurmctld "$s/log/slurmctld.out" "$s/log/slurmctld.log"
pass "slurmctld: up on port $ctld_port"

slurmd -D -N "$node" >"$s/log/slurmd.out" 2>&1 &
slurmd_pid=$!
daemons+=("slurmd:$slurmd_pid")
up=""
for _ in $(seq 150); do
  kill -0 "$slurmd_pid" 2>/dev/null || break
  [ "$(sinfo -h -n "$node" -o %T 2>/dev/null)" = idle ] && { up=1; break; }
  sleep 0.2
done
[ -n "$up" ] || daemon_failed slurmd "$s/log/slurmd.out" "$s/log/slurmd.log" "$s/log/slurmctld.log"
pass "slurmd: node $node idle with $cores CPUs ($(( SECONDS - t_start )) s)"

# ---- helpers -------------------------------------------------------------------------------------

MASKLE=$(cd "$(dirname "$bin")" && pwd)/$(basename "$bin")  # the jobs start in other folders
export MASKLE
array_script=$root/docs/slurm/maskle-array.sbatch
merge_script=$root/docs/slurm/maskle-merge.sbatch

# submit DIR LOG SBATCH_ARGS...: submits from DIR, the job's log DIR/logs/LOG (sbatch's % patterns);
# prints the job id.
submit() {
  local dir=$1 log=$2
  shift 2
  mkdir -p "$dir/logs"
  sbatch --parsable --chdir="$dir" --output="$dir/logs/$log" "$@" | cut -d';' -f1
}
# wait_jobs ID...: until none is queued or running (at most 4 minutes).
wait_jobs() {
  local ids
  ids=$(IFS=,; echo "$*")
  for _ in $(seq 1200); do
    [ -z "$(squeue -h -j "$ids" 2>/dev/null)" ] && return 0
    sleep 0.2
  done
  fail "jobs $ids finished within 4 minutes: $(squeue)"
  return 1
}
# job_field ID FIELD: FIELD of job ID (one array task: ARRAYID_TASK) from scontrol.
job_field() { scontrol -o show job "$1" | head -1 | tr ' ' '\n' | sed -n "s/^$2=//p"; }
# shard_states ARRAY_ID: one line per task: task, state, exit code.
shard_states() {
  scontrol -o show job "$1" | tr ' ' '\n' | awk -F= '
    $1 == "ArrayTaskId" { t = $2 } $1 == "JobState" { st = $2 }
    $1 == "ExitCode" { printf "  shard %s: %s, exit %s\n", t, st, $2 }' | sort -n -k2
}
logs_shown=" "
print_logs() {  # print_logs DIR: the job logs of DIR, once
  local f
  for f in "$1"/logs/*.log; do
    [ -e "$f" ] || continue
    case "$logs_shown" in *" $f "*) continue ;; esac
    logs_shown="$logs_shown$f "
    echo "---- $f"
    tail -n 30 "$f"
  done
}
# check NAME FILE 'js using s (the parsed JSON)': a JavaScript assertion over a JSON file.
check() {
  local name=$1 file=$2 body=$3
  if node -e "
const fs = require('fs');
const s = JSON.parse(fs.readFileSync(process.argv[1], 'utf8'));
const assert = (c, m) => { if (!c) throw new Error(m); };
const by = (n) => s.characters.find((c) => c.name === n);
$body" "$file" >"$tmp/js" 2>&1; then pass "$name"; else fail "$name: $(grep -m1 '^[A-Za-z]*Error' "$tmp/js" || head -3 "$tmp/js")"; fi
}
counts() {
  [ -f "$1" ] || { echo "  ${1#$tmp/}: absent"; return; }
  node -e "const s = JSON.parse(require('fs').readFileSync(process.argv[1], 'utf8'));
console.log('  ' + process.argv[1].replace(/.*\/(farm[^/]*\/)/, '\$1') + ': ' + JSON.stringify(s.totals) + ', exit_code ' + s.exit_code);" "$1"
}

# ---- the manifest --------------------------------------------------------------------------------

# CSV without a name column (the output's stem names each entry); inputs absolute except the broken
# entry's face, which is relative to the manifest's folder and does not exist. neutral_b writes
# .gltf + .bin.
rows=("$ex/mh_neutral/face.glb,$ex/mh_neutral/markers.json,out/neutral.glb,$ex/mh_neutral/gold.glb"
      "$ex/mh_caricature/face.glb,$ex/mh_caricature/markers.json,out/caricature.glb,$ex/mh_caricature/gold.glb"
      "$ex/mh_neutral/face.glb,$ex/mh_neutral/markers.json,out/neutral_b.gltf,$ex/mh_neutral/gold.glb")
good="neutral caricature neutral_b"
outputs="neutral.glb caricature.glb neutral_b.gltf neutral_b.bin"
if [ -d "$bench/cases" ]; then
  for c in bento_ruth2 mh_remeshed; do
    d=$bench/cases/$c
    rows+=("$d/face.glb,$d/markers.json,out/$c.glb,$d/gold.glb")
    good="$good $c"
    outputs="$outputs $c.glb"
  done
else
  echo "slurm e2e: no benchmark cases at $bench/cases: the examples only"
fi
manifest() {  # manifest DIR [broken]: DIR/manifest.csv, with the broken entry fourth when asked
  mkdir -p "$1"
  {
    echo "face,markers,output,gold"
    local k
    for k in "${!rows[@]}"; do
      [ "$k" = 3 ] && [ -n "${2:-}" ] && echo "missing/face.glb,$ex/mh_neutral/markers.json,out/broken.glb,"
      echo "${rows[k]}"
    done
    [ ${#rows[@]} -le 3 ] && [ -n "${2:-}" ] && echo "missing/face.glb,$ex/mh_neutral/markers.json,out/broken.glb,"
  } >"$1/manifest.csv"
}
same_outputs() {  # same_outputs NAME DIR_A DIR_B
  local f bad=""
  for f in $outputs; do cmp -s "$2/out/$f" "$3/out/$f" || bad="$bad $f"; done
  [ -z "$bad" ] && pass "$1" || fail "$1: differ:$bad"
}
n_good=$(echo $good | wc -w)
gate=50  # --max-mean far above every case's facial mean: only failures decide phase A's status

# ---- A: the array and its merge, against a local run ---------------------------------------------

farm=$tmp/farm
manifest "$farm" broken
t_a=$SECONDS
array_a=$(submit "$farm" "%x-%A_%a.log" --array=1-3 --cpus-per-task=1 "$array_script" manifest.csv summaries)
merge_a=$(submit "$farm" "%x-%j.log" --dependency=afterany:"$array_a" "$merge_script" summaries --max-mean "$gate")
jobs_submitted+=("$array_a" "$merge_a")
echo "slurm e2e: A: array job $array_a (3 shards, 1 CPU each), merge job $merge_a (afterany:$array_a)"
wait_jobs "$array_a" "$merge_a" || { print_logs "$farm"; exit 1; }
echo "slurm e2e: A: done in $(( SECONDS - t_a )) s"
shard_states "$array_a"
merge_exit=$(job_field "$merge_a" ExitCode)
echo "  merge: $(job_field "$merge_a" JobState), exit $merge_exit"
[ -f "$farm/summaries/summary.json" ] && counts "$farm/summaries/summary.json"

bad=""
for i in 1 2 3; do
  want=$(node -p "JSON.parse(require('fs').readFileSync('$farm/summaries/summary-$i.json', 'utf8')).exit_code" 2>/dev/null)
  got=$(job_field "${array_a}_$i" ExitCode)
  [ "$got" = "${want:-none}:0" ] || bad="$bad shard $i: job exit $got, summary ${want:-absent};"
done
[ -z "$bad" ] && pass "A: each shard's job exits with its summary's exit code" || { fail "A: shards:$bad"; print_logs "$farm"; }
[ "$merge_exit" = "6:0" ] && pass "A: the merge job exits 6 (the broken entry failed)" ||
  { fail "A: merge job exit $merge_exit, expected 6:0"; print_logs "$farm"; }
grep -q "broken *failed" "$farm"/logs/maskle-merge-*.log && grep -q "$n_good ok, 1 failed, 0 skipped" "$farm"/logs/maskle-merge-*.log &&
  pass "A: the merge job's log has the table" || fail "A: merge log: $(cat "$farm"/logs/maskle-merge-*.log)"
check "A: merged summary: every good character ok, the broken one failed with its reason" "$farm/summaries/summary.json" "
assert(s.shard === 'merged' && s.missing.length === 0, 'missing ' + s.missing);
assert(s.exit_code === 6 && s.max_mean === $gate, 'exit_code ' + s.exit_code + ', max_mean ' + s.max_mean);
for (const n of '$good'.split(' '))
  assert(by(n) && by(n).status === 'ok' && by(n).score && by(n).vertices > 0, n + ': ' + JSON.stringify(by(n)));
const b = by('broken');
assert(b.status === 'failed' && b.exit_code === 2, 'broken: ' + JSON.stringify(b));
assert(b.face === 'missing/face.glb' && b.reason === 'missing/face.glb: cannot open: No such file or directory', 'reason: ' + b.reason);
assert(s.totals.ok === $n_good && s.totals.failed === 1, JSON.stringify(s.totals));"

# The same manifest run on this machine, from its folder as the jobs were.
local_=$tmp/local
manifest "$local_" broken
(cd "$local_" && exec "$MASKLE" batch manifest.csv -j 2 -q --max-mean "$gate" --summary summary.json) >"$tmp/out" 2>"$tmp/err"
local_rc=$?
[ "$local_rc:0" = "$merge_exit" ] && pass "A: the merge job's exit is the local batch's ($local_rc)" ||
  fail "A: local batch exit $local_rc, merge job $merge_exit: $(cat "$tmp/err")"
same_outputs "A: the array's outputs are byte-identical to a local maskle batch -j 2" "$farm" "$local_"
check "A: the merged summary equals the local one (but times, jobs and shard)" "$farm/summaries/summary.json" "
const strip = (x) => JSON.stringify(x.characters.map((c) => ({...c, total_seconds: 0,
  stages: c.stages.map((st) => st.name)})));
const l = JSON.parse(fs.readFileSync('$local_/summary.json', 'utf8'));
assert(strip(s) === strip(l), 'summaries differ');
assert(s.exit_code === l.exit_code && JSON.stringify(s.totals) === JSON.stringify(l.totals), 'exit codes or totals differ');"
if [ -d "$here/node_modules/gltf-validator" ]; then
  files=""
  for f in $outputs; do [ "${f%.bin}" = "$f" ] && files="$files $farm/out/$f"; done
  validate $files >"$tmp/val" 2>&1 && pass "A: validator: 0 errors 0 warnings on every output" || fail "A: validator: $(cat "$tmp/val")"
else
  fail "gltf-validator not installed in tests/e2e (npm install)"
fi
[ ! -e "$farm/out/broken.glb" ] && pass "A: no output for the broken entry" || fail "A: broken.glb exists"

# ---- B: a cancelled shard loses nothing; resubmitting its index does the rest --------------------

farm2=$tmp/farm2
manifest "$farm2"
t_b=$SECONDS
array_b=$(submit "$farm2" "%x-%A_%a.log" --array=1-2 --cpus-per-task=1 "$array_script" manifest.csv summaries)
jobs_submitted+=("$array_b")
echo "slurm e2e: B: array job $array_b (2 shards); scancel ${array_b}_1 once out/neutral.glb exists"
for _ in $(seq 1200); do
  [ -e "$farm2/out/neutral.glb" ] && break
  [ -z "$(squeue -h -j "${array_b}_1" 2>/dev/null)" ] && break  # shard 1 ended without it
  sleep 0.1
done
scancel "${array_b}_1"
[ -e "$farm2/out/neutral.glb" ] && pass "B: shard 1 wrote its first output, then was cancelled" ||
  { fail "B: shard 1 wrote no first output to cancel after"; print_logs "$farm2"; }
wait_jobs "$array_b" || { print_logs "$farm2"; exit 1; }
shard_states "$array_b"
state=$(job_field "${array_b}_1" JobState)
[ "$state" = CANCELLED ] && pass "B: shard 1 cancelled" || fail "B: shard 1 is $state"
bad=""
for f in $(ls -A "$farm2/out" 2>/dev/null); do
  case " $outputs " in
    *" $f "*) cmp -s "$farm2/out/$f" "$local_/out/$f" || bad="$bad $f" ;;
    *) [[ "$f" == .*.tmp-* ]] || bad="$bad $f(unknown)" ;;
  esac
done
[ -z "$bad" ] && pass "B: after scancel every output present is complete (identical to the local run): $(ls -A "$farm2/out" 2>/dev/null | tr '\n' ' ')" ||
  fail "B: after scancel:$bad"
tmps=$(ls -A "$farm2/out" 2>/dev/null | grep -c '\.tmp-')
echo "  temporary files left by the cancelled shard: $tmps"
# Shard 1 of 2 has entries 0, 2, 4, ...: with three or more, one is not started when the first ends.
done_before=$(ls "$farm2/out" 2>/dev/null | wc -l)
if [ "$n_good" -ge 5 ]; then
  [ "$done_before" -lt "$(echo $outputs | wc -w)" ] && pass "B: the cancelled shard left work undone ($done_before of $(echo $outputs | wc -w) files)" ||
    fail "B: scancel came too late: every output is there"
fi
if [ -f "$farm2/summaries/summary-1.json" ]; then
  counts "$farm2/summaries/summary-1.json"
  check "B: the cancelled shard's summary: finished ok, the rest not run" "$farm2/summaries/summary-1.json" "
for (const c of s.characters)
  assert(c.status === 'ok' || c.reason === 'not run: the batch was interrupted', c.name + ': ' + c.status + ' ' + c.reason);"
else
  echo "  the cancelled shard wrote no summary (killed before it could)"
fi
cp -p "$farm2/out/neutral.glb" "$tmp/neutral_before.glb" 2>/dev/null

# Resubmit index 1 of 2, then merge under two gates.
array_r=$(submit "$farm2" "%x-%A_%a.log" --array=1 --cpus-per-task=1 "$array_script" manifest.csv summaries 2)
merge_5=$(submit "$farm2" "%x-%j.log" --dependency=afterany:"$array_r" "$merge_script" summaries --max-mean 0.01)
merge_0=$(submit "$farm2" "%x-%j.log" --dependency=afterany:"$merge_5" "$merge_script" summaries --max-mean "$gate")
jobs_submitted+=("$array_r" "$merge_5" "$merge_0")
echo "slurm e2e: B: resubmitted index 1 as job $array_r, merges $merge_5 (--max-mean 0.01) and $merge_0 (--max-mean $gate)"
wait_jobs "$array_r" "$merge_5" "$merge_0" || { print_logs "$farm2"; exit 1; }
echo "slurm e2e: B: done in $(( SECONDS - t_b )) s"
shard_states "$array_r"
echo "  merge --max-mean 0.01: $(job_field "$merge_5" JobState), exit $(job_field "$merge_5" ExitCode)"
echo "  merge --max-mean $gate: $(job_field "$merge_0" JobState), exit $(job_field "$merge_0" ExitCode)"
counts "$farm2/summaries/summary.json"
[ "$(job_field "${array_r}_1" ExitCode)" = "0:0" ] && pass "B: the resubmitted shard exits 0" || fail "B: resubmitted shard: $(job_field "${array_r}_1" ExitCode)"
same_outputs "B: after the resubmission every output is there, byte-identical to the local run" "$farm2" "$local_"
ls -A "$farm2/out" 2>/dev/null | grep -q '\.tmp-' && fail "B: temporary files left: $(ls -A "$farm2/out")" || pass "B: no temporary files left"
cmp -s "$farm2/out/neutral.glb" "$tmp/neutral_before.glb" && [ ! "$farm2/out/neutral.glb" -nt "$tmp/neutral_before.glb" ] &&
  [ ! "$farm2/out/neutral.glb" -ot "$tmp/neutral_before.glb" ] && pass "B: the finished output was not rewritten" ||
  fail "B: neutral.glb was rewritten"
check "B: the resubmitted shard skipped what was done" "$farm2/summaries/summary-1.json" "
assert(by('neutral').status === 'skipped', 'neutral: ' + by('neutral').status);
assert(s.characters.every((c) => c.status !== 'failed'), JSON.stringify(s.totals));"
[ "$(job_field "$merge_5" ExitCode)" = "5:0" ] && pass "B: merge --max-mean 0.01 exits 5 (the gate)" ||
  { fail "B: merge --max-mean 0.01: $(job_field "$merge_5" ExitCode)"; print_logs "$farm2"; }
[ "$(job_field "$merge_0" ExitCode)" = "0:0" ] && pass "B: merge --max-mean $gate exits 0" ||
  { fail "B: merge --max-mean $gate: $(job_field "$merge_0" ExitCode)"; print_logs "$farm2"; }
check "B: the merged summary covers the manifest, all ok or skipped" "$farm2/summaries/summary.json" "
assert(s.missing.length === 0 && s.characters.length === $n_good, 'missing ' + s.missing);
assert(s.exit_code === 0 && s.max_mean === $gate, 'exit_code ' + s.exit_code);
assert(s.characters.every((c) => (c.status === 'ok' || c.status === 'skipped') && !c.gate_exceeded), JSON.stringify(s.totals));"

system_dirs=""
for d in /etc/slurm /etc/slurm-llnl /etc/munge /var/spool/slurm /var/spool/slurmd /var/spool/slurmctld /var/lib/slurm \
  /var/lib/slurm-llnl /var/lib/munge /var/log/slurm /var/log/slurm-llnl /var/log/munge /run/slurm /run/munge; do
  [ -e "$d" ] && system_dirs="$system_dirs $d"
done
changed=$([ -n "$system_dirs" ] && find $system_dirs -newer "$tmp/started" 2>/dev/null | head -5)
[ -z "$changed" ] && pass "nothing written to the system's Slurm and munge folders (/etc, /var, /run)" ||
  fail "written outside the temporary folder: $changed"

echo "slurm e2e: $(( SECONDS - t_start )) s in all, $fails failure(s)"
[ "$fails" = 0 ]
