// Validates glTF/GLB files with the Khronos glTF-Validator; prints one line per file and exits
// non-zero when any file has errors or warnings. Usage: node validate.js FILE...
const fs = require('fs');
const path = require('path');
const validator = require('gltf-validator');

async function check(file) {
  const data = new Uint8Array(fs.readFileSync(file));
  const report = await validator.validateBytes(data, {
    uri: path.basename(file),
    externalResourceFunction: (uri) =>
      new Promise((resolve, reject) => {
        try { resolve(new Uint8Array(fs.readFileSync(path.join(path.dirname(file), decodeURIComponent(uri))))); }
        catch (e) { reject(e.toString()); }
      }),
  });
  const i = report.issues;
  const bad = i.numErrors + i.numWarnings;
  console.log(`${file}: ${i.numErrors} errors, ${i.numWarnings} warnings, ${i.numInfos} infos`);
  for (const m of i.messages) if (m.severity <= 1) console.log(`  ${m.severity === 0 ? 'error' : 'warning'} ${m.code}: ${m.message} (${m.pointer || ''})`);
  return bad === 0;
}

(async () => {
  let ok = true;
  for (const f of process.argv.slice(2)) ok = (await check(f)) && ok;
  process.exit(ok ? 0 : 1);
})().catch((e) => { console.error(e); process.exit(2); });
