// The crafted inputs of robust_e2e.sh, written from the bundled example face and a Maskle:
// real-world glTF variety (external .bin + image, data URIs, centimetres, millimetres rotated,
// an eyeball + teeth + tongue, a body skin), bad files (Draco over plain data, NaN, an accessor
// out of range, JSON syntax, corrupt GLB, collinear markers, a face with a hole where the mask
// goes) and bad Maskles (a landmark missing, a joint index out of range).
// Usage: node robust_inputs.js FACE.glb MASKLE.glb OUT_DIR   (markers.json is read beside FACE.glb)
const fs = require('fs'), path = require('path');
const [src, maskleSrc, out] = process.argv.slice(2);
const {readGlb, glb} = require('./glb.js');
const w = (name, data) => fs.writeFileSync(path.join(out, name), data);
const clone = (x) => JSON.parse(JSON.stringify(x));
const face = readGlb(src);
const V = face.doc.accessors[0].count;
function append(f, buf) {  // a bufferView at the end of the BIN chunk
  const pad = (4 - f.bin.length % 4) % 4;
  f.bin = Buffer.concat([f.bin, Buffer.alloc(pad), buf]);
  f.doc.bufferViews.push({buffer: 0, byteOffset: f.bin.length - buf.length, byteLength: buf.length});
  return f.doc.bufferViews.length - 1;
}
const png = Buffer.from('iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAIAAACQd1PeAAAADElEQVR4nGP4z8AAAAMBAQDJ/pLvAAAAAElFTkSuQmCC', 'base64');

