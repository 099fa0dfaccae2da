// The summary of batch_e2e.sh's -j1 run over its manifest (neutral, caricature, broken, copy):
// statuses, reasons, scores, stages, exit code, outputs relative to the manifest.
// Usage: node batch_check.js SUMMARY.json RUN_DIR   (exit 0 when right; else throws what is wrong)
const s = JSON.parse(require('fs').readFileSync(process.argv[2], 'utf8'));
const dir = process.argv[3];
const assert = (c, m) => { if (!c) throw new Error(m); };
const by = (n) => s.characters.find((c) => c.name === n);
assert(s.characters.length === 4, 'characters ' + s.characters.length);
assert(s.characters.map((c) => c.index).join() === '0,1,2,3', 'manifest order');
assert(s.manifest_entries === 4 && s.shard === '1/1' && s.jobs === 1 && s.method === 'maskle', 'header');
assert(s.max_mean === null, 'no gate');
assert(s.exit_code === 6, 'exit_code ' + s.exit_code);
const t = s.totals;
assert(t.characters === 4 && t.ok === 3 && t.failed === 1 && t.skipped === 0 && t.missing === 0, 'totals ' + JSON.stringify(t));
for (const n of ['neutral', 'caricature', 'copy']) {
  const c = by(n);
  assert(c.status === 'ok' && c.reason === '' && c.exit_code === 0, n + ' ' + JSON.stringify(c));
  assert(c.vertices === 4491, n + ' vertices ' + c.vertices);
  const st = c.stages.map((x) => x.name);
  for (const x of ['load', 'registration', 'transfer', 'skin', 'write'])
    assert(st.includes(x), n + ' lacks stage ' + x);
  assert(c.total_seconds > 0, n + ' total_seconds');
}
for (const n of ['neutral', 'caricature']) {
  const sc = by(n).score;
  assert(sc && sc.case_mean >= 0 && sc.case_mean < 5 && sc.scored_vertices > 1000, n + ' score ' + JSON.stringify(sc));
  assert(by(n).stages.some((x) => x.name === 'compare'), n + ' compare stage');
}
assert(by('caricature').score.case_mean < 2.0, 'caricature under 2% like compare');
assert(by('copy').score === null && by('copy').gold === null, 'copy has no gold and no score');
assert(by('caricature').maskle.endsWith('maskles/default.glb'), 'explicit maskle');
assert(by('neutral').maskle.endsWith('default.glb'), 'the default Maskle is recorded');
const b = by('broken');
assert(b.status === 'failed' && b.exit_code === 2, 'broken ' + JSON.stringify(b));
assert(b.reason.includes('no/such/face.glb') && !b.reason.includes('\n'), 'broken reason: ' + b.reason);
assert(b.score === null, 'broken is not scored');
assert(by('neutral').output === dir + '/out/neutral.glb', 'outputs relative to the manifest: ' + by('neutral').output);
