#!/usr/bin/env node
// Validates glTF files with the Khronos glTF validator (npm package gltf-validator).
//
//   npm ci --prefix tools          (once: installs the pinned validator)
//   node tools/validate.js FILE...
//
// Prints one line per file, "FILE: N errors, M warnings", followed by each error and warning
// message (indented). External buffers and images are read relative to the file. Exits 1 when any file
// has errors or cannot be read, 2 on usage errors, 0 otherwise.
'use strict';

const fs = require('fs');
const path = require('path');

let validator;
try {
  validator = require('gltf-validator');
} catch (e) {
  console.error('validate.js: the gltf-validator package is missing: run `npm ci --prefix tools` ' +
                '(from the project root) first');
  process.exit(2);
}

function readExternal(file) {
  return (uri) => new Promise((resolve, reject) => {
    const resolved = path.resolve(path.dirname(file), decodeURIComponent(uri));
    fs.readFile(resolved, (err, data) => {
      if (err) reject(err.toString());
      else resolve(new Uint8Array(data));
    });
  });
}

function pointer(issue) {
  return issue.pointer ? ` (${issue.pointer})` : '';
}

async function validateFile(file) {
  let bytes;
  try {
    bytes = new Uint8Array(fs.readFileSync(file));
  } catch (e) {
    console.log(`${file}: cannot be read: ${e.message}`);
    return false;
  }
  const ext = path.extname(file).toLowerCase();
  const options = {
    uri: path.basename(file),
    maxIssues: 0,
    writeTimestamp: false,
    externalResourceFunction: readExternal(file),
  };
  if (ext === '.glb') options.format = 'glb';
  else if (ext === '.gltf') options.format = 'gltf';
  let report;
  try {
    report = await validator.validateBytes(bytes, options);
  } catch (e) {
    console.log(`${file}: not a glTF asset: ${e}`);
    return false;
  }
  const issues = report.issues || {};
  const errors = issues.numErrors || 0;
  const warnings = issues.numWarnings || 0;
  console.log(`${file}: ${errors} error${errors === 1 ? '' : 's'}, ${warnings} warning${warnings === 1 ? '' : 's'}`);
  for (const m of issues.messages || []) {
    if (m.severity === 0) console.log(`  error ${m.code}: ${m.message}${pointer(m)}`);
    else if (m.severity === 1) console.log(`  warning ${m.code}: ${m.message}${pointer(m)}`);
  }
  return errors === 0;
}

async function main(args) {
  if (args.length === 0 || args.includes('--help') || args.includes('-h')) {
    console.error('usage: node tools/validate.js FILE...   (.glb or .gltf)');
    return args.length === 0 ? 2 : 0;
  }
  let ok = true;
  for (const file of args) ok = (await validateFile(file)) && ok;
  return ok ? 0 : 1;
}

main(process.argv.slice(2)).then((code) => process.exit(code), (e) => {
  console.error(`validate.js: ${e && e.stack ? e.stack : e}`);
  process.exit(1);
});
