#!/usr/bin/python3
"""Build held-out MakeHuman validation cases in the maskle benchmark's case format.

usage: make_validation_cases.py [--out DIR] [--no-verify] [--only NAME ...]

Reads only the benchmark's folder MASKLE_BENCH_DIR (its glb.py and cases; default ../shared/bench
beside the checkout) and its sibling data-src, MASKLE_BENCH_DIR/../data-src (makehuman/: base mesh,
default rig weights, skeleton, targets). Follows the recipe of the benchmark's README
(MASKLE_BENCH_DIR/README.md), "MakeHuman cases":
- targets applied to all 19158 base vertices (new = base + sum amount x offset, decimetres);
- neck cut decided on the UNMORPHED base mesh: keep a body quad (all four indices < 13380) when all
  four corners have y > 5.30 dm and |x| < 1.50 dm; kept vertices re-indexed in original order;
- triangulation quad (a, b, c, d) -> (a, b, c), (a, c, d); scale 0.1 to metres;
- gold weights: default_weights.mhw grouped as data-src README 1.5, renormalised per row;
- joints: head of each group's main bone (mean of the joint's vertex list in default.mhskel,
  on the morphed mesh) x 0.1;
- face.glb (POSITION, smooth area-weighted NORMAL, indices), gold.glb (root joint "rest" with 7
  children, top-4 weights), markers.json (README base indices remapped), case.json.

By default it first regenerates mh_neutral and mh_child into a temp dir and compares them with the
shipped cases (positions, markers, gold weights, joints); the build stops if they differ.
The validation cases use target combinations that no bench case uses (checked against every
shipped case.json's source.targets).
"""
import argparse
import json
import os
import sys
import tempfile

PROJECT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BENCH = os.path.abspath(os.environ.get("MASKLE_BENCH_DIR", os.path.join(PROJECT, "..", "shared", "bench")))
DATA = os.path.join(os.path.dirname(BENCH), "data-src", "makehuman")
if not (os.path.isfile(os.path.join(BENCH, "glb.py")) and os.path.isdir(DATA)):
    print(f"make_validation_cases.py: skip: needs the benchmark's folder {BENCH} (with glb.py; set "
          f"MASKLE_BENCH_DIR) and its sibling {DATA}", file=sys.stderr)
    sys.exit(0)
import numpy as np  # noqa: E402

sys.path.insert(0, BENCH)
import glb  # noqa: E402

GROUPS = ["rest", "upper_lip", "lower_lip", "mouth_corner_L", "mouth_corner_R", "brow_L", "brow_R", "jaw"]
MEMBERS = {
    "upper_lip": ["oris05", "oris03.L", "oris03.R"],
    "lower_lip": ["oris01", "oris07.L", "oris07.R"],
    "mouth_corner_L": ["levator05.L"],
    "mouth_corner_R": ["levator05.R"],
    "brow_L": ["oculi01.L"],
    "brow_R": ["oculi01.R"],
    "jaw": ["jaw"],
}
MAIN_BONE = {"rest": "head", "upper_lip": "oris05", "lower_lip": "oris01",
             "mouth_corner_L": "levator05.L", "mouth_corner_R": "levator05.R",
             "brow_L": "oculi01.L", "brow_R": "oculi01.R", "jaw": "jaw"}
MARKERS_BASE = {"mouth_corner_left": 7192, "mouth_corner_right": 432, "upper_lip_top": 455,
                "upper_lip_bottom": 474, "lower_lip_top": 493, "lower_lip_bottom": 492,
                "eye_left_inner": 7769, "eye_left_outer": 7754, "eye_right_inner": 1077,
                "eye_right_outer": 1062}
NBODY = 13380
NALL = 19158
BODY_PART = "head and neck: body quads with all corners y > 5.3 dm and |x| < 1.5 dm on the base mesh"
LICENSE = "CC0 1.0 (MakeHuman assets: base mesh hm08, default rig weights, targets)"

