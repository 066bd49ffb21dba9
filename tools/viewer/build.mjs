// Bundles src/viewer.js (three.js, its BVHLoader and OrbitControls) into one
// minified IIFE script for the pages of nmd view: node build.mjs OUT.js
// Run by the CMake target nmd_viewer_bundle; uses esbuild's API, which finds
// its own platform binary whether or not npm ran its install script.
import { buildSync } from 'esbuild';
import { fileURLToPath } from 'node:url';
import path from 'node:path';

const out = process.argv[2];
if (!out) {
  console.error('usage: node build.mjs OUT.js');
  process.exit(2);
}
const here = path.dirname(fileURLToPath(import.meta.url));
buildSync({
  entryPoints: [path.join(here, 'src', 'viewer.js')],
  bundle: true,
  format: 'iife',
  minify: true,
  target: 'es2020',
  legalComments: 'eof', // three.js's licence header stays in the page
  logLevel: 'warning',
  outfile: out,
});
