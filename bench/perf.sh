#!/usr/bin/env bash
# Whole-process performance of `maskle fit` at every size and face shape (docs/performance.md).
#
#   bash bench/perf.sh [BUILD_DIR]        # default BUILD_DIR: build-perf next to this checkout's root
#
# Builds (Release) maskle, maskle_make_dense_face and maskle_io_floor, makes the faces into a
# temporary directory (removed at the end; KEEP=1 keeps it), then for each face runs
#   - the I/O floor: maskle_io_floor (load_face + write_unchanged, nothing in between),
#   - maskle fit -j2 --report, and maskle fit -j1 --report,
# and measures the wall time of each process (date around it) and its peak memory
# (/usr/bin/time "Maximum resident set size"). SIZES lists the faces:
#   - a number V: the bundled example (4491 vertices) for V <= 5000, else make_dense_face's flat
#     split whose vertex count is closest to V (the "split" family);
#   - subN: the example after N midpoint 1 -> 4 subdivisions (make_dense_face --subdivide N; the
#     "subdivided" family: 71,505 / 285,793 / 1,142,721 vertices for N = 2 / 3 / 4).
# With Blender installed, the faces in BLENDER_SIZES also time Blender's Data Transfer operator
# alone (bench/blender_data_transfer.py, from the example's gold rig; best of 3).
# Prints one table (vertices, floor, fit, ratios, memory, per-stage seconds of the -j2 run, the
# transfer+smoothing speed-up -j1/-j2, Blender) and the target checks per family (its largest face
# against the floor, and its per-vertex time against its smallest face of at least 20k vertices).
# Small faces (< 100k vertices) take the best of REPEAT_SMALL runs (default 3), the others the best
# of REPEAT_LARGE (default 1; 3 for a record).
#
# Environment: SIZES (default "5000 50000 500000 2000000 sub2 sub3 sub4"), BLENDER_SIZES ("sub3"),
# REPEAT_SMALL (3), REPEAT_LARGE (1), KEEP (0), FIT_ARGS (extra arguments for maskle fit, e.g.
# "--smooth 2" or "--method paper").
# Runtime on a 2-core machine: several minutes, most of it the 2M and 1.1M faces.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/.." && pwd)"
build="${1:-$root/build-perf}"
sizes="${SIZES:-5000 50000 500000 2000000 sub2 sub3 sub4}"
blender_sizes="${BLENDER_SIZES:-sub3}"
repeat_small="${REPEAT_SMALL:-3}"
repeat_large="${REPEAT_LARGE:-1}"
fit_args="${FIT_ARGS:-}"

if [[ ! -x /usr/bin/time ]]; then
  echo "perf.sh: /usr/bin/time is missing; installing Debian 'time'" >&2
  apt-get install -y time >/dev/null
fi

cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" -j2 --target maskle maskle_make_dense_face maskle_io_floor >/dev/null

maskle="$build/maskle"
dense="$build/bench/maskle_make_dense_face"
floor="$build/bench/maskle_io_floor"
example="$root/examples/mh_neutral"

tmp="$(mktemp -d "${TMPDIR:-/tmp}/maskle-perf.XXXXXX")"
if [[ "${KEEP:-0}" != 1 ]]; then trap 'rm -rf "$tmp"' EXIT; else echo "perf.sh: keeping $tmp" >&2; fi

# run OUT_PREFIX CMD...: wall seconds -> OUT_PREFIX.wall, peak RSS (KiB) -> OUT_PREFIX.rss
run() {
  local out="$1"; shift
  local t0 t1 args=() a
  for a in "$@"; do args+=("${a//@OUT@/$out}"); done  # @OUT@: this run's file prefix
  t0=$(date +%s.%N)
  /usr/bin/time -f "%M" -o "$out.rss" "${args[@]}" >"$out.log" 2>&1 || { echo "perf.sh: failed: $*" >&2; cat "$out.log" >&2; exit 1; }
  t1=$(date +%s.%N)
  echo "$t0 $t1" | awk '{printf "%.4f\n", $2 - $1}' >"$out.wall"
}

