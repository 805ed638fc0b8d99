// Reads USD files with TinyUSDZ (npm tinyusdz, a WebAssembly build that runs in browsers only)
// inside headless Chromium, and prints what it saw as JSON on stdout:
//   node usd_independent.mjs <tinyusdz prefix> <work dir> FILE...
//   -> [{"file", "ok", "error", "meshes": [{"name", "path", "points": [x, y, z, ...]}], "usda"}]
// "usda" is the layer as TinyUSDZ writes it back as text (layerToString), "" when it cannot.
// Chromium runs with a fresh profile and no network use (the flags below); files are read from
// file:// URLs. Exit status 0 when Chromium ran and every file was reported (a file TinyUSDZ
// refuses is reported with ok=false), 2 otherwise.
import { spawnSync } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { pathToFileURL } from 'node:url';

const [prefix, work, ...files] = process.argv.slice(2);
if (!prefix || !work || files.length === 0) {
  console.error('usage: usd_independent.mjs <tinyusdz prefix> <work dir> FILE...');
  process.exit(2);
}
fs.mkdirSync(work, { recursive: true });
const module = pathToFileURL(path.join(prefix, 'node_modules', 'tinyusdz', 'tinyusdz.js')).href;
const urls = files.map((f) => pathToFileURL(path.resolve(f)).href);

// The page: load each file, list its meshes and points, write the result base64-encoded into
// the DOM (the dumped DOM is HTML; base64 survives it unescaped).
const page = `<!doctype html><html><body><pre id="out">pending</pre><script type="module">
import init from ${JSON.stringify(module)};
const urls = ${JSON.stringify(urls)};
const out = [];
function b64(s) { const u = new TextEncoder().encode(s); let b = ''; for (let i = 0; i < u.length; i += 0x8000) b += String.fromCharCode(...u.subarray(i, i + 0x8000)); return btoa(b); }
try {
  const native = await init({});
  for (const url of urls) {
    const r = { file: decodeURIComponent(new URL(url).pathname), ok: false, error: '', meshes: [], usda: '' };
    try {
      const bytes = new Uint8Array(await (await fetch(url)).arrayBuffer());
      const name = url.split('/').pop();
      const loader = new native.TinyUSDZLoaderNative();
      r.ok = !!loader.loadFromBinary(bytes, name);
      if (!r.ok) r.error = String(loader.error());
      else {
        const n = loader.numMeshes();
        for (let i = 0; i < n; ++i) {
          const m = loader.getMesh(i);
          r.meshes.push({ name: String(m.primName), path: String(m.absPath), points: Array.from(m.points || []) });
        }
      }
      const layer = new native.TinyUSDZLoaderNative();
      if (layer.loadAsLayerFromBinary(bytes, name)) r.usda = String(layer.layerToString());
    } catch (e) { r.error = String(e); }
    out.push(r);
  }
  document.getElementById('out').textContent = 'OK:' + b64(JSON.stringify(out));
} catch (e) {
  document.getElementById('out').textContent = 'FAIL:' + b64(String(e));
}
</script></body></html>`;
const pagePath = path.join(work, 'tinyusdz_read.html');
fs.writeFileSync(pagePath, page);
const profile = fs.mkdtempSync(path.join(os.tmpdir(), 'cagemark-chromium-'));
const chromium = process.env.CAGEMARK_CHROMIUM || 'chromium';
const run = spawnSync(chromium, [
  '--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
  '--disable-background-networking', '--disable-component-update', '--disable-sync',
  `--user-data-dir=${profile}`, '--allow-file-access-from-files', '--virtual-time-budget=120000',
  '--dump-dom', pathToFileURL(pagePath).href,
], { encoding: 'utf8', maxBuffer: 1 << 30, timeout: 600000 });
fs.rmSync(profile, { recursive: true, force: true });
const m = /<pre id="out">(OK|FAIL):([A-Za-z0-9+/=]*)<\/pre>/.exec(run.stdout || '');
if (!m) {
  console.error(`usd_independent: chromium gave no result (status ${run.status}): ${(run.stderr || '').slice(-2000)}`);
  process.exit(2);
}
const text = Buffer.from(m[2], 'base64').toString('utf8');
if (m[1] === 'FAIL') {
  console.error(`usd_independent: tinyusdz failed to start: ${text}`);
  process.exit(2);
}
process.stdout.write(text + '\n');
