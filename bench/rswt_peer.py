#!/usr/bin/python3
"""The peer Robust Skin Weights Transfer (Abdrashitov et al. 2023), reimplemented for the bench.

usage: rswt_peer.py --source CASE --targets CASE [CASE ...] [--smooth N] [--json FILE]

Transfers the gold weights of the case --source (gold_weights.f32 on its face.glb) to the face of
each target case and scores them against the target's gold like `maskle compare` (facial-bone mean
absolute weight difference over the vertices where the gold or the result has a facial weight
above 0.01, per bone, then the mean of the seven bones; all eight columns, no influence limit).
The method, as the paper describes it:
1. the source is aligned to the target by the least-squares similarity of their ten markers
   (Umeyama 1991; the paper assumes aligned meshes, the bench's heads are not);
2. every target vertex takes the barycentric weights of its closest point on the source surface
   when that point is within 5 % of the target's bounding-box diagonal and the normals there differ
   by at most 30 degrees;
3. the other vertices are inpainted: the weights minimising the biharmonic energy w' L M^-1 L w
   (cotangent Laplacian L, lumped mass M) with the matched vertices fixed, solved per column by
   conjugate gradients;
4. optionally (--smooth N) N rounds of uniform Laplacian smoothing (factor 0.5) on the inpainted
   vertices and the two rings of matched vertices around them;
5. clamped to [0, 1] and each row normalised.
The closest point is searched on the triangles around the 8 nearest source vertices (exact for the
heads here, whose triangles are small against the 5 % radius). Python 3 standard library and
numpy; reads the bench's cases (MASKLE_BENCH_DIR/cases, default ../shared/bench beside the
checkout) or any case folders given by path.
"""
import argparse
import json
import os
import struct
import sys

import numpy as np

PROJECT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BENCH = os.path.abspath(os.environ.get("MASKLE_BENCH_DIR", os.path.join(PROJECT, "..", "shared", "bench")))
MARKERS = ["mouth_corner_left", "mouth_corner_right", "upper_lip_top", "upper_lip_bottom", "lower_lip_top",
           "lower_lip_bottom", "eye_left_inner", "eye_left_outer", "eye_right_inner", "eye_right_outer"]
COMPONENT = {5121: np.uint8, 5123: np.uint16, 5125: np.uint32, 5126: np.float32}


def case_dir(name):
    return name if os.path.isdir(name) else os.path.join(BENCH, "cases", name)


def read_face(path):
    """Positions and triangles of the mesh of the first node with a mesh (the bench's face)."""
    data = open(path, "rb").read()
    length = struct.unpack_from("<I", data, 8)[0]
    off, doc, binary = 12, None, b""
    while off < length:
        clen, ctype = struct.unpack_from("<II", data, off)
        if ctype == 0x4E4F534A:
            doc = json.loads(data[off + 8:off + 8 + clen].decode("utf-8"))
        elif ctype == 0x004E4942:
            binary = data[off + 8:off + 8 + clen]
        off += 8 + clen

    def accessor(i, ncomp):
        a = doc["accessors"][i]
        v = doc["bufferViews"][a["bufferView"]]
        dt = np.dtype(COMPONENT[a["componentType"]])
        base = v.get("byteOffset", 0) + a.get("byteOffset", 0)
        stride = v.get("byteStride", dt.itemsize * ncomp)
        rows = [np.frombuffer(binary, dtype=dt, count=ncomp, offset=base + k * stride) for k in range(a["count"])]
        return np.array(rows)

    node = next(n for n in doc["nodes"] if "mesh" in n)
    prim = doc["meshes"][node["mesh"]]["primitives"][0]
    P = accessor(prim["attributes"]["POSITION"], 3).astype(np.float64)
    T = accessor(prim["indices"], 1).reshape(-1, 3).astype(np.int64)
    return P, T


def load_case(name):
    d = case_dir(name)
    P, T = read_face(os.path.join(d, "face.glb"))
    m = json.load(open(os.path.join(d, "markers.json")))["markers"]
    W = np.fromfile(os.path.join(d, "gold_weights.f32"), dtype="<f4").reshape(-1, 8).astype(np.float64)
    if len(W) != len(P):
        raise SystemExit("%s: gold_weights.f32 has %d rows for %d vertices" % (d, len(W), len(P)))
    return dict(name=os.path.basename(os.path.normpath(d)), P=P, T=T, W=W, markers=np.array([P[m[k]] for k in MARKERS]))


