// The inputs of markers_e2e.sh, made from the bundled example face: the face rotated (15 degrees
// about the vertical, 10 about the lateral axis), in centimetres and moved; the same face turned
// round (seen from behind); and a sphere of about a head's size (no face at all).
// Usage: node markers_inputs.js FACE.glb OUT_DIR
const fs = require('fs'), path = require('path');
const [src, out] = process.argv.slice(2);
const {readGlb, glb} = require('./glb.js');
// Rotation about y by a, then about x by b (degrees), as a 3x3 row-major matrix.
function rotation(a, b) {
  const ca = Math.cos(a * Math.PI / 180), sa = Math.sin(a * Math.PI / 180);
  const cb = Math.cos(b * Math.PI / 180), sb = Math.sin(b * Math.PI / 180);
  const ry = [ca, 0, sa, 0, 1, 0, -sa, 0, ca], rx = [1, 0, 0, 0, cb, -sb, 0, sb, cb];
  const m = new Array(9).fill(0);
  for (let r = 0; r < 3; r++)
    for (let c = 0; c < 3; c++)
      for (let k = 0; k < 3; k++) m[r * 3 + c] += rx[r * 3 + k] * ry[k * 3 + c];
  return m;
}
// Applies x -> scale * R x + shift to POSITION and R to NORMAL of every primitive; fixes min/max.
function transformed(face, R, scale, shift) {
  const doc = JSON.parse(JSON.stringify(face.doc)), bin = Buffer.from(face.bin);
  for (const mesh of doc.meshes)
    for (const prim of mesh.primitives)
      for (const [attr, isPos] of [['POSITION', true], ['NORMAL', false]]) {
        if (prim.attributes[attr] === undefined) continue;
        const acc = doc.accessors[prim.attributes[attr]], view = doc.bufferViews[acc.bufferView];
        const base = (view.byteOffset || 0) + (acc.byteOffset || 0), stride = view.byteStride || 12;
        const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
        for (let i = 0; i < acc.count; i++) {
          const o = base + i * stride, p = [0, 1, 2].map((k) => bin.readFloatLE(o + 4 * k));
          for (let r = 0; r < 3; r++) {
            let v = R[r * 3] * p[0] + R[r * 3 + 1] * p[1] + R[r * 3 + 2] * p[2];
            if (isPos) v = scale * v + shift[r];
            bin.writeFloatLE(v, o + 4 * r);
            const f = bin.readFloatLE(o + 4 * r);
            lo[r] = Math.min(lo[r], f); hi[r] = Math.max(hi[r], f);
          }
        }
        if (acc.min) { acc.min = lo; acc.max = hi; }
      }
  return glb(doc, bin);
}
// An icosphere (4 subdivisions) of radius r: POSITION, NORMAL, indices.
function sphere(r) {
  const t = (1 + Math.sqrt(5)) / 2;
  let v = [[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t], [0, -1, -t], [0, 1, -t],
           [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]].map((p) => { const l = Math.hypot(...p); return p.map((x) => x / l); });
  let f = [[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4], [11, 10, 2], [10, 7, 6],
           [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]];
  for (let s = 0; s < 4; s++) {
    const mid = new Map(), nf = [];
    const m = (a, b) => {
      const k = a < b ? a + ',' + b : b + ',' + a;
      if (!mid.has(k)) { const p = v[a].map((x, i) => x + v[b][i]), l = Math.hypot(...p); v.push(p.map((x) => x / l)); mid.set(k, v.length - 1); }
      return mid.get(k);
    };
    for (const [a, b, c] of f) { const ab = m(a, b), bc = m(b, c), ca = m(c, a); nf.push([a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]); }
    f = nf;
  }
  const n = v.length, bin = Buffer.alloc(n * 24 + f.length * 12);
  v.forEach((p, i) => p.forEach((x, k) => { bin.writeFloatLE(x * r, i * 12 + 4 * k); bin.writeFloatLE(x, n * 12 + i * 12 + 4 * k); }));
  f.forEach((t3, i) => t3.forEach((x, k) => bin.writeUInt32LE(x, n * 24 + i * 12 + 4 * k)));
  const doc = {asset: {version: '2.0'}, scene: 0, scenes: [{nodes: [0]}], nodes: [{mesh: 0, name: 'ball'}],
    meshes: [{primitives: [{attributes: {POSITION: 0, NORMAL: 1}, indices: 2}]}],
    bufferViews: [{buffer: 0, byteOffset: 0, byteLength: n * 12}, {buffer: 0, byteOffset: n * 12, byteLength: n * 12},
                  {buffer: 0, byteOffset: n * 24, byteLength: f.length * 12}],
    accessors: [{bufferView: 0, componentType: 5126, count: n, type: 'VEC3', min: [-r, -r, -r], max: [r, r, r]},
                {bufferView: 1, componentType: 5126, count: n, type: 'VEC3'},
                {bufferView: 2, componentType: 5125, count: f.length * 3, type: 'SCALAR'}]};
  return glb(doc, bin);
}
const face = readGlb(src);
fs.writeFileSync(path.join(out, 'rotated_cm.glb'), transformed(face, rotation(15, 10), 100, [12, -30, 7]));
fs.writeFileSync(path.join(out, 'from_behind.glb'), transformed(face, rotation(180, 0), 1, [0, 0, 0]));
fs.writeFileSync(path.join(out, 'sphere.glb'), sphere(0.1));
// Two spheres, two meshes: the search warns which mesh it picked, and a refusal prints only its error.
const two = readGlb(path.join(out, 'sphere.glb'));
two.doc.meshes.push(JSON.parse(JSON.stringify(two.doc.meshes[0])));
two.doc.nodes.push({mesh: 1, name: 'ball2', translation: [0.3, 0, 0]});
two.doc.scenes[0].nodes.push(1);
fs.writeFileSync(path.join(out, 'two_spheres.glb'), glb(two.doc, two.bin));
