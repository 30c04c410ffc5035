#!/usr/bin/env node
// Writes a Draco-compressed copy of a glTF file (KHR_draco_mesh_compression), as web pipelines
// do, so that the tests read Draco files made by an encoder other than the one they link.
//
//   node tools/draco.mjs IN OUT [--method edgebreaker|sequential] [--position BITS]
//                               [--normal BITS] [--texcoord BITS] [--generic BITS] [--fallback]
//   node tools/draco.mjs IN OUT --decode
//
// gltf-transform (@gltf-transform/core, @gltf-transform/extensions) with Google's encoder
// (draco3dgltf), the defaults of `gltf-transform draco`: edgebreaker, positions 14 bits, normals
// 10, texture coordinates 12, other attributes 12. --fallback keeps no uncompressed data either
// way; it marks the extension used but not required, as a file with a fallback would.
// --decode does the opposite: it decodes IN's Draco primitives with Google's decoder (as web
// viewers do) and writes OUT without Draco, so the tests can check the writer's Draco output
// with a decoder other than the one it links, and let the glTF-Validator (which cannot decode
// Draco) check the decoded data against the accessors' counts and bounds.
// Exits 1 on failure (with the reason), 2 on usage errors.
import { NodeIO } from '@gltf-transform/core';
import { ALL_EXTENSIONS, KHRDracoMeshCompression } from '@gltf-transform/extensions';
import draco3d from 'draco3dgltf';

function usage(message) {
  console.error(`draco.mjs: ${message}\nusage: node tools/draco.mjs IN OUT [--method edgebreaker|sequential] ` +
                '[--position BITS] [--normal BITS] [--texcoord BITS] [--generic BITS] [--fallback]\n' +
                '       node tools/draco.mjs IN OUT --decode');
  process.exit(2);
}

const args = process.argv.slice(2);
const files = [];
const bits = { POSITION: 14, NORMAL: 10, TEX_COORD: 12, COLOR: 8, GENERIC: 12 };
const bitOptions = { '--position': 'POSITION', '--normal': 'NORMAL', '--texcoord': 'TEX_COORD', '--generic': 'GENERIC' };
let method = KHRDracoMeshCompression.EncoderMethod.EDGEBREAKER;
let required = true;
let decode = false;
for (let i = 0; i < args.length; ++i) {
  const a = args[i];
  if (a === '--method') {
    const m = args[++i];
    if (m === 'edgebreaker') method = KHRDracoMeshCompression.EncoderMethod.EDGEBREAKER;
    else if (m === 'sequential') method = KHRDracoMeshCompression.EncoderMethod.SEQUENTIAL;
    else usage(`--method takes edgebreaker or sequential, not ${m}`);
  } else if (a in bitOptions) {
    const n = Number(args[++i]);
    if (!Number.isInteger(n) || n < 1 || n > 30) usage(`${a} takes 1..30 bits`);
    bits[bitOptions[a]] = n;
  } else if (a === '--decode') {
    decode = true;
  } else if (a === '--fallback') {
    required = false;
  } else if (a.startsWith('--')) {
    usage(`unknown option ${a}`);
  } else {
    files.push(a);
  }
}
if (files.length !== 2) usage('needs IN and OUT');

try {
  const io = new NodeIO().registerExtensions(ALL_EXTENSIONS).registerDependencies({
    'draco3d.decoder': await draco3d.createDecoderModule(),
    'draco3d.encoder': await draco3d.createEncoderModule(),
  });
  const document = await io.read(files[0]);
  if (decode) {
    const used = document.getRoot().listExtensionsUsed().find((e) => e.extensionName === KHRDracoMeshCompression.EXTENSION_NAME);
    if (!used) throw new Error('does not use KHR_draco_mesh_compression');
    used.dispose();
  } else {
    document.createExtension(KHRDracoMeshCompression)
        .setRequired(required)
        .setEncoderOptions({ method, encodeSpeed: 5, decodeSpeed: 5, quantizationBits: bits });
  }
  await io.write(files[1], document);
} catch (e) {
  console.error(`draco.mjs: ${files[0]}: ${e.message || e}`);
  process.exit(1);
}