def vertex_normals(P, T):
    fn = np.cross(P[T[:, 1]] - P[T[:, 0]], P[T[:, 2]] - P[T[:, 0]])
    N = np.zeros_like(P)
    for k in range(3):
        np.add.at(N, T[:, k], fn)
    return N / np.maximum(np.linalg.norm(N, axis=1, keepdims=True), 1e-30)


def similarity(src, dst):
    """s, R, t with dst ~ s R src + t (Umeyama 1991)."""
    ms, md = src.mean(0), dst.mean(0)
    a, b = src - ms, dst - md
    U, D, Vt = np.linalg.svd(b.T @ a / len(src))
    S = np.eye(3)
    if np.linalg.det(U) * np.linalg.det(Vt) < 0:
        S[2, 2] = -1
    R = U @ S @ Vt
    s = np.trace(np.diag(D) @ S) / (a ** 2).sum(1).mean()
    return s, R, md - s * R @ ms


def closest_on_triangles(p, A, B, C):
    """Closest points of p (3,) on triangles (A, B, C: k x 3) and their barycentric coordinates."""
    ab, ac, ap = B - A, C - A, p - A
    n = np.cross(ab, ac)
    nn = np.maximum((n * n).sum(1), 1e-30)
    # Project onto the plane, then clamp the barycentric coordinates by testing the edges.
    q = p - ((ap * n).sum(1) / nn)[:, None] * n
    best_q, best_b, best_d = None, None, None
    cands = []
    v0, v1 = ab, ac
    v2 = q - A
    d00, d01, d11 = (v0 * v0).sum(1), (v0 * v1).sum(1), (v1 * v1).sum(1)
    d20, d21 = (v2 * v0).sum(1), (v2 * v1).sum(1)
    den = np.maximum(d00 * d11 - d01 * d01, 1e-30)
    v = (d11 * d20 - d01 * d21) / den
    w = (d00 * d21 - d01 * d20) / den
    u = 1 - v - w
    inside = (u >= 0) & (v >= 0) & (w >= 0)
    cands.append((np.where(inside[:, None], q, np.nan), np.stack([u, v, w], 1)))
    for (X, Y, i, j) in ((A, B, 0, 1), (B, C, 1, 2), (C, A, 2, 0)):
        e = Y - X
        t = np.clip(((p - X) * e).sum(1) / np.maximum((e * e).sum(1), 1e-30), 0, 1)
        qq = X + t[:, None] * e
        bb = np.zeros((len(A), 3))
        bb[:, i] = 1 - t
        bb[:, j] = t
        cands.append((qq, bb))
    for qq, bb in cands:
        d = np.linalg.norm(qq - p, axis=1)
        d = np.where(np.isnan(d), np.inf, d)
        if best_d is None:
            best_q, best_b, best_d = qq.copy(), bb.copy(), d
        else:
            better = d < best_d
            best_q[better], best_b[better], best_d[better] = qq[better], bb[better], d[better]
    return best_q, best_b, best_d


def cotan_laplacian(P, T):
    """Sparse cotangent Laplacian as COO arrays (rows, cols, values; L = sum, negative off the
    diagonal convention: L x = sum_j w_ij (x_j - x_i)) and the lumped (barycentric) mass."""
    rows, cols, vals = [], [], []
    mass = np.zeros(len(P))
    for k in range(3):
        i, j, o = T[:, k], T[:, (k + 1) % 3], T[:, (k + 2) % 3]
        u, v = P[i] - P[o], P[j] - P[o]
        cot = (u * v).sum(1) / np.maximum(np.linalg.norm(np.cross(u, v), axis=1), 1e-30)
        w = 0.5 * cot
        rows += [i, j, i, j]
        cols += [j, i, i, j]
        vals += [w, w, -w, -w]
    area = 0.5 * np.linalg.norm(np.cross(P[T[:, 1]] - P[T[:, 0]], P[T[:, 2]] - P[T[:, 0]]), axis=1)
    for k in range(3):
        np.add.at(mass, T[:, k], area / 3)
    return np.concatenate(rows), np.concatenate(cols), np.concatenate(vals), np.maximum(mass, 1e-30)


def spmv(r, c, v, x, n):
    return np.bincount(r, weights=v * x[c], minlength=n)


