#!/usr/bin/env node
// Validator harness for ease-gltf.
//
//   node tests/validator/validate.mjs FILE...
//
// Runs the Khronos glTF validator (npm gltf-validator, pinned in package.json,
// install with `npm ci --prefix tests/validator`) on every FILE and prints one
// JSON line per file on stdout:
//
//   {"file": "...", "errors": N, "warnings": N, "infos": N, "hints": N,
//    "messages": [{"code", "pointer", "message", "severity"}, ...]}
//
// "messages" holds the first 20 issues of severity 0 (errors).
// External resources (buffers, images) are loaded from the file's directory
// (uris are percent-decoded); data: URIs are handled by the validator itself.
// The number of reported issues is unlimited, so the counts are complete.
//
// Exit codes: 0 every file was validated (whatever the errors found),
//             2 the validator could not be loaded or run, or a FILE could not
//               be read (message on stderr; lines for the other files are still
//               printed).

import { createRequire } from 'node:module';
import { readFile } from 'node:fs/promises';
import path from 'node:path';

const MAX_MESSAGES = 20;

function fail(msg) {
  process.stderr.write(`validate.mjs: ${msg}\n`);
  process.exit(2);
}

const args = process.argv.slice(2);
if (args.length === 0 || args.includes('-h') || args.includes('--help')) {
  process.stderr.write('usage: node tests/validator/validate.mjs FILE...\n');
  process.exit(args.length === 0 ? 2 : 0);
}

let validator;
try {
  const require = createRequire(import.meta.url);
  validator = require('gltf-validator');
  if (typeof validator.validateBytes !== 'function') {
    throw new Error('gltf-validator has no validateBytes()');
  }
} catch (e) {
  fail(`cannot load gltf-validator (run \`npm ci --prefix tests/validator\`): ${e && e.message ? e.message : e}`);
}

function decodeUri(uri) {
  try {
    return decodeURIComponent(uri);
  } catch {
    return uri; // malformed escape: use the text as it is
  }
}

function makeLoader(dir) {
  return async (uri) => {
    const p = path.resolve(dir, decodeUri(uri));
    try {
      return new Uint8Array(await readFile(p));
    } catch (e) {
      // A rejection makes the validator report IO_ERROR for that resource.
      throw `${e && e.code ? e.code : 'error'}: ${p}`;
    }
  };
}

function formatFromExtension(file) {
  const ext = path.extname(file).toLowerCase();
  if (ext === '.glb' || ext === '.vrm') return 'glb';
  return 'gltf';
}

async function validateOne(file) {
  let bytes;
  try {
    bytes = new Uint8Array(await readFile(file));
  } catch (e) {
    return { readError: `${file}: cannot read: ${e && e.message ? e.message : e}` };
  }
  const base = {
    uri: path.basename(file),
    maxIssues: 0,
    writeTimestamp: false,
    externalResourceFunction: makeLoader(path.dirname(path.resolve(file))),
  };
  let report;
  try {
    // First let the validator detect the format from the first byte.
    report = await validator.validateBytes(bytes, base);
  } catch (first) {
    // Detection failed (not JSON, not GLB magic): force the format given by
    // the file extension so the validator reports what is wrong as issues.
    try {
      report = await validator.validateBytes(bytes, { ...base, format: formatFromExtension(file) });
    } catch (second) {
      return { runError: `${file}: validator failed: ${String(second || first)}` };
    }
  }
  const issues = (report && report.issues) || {};
  const messages = (issues.messages || [])
    .filter((m) => m.severity === 0)
    .slice(0, MAX_MESSAGES)
    .map((m) => ({
      code: m.code,
      pointer: m.pointer !== undefined ? m.pointer : (m.offset !== undefined ? `@${m.offset}` : null),
      message: m.message,
      severity: m.severity,
    }));
  return {
    line: {
      file,
      errors: issues.numErrors ?? 0,
      warnings: issues.numWarnings ?? 0,
      infos: issues.numInfos ?? 0,
      hints: issues.numHints ?? 0,
      messages,
    },
  };
}

let status = 0;
for (const file of args) {
  let r;
  try {
    r = await validateOne(file);
  } catch (e) {
    r = { runError: `${file}: ${e && e.stack ? e.stack : e}` };
  }
  if (r.line) {
    process.stdout.write(JSON.stringify(r.line) + '\n');
  } else {
    process.stderr.write(`validate.mjs: ${r.readError || r.runError}\n`);
    status = 2;
  }
}
process.exitCode = status;
