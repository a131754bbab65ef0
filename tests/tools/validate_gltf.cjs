// Runs the Khronos glTF-Validator (npm package gltf-validator) on one file; prints its issue counts and
// messages; exits 1 when it reports any error. Used by tests/unit_mesh_out.cpp.
//   node tests/tools/validate_gltf.cjs MODULES_DIR FILE
const path = require('path');
const fs = require('fs');
const validator = require(path.resolve(process.argv[2], 'node_modules', 'gltf-validator'));
const file = process.argv[3];
const folder = path.dirname(file);
validator.validateBytes(new Uint8Array(fs.readFileSync(file)), {
  uri: path.basename(file),
  externalResourceFunction: (uri) =>
    new Promise((resolve, reject) => {
      fs.readFile(path.join(folder, decodeURIComponent(uri)), (err, data) => (err ? reject(err.toString()) : resolve(new Uint8Array(data))));
    }),
}).then((report) => {
  const issues = report.issues;
  console.log(`errors ${issues.numErrors} warnings ${issues.numWarnings} infos ${issues.numInfos} hints ${issues.numHints}`);
  for (const m of issues.messages) console.log(`${m.severity} ${m.code} ${m.pointer || ''} ${m.message}`);
  process.exit(issues.numErrors > 0 ? 1 : 0);
}, (error) => {
  console.log('validator failed: ' + error);
  process.exit(2);
});
