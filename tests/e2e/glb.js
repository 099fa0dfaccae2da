// GLB reading and writing for the e2e input makers (robust_inputs.js, markers_inputs.js): the
// JSON chunk parsed and the BIN chunk as a Buffer, and back (chunks padded to 4 bytes).
function readGlb(buffer) {
  const b = Buffer.isBuffer(buffer) ? buffer : require('fs').readFileSync(buffer), jl = b.readUInt32LE(12);
  const doc = JSON.parse(b.subarray(20, 20 + jl).toString());
  const bl = b.readUInt32LE(20 + jl);
  return {doc, bin: Buffer.from(b.subarray(28 + jl, 28 + jl + bl))};
}
function glb(doc, bin) {
  doc = JSON.parse(JSON.stringify(doc));
  doc.buffers = [{byteLength: bin.length}];
  let j = Buffer.from(JSON.stringify(doc));
  j = Buffer.concat([j, Buffer.alloc((4 - j.length % 4) % 4, 0x20)]);
  const b = Buffer.concat([bin, Buffer.alloc((4 - bin.length % 4) % 4)]);
  const h = Buffer.alloc(20);
  h.write('glTF', 0); h.writeUInt32LE(2, 4); h.writeUInt32LE(28 + j.length + b.length, 8);
  h.writeUInt32LE(j.length, 12); h.write('JSON', 16);
  const bh = Buffer.alloc(8); bh.writeUInt32LE(b.length, 0); bh.write('BIN\0', 4);
  return Buffer.concat([h, j, bh, b]);
}
module.exports = {readGlb, glb};
