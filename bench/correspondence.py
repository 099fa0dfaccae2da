#!/usr/bin/python3
"""How far the registration puts each Maskle vertex from where it belongs (docs/benchmarks.md).

The default Maskle is cut from the MakeHuman neutral head (examples/mh_neutral): each of its
vertices is a vertex of that mesh, at the same position. A face of the same mesh (the same vertex
count and order: the MakeHuman morphs of the bench and of bench/make_validation_cases.py) carries
its gold weights on those same vertices, so where each Maskle vertex belongs on it is known: on the
face vertex of the same index. For every such face in the cases folder this script fits the face
with the default method and its markers (the Python module, `Rig.fitted_maskle`) and prints the
correspondence error e = fitted position - true position, in face sizes S (eye centre to mouth
centre) and in millimetres:

  - mean |e|, its part along the face's normal at the true position and the part across it
    (tangential: the mask slid along the surface), the 95th percentile;
  - mean |e| by region of the neutral head: the mouth interior (behind the slit, between the
    corners), the band |h| < 0.3 S around the mouth (h: height above the mouth corners), the chin
    (h < -0.3 S) and above (h > 0.3 S);
  - with --grid CASE, the mean error of the front-facing Maskle vertices on a grid around the
    mouth, its components along the face's up and lateral axes (S/100; on front-facing vertices
    these are across the surface), to see which way the mask slid.

Maskle vertices whose error is over 0.15 S (parts inside the mouth the face has no surface near:
unmatched) are left out and counted.

  PYTHONPATH=build/python /usr/bin/python3 bench/correspondence.py [--cases DIR] [--grid mh_asian_male_old]
"""
import argparse
import json
import os
import sys

import numpy as np

from rswt_peer import MARKERS, read_face, vertex_normals  # the bench's reader of a face .glb (no node transforms)

PROJECT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BENCH_DIR = os.environ.get("MASKLE_BENCH_DIR", os.path.join(PROJECT, "..", "shared", "bench"))
UNMATCHED = 0.15  # face sizes


def frame(P, markers):
    """Mouth-corner midpoint, slit, up / lateral / forward axes and the face size S of the markers."""
    m = np.array([P[markers[k]] for k in MARKERS])
    mouth, eyes = m[:6].mean(0), m[6:].mean(0)
    size = np.linalg.norm(eyes - mouth)
    up = (eyes - mouth) / size
    lat = m[[0, 6, 7]].mean(0) - m[[1, 8, 9]].mean(0)
    lat -= up * (lat @ up)
    lat /= np.linalg.norm(lat)
    return dict(corners=m[[0, 1]].mean(0), slit=(m[3] + m[4]) / 2, up=up, lat=lat, fw=np.cross(lat, up),
                size=size, half_width=np.linalg.norm(m[0] - m[1]) / 2 / size)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--cases", default=os.path.join(BENCH_DIR, "cases"), help="folder of cases (face.glb, markers.json)")
    p.add_argument("--reference", default=os.path.join(PROJECT, "examples", "mh_neutral"),
                   help="the head the Maskle is cut from (face.glb, markers.json)")
    p.add_argument("--maskle", default=os.path.join(PROJECT, "maskles", "default.glb"))
    p.add_argument("--grid", default=None, help="a case to print the tangential error grid of")
    a = p.parse_args()
    import maskle

    ref_p, ref_t = read_face(os.path.join(a.reference, "face.glb"))
    ref_m = json.load(open(os.path.join(a.reference, "markers.json")))["markers"]
    mask_p, _ = read_face(a.maskle)
    # Each Maskle vertex's vertex on the reference head (exact positions: distance 0).
    source = np.empty(len(mask_p), np.int64)
    for i in range(0, len(mask_p), 256):
        d = ((mask_p[i:i + 256, None, :] - ref_p[None, :, :]) ** 2).sum(-1)
        source[i:i + 256] = d.argmin(1)
        if np.sqrt(d.min(1)).max() > 1e-6:
            sys.exit("correspondence: the Maskle's vertices are not vertices of the reference head")
    rf = frame(ref_p, ref_m)
    rel = (ref_p[source] - rf["corners"]) / rf["size"]
    h, lat = rel @ rf["up"], rel @ rf["lat"]
    ref_n = vertex_normals(ref_p, ref_t)[source]
    behind = ((ref_p[source] - rf["slit"]) / rf["size"]) @ rf["fw"]
    interior = (np.abs(lat) < 1.1 * rf["half_width"]) & (np.abs(h) < 0.35) & (behind < -0.02) & (ref_n @ rf["fw"] < 0.3)
    regions = [("mouth interior", interior), ("mouth band", ~interior & (np.abs(h) < 0.3)),
               ("chin", ~interior & (h <= -0.3)), ("above", ~interior & (h >= 0.3))]

    print("| face | mean S/100 | mm | tangential | normal | p95 | " + " | ".join(r for r, _ in regions) +
          " | unmatched |")
    print("|---|" + "---:|" * (6 + len(regions)))
    grid = None
    for case in sorted(os.listdir(a.cases)):
        d = os.path.join(a.cases, case)
        if not os.path.exists(os.path.join(d, "markers.json")):
            continue
        P, T = read_face(os.path.join(d, "face.glb"))
        if len(P) != len(ref_p):
            continue  # not the reference head's mesh: no known correspondence
        rig = maskle.fit(os.path.join(d, "face.glb"), markers=os.path.join(d, "markers.json"), maskle=a.maskle)
        size = rig.report["placement"]["face_size"]
        size_mm = size * 1000.0  # glTF units are metres
        e = (rig.fitted_maskle - P[source]) / size
        norm = np.linalg.norm(e, axis=1)
        ok = norm <= UNMATCHED
        n = vertex_normals(P, T)[source]
        along = np.abs((e * n).sum(1))
        across = np.linalg.norm(e - (e * n).sum(1)[:, None] * n, axis=1)
        cells = [f"{100 * norm[ok & s].mean():.2f}" for _, s in regions]
        mm = f"{norm[ok].mean() * size_mm:.2f}"
        print(f"| {case} | {100 * norm[ok].mean():.2f} | {mm} | {100 * across[ok].mean():.2f} | "
              f"{100 * along[ok].mean():.2f} | {100 * np.percentile(norm[ok], 95):.2f} | " + " | ".join(cells) +
              f" | {int((~ok).sum())} |")
        if case == a.grid:
            grid = (case, e, ok, frame(P, json.load(open(os.path.join(d, "markers.json")))["markers"]))
    if grid:
        case, e, ok, f = grid
        front = ok & (ref_n @ rf["fw"] > 0.3)
        print(f"\n{case}: mean error of front-facing Maskle vertices, S/100, as (up, lateral) components; "
              "rows: height above the mouth corners on the neutral head (S), columns: lateral (S, + = the face's left)")
        cols = np.arange(-0.6, 0.61, 0.1)
        print("| h \\ lateral | " + " | ".join(f"{c:+.1f}" for c in cols) + " |")
        print("|---|" + "---:|" * len(cols))
        for row in np.arange(0.3, -0.55, -0.1):
            out = []
            for c in cols:
                s = front & (np.abs(h - row) < 0.05) & (np.abs(lat - c) < 0.05)
                out.append(f"{100 * (e[s] @ f['up']).mean():+.0f}, {100 * (e[s] @ f['lat']).mean():+.0f}" if s.any() else "")
            print(f"| {row:+.1f} | " + " | ".join(out) + " |")


if __name__ == "__main__":
    main()
