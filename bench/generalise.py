#!/usr/bin/python3
"""What a baked Maskle generalises to: bake from one face, fit every other face with it.

For every bench case (folders of --cases, default $MASKLE_BENCH_DIR/cases, MASKLE_BENCH_DIR
defaulting to <project>/../shared/bench; without them the project's examples/) with face.glb,
markers.json and gold.glb, it bakes a Maskle in cut mode

  maskle bake --gold CASE/gold.glb -m CASE/markers.json -o SRC.glb

and adds the shipped maskles/default.glb and maskles/bento_ruth2.glb as sources. With --multi it
also bakes from several faces at once (`--gold G -m M` repeated): from all MakeHuman faces, and
for each MakeHuman test face from all MakeHuman faces (or the --pool) but that face and its
near-copies (true leave-one-out). Every source Maskle fits every test face

  maskle fit -i TEST/face.glb -m TEST/markers.json --maskle SRC.glb -o OUT.glb

(default method, default settings, plus --extra-args) and is scored by
`maskle compare --gold TEST/gold.glb --result OUT.glb --json` (case_mean, % weight error).

It prints a Markdown table (rows = sources, columns = test faces; cells of faces the source has
seen are marked *) and per source the mean and worst over the MakeHuman faces it has NOT seen and
its Bento score when it has not seen the Bento head. "Seen" includes near-copies, by construction
of the bench (/work/shared/bench/README.md): mh_neutral, mh_fullbody and mh_remeshed are the same
head with the same weights (the default Maskle is baked from it), mh_remeshed_dense is
mh_african_female re-triangulated. Every MakeHuman face carries the same artist weights on a
morphed shape, so "unseen" within that family means an unseen shape, not an unseen artist.

The baked Maskles keep the gold's flat joint tree (the shipped ones have lower_lip re-parented
under jaw); the scores do not depend on it (compare poses each joint alone).

Python 3 standard library only. Exit code 0 unless a bake, fit or compare failed (1), 2 for a
bad command line / setup.

  /usr/bin/python3 bench/generalise.py [-j 2] [--multi] [--json all.json] [--extra-args="--smooth 2"]
"""

import argparse
import concurrent.futures
import json
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
import time

PROJECT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BENCH_DIR = os.environ.get("MASKLE_BENCH_DIR", os.path.join(PROJECT, "..", "shared", "bench"))

# Cases that are the same head (same shape and weights, or one re-triangulated from the other).
SAME_HEAD = [("mh_neutral", "mh_fullbody", "mh_remeshed"), ("mh_african_female", "mh_remeshed_dense")]


def parse_args():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--cases", default=os.path.join(BENCH_DIR, "cases"))
    p.add_argument("--binary", default=os.path.join(PROJECT, "build", "maskle"))
    p.add_argument("--out-dir", default=None, help="keep the Maskles and outputs here (default: a temporary folder)")
    p.add_argument("--json", default=None, metavar="FILE", help="write all numbers as JSON")
    p.add_argument("--extra-args", default="", help="extra options for every fit, one shell-quoted string")
    p.add_argument("--multi", action="store_true",
                   help="also bake from several faces: all MakeHuman faces, and leave-one-out per test face")
    p.add_argument("--pool", default=None, metavar="A,B,...",
                   help="--multi: the MakeHuman faces the multi-face bakes draw from (default: all mh_* cases)")
    p.add_argument("--no-single", action="store_true", help="skip the one-face bakes of every case")
    p.add_argument("-j", "--jobs", type=int, default=2, help="runs in parallel (default 2)")
    p.add_argument("--fit-threads", type=int, default=1, help="-j of each fit (default 1)")
    a = p.parse_args()
    if a.jobs < 1:
        p.error("-j must be at least 1")
    return a


def find_cases(cases_dir):
    need = ("face.glb", "markers.json", "gold.glb")
    for root in (cases_dir, os.path.join(PROJECT, "examples")):
        if os.path.isdir(root):
            out = [(n, os.path.join(root, n)) for n in sorted(os.listdir(root))
                   if all(os.path.isfile(os.path.join(root, n, f)) for f in need)]
            if out:
                return root, out
    return None, []


