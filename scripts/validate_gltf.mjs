// Validates glTF / GLB files with the Khronos glTF-Validator (npm package gltf-validator):
//   node validate_gltf.mjs <path of the gltf-validator package> <file or folder>...
// Folders are searched recursively for .gltf and .glb files. Prints one line per file
// (errors, warnings) and every error message; the exit status is 1 when any file has an
// error (or cannot be validated), 0 otherwise. Warnings, infos and hints never fail.
import { createRequire } from 'node:module';
import fs from 'node:fs';
import path from 'node:path';

const [pkg, ...inputs] = process.argv.slice(2);
if (!pkg || inputs.length === 0) {
  console.error('usage: node validate_gltf.mjs <gltf-validator package dir> <file or folder>...');
  process.exit(2);
}
const validator = createRequire(import.meta.url)(path.resolve(pkg));

function collect(p, out) {
  const st = fs.statSync(p);
  if (st.isDirectory()) {
    for (const e of fs.readdirSync(p).sort()) collect(path.join(p, e), out);
  } else if (/\.(gltf|glb)$/i.test(p) || out.explicit.has(p)) {
    out.files.push(p);
  }
}

const found = { files: [], explicit: new Set(inputs) };
for (const p of inputs) collect(p, found);
if (found.files.length === 0) {
  console.error('validate_gltf: no .gltf or .glb file in ' + inputs.join(' '));
  process.exit(1);
}

let failed = 0;
for (const file of found.files) {
  try {
    const report = await validator.validateBytes(new Uint8Array(fs.readFileSync(file)), {
      uri: path.basename(file),
      maxIssues: 0,
      externalResourceFunction: (uri) =>
        fs.promises.readFile(path.resolve(path.dirname(file), decodeURIComponent(uri)))
          .then((b) => new Uint8Array(b)),
    });
    const n = report.issues;
    console.log(`${n.numErrors ? 'FAIL' : 'ok  '} ${file}: ${n.numErrors} errors, ${n.numWarnings} warnings`);
    for (const m of n.messages)
      if (m.severity === 0) console.log(`     ${m.code} at ${m.pointer || '-'}: ${m.message}`);
    if (n.numErrors) failed++;
  } catch (e) {
    console.log(`FAIL ${file}: cannot be validated: ${e}`);
    failed++;
  }
}
console.log(`${found.files.length - failed}/${found.files.length} files without errors`);
process.exit(failed ? 1 : 0);
