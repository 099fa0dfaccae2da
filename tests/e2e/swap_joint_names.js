// A copy of a GLB with the names of two joint nodes swapped (the bytes otherwise unchanged): a rig
// whose joint A carries B's weights, for the clients' checks to reject.
// Usage: node swap_joint_names.js IN.glb OUT.glb A B
const fs = require("fs");
const [src, out, a, b] = process.argv.slice(2);
const buf = fs.readFileSync(src);
const len = buf.readUInt32LE(12);
const j = JSON.parse(buf.subarray(20, 20 + len));
for (const n of j.nodes) n.name = n.name === a ? b : n.name === b ? a : n.name;
let js = Buffer.from(JSON.stringify(j));
js = Buffer.concat([js, Buffer.alloc((4 - (js.length % 4)) % 4, 0x20)]);
const bin = buf.subarray(20 + len);
const head = Buffer.alloc(20);
head.writeUInt32LE(0x46546c67, 0); head.writeUInt32LE(2, 4); head.writeUInt32LE(20 + js.length + bin.length, 8);
head.writeUInt32LE(js.length, 12); head.writeUInt32LE(0x4e4f534a, 16);
fs.writeFileSync(out, Buffer.concat([head, js, bin]));
