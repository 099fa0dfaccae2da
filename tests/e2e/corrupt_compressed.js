// Corrupts the compressed stream of a Draco or meshopt face for codec_e2e.sh: the bytes of buffer
// view VIEW's data (its meshopt extension's range when it has one) overwritten, after the first 8.
// Usage: node corrupt_compressed.js IN.glb OUT.glb VIEW
const fs = require('fs');
const [src, out, view] = process.argv.slice(2);
const b = Buffer.from(fs.readFileSync(src)), jl = b.readUInt32LE(12), d = JSON.parse(b.subarray(20, 20 + jl));
const bv = d.bufferViews[Number(view)], e = bv.extensions ? bv.extensions.EXT_meshopt_compression : null;
const at = 28 + jl + ((e || bv).byteOffset || 0), n = (e || bv).byteLength;
b.fill(0xff, at + 8, at + n);
fs.writeFileSync(out, b);