# best_of N OUT_PREFIX CMD...: keeps the run with the smallest wall time in OUT_PREFIX.*
best_of() {
  local n="$1" out="$2"; shift 2
  run "$out" "$@"
  local i
  for ((i = 1; i < n; i++)); do
    run "$out.try" "$@"
    if awk -v a="$(cat "$out.try.wall")" -v b="$(cat "$out.wall")" 'BEGIN{exit !(a < b)}'; then
      for ext in wall rss log; do mv "$out.try.$ext" "$out.$ext"; done
      [[ -f "$out.try.json" ]] && mv "$out.try.json" "$out.json"
      [[ -f "$out.try.glb" ]] && mv "$out.try.glb" "$out.glb"
    fi
  done
  rm -f "$out.try."* 2>/dev/null || true
}

rows="$tmp/rows.jsonl"
: >"$rows"
for target in $sizes; do
  dir="$tmp/v$target"
  mkdir -p "$dir"
  if [[ "$target" == sub* ]]; then
    family=subdivided
    split=$("$dense" -i "$example/face.glb" -m "$example/markers.json" -o "$dir" --subdivide "${target#sub}" | awk '{print $6}')
  elif ((target <= 5000)); then
    family=example
    cp "$example/face.glb" "$example/markers.json" "$dir/"
    split=1
  else
    family=split
    split=$("$dense" -i "$example/face.glb" -m "$example/markers.json" -o "$dir" --target-vertices "$target" | awk '{print $6}')
  fi
  verts=$(python3 -c "import json,struct,sys; b=open(sys.argv[1],'rb').read(); n=struct.unpack('<I',b[12:16])[0]; j=json.loads(b[20:20+n]); print(j['accessors'][j['meshes'][0]['primitives'][0]['attributes']['POSITION']]['count'])" "$dir/face.glb")
  n="$repeat_large"
  ((verts < 100000)) && n="$repeat_small"
  echo "perf.sh: $family face $target ($verts vertices, split $split): floor, fit -j2, fit -j1 (best of $n)" >&2
  best_of "$n" "$dir/floor" "$floor" -i "$dir/face.glb" -o "$dir/floor_out.glb"
  # shellcheck disable=SC2086
  best_of "$n" "$dir/fit2" "$maskle" fit -q -j 2 -i "$dir/face.glb" -m "$dir/markers.json" -o @OUT@.glb --report @OUT@.json $fit_args
  # shellcheck disable=SC2086
  best_of "$n" "$dir/fit1" "$maskle" fit -q -j 1 -i "$dir/face.glb" -m "$dir/markers.json" -o @OUT@.glb --report @OUT@.json $fit_args
  cmp -s "$dir/fit1.glb" "$dir/fit2.glb" && same=1 || same=0
  blender_s=""
  if [[ " $blender_sizes " == *" $target "* ]] && command -v blender >/dev/null 2>&1; then
    echo "perf.sh: $family face $target: Blender's Data Transfer operator (best of 3)" >&2
    blender -b --factory-startup --python "$here/blender_data_transfer.py" -- "$example/gold.glb" "$dir/face.glb" 3 \
      >"$dir/blender.log" 2>&1 || { echo "perf.sh: Blender failed" >&2; tail -20 "$dir/blender.log" >&2; exit 1; }
    blender_s=$(grep '^{"vertices"' "$dir/blender.log" | python3 -c "import json,sys; print(json.loads(sys.stdin.read())['operator_s'])")
  fi
  python3 - "$dir" "$split" "$same" "$family" "$blender_s" >>"$rows" <<'PY'
import json, sys
d, split, same, family, blender_s = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4], sys.argv[5]
rd = lambda p: open(f"{d}/{p}").read().strip()
floor = json.loads(rd("floor.log").splitlines()[-1])
row = {"family": family, "split": split, "vertices": floor["vertices"], "identical_j1_j2": same,
       "blender_s": float(blender_s) if blender_s else None}
for k in ("floor", "fit2", "fit1"):
    row[k + "_wall"] = float(rd(k + ".wall"))
    row[k + "_rss_kib"] = int(rd(k + ".rss").splitlines()[-1])
row["floor_load"], row["floor_write"] = floor["load_s"], floor["write_s"]
for k in ("fit2", "fit1"):
    rep = json.load(open(f"{d}/{k}.json"))
    row[k + "_stages"] = {s["name"]: s["seconds"] for s in rep["stages"]}
    row[k + "_total"] = rep["total_seconds"]
print(json.dumps(row))
PY
done

