// Compares markers found on a face with the given ones: prints the largest distance between a
// found and a given marker vertex in % of the outer-eye distance, exits 1 above the bound.
// Usage: node markers_check.js FACE.glb GIVEN.json FOUND.json MAX_PERCENT
const fs = require('fs');
const [face, given, found, bound] = process.argv.slice(2);
const b = fs.readFileSync(face), jl = b.readUInt32LE(12);
const doc = JSON.parse(b.subarray(20, 20 + jl).toString()), bin = b.subarray(28 + jl);
const acc = doc.accessors[doc.meshes[doc.nodes.find((n) => n.mesh !== undefined).mesh].primitives[0].attributes.POSITION];
const view = doc.bufferViews[acc.bufferView], base = (view.byteOffset || 0) + (acc.byteOffset || 0), stride = view.byteStride || 12;
const pos = (i) => [0, 1, 2].map((k) => bin.readFloatLE(base + i * stride + 4 * k));
const g = JSON.parse(fs.readFileSync(given)).markers, f = JSON.parse(fs.readFileSync(found)).markers;
const dist = (a, c) => Math.hypot(a[0] - c[0], a[1] - c[1], a[2] - c[2]);
const eye = dist(pos(g.eye_left_outer), pos(g.eye_right_outer));
let worst = 0, which = '';
for (const k of Object.keys(g)) {
  const d = 100 * dist(pos(g[k]), pos(f[k])) / eye;
  if (d > worst) { worst = d; which = k; }
}
console.log(`largest marker error ${worst.toFixed(2)}% of the outer-eye distance (${which})`);
process.exit(worst <= Number(bound) ? 0 : 1);