// .gltf with an external .bin and an external texture (with TEXCOORD_0).
{
  const f = {doc: clone(face.doc), bin: Buffer.from(face.bin)};
  const uv = append(f, Buffer.alloc(V * 8));
  f.doc.accessors.push({bufferView: uv, componentType: 5126, count: V, type: 'VEC2'});
  f.doc.meshes[0].primitives[0].attributes.TEXCOORD_0 = f.doc.accessors.length - 1;
  f.doc.meshes[0].primitives[0].material = 0;
  f.doc.images = [{uri: 'skin.png'}];
  f.doc.textures = [{source: 0}];
  f.doc.materials = [{name: 'skin', pbrMetallicRoughness: {baseColorTexture: {index: 0}}}];
  f.doc.buffers = [{byteLength: f.bin.length, uri: 'external.bin'}];
  w('external.gltf', JSON.stringify(f.doc, null, 1)); w('external.bin', f.bin); w('skin.png', png);
  f.doc.buffers = [{byteLength: f.bin.length, uri: 'data:application/octet-stream;base64,' + f.bin.toString('base64')}];
  f.doc.images = [{uri: 'data:image/png;base64,' + png.toString('base64')}];
  w('datauri.gltf', JSON.stringify(f.doc));
}
// Centimetres (a parent node scaled by 100) and millimetres (vertices x 1000, node rotated 30 deg about Y).
{
  const d = clone(face.doc);
  d.nodes.push({name: 'cm', scale: [100, 100, 100], children: [0]});
  d.scenes[0].nodes = [1];
  w('cm.glb', glb(d, face.bin));
  const bin = Buffer.from(face.bin), d2 = clone(face.doc), a = d2.accessors[0];
  for (let i = 0; i < V * 3; ++i) bin.writeFloatLE(bin.readFloatLE(i * 4) * 1000, i * 4);
  a.min = a.min.map((x) => x * 1000); a.max = a.max.map((x) => x * 1000);
  const s = Math.sin(Math.PI / 12), c = Math.cos(Math.PI / 12);
  d2.nodes[0].rotation = [0, s, 0, c];
  w('mm.glb', glb(d2, bin));
}
// An eyeball (an octahedron, radius 12 mm) in front of the left eye, teeth (a box 36 x 8 x 6 mm
// just behind the lips' slit) and a tongue (a flat octahedron behind the teeth): separate meshes
// where the mask goes.
{
  const f = {doc: clone(face.doc), bin: Buffer.from(face.bin)};
  const m = JSON.parse(fs.readFileSync(path.join(path.dirname(src), 'markers.json'))).markers;
  const p = (i) => [0, 1, 2].map((k) => face.bin.readFloatLE((i * 3 + k) * 4));
  const mid = (a, b) => a.map((x, k) => (x + b[k]) / 2);
  const add_mesh = (name, vs, tris, translation) => {
    const pos = Buffer.alloc(vs.length * 12);
    vs.forEach((v, i) => v.forEach((x, k) => pos.writeFloatLE(x, (i * 3 + k) * 4)));
    const idx = Buffer.alloc(tris.length * 2);
    tris.forEach((t, i) => idx.writeUInt16LE(t, i * 2));
    const pv = append(f, pos), iv = append(f, idx);
    const lo = [0, 1, 2].map((k) => Math.min(...vs.map((v) => Math.fround(v[k]))));
    const hi = [0, 1, 2].map((k) => Math.max(...vs.map((v) => Math.fround(v[k]))));
    f.doc.accessors.push({bufferView: pv, componentType: 5126, count: vs.length, type: 'VEC3', min: lo, max: hi});
    f.doc.accessors.push({bufferView: iv, componentType: 5123, count: tris.length, type: 'SCALAR'});
    const n = f.doc.accessors.length;
    f.doc.meshes.push({name, primitives: [{attributes: {POSITION: n - 2}, indices: n - 1}]});
    f.doc.nodes.push({name, mesh: f.doc.meshes.length - 1, translation});
    f.doc.scenes[0].nodes.push(f.doc.nodes.length - 1);
  };
  const octahedron = (rx, ry, rz) => [[rx, 0, 0], [-rx, 0, 0], [0, ry, 0], [0, -ry, 0], [0, 0, rz], [0, 0, -rz]];
  const octa_tris = [0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4, 2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5];
  const eye = mid(p(m.eye_left_inner), p(m.eye_left_outer));
  add_mesh('eye_L', octahedron(0.012, 0.012, 0.012), octa_tris, [eye[0], eye[1], eye[2] + 0.004]);
  const slit = mid(p(m.upper_lip_bottom), p(m.lower_lip_top));
  const [bx, by, bz] = [0.018, 0.004, 0.003];
  const box = [];
  for (let i = 0; i < 8; ++i) box.push([i & 1 ? bx : -bx, i & 2 ? by : -by, i & 4 ? bz : -bz]);
  const box_tris = [0, 2, 1, 1, 2, 3, 4, 5, 6, 5, 7, 6, 0, 1, 4, 1, 5, 4, 2, 6, 3, 3, 6, 7, 0, 4, 2, 2, 4, 6, 1, 3, 5, 3, 7, 5];
  add_mesh('teeth', box, box_tris, [slit[0], slit[1], slit[2] - 0.006]);
  add_mesh('tongue', octahedron(0.016, 0.003, 0.014), octa_tris, [slit[0], slit[1] - 0.006, slit[2] - 0.022]);
  w('eye.glb', glb(f.doc, f.bin));
}
// The face skinned to a body: `joints` (nodes 1..; the first child of the scene, each the parent of
// the next), every vertex with the same influences `slots` ([skin joint, weight] per slot), inverse
// binds from `binds` (the joints' world positions, identity rotations).
function skinned_body(joints, slots, binds) {
  const f = {doc: clone(face.doc), bin: Buffer.from(face.bin)};
  const j = Buffer.alloc(V * 4), wt = Buffer.alloc(V * 16);
  for (let v = 0; v < V; ++v)
    slots.forEach(([joint, x], k) => { j[v * 4 + k] = joint; wt.writeFloatLE(x, v * 16 + k * 4); });
  const ibm = Buffer.alloc(binds.length * 64);
  binds.forEach((t, k) => {
    [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0 - t[0], 0 - t[1], 0 - t[2], 1].forEach((x, i) => ibm.writeFloatLE(x, k * 64 + i * 4));
  });
  const jv = append(f, j), wv = append(f, wt), bv = append(f, ibm);
  f.doc.accessors.push({bufferView: jv, componentType: 5121, count: V, type: 'VEC4'});
  f.doc.accessors.push({bufferView: wv, componentType: 5126, count: V, type: 'VEC4'});
  f.doc.accessors.push({bufferView: bv, componentType: 5126, count: binds.length, type: 'MAT4'});
  const n = f.doc.accessors.length;
  Object.assign(f.doc.meshes[0].primitives[0].attributes, {JOINTS_0: n - 3, WEIGHTS_0: n - 2});
  f.doc.nodes[0].skin = 0;
  joints.forEach((jt, k) => f.doc.nodes.push(k + 1 < joints.length ? {...jt, children: [f.doc.nodes.length + 1]} : jt));
  f.doc.scenes[0].nodes.push(1);
  f.doc.skins = [{joints: joints.map((_, k) => k + 1), inverseBindMatrices: n - 1, skeleton: 1}];
  return f;
}
// spine (0, 0.4, 0) -> head (0, 0.6, 0); every vertex 0.8 head 0.2 spine.
{
  const f = skinned_body([{name: 'spine', translation: [0, 0.4, 0]}, {name: 'head', translation: [0, 0.2, 0]}],
                         [[1, 0.8], [0, 0.2]], [[0, 0.4, 0], [0, 0.6, 0]]);
  w('skinned.glb', glb(f.doc, f.bin));
}
// The same body with its own jaw joint, named like the Maskle's: head -> jaw (0, -0.1, 0.05), binding
// the mesh as head does; every vertex 0.2 spine, 0.6 head, 0.2 jaw (head + jaw = skinned.glb's 0.8).
{
  const f = skinned_body([{name: 'spine', translation: [0, 0.4, 0]}, {name: 'head', translation: [0, 0.2, 0]},
                          {name: 'jaw', translation: [0, -0.1, 0.05]}],
                         [[1, 0.6], [0, 0.2], [2, 0.2]], [[0, 0.4, 0], [0, 0.6, 0], [0, 0.5, 0.05]]);
  w('skinned_jaw.glb', glb(f.doc, f.bin));
}
// Draco extension over uncompressed data, NaN, accessor out of range, JSON syntax error, corrupt GLB.
{
  const d = clone(face.doc);
  d.extensionsUsed = d.extensionsRequired = ['KHR_draco_mesh_compression'];
  d.meshes[0].primitives[0].extensions = {KHR_draco_mesh_compression: {bufferView: 0, attributes: {POSITION: 0}}};
  w('draco.glb', glb(d, face.bin));
  const nan = Buffer.from(face.bin);
  nan.writeFloatLE(NaN, 100 * 12 + 4);
  w('nan.glb', glb(face.doc, nan));
  const o = clone(face.doc);
  o.accessors[1].byteOffset = 1000000;
  w('oob.glb', glb(o, face.bin));
  w('syntax.gltf', JSON.stringify(face.doc).slice(0, 300));
  const c = glb(face.doc, face.bin);
  c.fill(0x7b, 40, 60);  // '{' over the JSON
  w('corrupt.glb', c);
}
// A flat 10 x 10 grid face, its markers on one row (collinear).
{
  const pos = Buffer.alloc(100 * 12), idx = [];
  for (let y = 0; y < 10; ++y) for (let x = 0; x < 10; ++x) {
    pos.writeFloatLE(x * 0.01, (y * 10 + x) * 12); pos.writeFloatLE(y * 0.01, (y * 10 + x) * 12 + 4);
  }
  for (let y = 0; y < 9; ++y) for (let x = 0; x < 9; ++x) { const i = y * 10 + x; idx.push(i, i + 1, i + 11, i, i + 11, i + 10); }
  const ib = Buffer.alloc(idx.length * 2);
  idx.forEach((t, i) => ib.writeUInt16LE(t, i * 2));
  const doc = {asset: {version: '2.0'}, scene: 0, scenes: [{nodes: [0]}], nodes: [{name: 'grid', mesh: 0}],
    meshes: [{name: 'grid', primitives: [{attributes: {POSITION: 0}, indices: 1}]}],
    bufferViews: [{buffer: 0, byteOffset: 0, byteLength: pos.length}, {buffer: 0, byteOffset: pos.length, byteLength: ib.length}],
    accessors: [{bufferView: 0, componentType: 5126, count: 100, type: 'VEC3', min: [0, 0, 0], max: [0.09, 0.09, 0]},
                {bufferView: 1, componentType: 5123, count: idx.length, type: 'SCALAR'}]};
  w('grid.glb', glb(doc, Buffer.concat([pos, ib])));
  const names = ['mouth_corner_left', 'mouth_corner_right', 'upper_lip_top', 'upper_lip_bottom', 'lower_lip_top',
                 'lower_lip_bottom', 'eye_left_inner', 'eye_left_outer', 'eye_right_inner', 'eye_right_outer'];
  const mk = {}; names.forEach((n, i) => mk[n] = 40 + i);
  w('collinear.json', JSON.stringify({markers: mk}));
}
// A face with a hole where the Maskle goes: only the neck's triangles are kept (every vertex
// 1.5 face sizes below the lower lip), so the paper's shrinking never touches anything.
{
  const f = {doc: clone(face.doc), bin: Buffer.from(face.bin)};
  const prim = f.doc.meshes[0].primitives[0], pa = f.doc.accessors[prim.attributes.POSITION];
  const pv = f.doc.bufferViews[pa.bufferView], po = (pv.byteOffset || 0) + (pa.byteOffset || 0), ps = pv.byteStride || 12;
  const y = (v) => f.bin.readFloatLE(po + v * ps + 4);
  const mk = JSON.parse(fs.readFileSync(path.join(path.dirname(src), 'markers.json'))).markers;
  const mouth = y(mk.lower_lip_bottom), eyes = y(mk.eye_left_inner);
  const limit = mouth - 1.5 * Math.abs(eyes - mouth);
  const ia = f.doc.accessors[prim.indices], iv = f.doc.bufferViews[ia.bufferView];
  const io = (iv.byteOffset || 0) + (ia.byteOffset || 0), is = ia.componentType === 5125 ? 4 : 2;
  const read = (k) => is === 4 ? f.bin.readUInt32LE(io + k * 4) : f.bin.readUInt16LE(io + k * 2);
  const kept = [];
  for (let t = 0; t < ia.count / 3; ++t) {
    const c = [read(3 * t), read(3 * t + 1), read(3 * t + 2)];
    if (c.every((v) => y(v) < limit)) kept.push(...c);
  }
  const ib = Buffer.alloc(kept.length * 4);
  kept.forEach((v, i) => ib.writeUInt32LE(v, i * 4));
  const view = append(f, ib);
  f.doc.accessors.push({bufferView: view, componentType: 5125, count: kept.length, type: 'SCALAR'});
  prim.indices = f.doc.accessors.length - 1;
  w('hole.glb', glb(f.doc, f.bin));
}
// Maskles: a landmark missing; a joint index out of range in JOINTS_0.
{
  const mk = readGlb(maskleSrc);
  const d = clone(mk.doc);
  delete d.nodes[0].extras.maskle.landmarks.eye_left_inner;
  w('maskle_nolandmark.glb', glb(d, mk.bin));
  const bin = Buffer.from(mk.bin), d2 = clone(mk.doc);
  const ja = d2.accessors[d2.meshes[0].primitives[0].attributes.JOINTS_0], bv = d2.bufferViews[ja.bufferView];
  const cs = ja.componentType === 5121 ? 1 : 2;
  const wa = d2.accessors[d2.meshes[0].primitives[0].attributes.WEIGHTS_0];
  const wb = d2.bufferViews[wa.bufferView];
  if (cs === 1) bin[(bv.byteOffset || 0) + (ja.byteOffset || 0)] = 200; else bin.writeUInt16LE(200, (bv.byteOffset || 0) + (ja.byteOffset || 0));
  bin.writeFloatLE(1.0, (wb.byteOffset || 0) + (wa.byteOffset || 0));
  w('maskle_badjoint.glb', glb(d2, bin));
}
