// Browser test of the web viewer: headless Chromium loads `decouple view` on two clips, checks that
// each skeleton is drawn (its colour is on the canvas), that scrubbing changes the picture, and
// saves a screenshot; then on a split folder, that the legend shows and E*'s joints take the colour
// of their activity A at the current frame.
// Then split --format glb: layers.glb's animations play beside mechanics.bvh and match it; and a
// skinned character's layers.glb (blender.exports leaves one) is drawn with its mesh.
//   node tests/viewer_test.mjs BIN_DIR VIEWER_DIR OUTPUT_DIR SOURCE_DIR [CHARACTER_LAYERS_GLB]
import { spawn, execFileSync } from 'node:child_process';
import { copyFileSync, existsSync, mkdirSync, mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { createRequire } from 'node:module';

const [binDir, viewerDir, outputDir, sourceDir, characterLayers] = process.argv.slice(2);
const require = createRequire(join(viewerDir, 'package.json'));
const { chromium } = require('playwright-core');

const dir = mkdtempSync(join(tmpdir(), 'decouple-viewer-'));
execFileSync(join(binDir, 'decouple'), ['synth', '--out', dir, '--neutral', '2', '--expressive', '0', '--seconds', '3']);
const servers = [];
// `decouple view DIR` on a free port; resolves to its address.
const startViewer = (folder) => new Promise((resolve, reject) => {
  const server = spawn(join(binDir, 'decouple'), ['view', folder, '--port', '0', '--viewer', viewerDir]);
  servers.push(server);
  server.stdout.on('data', (d) => { const m = String(d).match(/http:\/\/127\.0\.0\.1:\d+\//); if (m) resolve(m[0]); });
  server.on('exit', (code) => reject(new Error(`decouple view exited with ${code}`)));
  setTimeout(() => reject(new Error('decouple view printed no address')), 10000);
});
let passed = 0, failed = 0;
const check = (name, ok, detail = '') => {
  if (ok) passed++; else { failed++; console.log(`FAILED ${name} ${detail}`); }
};
let browser;
try {
  const url = await startViewer(join(dir, 'neutral'));
  browser = await chromium.launch({
    executablePath: '/usr/bin/chromium',
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--disable-quic',
           '--no-first-run', '--disable-background-networking', '--disable-component-update', '--disable-sync'],
  });
  const page = await browser.newPage({ viewport: { width: 900, height: 600 } });
  // The viewer's canvas as RGBA bytes, in every page the test opens (the pixel checks below).
  await page.addInitScript(() => {
    window.canvasPixels = () => {
      const gl = document.querySelector('canvas');
      const c = document.createElement('canvas');
      c.width = gl.width; c.height = gl.height;
      const ctx = c.getContext('2d');
      ctx.drawImage(gl, 0, 0);
      return ctx.getImageData(0, 0, c.width, c.height).data;
    };
  });
  page.on('pageerror', (e) => console.log('page error:', e.message));
  await page.goto(url);
  await page.waitForFunction(() => window.viewer && (window.viewer.ready || window.viewer.error), null, { timeout: 30000 });
  check('loaded', await page.evaluate(() => window.viewer.ready), await page.evaluate(() => window.viewer.error));
  check('two clips', (await page.evaluate(() => window.viewer.clips.length)) === 2);
  // Pixels of each clip's colour on the canvas, at time 0 and half way.
  const colourCounts = () => page.evaluate(() => {
    const d = window.canvasPixels();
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

  // A split folder: E* (expression.bvh) comes with its activity per frame and joint.
  execFileSync(join(binDir, 'decouple'), ['synth', '--out', join(dir, 'x'), '--neutral', '1', '--expressive', '1', '--seconds', '3']);
  const expressive = join(dir, 'x', 'expressive', execFileSync('ls', [join(dir, 'x', 'expressive')]).toString().split('\n').find((f) => f.endsWith('.bvh')));
  execFileSync(join(binDir, 'decouple'), ['split', join(sourceDir, 'tests', 'data', 'golden_v1.dcm'), expressive, '--out', join(dir, 'split'), '--additive']);
  copyFileSync(expressive, join(dir, 'split', 'original.bvh'));
  await page.goto(await startViewer(join(dir, 'split')));
  await page.waitForFunction(() => window.viewer && (window.viewer.ready || window.viewer.error), null, { timeout: 30000 });
  check('split loaded', await page.evaluate(() => window.viewer.ready), await page.evaluate(() => window.viewer.error));
  check('legend shown', await page.evaluate(() => getComputedStyle(document.getElementById('legend')).display !== 'none'));
  const found = await page.evaluate(() => {
    const v = window.viewer;
    const index = v.clips.findIndex((c) => c.name === 'expression.bvh');
    const c = v.clips[index];
    if (!c || !c.activity) return null;
    // A joint whose A changes by more than 0.5 between two frames.
    for (let column = 0; column < c.activity.joints.length; ++column)
      for (let f = 1; f < c.activity.rows.length; ++f)
        if (Math.abs(c.activity.rows[f][column] - c.activity.rows[0][column]) > 0.5)
          return { index, joint: c.activity.joints[column], frames: [0, f], dt: c.activity.frameTime, balls: c.balls.length };
    return { index, joint: null, balls: c.balls.length };
  });
  check('expression has coloured joints', found && found.balls > 20, JSON.stringify(found));
  check('a joint whose activity changes', found && found.joint, JSON.stringify(found));
  if (found && found.joint) {
    const colours = [];
    for (const f of found.frames) {
      await page.evaluate((t) => { window.viewer.playing = false; window.viewer.setTime(t); }, f * found.dt + 1e-4);
      colours.push(await page.evaluate(([i, j]) => window.viewer.jointColour(i, j), [found.index, found.joint]));
    }
    check("a joint's colour follows its activity", colours[0] !== colours[1], JSON.stringify(colours));
  }
  // B' with the additive E* on top, composed live by three.js, is the original clip.
  const composed = 'mechanics.bvh + expression.additive.bvh';
  for (const t of [0.5, 1.7]) {
    await page.evaluate((x) => window.viewer.setTime(x), t);
    const off = await page.evaluate((n) => window.viewer.jointDistance(n, 'original.bvh'), composed);
    const mechanics = await page.evaluate(() => window.viewer.jointDistance('mechanics.bvh', 'original.bvh'));
    check(`composed layers are the original at ${t} s`, off !== null && off < 0.05, `${off} cm`);
    check(`B' alone is not the original at ${t} s`, mechanics > 1, `${mechanics} cm`);
  }
  await page.screenshot({ path: join(outputDir, 'viewer_activity_test.png') });

  // The same split as one layers.glb: an animation per layer, beside the BVH mechanics.
  execFileSync(join(binDir, 'decouple'), ['split', join(sourceDir, 'tests', 'data', 'golden_v1.dcm'), expressive, '--out', join(dir, 'glb'), '--format', 'glb']);
  copyFileSync(join(dir, 'split', 'mechanics.bvh'), join(dir, 'glb', 'mechanics.bvh'));
  await page.goto(await startViewer(join(dir, 'glb')));
  await page.waitForFunction(() => window.viewer && (window.viewer.ready || window.viewer.error), null, { timeout: 30000 });
  check('layers.glb loaded', await page.evaluate(() => window.viewer.ready), await page.evaluate(() => window.viewer.error));
  const names = await page.evaluate(() => window.viewer.clips.map((c) => c.name));
  check('an entry per layer', ['original', 'mechanics', 'expression', 'network'].every((n) => names.includes(`layers.glb: ${n}`)), JSON.stringify(names));
  check("layers.glb's expression has coloured joints", await page.evaluate(() => window.viewer.clips.find((c) => c.name === 'layers.glb: expression').balls.length > 20));
  for (const t of [0.5, 1.7]) {
    await page.evaluate((x) => { window.viewer.playing = false; window.viewer.setTime(x); }, t);
    const off = await page.evaluate(() => window.viewer.jointDistance('layers.glb: mechanics', 'mechanics.bvh'));
    check(`layers.glb's mechanics is mechanics.bvh at ${t} s`, off !== null && off < 0.05, `${off} cm`);
  }
  await page.screenshot({ path: join(outputDir, 'viewer_glb_test.png') });

  // A skinned character (made by Blender in blender.exports): its mesh is drawn and animates.
  if (characterLayers && existsSync(characterLayers)) {
    const folder = join(dir, 'character');
    mkdirSync(folder);
    copyFileSync(characterLayers, join(folder, 'layers.glb'));
    await page.goto(await startViewer(folder));
    await page.waitForFunction(() => window.viewer && (window.viewer.ready || window.viewer.error), null, { timeout: 30000 });
    check('character loaded', await page.evaluate(() => window.viewer.ready), await page.evaluate(() => window.viewer.error));
    const meshes = await page.evaluate(() => { let n = 0; window.viewer.clips[0].group.traverse((o) => { if (o.isSkinnedMesh) n++; }); return n; });
    check('the character has its skinned mesh', meshes === 1, `${meshes}`);
    const shaded = () => page.evaluate(() => {
      const d = window.canvasPixels();
      let grey = 0, signature = 0;  // the mesh's lit grey (neither white background nor a skeleton's colour)
      for (let i = 0; i < d.length; i += 4) {
        if (Math.abs(d[i] - d[i + 1]) < 12 && Math.abs(d[i + 1] - d[i + 2]) < 12 && d[i] < 235 && d[i] > 40) { grey++; signature = (signature * 31 + i) % 1000000007; }
      }
      return { grey, signature };
    });
    await page.evaluate(() => { window.viewer.playing = false; window.viewer.setTime(0); });
    const a = await shaded();
    await page.evaluate(() => window.viewer.setTime(window.viewer.duration / 2));
    const b = await shaded();
    check('the mesh is drawn', a.grey > 500, JSON.stringify(a));
    check('the mesh moves with the animation', a.signature !== b.signature);
    await page.screenshot({ path: join(outputDir, 'viewer_character_test.png') });
  } else if (characterLayers) {
    console.log(`(no character: ${characterLayers} not found; blender.exports makes it)`);
  }
} catch (e) {
  failed++;
  console.log('FAILED', e.message);
} finally {
  if (browser) await browser.close();
  for (const server of servers) server.kill();
  rmSync(dir, { recursive: true, force: true });
}
console.log(`${passed} passed, ${failed} failed`);
process.exit(failed ? 1 : 0);
