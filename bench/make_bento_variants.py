#!/usr/bin/python3
"""Bento head shapes the bench does not have: smooth warps of the bench's Ruth2 case.

usage: make_bento_variants.py [--out DIR]

Reads MASKLE_BENCH_DIR/cases/bento_ruth2 (default ../shared/bench beside the checkout) and writes
one case folder per warp into --out (default $TMPDIR/maskle-bento/cases), in the bench's case
format: face.glb and gold.glb with every POSITION accessor (the face and its mouth interior)
moved by the same warp, the accessors' min/max rewritten, markers.json, gold_weights.f32 and
case.json copied (the same vertices, so the same marker indices and gold weights per vertex).
The joints are not moved: the weight error is what these cases measure; the deformation error
of `maskle compare` is not meaningful on them.

Each warp is a sum of smooth displacements in units of the head's face size S (mouth centre to
eye centre), centred on one feature: a wider or narrower mouth, a longer or shorter chin, a
larger nose, eyes set wider, a fuller lower face, with fixed amounts per variant. The shapes are
the Ruth2 artist's weights on new shapes: they test shape, not another artist.

The output derives from the Ruth2 mesh (AGPL-3.0-or-later, see the case's LICENSE.md); it is
written to a temporary folder for the benchmark and is not part of the project.
Python 3 standard library and numpy.
"""
import argparse
import json
import os
import shutil
import struct
import sys
import tempfile

import numpy as np

PROJECT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BENCH = os.path.abspath(os.environ.get("MASKLE_BENCH_DIR", os.path.join(PROJECT, "..", "shared", "bench")))
SOURCE = os.path.join(BENCH, "cases", "bento_ruth2")

# name -> feature amounts (fractions of S): mouth width, chin length, nose size, eye spacing,
# lower-face fullness.
VARIANTS = {
    "bento_wide_mouth": dict(mouth=0.18, chin=0.0, nose=0.0, eyes=0.0, full=0.0),
    "bento_long_chin": dict(mouth=0.0, chin=0.22, nose=0.05, eyes=0.0, full=0.0),
    "bento_narrow_mouth_short_chin": dict(mouth=-0.14, chin=-0.15, nose=0.0, eyes=0.05, full=0.0),
    "bento_full_face": dict(mouth=0.08, chin=0.1, nose=0.1, eyes=-0.04, full=0.12),
}


def read_glb(path):
    data = open(path, "rb").read()
    magic, _, length = struct.unpack_from("<4sII", data, 0)
    if magic != b"glTF":
        raise ValueError(path + ": not a GLB")
    off, doc, binary = 12, None, b""
    while off < length:
        clen, ctype = struct.unpack_from("<II", data, off)
        chunk = data[off + 8:off + 8 + clen]
        if ctype == 0x4E4F534A:
            doc = json.loads(chunk.decode("utf-8"))
        elif ctype == 0x004E4942:
            binary = bytearray(chunk)
        off += 8 + clen
    return doc, binary


def write_glb(path, doc, binary):
    js = json.dumps(doc, separators=(",", ":")).encode("utf-8")
    js += b" " * ((4 - len(js) % 4) % 4)
    binary = bytes(binary) + b"\0" * ((4 - len(binary) % 4) % 4)
    total = 12 + 8 + len(js) + 8 + len(binary)
    with open(path, "wb") as f:
        f.write(struct.pack("<4sII", b"glTF", 2, total))
        f.write(struct.pack("<II", len(js), 0x4E4F534A) + js)
        f.write(struct.pack("<II", len(binary), 0x004E4942) + binary)


def position_views(doc):
    """(accessor index, byte offset, stride, count) of every POSITION accessor, once each."""
    seen = []
    for mesh in doc["meshes"]:
        for prim in mesh["primitives"]:
            a = prim["attributes"]["POSITION"]
            if a in [s[0] for s in seen]:
                continue
            acc = doc["accessors"][a]
            view = doc["bufferViews"][acc["bufferView"]]
            base = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
            seen.append((a, base, view.get("byteStride", 12), acc["count"]))
    return seen