def is_mh(name):
    return name.startswith("mh_")


def is_bento(name):
    return name.startswith("bento")


def head_group(name):
    for g in SAME_HEAD:
        if name in g:
            return set(g)
    return {name}


def run(cmd):
    try:
        p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, universal_newlines=True)
        return p.returncode, p.stdout, p.stderr
    except OSError as e:
        return -1, "", str(e)


def last_line(s):
    return (s.strip().splitlines() or [""])[-1]


def bake_order(names):
    """First face = the mask's topology: mh_neutral when present, then the other MakeHuman-topology
    faces, the re-triangulated ones last."""
    return sorted(names, key=lambda n: (n != "mh_neutral", "remeshed" in n, n))


def mean(xs):
    xs = [x for x in xs if x is not None]
    return sum(xs) / len(xs) if xs else None


def fmt(x, spec="%.2f"):
    return "n/a" if x is None else spec % x


def main():
    args = parse_args()
    args.binary = os.path.abspath(args.binary)
    if not (os.path.isfile(args.binary) and os.access(args.binary, os.X_OK)):
        print("generalise.py: error: %s: not an executable maskle binary" % args.binary, file=sys.stderr)
        return 2
    root, cases = find_cases(args.cases)
    if not cases:
        print("generalise.py: error: %s: no cases (folders with face.glb, markers.json, gold.glb)" % args.cases,
              file=sys.stderr)
        return 2
    if os.path.abspath(root) != os.path.abspath(args.cases):
        print("generalise.py: %s not present (set MASKLE_BENCH_DIR); using %s" % (args.cases, root),
              file=sys.stderr)
    case_dir = dict(cases)
    names = [n for n, _ in cases]
    mh = [n for n in names if is_mh(n)]
    extra = shlex.split(args.extra_args)

    tmp = None
    if args.out_dir:
        out_dir = os.path.abspath(args.out_dir)
        os.makedirs(out_dir, exist_ok=True)
    else:
        out_dir = tmp = tempfile.mkdtemp(prefix="maskle-generalise-")

    # Sources: label, Maskle path, the cases it was baked from (None = shipped), seen set, tests.
    sources = []
    if not args.no_single:
        for n in names:
            sources.append({"label": n, "from": [n], "seen": head_group(n), "tests": names})
    for label, file, seen in (("maskles/default.glb", "default.glb", head_group("mh_neutral")),
                              ("maskles/bento_ruth2.glb", "bento_ruth2.glb", {"bento_ruth2"})):
        path = os.path.join(PROJECT, "maskles", file)
        if os.path.isfile(path):
            sources.append({"label": label, "maskle": path, "from": None, "seen": seen, "tests": names})
    loo_rows = []
    pool = mh if args.pool is None else [n for n in args.pool.split(",") if n]
    unknown = [n for n in pool if n not in mh]
    if unknown:
        print("generalise.py: error: --pool: %s: not a MakeHuman case here" % ",".join(unknown), file=sys.stderr)
        return 2
    if args.multi and len(pool) >= 2:
        all_mh = bake_order(pool)
        sources.append({"label": "all MakeHuman faces" if len(pool) == len(mh) else "pool " + ",".join(all_mh),
                        "from": all_mh, "seen": set(all_mh), "tests": names})
        # Leave-one-out: one bake per distinct set of excluded near-copies.
        by_excluded = {}
        for t in mh:
            ex = frozenset(head_group(t))
            by_excluded.setdefault(ex, []).append(t)
        for ex, tests in sorted(by_excluded.items(), key=lambda kv: sorted(kv[0])):
            src = bake_order([n for n in pool if n not in ex])
            if not src:
                continue
            s = {"label": ("all MakeHuman" if len(pool) == len(mh) else "pool") + " but %s" % "/".join(sorted(ex)), "from": src, "seen": set(src),
                 "tests": tests}
            sources.append(s)
            loo_rows.append(s)
    for i, s in enumerate(sources):
        s["id"] = "src%02d" % i
        if s.get("from"):
            s["maskle"] = os.path.join(out_dir, s["id"] + ".glb")

    t_start = time.monotonic()
    failures = []

    def bake(s):
        cmd = [args.binary, "bake", "-o", s["maskle"], "--name", s["id"]]
        for n in s["from"]:
            cmd += ["--gold", os.path.join(case_dir[n], "gold.glb"), "-m", os.path.join(case_dir[n], "markers.json")]
        rc, _, se = run(cmd)
        return s, rc, se, cmd

    with concurrent.futures.ThreadPoolExecutor(max_workers=args.jobs) as ex:
        for s, rc, se, cmd in ex.map(bake, [s for s in sources if s.get("from")]):
            if rc != 0:
                s["error"] = "bake exit %d: %s" % (rc, last_line(se))
                failures.append("%s: %s\n  %s" % (s["label"], s["error"], " ".join(shlex.quote(c) for c in cmd)))
    t_bake = time.monotonic() - t_start

    def fit(task):
        s, t = task
        d = case_dir[t]
        out = os.path.join(out_dir, "%s__%s.glb" % (s["id"], t))
        cmd = [args.binary, "fit", "-i", os.path.join(d, "face.glb"), "-m", os.path.join(d, "markers.json"),
               "--maskle", s["maskle"], "-o", out, "-q", "-j", str(args.fit_threads)] + extra
        rc, _, se = run(cmd)
        if rc != 0:
            return s, t, None, "fit exit %d: %s" % (rc, last_line(se)), cmd
        ccmd = [args.binary, "compare", "--gold", os.path.join(d, "gold.glb"), "--result", out, "--json"]
        rc, so, se = run(ccmd)
        try:
            c = json.loads(so)
        except ValueError:
            c = None
        if rc != 0 or c is None:
            return s, t, None, "compare exit %d: %s" % (rc, last_line(se)), ccmd
        if tmp:
            os.remove(out)
        return s, t, c, None, cmd

    tasks = [(s, t) for s in sources if "error" not in s for t in s["tests"]]
    size = {n: os.path.getsize(os.path.join(case_dir[n], "face.glb")) for n in names}
    tasks.sort(key=lambda st: -size[st[1]])
    score, deform = {}, {}
    with concurrent.futures.ThreadPoolExecutor(max_workers=args.jobs) as ex:
        for s, t, c, err, cmd in ex.map(fit, tasks):
            if err:
                failures.append("%s on %s: %s\n  %s" % (s["label"], t, err, " ".join(shlex.quote(x) for x in cmd)))
                continue
            score[(s["id"], t)] = c["case_mean"]
            deform[(s["id"], t)] = (c.get("deformation") or {}).get("mean_mm")
    wall = time.monotonic() - t_start

    print("maskle generalisation (bake from one face, fit the others): %d cases from %s, %d sources, "
          "%d fits, -j %d x %d threads, %.1f s wall (bakes %.1f s)"
          % (len(names), os.path.relpath(root, PROJECT), len(sources), len(tasks), args.jobs, args.fit_threads,
             wall, t_bake))
    if extra:
        print("extra fit args: %s" % " ".join(shlex.quote(e) for e in extra))
    print()
    print("case_mean %% per test face; * = the source was baked from this face or a near-copy of it "
          "(same head: %s)." % "; ".join(", ".join(g) for g in SAME_HEAD))
    print()

    def summary(s):
        unseen_mh = [score.get((s["id"], t)) for t in mh if t not in s["seen"] and t in s["tests"]]
        unseen_mh = [x for x in unseen_mh if x is not None]
        unseen_mm = [deform.get((s["id"], t)) for t in mh if t not in s["seen"] and t in s["tests"]]
        bento = [score.get((s["id"], t)) for t in names if is_bento(t) and t not in s["seen"] and t in s["tests"]]
        return {"unseen_mh_mean": mean(unseen_mh), "unseen_mh_worst": max(unseen_mh) if unseen_mh else None,
                "unseen_mh_n": len(unseen_mh), "unseen_mh_mean_mm": mean(unseen_mm),
                "unseen_bento_mean": mean(bento)}

    head = ["source"] + names + ["unseen MH mean", "unseen MH worst (n)", "unseen MH mean mm", "unseen Bento"]
    print("| " + " | ".join(head) + " |")
    print("|" + "|".join("---" for _ in head) + "|")
    rows = []
    for s in sources:
        sm = summary(s)
        cells = [s["label"]]
        for t in names:
            v = score.get((s["id"], t))
            cells.append("" if t not in s["tests"] else fmt(v) + ("*" if t in s["seen"] and v is not None else ""))
        cells += [fmt(sm["unseen_mh_mean"]),
                  "%s (%d)" % (fmt(sm["unseen_mh_worst"]), sm["unseen_mh_n"]),
                  fmt(sm["unseen_mh_mean_mm"], "%.3f"), fmt(sm["unseen_bento_mean"])]
        print("| " + " | ".join(cells) + " |")
        rows.append({"label": s["label"], "from": s.get("from"), "seen": sorted(s["seen"]),
                     "scores": {t: score.get((s["id"], t)) for t in s["tests"]},
                     "deformation_mean_mm": {t: deform.get((s["id"], t)) for t in s["tests"]}, **sm})

    if loo_rows:
        # True leave-one-out: every MakeHuman face scored by the Maskle baked from all the others.
        loo = {t: score.get((s["id"], t)) for s in loo_rows for t in s["tests"]}
        loo_mm = {t: deform.get((s["id"], t)) for s in loo_rows for t in s["tests"]}
        default = next((s for s in sources if s["label"] == "maskles/default.glb"), None)
        print()
        print("Leave-one-out over the MakeHuman family: each face fitted with the Maskle baked from all "
              "MakeHuman faces but it and its near-copies, beside the default Maskle (* = seen by it):")
        print()
        print("| test face | leave-one-out % | leave-one-out mm | default.glb % | default.glb mm |")
        print("|---|---|---|---|---|")
        for t in mh:
            dv = score.get((default["id"], t)) if default else None
            dm = deform.get((default["id"], t)) if default else None
            print("| %s | %s | %s | %s%s | %s |" % (t, fmt(loo.get(t)), fmt(loo_mm.get(t), "%.3f"), fmt(dv),
                                                     "*" if default and t in default["seen"] else "",
                                                     fmt(dm, "%.3f")))
        lv = [loo[t] for t in mh if loo.get(t) is not None]
        print("| **mean / worst** | %s / %s | %s | | |" % (fmt(mean(lv)), fmt(max(lv) if lv else None),
                                                           fmt(mean(loo_mm.get(t) for t in mh), "%.3f")))
        if default:
            unseen = [t for t in mh if t not in default["seen"]]
            lu = [loo[t] for t in unseen if loo.get(t) is not None]
            du = [score.get((default["id"], t)) for t in unseen]
            du = [x for x in du if x is not None]
            print("| **mean / worst, faces default.glb has not seen (%d)** | %s / %s | %s | %s / %s | %s |"
                  % (len(unseen), fmt(mean(lu)), fmt(max(lu) if lu else None),
                     fmt(mean(loo_mm.get(t) for t in unseen), "%.3f"), fmt(mean(du)),
                     fmt(max(du) if du else None), fmt(mean(deform.get((default["id"], t)) for t in unseen), "%.3f")))

    if failures:
        print()
        print("FAILED RUNS: %d" % len(failures))
        for f in failures:
            print("- " + f)
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"binary": args.binary, "cases_dir": os.path.abspath(root), "extra_args": extra,
                       "jobs": args.jobs, "wall_seconds": wall, "rows": rows, "failures": failures},
                      f, indent=1, sort_keys=True)
            f.write("\n")
    if tmp:
        shutil.rmtree(tmp, ignore_errors=True)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
