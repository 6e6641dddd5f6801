// Browser test of the web viewer: headless Chromium loads `decouple view` on two clips, checks that
// each skeleton is drawn (its colour is on the canvas), that scrubbing changes the picture, and
// saves a screenshot.
//   node tests/viewer_test.mjs BIN_DIR VIEWER_DIR OUTPUT_DIR
import { spawn, execFileSync } from 'node:child_process';
import { mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { createRequire } from 'node:module';

const [binDir, viewerDir, outputDir] = process.argv.slice(2);
const require = createRequire(join(viewerDir, 'package.json'));
const { chromium } = require('playwright-core');

const dir = mkdtempSync(join(tmpdir(), 'decouple-viewer-'));
execFileSync(join(binDir, 'decouple'), ['synth', '--out', dir, '--neutral', '2', '--expressive', '0', '--seconds', '3']);
const server = spawn(join(binDir, 'decouple'), ['view', join(dir, 'neutral'), '--port', '0', '--viewer', viewerDir]);
let passed = 0, failed = 0;
const check = (name, ok, detail = '') => {
  if (ok) passed++; else { failed++; console.log(`FAILED ${name} ${detail}`); }
};
let browser;
try {
  const url = await new Promise((resolve, reject) => {
    server.stdout.on('data', (d) => { const m = String(d).match(/http:\/\/127\.0\.0\.1:\d+\//); if (m) resolve(m[0]); });
    server.on('exit', (code) => reject(new Error(`decouple view exited with ${code}`)));
    setTimeout(() => reject(new Error('decouple view printed no address')), 10000);
  });
  browser = await chromium.launch({
    executablePath: '/usr/bin/chromium',
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--disable-quic',
           '--no-first-run', '--disable-background-networking', '--disable-component-update', '--disable-sync'],
  });
  const page = await browser.newPage({ viewport: { width: 900, height: 600 } });
  page.on('pageerror', (e) => console.log('page error:', e.message));
  await page.goto(url);
  await page.waitForFunction(() => window.viewer && (window.viewer.ready || window.viewer.error), null, { timeout: 30000 });
  check('loaded', await page.evaluate(() => window.viewer.ready), await page.evaluate(() => window.viewer.error));
  check('two clips', (await page.evaluate(() => window.viewer.clips.length)) === 2);
  // Pixels of each clip's colour on the canvas, at time 0 and half way.
  const colourCounts = () => page.evaluate(() => {
    const gl = document.querySelector('canvas');
    const c = document.createElement('canvas');
    c.width = gl.width; c.height = gl.height;
    const ctx = c.getContext('2d');
    ctx.drawImage(gl, 0, 0);
    const d = ctx.getImageData(0, 0, c.width, c.height).data;
    const targets = [[0x2a, 0x70, 0xbf], [0xd9, 0x5f, 0x00]];
    const counts = targets.map(() => 0);
    let signature = 0;
    for (let i = 0; i < d.length; i += 4) {
      targets.forEach((t, k) => { if (Math.abs(d[i] - t[0]) + Math.abs(d[i + 1] - t[1]) + Math.abs(d[i + 2] - t[2]) < 90) counts[k]++; });
      if (d[i] < 250) signature = (signature * 31 + i) % 1000000007;
    }
    return { counts, signature };
  });
  await page.evaluate(() => { window.viewer.playing = false; window.viewer.setTime(0); });
  const before = await colourCounts();
  check('first skeleton drawn', before.counts[0] > 30, JSON.stringify(before.counts));
  check('second skeleton drawn', before.counts[1] > 30, JSON.stringify(before.counts));
  await page.evaluate(() => window.viewer.setTime(window.viewer.duration / 2));
  const after = await colourCounts();
  check('scrubbing changes the picture', after.signature !== before.signature);
  check('time follows the scrubber', Math.abs((await page.evaluate(() => window.viewer.time)) - (await page.evaluate(() => window.viewer.duration / 2))) < 1e-6);
  await page.screenshot({ path: join(outputDir, 'viewer_test.png') });
} catch (e) {
  failed++;
  console.log('FAILED', e.message);
} finally {
  if (browser) await browser.close();
  server.kill();
  rmSync(dir, { recursive: true, force: true });
}
console.log(`${passed} passed, ${failed} failed`);
process.exit(failed ? 1 : 0);