# Held-out validation faces. Every combination differs from the bench cases' source.targets.
# (mouth-upper/lowerlip-volume-incr were left out of the caricature: even alone at 0.7 they push the
# midline upper-lip contact vertex below the lower-lip one, i.e. the lips cross.)
VALIDATION = [
    ("val_asian_female", [("macrodetails/asian-female-young", 1.0)],
     "Asian female, 25 years (macrodetails corner): smaller, narrower face than the average."),
    ("val_jaw_wide_chin", [("chin/chin-jaw-drop-incr", 1.0), ("chin/chin-width-incr", 1.0),
                           ("chin/chin-height-incr", 1.0)],
     "Dropped jaw line, wide and tall chin (chin targets): changes the jaw/lower-lip region only."),
    ("val_pursed_cheeks", [("expression/units/caucasian/mouth-pursing", 1.0),
                           ("cheek/l-cheek-volume-incr", 1.0), ("cheek/r-cheek-volume-incr", 1.0)],
     "Pursed lips (expression shape target) with fuller cheeks: mouth narrowed and pushed forward."),
    ("val_brow_nose", [("eyebrows/eyebrows-angle-down", 1.0), ("eyebrows/eyebrows-trans-forward", 1.0),
                       ("nose/nose-trans-forward", 1.0), ("nose/nose-scale-vert-incr", 1.0)],
     "Brows angled down and pushed forward, nose longer and more forward: stresses the brow region."),
    ("val_smile", [("expression/units/caucasian/mouth-corner-puller", 1.0)],
     "Smile (expression shape target mouth-corner-puller): mouth corners pulled up and out."),
    ("val_caricature07", [("head/head-angle-out", 0.7), ("head/head-scale-horiz-incr", 0.7),
                          ("head/head-oval", 0.7), ("mouth/mouth-scale-vert-incr", 0.7),
                          ("mouth/mouth-trans-forward", 0.7), ("mouth/mouth-angles-down", 0.7),
                          ("mouth/mouth-scale-horiz-decr", 0.7)],
     "Mixed caricature at amount 0.7: wide oval head angled out, narrower, taller, forward mouth with down-turned corners."),
]


# ---------------------------------------------------------------------------------------- data
def load_base():
    V, F = [], []
    with open(os.path.join(DATA, "base.obj")) as f:
        for line in f:
            if line.startswith("v "):
                V.append([float(x) for x in line.split()[1:4]])
            elif line.startswith("f "):
                F.append([int(tok.split("/")[0]) - 1 for tok in line.split()[1:]])
    V = np.array(V, dtype=np.float64)
    assert V.shape == (NALL, 3), V.shape
    assert all(len(q) == 4 for q in F)
    return V, np.array(F, dtype=np.int64)


def load_target(name):
    path = os.path.join(DATA, "targets", name + ".target")
    idx, off = [], []
    with open(path) as f:
        for line in f:
            s = line.strip()
            if not s or s.startswith("#"):
                continue
            p = s.split()
            idx.append(int(p[0]))
            off.append([float(p[1]), float(p[2]), float(p[3])])
    return np.array(idx, dtype=np.int64), np.array(off, dtype=np.float64)


def morph(V, targets):
    out = V.copy()
    for name, amount in targets:
        idx, off = load_target(name)
        np.add.at(out, idx, amount * off)
    return out


def load_weights():
    with open(os.path.join(DATA, "default_weights.mhw")) as f:
        wd = json.load(f)["weights"]
    W = np.zeros((NALL, len(GROUPS)))
    facial = {b: GROUPS.index(g) for g, bs in MEMBERS.items() for b in bs}
    for bone, pairs in wd.items():
        col = facial.get(bone, 0)
        for vi, w in pairs:
            W[vi, col] += w
    return W


def load_skel():
    with open(os.path.join(DATA, "default.mhskel")) as f:
        sk = json.load(f)
    return sk


def joint_positions(Vm, sk):
    out = []
    for g in GROUPS:
        jname = sk["bones"][MAIN_BONE[g]]["head"]
        verts = sk["joints"][jname]
        out.append(Vm[np.array(verts, dtype=np.int64)].mean(axis=0) * 0.1)
    return np.array(out)


