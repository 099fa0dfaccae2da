// Checks of robust_e2e.sh on rigged outputs (GLB, or .gltf with an external .bin):
//   node robust_check.js weights A B MAX_PERCENT
//     the skin weights of A and B, by joint name vertex by vertex (regardless of units); prints the
//     mean per-vertex difference (sum |a - b| / 2, in %), exit 0 when below MAX_PERCENT
//   node robust_check.js same-weights A B MAX_ABS
//     the skin weights of A and B, by joint name vertex by vertex; prints the largest absolute
//     difference of one weight, exit 0 when it is at most MAX_ABS (0: the same floats)
//   node robust_check.js bound OUT.glb MESH=JOINT...
//     each MESH node is a child of the joint node JOINT, and none is a scene root (--bind)
//   node robust_check.js joints OUT.glb NAME...
//     one skin, whose joints are named NAME... in this order
//   node robust_check.js kept-weight OUT.glb JOINT WEIGHT
//     on every vertex the skin joint of index JOINT keeps WEIGHT (within 1e-6), rows sum to 1
//     (JOINTS_0 unsigned bytes, WEIGHTS_0 floats, tightly packed)
const fs = require('fs'), path = require('path');
// Per vertex of the skinned mesh: {joint name: summed weight} from JOINTS_0/WEIGHTS_0.
function load(f) {
  let doc, bin;
  if (f.endsWith('.glb')) {
    const b = fs.readFileSync(f), jl = b.readUInt32LE(12);
    doc = JSON.parse(b.subarray(20, 20 + jl)); bin = b.subarray(28 + jl);
  } else {
    doc = JSON.parse(fs.readFileSync(f)); bin = fs.readFileSync(path.join(path.dirname(f), doc.buffers[0].uri));
  }
  const node = doc.nodes.find((n) => n.skin !== undefined && n.mesh !== undefined);
  const names = doc.skins[node.skin].joints.map((j) => doc.nodes[j].name);
  const prim = doc.meshes[node.mesh].primitives[0];
  const read = (a, size, get) => {
    const acc = doc.accessors[a], bv = doc.bufferViews[acc.bufferView];
    const base = (bv.byteOffset || 0) + (acc.byteOffset || 0), stride = bv.byteStride || size * 4;
    const out = [];
    for (let i = 0; i < acc.count; ++i) for (let c = 0; c < 4; ++c) out.push(get(base + i * stride + c * size));
    return out;
  };
  const jsize = doc.accessors[prim.attributes.JOINTS_0].componentType === 5121 ? 1 : 2;
  const J = read(prim.attributes.JOINTS_0, jsize, (o) => jsize === 1 ? bin[o] : bin.readUInt16LE(o));
  const W = read(prim.attributes.WEIGHTS_0, 4, (o) => bin.readFloatLE(o));
  const rows = [];
  for (let v = 0; v < J.length / 4; ++v) {
    const r = {};
    for (let c = 0; c < 4; ++c) if (W[v * 4 + c] > 0) r[names[J[v * 4 + c]]] = (r[names[J[v * 4 + c]]] || 0) + W[v * 4 + c];
    rows.push(r);
  }
  return rows;
}
function glbDoc(f) {  // a GLB's bytes and its JSON chunk
  const b = fs.readFileSync(f);
  return [b, JSON.parse(b.subarray(20, 20 + b.readUInt32LE(12)))];
}

const [cmd, file, ...rest] = process.argv.slice(2);
if (cmd === 'weights') {
  const a = load(file), b = load(rest[0]);
  if (a.length !== b.length) { console.log('vertex counts differ: ' + a.length + ' ' + b.length); process.exit(1); }
  let sum = 0;
  for (let v = 0; v < a.length; ++v) {
    const keys = new Set([...Object.keys(a[v]), ...Object.keys(b[v])]);
    for (const k of keys) sum += Math.abs((a[v][k] || 0) - (b[v][k] || 0));
  }
  const mean = 100 * sum / a.length / 2;
  console.log('mean weight difference ' + mean.toFixed(4) + '%');
  process.exit(mean < Number(rest[1]) ? 0 : 1);
} else if (cmd === 'same-weights') {
  const a = load(file), b = load(rest[0]);
  if (a.length !== b.length) { console.log('vertex counts differ: ' + a.length + ' ' + b.length); process.exit(1); }
  let max = 0;
  for (let v = 0; v < a.length; ++v)
    for (const k of new Set([...Object.keys(a[v]), ...Object.keys(b[v])]))
      max = Math.max(max, Math.abs((a[v][k] || 0) - (b[v][k] || 0)));
  console.log('largest weight difference ' + max.toExponential(2) + ' over ' + a.length + ' vertices');
  process.exit(max <= Number(rest[1]) ? 0 : 1);
} else if (cmd === 'bound') {
  const [, d] = glbDoc(file);
  const node = (name) => d.nodes.findIndex((n) => n.name === name && n.mesh !== undefined);
  const joint = (name) => d.nodes.find((n) => n.name === name && n.mesh === undefined);
  const under = (mesh, j) => (joint(j).children || []).includes(node(mesh));
  const roots = d.scenes[d.scene || 0].nodes;
  const pairs = rest.map((p) => p.split('='));
  const ok = pairs.every(([mesh, j]) => under(mesh, j)) && pairs.every(([mesh]) => !roots.includes(node(mesh)));
  process.exit(ok ? 0 : 1);
} else if (cmd === 'joints') {
  const [, d] = glbDoc(file);
  const names = d.skins[0].joints.map((j) => d.nodes[j].name);
  if (d.skins.length !== 1 || JSON.stringify(names) !== JSON.stringify(rest)) { console.error(names); process.exit(1); }
} else if (cmd === 'kept-weight') {
  const [b, d] = glbDoc(file);
  const joint = Number(rest[0]), weight = Number(rest[1]);
  const bin = b.subarray(28 + b.readUInt32LE(12)), p = d.meshes[d.nodes.find((n) => n.skin !== undefined).mesh].primitives[0];
  const acc = d.accessors[p.attributes.WEIGHTS_0], jac = d.accessors[p.attributes.JOINTS_0];
  const wo = d.bufferViews[acc.bufferView].byteOffset || 0, jo = d.bufferViews[jac.bufferView].byteOffset || 0;
  let bad = 0;
  for (let v = 0; v < acc.count; ++v) {
    let sum = 0, kept = 0;
    for (let c = 0; c < 4; ++c) { const w = bin.readFloatLE(wo + v * 16 + c * 4); sum += w; if (bin[jo + v * 4 + c] === joint) kept += w; }
    if (Math.abs(sum - 1) > 1e-5 || Math.abs(kept - weight) > 1e-6) ++bad;
  }
  if (bad) { console.error(bad + ' vertices'); process.exit(1); }
} else {
  console.error('usage: robust_check.js weights|same-weights|bound|joints|kept-weight ...');
  process.exit(2);
}
