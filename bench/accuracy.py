#!/usr/bin/python3
"""Gold-standard accuracy benchmark: the paper's Table 1 on our cases.

For every case folder in --cases (default $MASKLE_BENCH_DIR/cases, MASKLE_BENCH_DIR defaulting to
<project>/../shared/bench beside the checkout; without it only the examples run) and every project
example (examples/*/ with face.glb, markers.json, gold.glb) it runs `maskle fit` three ways:

  (a) maskle   : the default method with the default Maskle (maskles/default.glb); Bento cases
                 (name starting with "bento") use maskles/bento_ruth2.glb (n/a when missing);
  (b) paper    : --method paper --maskle maskles/paper.glb (the paper-faithful pipeline);
  (c) envelope : --transfer envelope --smooth 0 with the same Maskle (same bones) as (a) (no
                 smoothing even where the Maskle carries some, extras.maskle.fit);

scores every output with `maskle compare --gold CASE/gold.glb --result OUT --json` and prints a
Markdown table like the paper's Table 1, the MakeHuman average row (cases named mh_*; the
examples are copies of public cases and are listed but not averaged), the Bento line, a second
table with both metrics per method (weight error %, deformation error mean mm / p95 mm / mean %
over the four standard poses) with the MakeHuman mean and worst rows, and the targets (PASS/MISS).

--check-scorer also scores every (a) output with the reference scorer
(<cases>/../score.py CASE OUT --json, needs numpy) and reports the largest |difference| of the
case means (they must agree to 0.01).

Python 3 standard library only. Exit code 0 unless a run crashed (a fit, compare or score.py
exited non-zero or produced unreadable output), 1 then; 2 for a bad command line / setup.

  /usr/bin/python3 bench/accuracy.py [--check-scorer] [-j 2] [--only-default] [--json all.json]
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
# The benchmark's folder (cases/, score.py, README.md): MASKLE_BENCH_DIR, else beside the checkout.
BENCH_DIR = os.environ.get("MASKLE_BENCH_DIR", os.path.join(PROJECT, "..", "shared", "bench"))

TARGET_MH_MEAN = 0.8
TARGET_MH_WORST = 1.6
TARGET_BENTO = 3.0
TARGET_RATIO = 5.0
SCORER_TOLERANCE = 0.01


def parse_args():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--cases", default=os.path.join(BENCH_DIR, "cases"),
                   help="folder of benchmark cases (default: $MASKLE_BENCH_DIR/cases, "
                        "MASKLE_BENCH_DIR defaulting to <project>/../shared/bench)")
    p.add_argument("--binary", default=os.path.join(PROJECT, "build", "maskle"),
                   help="maskle binary (default: <project>/build/maskle)")
    p.add_argument("--out-dir", default=None,
                   help="where the rigged outputs go (default: a temporary folder, removed at the end)")
    p.add_argument("--json", default=None, metavar="FILE", help="write all numbers as JSON")
    p.add_argument("--extra-args", default="",
                   help="extra options for every default-method fit, (a) and (c); one shell-quoted string, write --extra-args=\"--opt v\"")
    p.add_argument("--only-default", action="store_true",
                   help="run only (a), skip the paper method and the envelope baseline")
    p.add_argument("--check-scorer", action="store_true",
                   help="also score the (a) outputs with the reference score.py and compare case means")
    p.add_argument("--score-py", default=None,
                   help="reference scorer (default: <cases>/../score.py)")
    p.add_argument("--score-python", default="/usr/bin/python3",
                   help="interpreter for score.py (needs numpy; default /usr/bin/python3)")
    p.add_argument("-j", "--jobs", type=int, default=2, help="fits run in parallel (default 2)")
    p.add_argument("--fit-threads", type=int, default=None,
                   help="-j passed to each fit (default: cores / jobs, at least 1; results do not depend on it)")
    p.add_argument("--bento-maskle", default=os.path.join(PROJECT, "maskles", "bento_ruth2.glb"),
                   help="Maskle for Bento cases (default: maskles/bento_ruth2.glb)")
    p.add_argument("--default-maskle", default=os.path.join(PROJECT, "maskles", "default.glb"))
    p.add_argument("--paper-maskle", default=os.path.join(PROJECT, "maskles", "paper.glb"))
    a = p.parse_args()
    if a.jobs < 1:
        p.error("-j must be at least 1")
    return a


def find_cases(cases_dir):
    """[(name, dir, kind)] kind = 'case' (public benchmark) or 'example' (project copy)."""
    out = []
    need = ("face.glb", "markers.json", "gold.glb")
    if os.path.isdir(cases_dir):
        for n in sorted(os.listdir(cases_dir)):
            d = os.path.join(cases_dir, n)
            if os.path.isdir(d) and all(os.path.isfile(os.path.join(d, f)) for f in need):
                out.append((n, d, "case"))
    ex = os.path.join(PROJECT, "examples")
    if os.path.isdir(ex):
        for n in sorted(os.listdir(ex)):
            d = os.path.join(ex, n)
            if os.path.isdir(d) and all(os.path.isfile(os.path.join(d, f)) for f in need):
                out.append(("examples/" + n, d, "example"))
    return out


def base_name(name):
    return name.split("/")[-1]


def is_bento(name):
    return base_name(name).startswith("bento")


def is_mh(name, kind):
    return kind == "case" and name.startswith("mh_")


def run(cmd):
    t0 = time.monotonic()
    try:
        p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                           universal_newlines=True)
        rc, so, se = p.returncode, p.stdout, p.stderr
    except OSError as e:
        rc, so, se = -1, "", str(e)
    return rc, so, se, time.monotonic() - t0


def job(args, task):
    """One fit + its compare. Returns a result dict (status 'ok' or 'crash')."""
    case_dir, out_path = task["case_dir"], task["out"]
    fit = [args.binary, "fit", "-i", os.path.join(case_dir, "face.glb"),
           "-m", os.path.join(case_dir, "markers.json"), "-o", out_path, "-q",
           "-j", str(args.fit_threads)] + task["fit_args"]
    res = {"variant": task["variant"], "case": task["case"], "output": out_path,
           "fit_cmd": " ".join(shlex.quote(c) for c in fit)}
    rc, so, se, dt = run(fit)
    res["seconds"] = dt
    res["fit_rc"] = rc
    if rc != 0:
        res["status"] = "crash"
        res["error"] = "fit exit %d: %s" % (rc, (se.strip().splitlines() or [""])[-1])
        return res
    cmp_cmd = [args.binary, "compare", "--gold", os.path.join(case_dir, "gold.glb"),
               "--result", out_path, "--json"]
    rc, so, se, _ = run(cmp_cmd)
    res["compare_rc"] = rc
    try:
        res["compare"] = json.loads(so)
    except ValueError:
        res["compare"] = None
    if rc != 0 or res["compare"] is None:
        res["status"] = "crash"
        res["error"] = "compare exit %d: %s" % (rc, (se.strip().splitlines() or [""])[-1])
        return res
    if se.strip():
        res["compare_stderr"] = se.strip()
    res["status"] = "ok"
    if task.get("score_py"):
        sc = [args.score_python, task["score_py"], case_dir, out_path, "--json"]
        rc, so, se, _ = run(sc)
        res["score_py_rc"] = rc
        try:
            res["score_py"] = json.loads(so[so.index("{"):]) if "{" in so else None
        except ValueError:
            res["score_py"] = None
        if rc != 0 or res["score_py"] is None:
            res["status"] = "crash"
            res["error"] = "score.py exit %d: %s" % (rc, (se.strip().splitlines() or [""])[-1])
    return res


def fmt(x, spec="%.2f"):
    return "n/a" if x is None else spec % x


def mean(xs):
    xs = [x for x in xs if x is not None]
    return sum(xs) / len(xs) if xs else None


def main():
    args = parse_args()
    args.binary = os.path.abspath(args.binary)
    if not (os.path.isfile(args.binary) and os.access(args.binary, os.X_OK)):
        print("accuracy.py: error: %s: not an executable maskle binary" % args.binary, file=sys.stderr)
        return 2
    if args.fit_threads is None:
        args.fit_threads = max(1, (os.cpu_count() or 1) // args.jobs)
    if not os.path.isdir(args.cases):
        print("accuracy.py: skip the benchmark cases: %s is not present (set MASKLE_BENCH_DIR); "
              "only the project's examples run" % args.cases, file=sys.stderr)
    cases = find_cases(args.cases)
    if not cases:
        print("accuracy.py: error: %s: no cases (folders with face.glb, markers.json, gold.glb)"
              % args.cases, file=sys.stderr)
        return 2
    score_py = args.score_py or os.path.join(os.path.dirname(os.path.abspath(args.cases)), "score.py")
    if args.check_scorer and not os.path.isfile(score_py):
        print("accuracy.py: error: %s: reference scorer not found" % score_py, file=sys.stderr)
        return 2
    extra = shlex.split(args.extra_args)
    bento_maskle = args.bento_maskle if os.path.isfile(args.bento_maskle) else None

    tmp = None
    if args.out_dir:
        out_dir = os.path.abspath(args.out_dir)
        os.makedirs(out_dir, exist_ok=True)
    else:
        out_dir = tmp = tempfile.mkdtemp(prefix="maskle-accuracy-")

    variants = ["maskle"] if args.only_default else ["maskle", "paper", "envelope"]
    tasks, skipped = [], {}
    for name, d, kind in cases:
        odir = os.path.join(out_dir, name.replace("/", "__"))
        os.makedirs(odir, exist_ok=True)
        maskle = args.default_maskle
        if is_bento(name):
            maskle = bento_maskle
        for v in variants:
            t = {"case": name, "case_dir": d, "variant": v, "out": os.path.join(odir, v + ".glb")}
            if v == "maskle":
                if maskle is None:
                    skipped[(name, v)] = "no %s" % os.path.relpath(args.bento_maskle, PROJECT)
                    continue
                t["fit_args"] = ["--maskle", maskle] + extra
                if args.check_scorer and os.path.isfile(os.path.join(d, "gold_weights.f32")):
                    t["score_py"] = score_py
            elif v == "paper":
                t["fit_args"] = ["--method", "paper", "--maskle", args.paper_maskle]
            else:
                if maskle is None:
                    skipped[(name, v)] = "no %s" % os.path.relpath(args.bento_maskle, PROJECT)
                    continue
                # The baseline unsmoothed, whatever smoothing the Maskle carries (unless --extra-args sets it).
                smooth = [] if "--smooth" in extra else ["--smooth", "0"]
                t["fit_args"] = ["--transfer", "envelope"] + smooth + ["--maskle", maskle] + extra
            tasks.append(t)
    # biggest faces first, for a better balance of the parallel runs
    size = {d: os.path.getsize(os.path.join(d, "face.glb")) for _, d, _ in cases}
    tasks.sort(key=lambda t: -size[t["case_dir"]])

    results = {}
    t_start = time.monotonic()
    with concurrent.futures.ThreadPoolExecutor(max_workers=args.jobs) as ex:
        futs = {ex.submit(job, args, t): t for t in tasks}
        for f in concurrent.futures.as_completed(futs):
            r = f.result()
            results[(r["case"], r["variant"])] = r
            if r["status"] != "ok":
                print("accuracy.py: %s %s: %s" % (r["case"], r["variant"], r["error"]), file=sys.stderr)
    total_wall = time.monotonic() - t_start

    def get(name, v, field):
        r = results.get((name, v))
        if not r or r["status"] != "ok" and not r.get("compare"):
            return None
        c = r.get("compare")
        return None if c is None else c.get(field)

    def cell_mean(name, v):
        if (name, v) in skipped:
            return None
        return get(name, v, "case_mean")

    crashed = [r for r in results.values() if r["status"] != "ok"]

    # ---- table ----
    print("maskle accuracy benchmark: %s, %d cases, -j %d processes x %d threads, %.1f s wall"
          % (os.path.relpath(args.binary, PROJECT) if args.binary.startswith(PROJECT) else args.binary,
             len(cases), args.jobs, args.fit_threads, total_wall))
    if extra:
        print("extra args for the default-method fits: %s" % " ".join(shlex.quote(e) for e in extra))
    print("Bento Maskle: %s" % (os.path.relpath(bento_maskle, PROJECT) if bento_maskle
                                else "n/a (%s missing)" % os.path.relpath(args.bento_maskle, PROJECT)))
    print()
    head = ["case", "vertices", "maskle mean %", "worst vertex (max abs diff)", "dominant agreement %",
            "seconds (a)", "paper-method mean %", "envelope mean %", "ratio (envelope / maskle)"]
    print("| " + " | ".join(head) + " |")
    print("|" + "|".join("---" for _ in head) + "|")
    rows = []
    for name, d, kind in cases:
        m = cell_mean(name, "maskle")
        mx = get(name, "maskle", "max_abs_diff")
        wv = get(name, "maskle", "worst_vertex")
        dom = get(name, "maskle", "dominant_agreement")
        nv = get(name, "maskle", "n_vertices")
        if nv is None:
            nv = get(name, "paper", "n_vertices") or get(name, "envelope", "n_vertices")
        if nv is None:
            try:
                nv = json.load(open(os.path.join(d, "case.json"))).get("vertex_count")
            except (OSError, ValueError):
                nv = None
        r_a = results.get((name, "maskle"))
        secs = r_a["seconds"] if r_a and r_a.get("compare") else None
        pm = cell_mean(name, "paper")
        em = cell_mean(name, "envelope")
        ratio = em / m if (em is not None and m) else None
        rows.append({"case": name, "kind": kind, "vertices": nv, "maskle_mean": m, "max_abs_diff": mx,
                     "worst_vertex": wv, "dominant_agreement": dom, "seconds": secs,
                     "paper_mean": pm, "envelope_mean": em, "ratio": ratio,
                     "scored_vertices": get(name, "maskle", "scored_vertices")})

        def status(v, s):
            r = results.get((name, v))
            if (name, v) in skipped:
                return "n/a"
            if v != "maskle" and args.only_default:
                return "-"
            if r and r["status"] != "ok" and r.get("compare") is None:
                return "CRASH"
            return s
        worst = "n/a" if mx is None else ("%.3f" % mx + ("" if wv is None else " (v%d)" % wv))
        print("| " + " | ".join([
            name, fmt(nv, "%d"),
            status("maskle", fmt(m)), status("maskle", worst),
            status("maskle", fmt(None if dom is None else 100 * dom, "%.1f")),
            status("maskle", fmt(secs, "%.2f")),
            status("paper", fmt(pm)), status("envelope", fmt(em)),
            status("envelope", fmt(ratio, "%.1fx"))]) + " |")

    mh = [r for r in rows if is_mh(r["case"], r["kind"])]
    bento = [r for r in rows if r["kind"] == "case" and is_bento(r["case"])]
    public = [r for r in rows if r["kind"] == "case"]
    mh_mean = mean(r["maskle_mean"] for r in mh)
    mh_all = mh and all(r["maskle_mean"] is not None for r in mh)
    mh_worst_row = max((r for r in mh if r["maskle_mean"] is not None),
                       key=lambda r: r["maskle_mean"], default=None)
    mh_env = mean(r["envelope_mean"] for r in mh)
    mh_paper = mean(r["paper_mean"] for r in mh)
    mh_ratio = mh_env / mh_mean if (mh_env is not None and mh_mean) else None
    print("| " + " | ".join([
        "**mean, %d mh_* cases**" % len(mh), "",
        "**%s**" % fmt(mh_mean), fmt(mean(r["max_abs_diff"] for r in mh), "%.3f"),
        fmt(None if mean(r["dominant_agreement"] for r in mh) is None
            else 100 * mean(r["dominant_agreement"] for r in mh), "%.1f"),
        fmt(mean(r["seconds"] for r in mh))] +
        (["-", "-", "-"] if args.only_default else [fmt(mh_paper), fmt(mh_env), fmt(mh_ratio, "%.1fx")])) + " |")
    print()
    print("MakeHuman (%d mh_* cases): maskle mean %s, worst case %s (%s); paper method mean %s; "
          "envelope mean %s; ratio %s"
          % (len(mh), fmt(mh_mean, "%.2f %%"), fmt(mh_worst_row and mh_worst_row["maskle_mean"], "%.2f %%"),
             mh_worst_row["case"] if mh_worst_row else "n/a", fmt(mh_paper, "%.2f %%"),
             fmt(mh_env, "%.2f %%"), fmt(mh_ratio, "%.1fx")))
    for r in bento:
        print("Bento %s: maskle %s; paper method %s; envelope %s; ratio %s"
              % (r["case"], fmt(r["maskle_mean"], "%.2f %%"), fmt(r["paper_mean"], "%.2f %%"),
                 fmt(r["envelope_mean"], "%.2f %%"), fmt(r["ratio"], "%.1fx")))
    if not bento:
        print("Bento: no bento* case")

    # ---- both metrics: weight error and deformation error per method ----
    def deform(name, v, field):
        if (name, v) in skipped:
            return None
        d = get(name, v, "deformation")
        return None if d is None else d.get(field)

    methods = [("maskle", "default")] + ([] if args.only_default else [("paper", "paper"), ("envelope", "envelope")])
    print()
    print("Weight error (facial mean %) and deformation error (the four standard poses, mm and % of the "
          "face size; docs/algorithms/compare.md) per method:")
    print()
    head2 = ["case"]
    for _, label in methods:
        head2 += ["%s weight %%" % label, "%s mean mm" % label, "%s p95 mm" % label, "%s mean %%" % label]
    print("| " + " | ".join(head2) + " |")
    print("|" + "|".join("---" for _ in head2) + "|")
    for r in rows:
        name = r["case"]
        r["deformation"] = {v: {"mean_mm": deform(name, v, "mean_mm"), "p95_mm": deform(name, v, "p95_mm"),
                                "mean_pct": deform(name, v, "mean_pct")} for v, _ in methods}
        cells = [name]
        for v, _ in methods:
            d = r["deformation"][v]
            cells += [fmt(cell_mean(name, v)), fmt(d["mean_mm"], "%.3f"), fmt(d["p95_mm"], "%.3f"),
                      fmt(d["mean_pct"], "%.3f")]
        print("| " + " | ".join(cells) + " |")
    for label, agg in (("mean", mean), ("worst", lambda xs: max((x for x in xs if x is not None), default=None))):
        cells = ["**%s, %d mh_* cases**" % (label, len(mh))]
        for v, _ in methods:
            cells += [fmt(agg(cell_mean(r["case"], v) for r in mh)),
                      fmt(agg(r["deformation"][v]["mean_mm"] for r in mh), "%.3f"),
                      fmt(agg(r["deformation"][v]["p95_mm"] for r in mh), "%.3f"),
                      fmt(agg(r["deformation"][v]["mean_pct"] for r in mh), "%.3f")]
        print("| " + " | ".join(cells) + " |")

    # ---- targets ----
    # ratio: mean envelope / mean maskle over the public cases where both exist (mh and bento)
    both = [r for r in public if r["maskle_mean"] is not None and r["envelope_mean"] is not None]
    all_ratio = (mean(r["envelope_mean"] for r in both) / mean(r["maskle_mean"] for r in both)
                 if both and mean(r["maskle_mean"] for r in both) else None)
    min_ratio_row = min((r for r in both if r["ratio"] is not None), key=lambda r: r["ratio"], default=None)

    def verdict(ok, n_have, n_all):
        if n_have == 0:
            return "MISS (n/a)"
        v = "PASS" if ok else "MISS"
        return v if n_have == n_all else "%s (only %d of %d cases ran)" % (v, n_have, n_all)
    targets = []
    n_mh = sum(1 for r in mh if r["maskle_mean"] is not None)
    targets.append(("MakeHuman mean <= %.1f %%" % TARGET_MH_MEAN, fmt(mh_mean),
                    verdict(mh_mean is not None and mh_mean <= TARGET_MH_MEAN, n_mh, len(mh))))
    wv = mh_worst_row["maskle_mean"] if mh_worst_row else None
    targets.append(("MakeHuman worst case <= %.1f %%" % TARGET_MH_WORST,
                    "%s (%s)" % (fmt(wv), mh_worst_row["case"]) if mh_worst_row else "n/a",
                    verdict(wv is not None and wv <= TARGET_MH_WORST, n_mh, len(mh))))
    for r in bento:
        v = r["maskle_mean"]
        targets.append(("%s <= %.1f %%" % (r["case"], TARGET_BENTO), fmt(v),
                        verdict(v is not None and v <= TARGET_BENTO, int(v is not None), 1)))
    if not args.only_default:
        targets.append(("ratio envelope / maskle >= %.0fx (mean envelope / mean maskle, public cases)"
                        % TARGET_RATIO,
                        "%s (lowest case %s: %s)" % (fmt(all_ratio, "%.1fx"),
                                                     min_ratio_row["case"] if min_ratio_row else "n/a",
                                                     fmt(min_ratio_row and min_ratio_row["ratio"], "%.1fx")),
                        verdict(all_ratio is not None and all_ratio >= TARGET_RATIO, len(both), len(public))))
    print()
    print("Targets:")
    for t, v, s in targets:
        print("- %s: %s  %s" % (t, v, s))

    # ---- scorer agreement ----
    scorer = None
    if args.check_scorer:
        diffs = []
        print()
        print("Scorer check (maskle compare vs %s, case_mean of the (a) outputs):" % score_py)
        print()
        print("| case | compare case_mean | score.py case_mean | abs diff | compare max_abs_diff | "
              "score.py max_abs_diff | compare dominant % | score.py dominant % |")
        print("|---|---|---|---|---|---|---|---|")
        for name, d, kind in cases:
            r = results.get((name, "maskle"))
            if not r:
                continue
            c, s = r.get("compare"), r.get("score_py")
            if s is None or c is None:
                why = ("no gold_weights.f32 (not scored by score.py)"
                       if not os.path.isfile(os.path.join(d, "gold_weights.f32")) else "score.py failed")
                print("| %s | %s | %s | | | | | |" % (name, fmt(c and c.get("case_mean"), "%.4f"), why))
                continue
            dd = abs(c["case_mean"] - s["case_mean"])
            diffs.append((dd, name))
            print("| %s | %.4f | %.4f | %.4f | %.4f | %.4f | %.2f | %.2f |" % (
                name, c["case_mean"], s["case_mean"], dd, c["max_abs_diff"], s["max_abs_diff"],
                100 * c["dominant_agreement"], 100 * s["dominant_agreement"]))
        worst = max(diffs) if diffs else None
        print()
        if worst:
            print("max |compare - score.py| case_mean: %.4f (%s) over %d cases: %s (tolerance %.2f)"
                  % (worst[0], worst[1], len(diffs),
                     "AGREE" if worst[0] <= SCORER_TOLERANCE else "DISAGREE", SCORER_TOLERANCE))
        else:
            print("no case scored by both")
        scorer = {"score_py": score_py, "tolerance": SCORER_TOLERANCE,
                  "max_abs_diff_case_mean": worst[0] if worst else None,
                  "worst_case": worst[1] if worst else None,
                  "agree": bool(worst and worst[0] <= SCORER_TOLERANCE),
                  "per_case": {n: dd for dd, n in diffs}}

    if crashed:
        print()
        print("CRASHED RUNS: %d" % len(crashed))
        for r in sorted(crashed, key=lambda r: (r["case"], r["variant"])):
            print("- %s %s: %s\n  %s" % (r["case"], r["variant"], r["error"], r["fit_cmd"]))

    if args.json:
        doc = {"binary": args.binary, "cases_dir": os.path.abspath(args.cases), "jobs": args.jobs,
               "fit_threads": args.fit_threads, "extra_args": extra, "only_default": args.only_default,
               "bento_maskle": bento_maskle, "wall_seconds": total_wall,
               "rows": rows,
               "summary": {"mh_cases": len(mh), "mh_mean": mh_mean,
                           "mh_worst": wv, "mh_worst_case": mh_worst_row["case"] if mh_worst_row else None,
                           "mh_paper_mean": mh_paper, "mh_envelope_mean": mh_env, "mh_ratio": mh_ratio,
                           "bento": {r["case"]: r["maskle_mean"] for r in bento},
                           "ratio_public": all_ratio},
               "targets": [{"target": t, "value": v, "verdict": s} for t, v, s in targets],
               "scorer_check": scorer,
               "skipped": ["%s %s: %s" % (k[0], k[1], v) for k, v in sorted(skipped.items())],
               "runs": [results[k] for k in sorted(results)],
               "crashed": len(crashed)}
        with open(args.json, "w") as f:
            json.dump(doc, f, indent=1, sort_keys=True)
            f.write("\n")
    if tmp:
        shutil.rmtree(tmp, ignore_errors=True)
    return 1 if crashed else 0


if __name__ == "__main__":
    sys.exit(main())