# ---------------------------------------------------------------------------------------- build
class Builder:
    def __init__(self):
        self.V, self.F = load_base()
        self.Wraw = load_weights()
        self.sk = load_skel()
        V, F = self.V, self.F
        body = (F < NBODY).all(axis=1)
        c = V[F]  # q x 4 x 3 on the unmorphed base
        keep = body & (c[:, :, 1] > 5.30).all(axis=1) & (np.abs(c[:, :, 0]) < 1.50).all(axis=1)
        self.quads = F[keep]
        self.kept = np.unique(self.quads)  # sorted = original order
        self.remap = -np.ones(NALL, dtype=np.int64)
        self.remap[self.kept] = np.arange(len(self.kept))
        q = self.remap[self.quads]
        self.T = np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]], axis=1).reshape(-1, 3)
        Wb = self.Wraw[:NBODY]
        facial_any = (Wb[:, 1:] > 0).any(axis=1)
        missing = np.setdiff1d(np.nonzero(facial_any)[0], self.kept)
        assert missing.size == 0, f"{missing.size} vertices with facial weight cut away"
        Wk = self.Wraw[self.kept]
        s = Wk.sum(axis=1, keepdims=True)
        assert (s > 0).all()
        self.W = Wk / s
        self.markers = {k: int(self.remap[v]) for k, v in MARKERS_BASE.items()}
        assert min(self.markers.values()) >= 0
        self.loops = self._loops()

    def _loops(self):
        """The lip contact loop (38 vertices, walked from 474 -> 7229) and the two lid-margin loops
        (28 each; left walked from 7749 -> 7747, right = its mirror by hm08.mirror), as quad edge
        loops on the body mesh, in the cut mesh's indices (data-src README 1.6)."""
        F = self.F[(self.F < NBODY).all(axis=1)]
        quads_of, nbr = {}, {}
        for qi, q in enumerate(F.tolist()):
            for k in range(4):
                quads_of.setdefault(q[k], []).append(qi)
                a, b = q[k], q[(k + 1) % 4]
                nbr.setdefault(a, set()).add(b)
                nbr.setdefault(b, set()).add(a)

        def walk(u, v):
            loop = [u]
            while v != loop[0]:
                loop.append(v)
                share = set()
                for qi in quads_of[v]:
                    if u in F[qi]:
                        share |= set(F[qi].tolist())
                nxt = [w for w in nbr[v] if w not in share]
                assert len(nxt) == 1 and len(loop) < 200, (v, nxt)
                u, v = v, nxt[0]
            return loop

        mirror = {}
        with open(os.path.join(DATA, "hm08.mirror")) as f:
            for line in f:
                p = line.split()
                if len(p) >= 2:
                    mirror[int(p[0])] = int(p[1])
        lip = walk(474, 7229)
        eye_l = walk(7749, 7747)
        eye_r = walk(mirror[7749], mirror[7747])
        assert (len(lip), len(eye_l), len(eye_r)) == (38, 28, 28)
        for k in ("mouth_corner_left", "mouth_corner_right", "upper_lip_bottom", "lower_lip_top"):
            assert MARKERS_BASE[k] in lip, k
        assert MARKERS_BASE["eye_left_inner"] in eye_l and MARKERS_BASE["eye_left_outer"] in eye_l
        assert MARKERS_BASE["eye_right_inner"] in eye_r and MARKERS_BASE["eye_right_outer"] in eye_r
        return {n: self.remap[np.array(l)] for n, l in (("lip", lip), ("eye_l", eye_l), ("eye_r", eye_r))}

    def build(self, name, targets, description, outdir):
        Vm = morph(self.V, targets)
        P = Vm[self.kept] * 0.1
        T = self.T
        J = joint_positions(Vm, self.sk)
        N = glb.smooth_normals(P, T)
        d = os.path.join(outdir, name)
        os.makedirs(d, exist_ok=True)
        # face.glb
        g = glb.GltfBuilder()
        m = g.mesh("face", P, T, normals=N)
        g.node("face", mesh=m)
        g.write(os.path.join(d, "face.glb"))
        # gold.glb
        gg = glb.build_skinned(P, T, self.W, J, GROUPS, normals=N, skin_name="maskle_gold")
        gg.write(os.path.join(d, "gold.glb"))
        # gold weights
        self.W.astype("<f4").tofile(os.path.join(d, "gold_weights.f32"))
        with open(os.path.join(d, "markers.json"), "w") as f:
            json.dump({"markers": self.markers}, f, indent=2)
            f.write("\n")
        mk = self.markers
        r4 = lambda a: [round(float(x), 4) for x in a]  # noqa: E731
        Pw = P.astype(np.float32).astype(np.float64)
        preview = {
            "vertices": int(len(P)),
            "bbox_world_min": r4(Pw.min(axis=0)),
            "bbox_world_max": r4(Pw.max(axis=0)),
            "vertices_with_facial_weight_gt_0.01": int((self.W[:, 1:] > 0.01).any(axis=1).sum()),
            "markers_world": {k: r4(Pw[i]) for k, i in mk.items()},
            "joints_world": {GROUPS[k]: r4(J[k]) for k in range(len(GROUPS))},
            "mouth_width": round(float(np.linalg.norm(Pw[mk["mouth_corner_left"]] - Pw[mk["mouth_corner_right"]])), 4),
            "left_is_plus_x_in_mesh_frame": bool(Pw[mk["mouth_corner_left"], 0] > 0 > Pw[mk["mouth_corner_right"], 0]
                                                 and Pw[mk["eye_left_outer"], 0] > 0 > Pw[mk["eye_right_outer"], 0]),
        }
        case = {
            "source": {
                "data_src_files": ["makehuman/base.obj", "makehuman/default_weights.mhw", "makehuman/default.mhskel"]
                + [f"makehuman/targets/{t}.target" for t, _ in targets],
                "targets": [{"target": t, "amount": float(a)} for t, a in targets],
                "body_part": BODY_PART,
            },
            "units": "metres",
            "license": LICENSE,
            "description": description,
            "name": name,
            "vertex_count": int(len(P)),
            "triangle_count": int(len(T)),
            "gold_columns": GROUPS,
            "preview": preview,
            "validation": {"held_out": True, "generator": "maskle bench/make_validation_cases.py"},
        }
        with open(os.path.join(d, "case.json"), "w") as f:
            json.dump(case, f, indent=2)
            f.write("\n")
        return d, P, J


