#!/usr/bin/python3
"""Noisy-marker benchmark: how much a person's imprecise click costs the fit.

For every case folder in --cases (default $MASKLE_BENCH_DIR/cases, MASKLE_BENCH_DIR defaulting to
<project>/../shared/bench beside the checkout) it runs `maskle fit` with the given markers and then
with every marker moved to a random face vertex exactly k rings of edge neighbours away (k in
--rings, default 1 and 2; --draws draws per k, each from its own fixed seed, so a rerun draws the
same markers), scores every output with `maskle compare --gold CASE/gold.glb --result OUT --json`
(case_mean) and prints a Markdown table: per face the given-marker %, mean / max over the draws of
each k, and the draws `fit` refused (its one-line message is listed below the table). The
MakeHuman row averages the cases named mh_*; "rise" is mean(noisy) - given on that average.

The face is the mesh of the first node with a mesh (the benchmark's case format); k-ring distance
is taken on its triangle edges. Markers of one draw are kept distinct (a vertex already taken is
drawn again).

Python 3 standard library only. Exit code 0 unless a fit or compare crashed (a refusal with
exit 2-4 and one line is counted, not a crash), 1 then; 2 for a bad command line / setup.

  /usr/bin/python3 bench/noisy_markers.py [--draws 5] [--rings 1 2] [-j 2] [--json all.json]
"""

import argparse
import concurrent.futures
import json
import os
import random
import shutil
import struct
import subprocess
import sys
import tempfile

PROJECT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BENCH_DIR = os.environ.get("MASKLE_BENCH_DIR", os.path.join(PROJECT, "..", "shared", "bench"))

COMPONENT_FORMAT = {5121: "B", 5123: "H", 5125: "I"}


def read_glb_triangles(path):
    """Triangle index triples and vertex count of the first node's mesh (all its primitives)."""
    with open(path, "rb") as f:
        data = f.read()
    magic, _, length = struct.unpack_from("<4sII", data, 0)
    if magic != b"glTF":
        raise ValueError("%s: not a .glb" % path)
    off, doc, binary = 12, None, b""
    while off < length:
        clen, ctype = struct.unpack_from("<II", data, off)
        chunk = data[off + 8:off + 8 + clen]
        if ctype == 0x4E4F534A:
            doc = json.loads(chunk.decode("utf-8"))
        elif ctype == 0x004E4942:
            binary = chunk
        off += 8 + clen
    node = next(n for n in doc["nodes"] if "mesh" in n)
    tris, vcount = [], 0
    for prim in doc["meshes"][node["mesh"]]["primitives"]:
        pos = doc["accessors"][prim["attributes"]["POSITION"]]
        vcount = max(vcount, pos["count"])
        acc = doc["accessors"][prim["indices"]]
        view = doc["bufferViews"][acc["bufferView"]]
        fmt = COMPONENT_FORMAT[acc["componentType"]]
        size = struct.calcsize(fmt)
        stride = view.get("byteStride", size)
        base = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
        idx = [struct.unpack_from("<" + fmt, binary, base + i * stride)[0] for i in range(acc["count"])]
        tris.extend(idx[i:i + 3] for i in range(0, len(idx) - 2, 3))
    return tris, vcount


def adjacency(tris, vcount):
    adj = [set() for _ in range(vcount)]
    for a, b, c in tris:
        adj[a].update((b, c))
        adj[b].update((a, c))
        adj[c].update((a, b))
    return [sorted(s) for s in adj]


def ring(adj, v, k):
    """The vertices at exactly k edges from v (breadth first)."""
    seen, frontier = {v}, [v]
    for _ in range(k):
        nxt = []
        for u in frontier:
            for w in adj[u]:
                if w not in seen:
                    seen.add(w)
                    nxt.append(w)
        frontier = nxt
    return sorted(frontier)


def perturb(markers, adj, k, seed):
    rng = random.Random(seed)
    out, taken = {}, set()
    for name in sorted(markers):
        cands = ring(adj, markers[name], k)
        for _ in range(100):
            pick = rng.choice(cands) if cands else markers[name]
            if pick not in taken:
                break
        taken.add(pick)
        out[name] = pick
    return out


def run(cmd):
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, universal_newlines=True)
    return p.returncode, p.stdout, p.stderr