python3 - "$rows" <<'PY'
import json, sys
rows = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
stages = ["load", "weld", "face_tree", "settle_markers", "placement", "registration", "shrink", "bones", "transfer",
          "smoothing", "skin", "write"]
stages = [s for s in stages if any(s in r["fit2_stages"] for r in rows)]
hdr = ["face", "vertices", "floor s", "fit s -j2", "fit/floor", "us/vertex", "peak MB", "B/vertex", "floor MB"] + \
      [s + " s" for s in stages] + ["t+s -j1 s", "t+s -j2 s", "t+s speed-up", "j1==j2", "Blender DT s"]
out = []
for r in rows:
    v = r["vertices"]
    ts1 = r["fit1_stages"].get("transfer", 0) + r["fit1_stages"].get("smoothing", 0)
    ts2 = r["fit2_stages"].get("transfer", 0) + r["fit2_stages"].get("smoothing", 0)
    r["ts2"] = ts2
    r["ts_speedup"] = ts1 / ts2 if ts2 > 0 else float("nan")
    r["us_per_vertex"] = r["fit2_wall"] / v * 1e6
    r["bytes_per_vertex"] = r["fit2_rss_kib"] * 1024 / v
    r["ratio"] = r["fit2_wall"] / r["floor_wall"]
    out.append([r["family"], f"{v}", f"{r['floor_wall']:.3f}", f"{r['fit2_wall']:.3f}", f"{r['ratio']:.2f}",
                f"{r['us_per_vertex']:.2f}", f"{r['fit2_rss_kib'] / 1024:.0f}", f"{r['bytes_per_vertex']:.0f}",
                f"{r['floor_rss_kib'] / 1024:.0f}"] +
               [f"{r['fit2_stages'].get(s, 0):.3f}" for s in stages] +
               [f"{ts1:.3f}", f"{ts2:.3f}", f"{r['ts_speedup']:.2f}", "yes" if r["identical_j1_j2"] else "NO",
                f"{r['blender_s']:.3f}" if r["blender_s"] is not None else "-"])
print("| " + " | ".join(hdr) + " |")
print("|" + "|".join("---:" for _ in hdr) + "|")
for o in out:
    print("| " + " | ".join(o) + " |")
print()
def verdict(ok): return "met" if ok else "MISSED"
for family in ("split", "subdivided"):
    fam = [r for r in rows if r["family"] == family]
    if not fam:
        continue
    big = max(fam, key=lambda r: r["vertices"])
    v = big["vertices"]
    print(f"{family}: fit <= 2x floor at {v} vertices: {big['ratio']:.2f}x -> {verdict(big['ratio'] <= 2.0)}")
    small = [r for r in fam if r["vertices"] >= 20000 and r is not big]
    if small:
        m = min(small, key=lambda r: r["vertices"])
        q = big["us_per_vertex"] / m["us_per_vertex"]
        print(f"{family}: us/vertex at {v} within 1.5x of {m['vertices']}: {q:.2f}x -> {verdict(q <= 1.5)}")
    print(f"{family}: peak memory <= 400 B/vertex at {v}: {big['bytes_per_vertex']:.0f} B -> "
          f"{verdict(big['bytes_per_vertex'] <= 400)}")
    for stage, key in (("load", "floor_load"), ("write", "floor_write")):
        q = big["fit2_stages"].get(stage, 0) / big[key] if big[key] > 0 else float("nan")
        print(f"{family}: fit's {stage} stage within 1.25x of the floor's at {v}: {q:.2f}x -> {verdict(q <= 1.25)}")
    print(f"{family}: transfer+smoothing -j1/-j2 >= 1.7x at {v}: {big['ts_speedup']:.2f}x -> "
          f"{verdict(big['ts_speedup'] >= 1.7)}")
for r in rows:
    if r["blender_s"] is None:
        continue
    v = r["vertices"]
    print(f"{r['family']} {v}: whole fit {r['fit2_wall']:.3f} s vs Blender's Data Transfer operator alone "
          f"{r['blender_s']:.3f} s -> {verdict(r['fit2_wall'] < r['blender_s'])}")
    q = r["blender_s"] / r["ts2"] if r["ts2"] > 0 else float("nan")
    print(f"{r['family']} {v}: transfer stage {q:.1f}x faster than the operator (goal 5x) -> {verdict(q >= 5)}")
PY