# ---------------------------------------------------------------------------------------- checks
def read_case(d):
    face = glb.load(os.path.join(d, "face.glb"))
    _, _, P, T = glb.first_mesh_node(face)
    W = np.fromfile(os.path.join(d, "gold_weights.f32"), dtype="<f4").reshape(-1, 8).astype(np.float64)
    with open(os.path.join(d, "markers.json")) as f:
        mk = json.load(f)["markers"]
    gold = glb.load(os.path.join(d, "gold.glb"))
    wm = gold.world_matrices()
    names = [n.get("name") for n in gold.json["nodes"]]
    J = np.array([wm[names.index(g)][:3, 3] for g in GROUPS])
    return P, T, W, mk, J


def verify_against_shipped(builder):
    tmp = tempfile.mkdtemp(prefix="maskle-val-verify-")
    ok = True
    for name in ("mh_neutral", "mh_child"):
        src = os.path.join(BENCH, "cases", name)
        with open(os.path.join(src, "case.json")) as f:
            c = json.load(f)
        targets = [(t["target"], t["amount"]) for t in c["source"]["targets"]]
        d, _, _ = builder.build(name, targets, c["description"], tmp)
        P0, T0, W0, m0, J0 = read_case(src)
        P1, T1, W1, m1, J1 = read_case(d)
        dp = float(np.abs(P0 - P1).max()) if P0.shape == P1.shape else float("inf")
        dw = float(np.abs(W0 - W1).max()) if W0.shape == W1.shape else float("inf")
        dj = float(np.abs(J0 - J1).max())
        tri_eq = T0.shape == T1.shape and bool((T0 == T1).all())
        face_bytes = open(os.path.join(src, "face.glb"), "rb").read() == open(os.path.join(d, "face.glb"), "rb").read()
        gold_bytes = open(os.path.join(src, "gold.glb"), "rb").read() == open(os.path.join(d, "gold.glb"), "rb").read()
        wbytes = open(os.path.join(src, "gold_weights.f32"), "rb").read() == open(os.path.join(d, "gold_weights.f32"), "rb").read()
        good = dp <= 1e-6 and dw <= 1e-6 and m0 == m1 and tri_eq and dj <= 1e-6
        ok &= good
        print(f"verify {name}: N={len(P1)} T={len(T1)} max|dpos|={dp:.2e} max|dW|={dw:.2e} max|djoint|={dj:.2e} "
              f"triangles_equal={tri_eq} markers_equal={m0 == m1} bytes_equal(face/gold/f32)="
              f"{face_bytes}/{gold_bytes}/{wbytes} -> {'OK' if good else 'MISMATCH'}")
    return ok


