#!/usr/bin/env bash
# Throughput of `maskle batch` (characters per second) with -j1 and -j2 over the benchmark cases,
# each scored against its gold rig as a CI gate would. Checks that both give the same bytes.
# Usage: bench/batch_throughput.sh [MASKLE_BINARY] [CASES_DIR]
#   defaults: build/maskle, $MASKLE_BENCH_DIR/cases (MASKLE_BENCH_DIR defaults to ../shared/bench
#   beside the checkout; skipped with a message when absent); REPEAT=N runs each N times and keeps the fastest
#   (the machine may be shared; repeats are interleaved); JOBS="1 2" the -j values to measure (the
#   first is the baseline). Prints wall seconds, characters/s, speed-up, CPU seconds and cores used.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
bin=${1:-$root/build/maskle}
cases=${2:-${MASKLE_BENCH_DIR:-$root/../shared/bench}/cases}
repeat=${REPEAT:-1}
jobs_list=${JOBS:-1 2}
[ -x "$bin" ] || { echo "batch_throughput: no maskle binary at $bin" >&2; exit 1; }
if [ ! -d "$cases" ]; then
  [ $# -ge 2 ] && { echo "batch_throughput: no cases directory $cases" >&2; exit 1; }
  echo "batch_throughput: skip: the benchmark cases $cases are not present (set MASKLE_BENCH_DIR)" >&2
  exit 0
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# One manifest over every case; the Bento case uses its own Maskle when it is bundled.
n=0
{
  echo "name,face,markers,maskle,output,gold"
  for c in "$cases"/*/; do
    name=$(basename "$c")
    maskle=""
    case $name in bento*) [ -f "$root/maskles/bento_ruth2.glb" ] && maskle=$root/maskles/bento_ruth2.glb ;; esac
    echo "$name,${c}face.glb,${c}markers.json,$maskle,out/$name.glb,${c}gold.glb"
    n=$((n + 1))
  done
} >"$tmp/manifest.csv"

# Interleaved repeats, so that each -j sees the same machine load; the fastest run of each is kept,
# with its CPU time (user + sys of the batch process): cores used = CPU / wall.
declare -A secs cpu
load_before=$(cut -d' ' -f1-3 /proc/loadavg)
for r in $(seq "$repeat"); do
  for j in $jobs_list; do
    rm -rf "$tmp/j$j"
    mkdir -p "$tmp/j$j"
    cp "$tmp/manifest.csv" "$tmp/j$j/manifest.csv"  # outputs land in j$j/out
    rc=0
    TIMEFORMAT='%R %U %S'
    { time "$bin" batch "$tmp/j$j/manifest.csv" -j "$j" -q --summary "$tmp/j$j/summary.json" >"$tmp/j$j/table" 2>"$tmp/j$j/err" || rc=$?; } 2>"$tmp/j$j/time"
    if [ "$rc" != 0 ]; then
      echo "batch_throughput: -j$j exited $rc:" >&2
      cat "$tmp/j$j/table" "$tmp/j$j/err" >&2
      exit 1
    fi
    read -r wall user sys <"$tmp/j$j/time"
    if [ -z "${secs[$j]:-}" ] || [ "$(echo "$wall < ${secs[$j]}" | bc -l)" = 1 ]; then
      secs[$j]=$wall
      cpu[$j]=$(echo "$user + $sys" | bc -l)
    fi
  done
done
load_after=$(cut -d' ' -f1-3 /proc/loadavg)

# Same bytes whatever -j.
first=${jobs_list%% *}
for j in $jobs_list; do
  for f in "$tmp/j$first/out"/*; do
    cmp -s "$f" "$tmp/j$j/out/$(basename "$f")" || { echo "batch_throughput: $(basename "$f") differs between -j$first and -j$j" >&2; exit 1; }
  done
done

echo "maskle batch throughput: $n characters from $cases, $(nproc) cores, best of $repeat"
echo "load average before: $load_before, after: $load_after (other processes share the cores when it exceeds $(nproc))"
printf "%-6s %10s %10s %8s %9s %12s %11s\n" "jobs" "characters" "seconds" "chars/s" "speed-up" "cpu seconds" "cores used"
for j in $jobs_list; do
  printf "%-6s %10d %10.2f %8.3f %8.2fx %12.2f %11.2f\n" "-j$j" "$n" "${secs[$j]}" "$(echo "$n / ${secs[$j]}" | bc -l)" \
    "$(echo "${secs[$first]} / ${secs[$j]}" | bc -l)" "${cpu[$j]}" "$(echo "${cpu[$j]} / ${secs[$j]}" | bc -l)"
done
echo "mean facial error (%) per case, -j$first: $(node -e '
const s = JSON.parse(require("fs").readFileSync(process.argv[1], "utf8"));
console.log(s.characters.map((c) => c.name + " " + (c.score ? c.score.case_mean.toFixed(2) : "-")).join(", "));' "$tmp/j$first/summary.json" 2>/dev/null || echo "(node not available)")"
# What the scheduling alone allows: with the -j1 per-character times, J workers taking the entries in
# manifest order would finish in max(worker) seconds. A measured speed-up well below this bound
# while "cores used" stays flat means the cores were busy with other processes, not that jobs wait.
node -e '
const s = JSON.parse(require("fs").readFileSync(process.argv[1], "utf8"));
const t = s.characters.map((c) => c.total_seconds), sum = t.reduce((a, b) => a + b, 0);
for (const j of process.argv.slice(2).map(Number)) {
  const w = new Array(j).fill(0);
  for (const x of t) w[w.indexOf(Math.min(...w))] += x;
  console.log(`schedule bound -j${j}: ${Math.max(...w).toFixed(2)} s of ${sum.toFixed(2)} s per-character work, at most ${(sum / Math.max(...w)).toFixed(2)}x`);
}' "$tmp/j$first/summary.json" $jobs_list 2>/dev/null || true