def frame(doc, binary, markers):
    """Mouth centre, eye centre and S of the face mesh (node 0's mesh, the first primitive)."""
    a, base, stride, count = position_views(doc)[0]
    P = np.array([struct.unpack_from("<3f", binary, base + i * stride) for i in range(count)])
    m = {k: P[v] for k, v in markers.items()}
    mouth = 0.25 * (m["mouth_corner_left"] + m["mouth_corner_right"] + m["upper_lip_bottom"] + m["lower_lip_top"])
    eyes = 0.25 * (m["eye_left_inner"] + m["eye_left_outer"] + m["eye_right_inner"] + m["eye_right_outer"])
    return mouth, eyes, float(np.linalg.norm(eyes - mouth))


def warp(P, mouth, eyes, S, amounts):
    """The warp of points P (N x 3, metres, +Y up, +Z front, x = 0 the midline)."""
    Q = P.copy()
    d = (P - mouth) / S
    g = lambda r2: np.exp(-r2)  # noqa: E731
    # Mouth width: x stretched around the mouth, fading above and below and sideways.
    wm = g((d[:, 1] / 0.35) ** 2 + (d[:, 0] / 0.9) ** 2)
    Q[:, 0] += amounts["mouth"] * (P[:, 0] - mouth[0]) * wm
    # Chin length: below the mouth, points move down, more the lower they are (to the jaw line).
    below = np.clip(-d[:, 1], 0.0, None)
    wc = (1.0 - np.exp(-(below / 0.6) ** 2)) * g((d[:, 0] / 1.1) ** 2)
    Q[:, 1] -= amounts["chin"] * S * wc
    # Nose size: around the nose (0.55 S above the mouth), scaled about its base.
    nose = mouth + np.array([0.0, 0.55 * S, 0.0])
    dn = (P - nose) / S
    wn = g((dn ** 2).sum(axis=1) / 0.3 ** 2)
    Q += amounts["nose"] * (P - nose) * wn[:, None]
    # Eye spacing: each eye region moved sideways.
    de = (P - eyes) / S
    we = g((de[:, 1] / 0.35) ** 2) * np.tanh(de[:, 0] / 0.3)
    Q[:, 0] += amounts["eyes"] * S * we
    # Lower-face fullness: the cheeks and chin pushed outward along x and forward.
    wf = g(((d[:, 1] + 0.4) / 0.6) ** 2) * g((d[:, 0] / 1.2) ** 2)
    Q[:, 0] += amounts["full"] * (P[:, 0] - mouth[0]) * wf
    Q[:, 2] += 0.3 * amounts["full"] * S * wf
    return Q


def warp_file(src, dst, mouth, eyes, S, amounts):
    doc, binary = read_glb(src)
    for a, base, stride, count in position_views(doc):
        P = np.array([struct.unpack_from("<3f", binary, base + i * stride) for i in range(count)])
        Q = warp(P, mouth, eyes, S, amounts).astype(np.float32)
        for i in range(count):
            struct.pack_into("<3f", binary, base + i * stride, *Q[i])
        doc["accessors"][a]["min"] = [float(v) for v in Q.min(axis=0)]
        doc["accessors"][a]["max"] = [float(v) for v in Q.max(axis=0)]
    write_glb(dst, doc, binary)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=os.path.join(tempfile.gettempdir(), "maskle-bento", "cases"))
    args = ap.parse_args()
    if not os.path.isdir(SOURCE):
        print("make_bento_variants.py: skip: no %s (set MASKLE_BENCH_DIR)" % SOURCE, file=sys.stderr)
        return 0
    markers = json.load(open(os.path.join(SOURCE, "markers.json")))["markers"]
    doc, binary = read_glb(os.path.join(SOURCE, "face.glb"))
    mouth, eyes, S = frame(doc, binary, markers)
    for name, amounts in VARIANTS.items():
        out = os.path.join(args.out, name)
        os.makedirs(out, exist_ok=True)
        for f in ("face.glb", "gold.glb"):
            warp_file(os.path.join(SOURCE, f), os.path.join(out, f), mouth, eyes, S, amounts)
        for f in ("markers.json", "gold_weights.f32", "LICENSE.md"):
            if os.path.exists(os.path.join(SOURCE, f)):
                shutil.copyfile(os.path.join(SOURCE, f), os.path.join(out, f))
        case = json.load(open(os.path.join(SOURCE, "case.json")))
        case["name"] = name
        case["description"] = "bento_ruth2 warped (make_bento_variants.py): " + json.dumps(amounts)
        json.dump(case, open(os.path.join(out, "case.json"), "w"), indent=1)
        print("%s: %s" % (out, amounts))
    return 0


if __name__ == "__main__":
    sys.exit(main())