def check_case(d, loops):
    P, T, W, mk, J = read_case(d)
    msgs = []
    ok = True
    assert abs(W.sum(axis=1) - 1).max() < 1e-6
    for side, col in (("left", 3), ("right", 4)):
        w = W[mk[f"mouth_corner_{side}"]]
        good = int(np.argmax(w)) == col and w[1] >= 0.1 and w[2] >= 0.1
        ok &= good
        msgs.append(f"corner_{side} corner={w[col]:.3f} up={w[1]:.3f} lo={w[2]:.3f}")
    for k in ("upper_lip_top", "upper_lip_bottom"):
        good = int(np.argmax(W[mk[k]])) == 1
        ok &= good
        msgs.append(f"{k} up={W[mk[k], 1]:.3f}")
    for k in ("lower_lip_top", "lower_lip_bottom"):
        good = int(np.argmax(W[mk[k]])) == 2
        ok &= good
        msgs.append(f"{k} lo={W[mk[k], 2]:.3f}")
    # geometry sanity: left is +x, midline markers on x = 0, lips ordered top to bottom
    x = lambda k: P[mk[k], 0]  # noqa: E731
    y = lambda k: P[mk[k], 1]  # noqa: E731
    geo = (x("mouth_corner_left") > 0 > x("mouth_corner_right") and x("eye_left_inner") > 0 > x("eye_right_inner")
           and abs(x("eye_left_outer")) > abs(x("eye_left_inner"))
           and max(abs(x(k)) for k in ("upper_lip_top", "upper_lip_bottom", "lower_lip_top", "lower_lip_bottom")) < 1e-6
           and y("upper_lip_top") > y("upper_lip_bottom") >= y("lower_lip_top") - 1e-3 > y("lower_lip_bottom") - 1e-3)
    ok &= bool(geo)
    # markers still at the extremes of their loops on the morphed face (within 1 mm; the README's
    # ties: the corner neighbours 7191/431 are within 1 mm, 7769/7770 tie at the inner canthus)
    ext = {"mouth_corner_left": ("lip", +1), "mouth_corner_right": ("lip", -1),
           "eye_left_inner": ("eye_l", -1), "eye_left_outer": ("eye_l", +1),
           "eye_right_inner": ("eye_r", +1), "eye_right_outer": ("eye_r", -1)}
    worst = 0.0
    for k, (ln, sgn) in ext.items():
        xs = sgn * P[loops[ln], 0]
        gap_k = float(xs.max() - sgn * P[mk[k], 0])
        worst = max(worst, gap_k)
    loop_ok = worst <= 1e-3
    ok &= loop_ok
    msgs.append(f"loop_extremes={'ok' if loop_ok else 'BAD'} (worst {1000 * worst:.2f}mm)")
    msgs.append(f"geometry={'ok' if geo else 'BAD'} lip_gap={1000 * (y('upper_lip_bottom') - y('lower_lip_top')):.1f}mm "
                f"mouth_width={1000 * np.linalg.norm(P[mk['mouth_corner_left']] - P[mk['mouth_corner_right']]):.1f}mm")
    return ok, "; ".join(msgs)


def shipped_combos():
    out = {}
    for c in sorted(os.listdir(os.path.join(BENCH, "cases"))):
        p = os.path.join(BENCH, "cases", c, "case.json")
        if os.path.exists(p):
            with open(p) as f:
                src = json.load(f).get("source", {})
            out[c] = frozenset((t["target"], float(t["amount"])) for t in src.get("targets", []))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=os.path.join(tempfile.gettempdir(), "maskle-val", "cases"))
    ap.add_argument("--no-verify", action="store_true", help="skip regenerating mh_neutral/mh_child")
    ap.add_argument("--only", nargs="*", help="build only these validation case names")
    a = ap.parse_args()
    b = Builder()
    print(f"cut: {len(b.quads)} quads, {len(b.kept)} vertices, {len(b.T)} triangles")
    if not a.no_verify and not verify_against_shipped(b):
        print("verification against shipped cases FAILED; not building validation cases")
        return 1
    ships = shipped_combos()
    os.makedirs(a.out, exist_ok=True)
    allok = True
    for name, targets, desc in VALIDATION:
        if a.only and name not in a.only:
            continue
        for t, _ in targets:
            assert os.path.exists(os.path.join(DATA, "targets", t + ".target")), t
        combo = frozenset((t, float(am)) for t, am in targets)
        clash = [c for c, s in ships.items() if s == combo]
        assert not clash, f"{name} duplicates {clash}"
        d, P, J = b.build(name, targets, desc, a.out)
        ok, msg = check_case(d, b.loops)
        allok &= ok
        print(f"{name}: {'OK' if ok else 'CHECK FAILED'}: {msg}")
    return 0 if allok else 1


if __name__ == "__main__":
    sys.exit(main())
