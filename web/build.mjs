// Bundles the dashboard (src/) into dist/: index.html, assets/app.js and assets/app.css,
// minified by esbuild; fails when the bundle is over 300 kB gzipped (issue 11). Usage:
// node build.mjs [--out DIR].
import { build } from 'esbuild';
import { copyFileSync, mkdirSync, readFileSync, readdirSync, rmSync } from 'node:fs';
import { join } from 'node:path';
import { gzipSync } from 'node:zlib';

const outIndex = process.argv.indexOf('--out');
const outDir = outIndex > 0 ? process.argv[outIndex + 1] : 'dist';
// The largest bundle the issue allows, gzipped.
const maxGzipBytes = 300 * 1024;

rmSync(outDir, { recursive: true, force: true });
mkdirSync(join(outDir, 'assets'), { recursive: true });
await build({
  entryPoints: { app: 'src/main.js' },
  bundle: true,
  minify: true,
  format: 'esm',
  target: ['es2022'],
  outdir: join(outDir, 'assets'),
  logLevel: 'warning',
});
copyFileSync('src/index.html', join(outDir, 'index.html'));

let gzipBytes = 0;
for (const name of readdirSync(join(outDir, 'assets'))) {
  gzipBytes += gzipSync(readFileSync(join(outDir, 'assets', name))).length;
}
gzipBytes += gzipSync(readFileSync(join(outDir, 'index.html'))).length;
console.log(`web: bundle ${(gzipBytes / 1024).toFixed(1)} kB gzipped in ${outDir}`);
if (gzipBytes > maxGzipBytes) {
  console.error(`web: bundle = ${gzipBytes} bytes gzipped: expected at most ${maxGzipBytes}`);
  process.exit(1);
}
