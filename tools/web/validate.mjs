// Validates GLB files with the Khronos glTF validator (npm gltf-validator): prints one line
// per file (errors, warnings, infos, hints) and every error or warning message; exits 1 when
// any file has an error or a warning. Usage: node tools/web/validate.mjs FILE.glb...
import { readFileSync } from 'node:fs';
import { createRequire } from 'node:module';

const require = createRequire(import.meta.url);
const validator = require('gltf-validator');

let bad = 0;
for (const path of process.argv.slice(2)) {
  const report = await validator.validateBytes(new Uint8Array(readFileSync(path)), { maxIssues: 100 });
  const i = report.issues;
  console.log(`${path}: ${i.numErrors} errors, ${i.numWarnings} warnings, ${i.numInfos} infos, ${i.numHints} hints`);
  for (const m of i.messages) {
    if (m.severity <= 1) console.log(`  ${m.severity === 0 ? 'error' : 'warning'} ${m.code} at ${m.pointer ?? ''}: ${m.message}`);
    else console.log(`  ${m.severity === 2 ? 'info' : 'hint'} ${m.code}: ${m.message}`);
  }
  if (i.numErrors > 0 || i.numWarnings > 0) bad += 1;
}
if (process.argv.length <= 2) {
  console.log('usage: node tools/web/validate.mjs FILE.glb...');
  process.exit(2);
}
process.exit(bad > 0 ? 1 : 0);