def inpaint(P, T, W, known, iters=3000):
    """Biharmonic inpainting of the rows of W not in `known` (boolean), per column, by CG on
    Q_uu x = -Q_uk w_k with Q = L M^-1 L."""
    n = len(P)
    r, c, v, mass = cotan_laplacian(P, T)
    Q = lambda x: spmv(r, c, v, spmv(r, c, v, x, n) / mass, n)  # noqa: E731
    U = ~known
    out = W.copy()
    if not U.any():
        return out
    for col in range(W.shape[1]):
        wk = np.where(known, W[:, col], 0.0)
        b = -Q(wk)[U]
        x = np.zeros(U.sum())
        full = np.zeros(n)

        def A(y):
            full[:] = 0
            full[U] = y
            return Q(full)[U]

        res = b - A(x)
        p = res.copy()
        rs = res @ res
        b2 = max(b @ b, 1e-300)
        for _ in range(iters):
            Ap = A(p)
            alpha = rs / max(p @ Ap, 1e-300)
            x += alpha * p
            res -= alpha * Ap
            rs_new = res @ res
            if rs_new < 1e-20 * b2:
                break
            p = res + (rs_new / rs) * p
            rs = rs_new
        out[U, col] = x
    return out


def rswt(src, dst, smooth=0):
    s, R, t = similarity(src["markers"], dst["markers"])
    Ps = (s * (R @ src["P"].T)).T + t
    Ts, Pt, Tt = src["T"], dst["P"], dst["T"]
    Nt = vertex_normals(Pt, Tt)
    fn = np.cross(Ps[Ts[:, 1]] - Ps[Ts[:, 0]], Ps[Ts[:, 2]] - Ps[Ts[:, 0]])
    fn /= np.maximum(np.linalg.norm(fn, axis=1, keepdims=True), 1e-30)
    incident = [[] for _ in range(len(Ps))]
    for f, tri in enumerate(Ts):
        for v in tri:
            incident[v].append(f)
    diag = np.linalg.norm(Pt.max(0) - Pt.min(0))
    W = np.zeros((len(Pt), 8))
    known = np.zeros(len(Pt), dtype=bool)
    chunk = 512
    for a in range(0, len(Pt), chunk):
        block = Pt[a:a + chunk]
        d2 = ((block[:, None, :] - Ps[None, :, :]) ** 2).sum(2)
        near = np.argpartition(d2, 8, axis=1)[:, :8]
        for k, p in enumerate(block):
            i = a + k
            faces = sorted({f for v in near[k] for f in incident[v]})
            if not faces:
                continue
            F = Ts[faces]
            q, bary, d = closest_on_triangles(p, Ps[F[:, 0]], Ps[F[:, 1]], Ps[F[:, 2]])
            j = int(np.argmin(d))
            if d[j] > 0.05 * diag or abs(fn[faces[j]] @ Nt[i]) < np.cos(np.radians(30)):
                continue
            W[i] = bary[j] @ src["W"][F[j]]
            known[i] = True
    W = inpaint(Pt, Tt, W, known)
    if smooth > 0 and (~known).any():
        nb = [set() for _ in range(len(Pt))]
        for x, y, z in Tt:
            nb[x] |= {y, z}
            nb[y] |= {x, z}
            nb[z] |= {x, y}
        region = ~known
        for _ in range(2):
            grow = region.copy()
            for v in np.nonzero(region)[0]:
                grow[list(nb[v])] = True
            region = grow
        idx = np.nonzero(region)[0]
        for _ in range(smooth):
            avg = np.array([W[list(nb[v])].mean(0) if nb[v] else W[v] for v in idx])
            W[idx] = 0.5 * W[idx] + 0.5 * avg
    W = np.clip(W, 0, 1)
    W /= np.maximum(W.sum(1, keepdims=True), 1e-30)
    return W, known.mean()


def score(gold, result):
    facial = slice(1, 8)
    m = (gold[:, facial] > 0.01).any(1) | (result[:, facial] > 0.01).any(1)
    per_bone = np.abs(gold[m][:, facial] - result[m][:, facial]).mean(0) * 100
    return float(per_bone.mean())


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--source", required=True)
    ap.add_argument("--targets", nargs="+", required=True)
    ap.add_argument("--smooth", type=int, default=0)
    ap.add_argument("--json")
    args = ap.parse_args()
    src = load_case(args.source)
    rows = []
    print("| source | target | matched %% | RSWT mean %% %s|" % ("(smoothed %d) " % args.smooth if args.smooth else ""))
    print("|---|---|---|---|")
    for name in args.targets:
        dst = load_case(name)
        W, matched = rswt(src, dst, args.smooth)
        sc = score(dst["W"], W)
        rows.append(dict(source=src["name"], target=dst["name"], matched=matched, mean=sc, smooth=args.smooth))
        print("| %s | %s | %.1f | %.2f |" % (src["name"], dst["name"], 100 * matched, sc), flush=True)
    if args.json:
        json.dump(rows, open(args.json, "w"), indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
