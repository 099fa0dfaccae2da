#!/usr/bin/python3
"""Where the weight error is: per face, per bone, and for each bone by region of the face.

For every MakeHuman case (mh_*) in $MASKLE_BENCH_DIR/cases (default <project>/../shared/bench)
it fits the face with the default method (`maskle fit`, the given markers), then reads the
result's and the gold's weights per vertex (the gold's untruncated gold_weights.f32; the bench's
reader glb.py and score.py from the bench folder, needing numpy) over the scored vertices (the
scoring rule of the bench README), and prints:

  1. the mean absolute error per bone (%), the case mean and the bone that carries most of it;
  2. for the worst bone of every face, the error by height band (signed distance from the mouth
     corners' midpoint along the face's up axis, eyes' midpoint minus mouth, in eye distances):
     each band's share of the bone's total error and its bias (mean of result - gold, %; negative:
     the result gives the bone too little weight there).

  /usr/bin/python3 bench/error_regions.py [--binary build/maskle] [--bone jaw]
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

PROJECT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BENCH_DIR = os.environ.get("MASKLE_BENCH_DIR", os.path.join(PROJECT, "..", "shared", "bench"))
BANDS = [(-9.0, -1.0), (-1.0, -0.6), (-0.6, -0.3), (-0.3, 0.0), (0.0, 0.3), (0.3, 9.0)]


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--binary", default=os.path.join(PROJECT, "build", "maskle"))
    p.add_argument("--bone", default=None, help="the bone to break down by region (default: each face's worst)")
    a = p.parse_args()
    cases_dir = os.path.join(BENCH_DIR, "cases")
    if not os.path.isdir(cases_dir):
        sys.exit(f"error_regions: no bench cases at {cases_dir} (set MASKLE_BENCH_DIR)")
    sys.path.insert(0, BENCH_DIR)
    import numpy as np
    import score as S

    cases = sorted(c for c in os.listdir(cases_dir) if c.startswith("mh_"))
    bones = list(S.FACIAL)
    with tempfile.TemporaryDirectory() as tmp:
        table, bands = [], []
        for case in cases:
            c = os.path.join(cases_dir, case)
            out = os.path.join(tmp, case + ".glb")
            subprocess.run([a.binary, "fit", "-q", "-j", "2", "-i", os.path.join(c, "face.glb"), "-m",
                            os.path.join(c, "markers.json"), "-o", out], check=True)
            gold = S.load_gold(c)
            res, info = S.result_weights(out, len(gold))
            P = info["positions"]
            mk = json.load(open(os.path.join(c, "markers.json")))
            mk = mk.get("markers", mk)
            at = lambda n: P[mk[n]]
            mouth = (at("mouth_corner_left") + at("mouth_corner_right")) / 2
            eyes = (at("eye_left_outer") + at("eye_right_outer")) / 2
            eye_distance = np.linalg.norm(at("eye_left_outer") - at("eye_right_outer"))
            up = (eyes - mouth) / np.linalg.norm(eyes - mouth)
            scored = (gold[:, 1:] > S.THRESH).any(1) | (res[:, 1:] > S.THRESH).any(1)
            err = {b: float(np.abs(res[scored, S.GROUPS.index(b)] - gold[scored, S.GROUPS.index(b)]).mean() * 100)
                   for b in bones}
            worst = max(err, key=err.get)
            table.append((case, float(np.mean(list(err.values()))), err, worst))
            bone = a.bone or worst
            j = S.GROUPS.index(bone)
            d = res[:, j] - gold[:, j]
            h = ((P - mouth) @ up) / eye_distance
            total = np.abs(d[scored]).sum()
            row = []
            for lo, hi in BANDS:
                s = scored & (h >= lo) & (h < hi)
                row.append((int(s.sum()), float(np.abs(d[s]).sum() / total) if total > 0 else 0.0,
                            float(d[s].mean() * 100) if s.any() else 0.0))
            bands.append((case, bone, row))

    print("| face | mean % | " + " | ".join(bones) + " | worst bone |")
    print("|---|---:|" + "---:|" * len(bones) + "---|")
    for case, mean, err, worst in sorted(table, key=lambda r: -r[1]):
        print(f"| {case} | {mean:.3f} | " + " | ".join(f"{err[b]:.2f}" for b in bones) + f" | {worst} |")
    print()
    print("Error of the bone by height band (eye distances from the mouth, + up): share of its error, bias %")
    print("| face | bone | " + " | ".join(f"[{lo:g}, {hi:g})" for lo, hi in BANDS) + " |")
    print("|---|---|" + "---:|" * len(BANDS))
    for case, bone, row in sorted(bands, key=lambda r: r[0]):
        print(f"| {case} | {bone} | " + " | ".join(f"{share:.2f} ({bias:+.1f})" for _, share, bias in row) + " |")


if __name__ == "__main__":
    main()