def job(args, task):
    case, label, markers_path, out = task
    case_dir = os.path.join(args.cases, case)
    cmd = [args.binary, "fit", "-q", "-i", os.path.join(case_dir, "face.glb"), "-m", markers_path, "-o", out,
           "-j", str(args.fit_threads)]
    if case.startswith("bento") and os.path.exists(args.bento_maskle):
        cmd += ["--maskle", args.bento_maskle]
    rc, _, se = run(cmd)
    res = {"case": case, "label": label}
    if rc != 0:
        res["status"] = "refused" if rc in (2, 3, 4) else "crash"
        res["message"] = (se.strip().splitlines() or [""])[-1]
        return res
    rc, so, se = run([args.binary, "compare", "--gold", os.path.join(case_dir, "gold.glb"), "--result", out, "--json"])
    try:
        res["mean"] = json.loads(so)["case_mean"]
        res["status"] = "ok"
    except (ValueError, KeyError):
        res["status"] = "crash"
        res["message"] = "compare exit %d: %s" % (rc, (se.strip().splitlines() or [""])[-1])
    os.remove(out) if os.path.exists(out) else None
    return res


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--cases", default=os.path.join(BENCH_DIR, "cases"))
    p.add_argument("--binary", default=os.path.join(PROJECT, "build", "maskle"))
    p.add_argument("--bento-maskle", default=os.path.join(PROJECT, "maskles", "bento_ruth2.glb"))
    p.add_argument("--draws", type=int, default=5, help="draws per ring distance (default 5)")
    p.add_argument("--rings", type=int, nargs="+", default=[1, 2], help="ring distances (default 1 2)")
    p.add_argument("--seed", type=int, default=12, help="base seed (default 12)")
    p.add_argument("--only", nargs="+", default=None, help="only these cases")
    p.add_argument("-j", "--jobs", type=int, default=2)
    p.add_argument("--fit-threads", type=int, default=1)
    p.add_argument("--json", default=None, metavar="FILE")
    args = p.parse_args()
    if not os.path.isdir(args.cases):
        print("noisy_markers: no cases folder %s (set MASKLE_BENCH_DIR)" % args.cases, file=sys.stderr)
        return 2
    if not os.access(args.binary, os.X_OK):
        print("noisy_markers: no maskle binary %s (build it or pass --binary)" % args.binary, file=sys.stderr)
        return 2
    cases = sorted(c for c in os.listdir(args.cases)
                   if os.path.exists(os.path.join(args.cases, c, "markers.json")))
    if args.only:
        cases = [c for c in cases if c in args.only]

    tmp = tempfile.mkdtemp(prefix="noisy_markers_")
    tasks, drawn = [], {}
    for ci, case in enumerate(cases):
        case_dir = os.path.join(args.cases, case)
        with open(os.path.join(case_dir, "markers.json")) as f:
            given = json.load(f)["markers"]
        tris, vcount = read_glb_triangles(os.path.join(case_dir, "face.glb"))
        adj = adjacency(tris, vcount)
        tasks.append((case, "given", os.path.join(case_dir, "markers.json"), os.path.join(tmp, case + "_given.glb")))
        for k in args.rings:
            for d in range(args.draws):
                m = perturb(given, adj, k, args.seed * 1000003 + ci * 1009 + k * 101 + d)
                label = "r%d_d%d" % (k, d)
                path = os.path.join(tmp, "%s_%s.json" % (case, label))
                with open(path, "w") as f:
                    json.dump({"markers": m}, f)
                drawn[(case, label)] = m
                tasks.append((case, label, path, os.path.join(tmp, "%s_%s.glb" % (case, label))))

    results = {}
    with concurrent.futures.ThreadPoolExecutor(max_workers=args.jobs) as ex:
        for r in ex.map(lambda t: job(args, t), tasks):
            results[(r["case"], r["label"])] = r
    shutil.rmtree(tmp, ignore_errors=True)

    def stats(case, k):
        vals = [results[(case, "r%d_d%d" % (k, d))] for d in range(args.draws)]
        ok = [r["mean"] for r in vals if r["status"] == "ok"]
        return ok, sum(1 for r in vals if r["status"] == "refused")

    head = "| case | given % |" + "".join(" %d-ring mean | %d-ring max | %d-ring refused |" % (k, k, k)
                                      for k in args.rings)
    print(head)
    print("|---" * (2 + 3 * len(args.rings)) + "|")
    mh = [c for c in cases if c.startswith("mh_")]
    for case in cases:
        g = results[(case, "given")]
        row = "| %s | %s |" % (case, "%.3f" % g["mean"] if g["status"] == "ok" else g["status"])
        for k in args.rings:
            ok, refused = stats(case, k)
            row += " %s | %s | %d/%d |" % ("%.3f" % (sum(ok) / len(ok)) if ok else "-",
                                            "%.3f" % max(ok) if ok else "-", refused, args.draws)
        print(row)
    crashed = any(r["status"] == "crash" for r in results.values())
    if mh:
        given = [results[(c, "given")]["mean"] for c in mh if results[(c, "given")]["status"] == "ok"]
        gm = sum(given) / len(given) if given else float("nan")
        row = "| MakeHuman mean | %.3f |" % gm
        rises = []
        for k in args.rings:
            # Mean over the draws of the per-draw MakeHuman average (refused draws left out).
            per_draw = []
            for d in range(args.draws):
                v = [results[(c, "r%d_d%d" % (k, d))] for c in mh]
                if all(r["status"] == "ok" for r in v):
                    per_draw.append(sum(r["mean"] for r in v) / len(v))
            refused = sum(stats(c, k)[1] for c in mh)
            m = sum(per_draw) / len(per_draw) if per_draw else float("nan")
            row += " %.3f | %s | %d |" % (m, "%.3f" % max(per_draw) if per_draw else "-", refused)
            rises.append("%d rings: %+.3f pp (worst draw %+.3f)" % (k, m - gm, (max(per_draw) if per_draw else m) - gm))
        print(row)
        print()
        print("MakeHuman rise over the given markers: " + "; ".join(rises))
    msgs = [(k, r["message"]) for k, r in sorted(results.items()) if r["status"] != "ok"]
    for (case, label), msg in msgs:
        print("%s %s: %s" % (case, label, msg))
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"results": [dict(r) for r in results.values()],
                       "markers": {"%s/%s" % k: v for k, v in drawn.items()}}, f, indent=1)
    return 1 if crashed else 0


if __name__ == "__main__":
    sys.exit(main())
