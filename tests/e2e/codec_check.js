// Helpers of codec_e2e.sh (compressed input), on uncompressed glTF read with @gltf-transform/core:
//   node codec_check.js remap FACE.glb MARKERS.json OTHER.glb OUT.json
//     the markers of FACE moved to the vertices of OTHER at the same world positions (compressors
//     reorder vertices); prints the largest distance moved
//   node codec_check.js same-order A.glb B.glb TOLERANCE
//     A and B have the same world positions vertex by vertex (within TOLERANCE metres)
//   node codec_check.js weights GOLD.glb RESULT.glb MAX_MEAN_PERCENT
//     the skin weights of RESULT against GOLD's, vertex by vertex matched by world position;
//     prints vertex counts, the mean and max per-vertex weight difference (sum |a - b| / 2, in %)
const fs = require('fs');
const {NodeIO} = require('@gltf-transform/core');
const {ALL_EXTENSIONS} = require('@gltf-transform/extensions');

async function read(file) {
  const doc = await new NodeIO().registerExtensions(ALL_EXTENSIONS).read(file);
  const root = doc.getRoot();
  const node = root.listNodes().find((n) => n.getMesh());
  const prim = node.getMesh().listPrimitives()[0];
  const m = node.getSkin() ? [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1] : node.getWorldMatrix();
  const pos = prim.getAttribute('POSITION'), p = [];
  for (let i = 0; i < pos.getCount(); ++i) {
    const [x, y, z] = pos.getElement(i, []);
    p.push([m[0] * x + m[4] * y + m[8] * z + m[12], m[1] * x + m[5] * y + m[9] * z + m[13], m[2] * x + m[6] * y + m[10] * z + m[14]]);
  }
  let w = null;
  if (node.getSkin()) {
    const names = node.getSkin().listJoints().map((j) => j.getName());
    const J = prim.getAttribute('JOINTS_0'), W = prim.getAttribute('WEIGHTS_0');
    w = [];
    for (let i = 0; i < J.getCount(); ++i) {
      const j = J.getElement(i, []), wt = W.getElement(i, []), r = {};
      for (let c = 0; c < 4; ++c) if (wt[c] > 0) r[names[j[c]]] = (r[names[j[c]]] || 0) + wt[c];
      w.push(r);
    }
  }
  return {p, w};
}
const dist = (a, b) => Math.hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);
function nearest(p, q) {  // index of the point of p nearest to q, and the distance
  let best = -1, bd = Infinity;
  for (let i = 0; i < p.length; ++i) { const d = dist(p[i], q); if (d < bd) bd = d, best = i; }
  return [best, bd];
}

(async () => {
  const [cmd, a, b, c, d] = process.argv.slice(2);
  if (cmd === 'remap') {
    const face = await read(a), other = await read(c);
    const markers = JSON.parse(fs.readFileSync(b)).markers, out = {};
    let worst = 0;
    for (const [k, v] of Object.entries(markers)) {
      const [i, dd] = nearest(other.p, face.p[v]);
      out[k] = i, worst = Math.max(worst, dd);
    }
    fs.writeFileSync(d, JSON.stringify({markers: out}));
    console.log('markers moved to the same positions (largest distance ' + worst.toExponential(2) + ' m)');
  } else if (cmd === 'same-order') {
    const A = await read(a), B = await read(b);
    if (A.p.length !== B.p.length) { console.log('vertex counts differ: ' + A.p.length + ' ' + B.p.length); process.exit(1); }
    let worst = 0;
    for (let i = 0; i < A.p.length; ++i) worst = Math.max(worst, dist(A.p[i], B.p[i]));
    console.log(A.p.length + ' vertices, same order, largest distance ' + worst.toExponential(2) + ' m');
    process.exit(worst <= Number(c) ? 0 : 1);
  } else if (cmd === 'weights') {
    const G = await read(a), R = await read(b);
    if (G.p.length !== R.p.length) { console.log('vertex counts differ: gold ' + G.p.length + ', result ' + R.p.length); process.exit(1); }
    let sum = 0, max = 0, far = 0, reordered = 0;
    for (let v = 0; v < R.p.length; ++v) {
      const [g, dd] = nearest(G.p, R.p[v]);
      far = Math.max(far, dd);
      if (g !== v) ++reordered;
      const keys = new Set([...Object.keys(G.w[g]), ...Object.keys(R.w[v])]);
      let diff = 0;
      for (const k of keys) diff += Math.abs((G.w[g][k] || 0) - (R.w[v][k] || 0));
      sum += diff / 2, max = Math.max(max, diff / 2);
    }
    const mean = 100 * sum / R.p.length;
    console.log(R.p.length + ' vertices (gold ' + G.p.length + ', ' + reordered + ' at another index), matched within ' +
                far.toExponential(2) + ' m; weight difference mean ' + mean.toFixed(4) + '%, max ' + (100 * max).toFixed(2) + '%');
    process.exit(mean < Number(c) ? 0 : 1);
  } else {
    console.error('usage: codec_check.js remap|same-order|weights ...');
    process.exit(2);
  }
})().catch((e) => { console.error(e); process.exit(2); });
