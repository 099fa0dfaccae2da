#!/usr/bin/python3
"""Coarser Bento heads the bench does not have: the bench's Ruth2 case simplified.

usage: make_bento_simplified.py [--out DIR] [--gltf-transform PATH] [--ratios 0.6,0.8]

Reads MASKLE_BENCH_DIR/cases/bento_ruth2 (default ../shared/bench beside the checkout) and, per
ratio, simplifies its gold.glb with `gltf-transform simplify --ratio R --error 1` (meshoptimizer's
edge collapses: the surviving vertices keep their positions and their gold weights), then writes a
case folder in the bench's format into --out (default $TMPDIR/maskle-bento-simplified/cases):
gold.glb (the simplified gold), face.glb (the same meshes without the skin), markers.json (each
marker moved to the surviving vertex nearest its original; the moves are printed) and LICENSE.md.
The heads are the Ruth2 artist's weights on a coarser mesh (60 % and 80 % of the vertices): they
test the mesh's resolution, not another artist, and their vertices are a subset of the Ruth2
mesh's, as a Maskle cut from Ruth2's are.

The output derives from the Ruth2 mesh (AGPL-3.0-or-later, see the case's LICENSE.md); it is
written to a temporary folder for the benchmark and is not part of the project.
Python 3 standard library and numpy; gltf-transform from tests/e2e/node_modules (npm ci there).
"""
import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile

import numpy as np

PROJECT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BENCH = os.path.abspath(os.environ.get("MASKLE_BENCH_DIR", os.path.join(PROJECT, "..", "shared", "bench")))
SOURCE = os.path.join(BENCH, "cases", "bento_ruth2")
sys.path.insert(0, BENCH)
import glb  # noqa: E402  (the bench's own glTF reader and writer)


def meshes(gltf):
    """(name, positions, triangles) of every mesh's first primitive."""
    out = []
    for m in gltf.json["meshes"]:
        p = m["primitives"][0]
        out.append((m.get("name", ""), gltf.accessor(p["attributes"]["POSITION"]),
                    gltf.accessor(p["indices"]).reshape(-1, 3)))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=os.path.join(tempfile.gettempdir(), "maskle-bento-simplified", "cases"))
    ap.add_argument("--gltf-transform", default=os.path.join(PROJECT, "tests", "e2e", "node_modules", ".bin",
                                                             "gltf-transform"))
    ap.add_argument("--ratios", default="0.6,0.8")
    a = ap.parse_args()
    source = meshes(glb.load(os.path.join(SOURCE, "gold.glb")))
    face0 = max(source, key=lambda m: len(m[1]))[1]
    markers = json.load(open(os.path.join(SOURCE, "markers.json")))["markers"]
    for ratio in a.ratios.split(","):
        d = os.path.join(a.out, "bento_simplified_" + ratio)
        os.makedirs(d, exist_ok=True)
        subprocess.run([a.gltf_transform, "simplify", os.path.join(SOURCE, "gold.glb"), os.path.join(d, "gold.glb"),
                        "--ratio", ratio, "--error", "1"], check=True, stdout=subprocess.DEVNULL)
        simplified = meshes(glb.load(os.path.join(d, "gold.glb")))
        b = glb.GltfBuilder("maskle bench/make_bento_simplified.py")
        for name, p, t in simplified:
            b.node(name, mesh=b.mesh(name, p, t, normals=glb.smooth_normals(p, t)))
        b.write(os.path.join(d, "face.glb"))
        face = max(simplified, key=lambda m: len(m[1]))[1]
        moved = {}
        for k, v in markers.items():
            dist = np.linalg.norm(face - face0[v], axis=1)
            markers_v = int(dist.argmin())
            moved[k] = markers_v
            if dist.min() > 0:
                print(f"{ratio}: {k} moved {dist.min() * 1000:.1f} mm to a surviving vertex")
        json.dump({"markers": moved}, open(os.path.join(d, "markers.json"), "w"), indent=2)
        shutil.copy(os.path.join(SOURCE, "LICENSE.md"), d)
        print(f"{d}: {len(face)} of {len(face0)} face vertices")


if __name__ == "__main__":
    main()
