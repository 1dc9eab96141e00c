// Browser test of `gesturexl view`: headless Debian chromium (driven by playwright-core) opens generated pages
// from file:// and checks that
//  - page.html#t=1 and #t=5 open paused at those times, the canvas shows the figure (pixels of its colour, and
//    non-background pixels at the projected joints) and the two screenshots differ;
//  - the page's joint positions equal `gesturexl bvh positions` to 1e-3 cm (GENEA sample: main agent and
//    interlocutor, whose position channels the three.js BVHLoader would double; ZEGGS);
//  - the page logs no console error and throws nothing.
// usage: node viewer_test.mjs GESTUREXL_BINARY SOURCE_DIR WORK_DIR
import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import { createRequire } from 'node:module';
import path from 'node:path';
import { pathToFileURL } from 'node:url';
import zlib from 'node:zlib';

const [bin, src, work] = process.argv.slice(2);
if (!bin || !src || !work) throw new Error('usage: node viewer_test.mjs GESTUREXL SOURCE_DIR WORK_DIR');
const require = createRequire(path.join(src, 'viewer', 'package.json'));
const { chromium } = require('playwright-core');

let failures = 0;
function check(ok, what) {
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}`);
  if (!ok) failures++;
}

// ---- inputs
fs.rmSync(work, { recursive: true, force: true });
fs.mkdirSync(work, { recursive: true });
const td = path.join(src, 'testdata');
const genea = path.join(td, 'bvh', 'genea2023_skeleton');
const tst = path.join(td, 'genea_tiny', 'tst');
const zeggs = path.join(td, 'bvh', 'zeggs', '067_Speech_2_x_1_0.bvh');
const run = (...args) => execFileSync(bin, args, { stdio: ['ignore', 'pipe', 'inherit'] }).toString();
run('view', path.join(genea, 'sample1.bvh'), '--interlocutor', path.join(genea, 'sample2.bvh'),
    '--audio', path.join(tst, 'main-agent', 'wav', 'tst_2023_v0_001_main-agent.wav'),
    '--transcript', path.join(tst, 'main-agent', 'tsv', 'tst_2023_v0_001_main-agent.tsv'),
    '--inter-audio', path.join(tst, 'interloctr', 'wav', 'tst_2023_v0_001_interloctr.wav'),
    '--inter-transcript', path.join(tst, 'interloctr', 'tsv', 'tst_2023_v0_001_interloctr.tsv'),
    '--out', path.join(work, 'genea.html'));
run('view', zeggs, '--out', path.join(work, 'zeggs.html'));
run('bvh', 'positions', path.join(genea, 'sample1.bvh'), '--out', path.join(work, 'sample1.npy'));
run('bvh', 'positions', path.join(genea, 'sample2.bvh'), '--out', path.join(work, 'sample2.npy'));
run('bvh', 'positions', zeggs, '--out', path.join(work, 'zeggs.npy'));

function readNpy(file) { // little-endian float32, C order
  const b = fs.readFileSync(file);
  const hlen = b.readUInt16LE(8);
  const header = b.subarray(10, 10 + hlen).toString('latin1');
  if (!header.includes("'<f4'") || header.includes("'fortran_order': True")) throw new Error(`${file}: ${header}`);
  const shape = header.match(/'shape': \(([^)]*)\)/)[1].split(',').filter((s) => s.trim()).map(Number);
  const off = 10 + hlen;
  const data = new Float32Array(b.buffer.slice(b.byteOffset + off, b.byteOffset + b.length));
  return { shape, data };
}

function decodePng(buf) { // 8-bit RGB or RGBA, non-interlaced (what chromium writes)
  let pos = 8, width = 0, height = 0, ctype = 0;
  const idat = [];
  while (pos < buf.length) {
    const len = buf.readUInt32BE(pos), type = buf.toString('latin1', pos + 4, pos + 8);
    const body = buf.subarray(pos + 8, pos + 8 + len);
    if (type === 'IHDR') {
      width = body.readUInt32BE(0); height = body.readUInt32BE(4); ctype = body[9];
      if (body[8] !== 8 || (ctype !== 2 && ctype !== 6) || body[12] !== 0) throw new Error('unsupported PNG');
    } else if (type === 'IDAT') idat.push(body);
    pos += 12 + len;
  }
  const bpp = ctype === 6 ? 4 : 3, stride = width * bpp;
  const raw = zlib.inflateSync(Buffer.concat(idat));
  const px = Buffer.alloc(width * height * 3);
  let prev = Buffer.alloc(stride), cur = Buffer.alloc(stride);
  for (let y = 0; y < height; ++y) {
    const f = raw[y * (stride + 1)];
    raw.copy(cur, 0, y * (stride + 1) + 1, (y + 1) * (stride + 1));
    for (let i = 0; i < stride; ++i) {
      const a = i >= bpp ? cur[i - bpp] : 0, b = prev[i], c = i >= bpp ? prev[i - bpp] : 0;
      let p = 0;
      if (f === 1) p = a; else if (f === 2) p = b; else if (f === 3) p = (a + b) >> 1;
      else if (f === 4) { const q = a + b - c, pa = Math.abs(q - a), pb = Math.abs(q - b), pc = Math.abs(q - c); p = pa <= pb && pa <= pc ? a : pb <= pc ? b : c; }
      cur[i] = (cur[i] + p) & 255;
    }
    for (let x = 0; x < width; ++x) for (let k = 0; k < 3; ++k) px[(y * width + x) * 3 + k] = cur[x * bpp + k];
    [prev, cur] = [cur, prev];
  }
  return { width, height, px };
}

const BG = [0x1d, 0x20, 0x27];
const far = (img, i, c, d) => Math.abs(img.px[i] - c[0]) + Math.abs(img.px[i + 1] - c[1]) + Math.abs(img.px[i + 2] - c[2]) > d;
function orangePixels(img) { // the main agent's colour (0xff8c1a, lit): red well above blue
  let n = 0;
  for (let i = 0; i < img.px.length; i += 3) if (img.px[i] > 120 && img.px[i] - img.px[i + 2] > 80 && img.px[i] > img.px[i + 1]) n++;
  return n;
}

// ---- browser
const profile = fs.mkdtempSync(path.join(work, 'chromium-profile-'));
const browser = await chromium.launchPersistentContext(profile, {
  executablePath: process.env.GXL_CHROMIUM || '/usr/bin/chromium',
  headless: true,
  args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
         '--disable-background-networking', '--disable-component-update', '--disable-sync',
         '--use-angle=swiftshader', '--enable-unsafe-swiftshader'],
  viewport: { width: 1280, height: 720 },
  timeout: 120000,
});

async function open(file, hash) {
  const page = await browser.newPage();
  const errors = [];
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  page.on('pageerror', (e) => errors.push(String(e)));
  page.on('request', (r) => { if (!r.url().startsWith('file:') && !r.url().startsWith('data:')) errors.push(`network request ${r.url()}`); });
  await page.goto(pathToFileURL(path.join(work, file)).href + hash, { waitUntil: 'load', timeout: 120000 });
  await page.waitForFunction(() => window.gxl && window.gxl.ready, null, { timeout: 120000 }).catch((e) => errors.push(String(e)));
  return { page, errors };
}

async function shot(name, page) {
  const buf = await page.locator('#view canvas').screenshot({ timeout: 60000 });
  fs.writeFileSync(path.join(work, name), buf);
  return decodePng(buf);
}

async function pageCase(file, figuresAndNpy) {
  const imgs = [];
  for (const t of [1, 5]) {
    const { page, errors } = await open(file, `#t=${t}`);
    const state = await page.evaluate(() => ({ time: gxl.time(), playing: gxl.playing(), figures: gxl.figures }));
    check(Math.abs(state.time - t) < 1e-9 && !state.playing, `${file}#t=${t}: opens paused at ${state.time} s`);
    const img = await shot(`${path.basename(file, '.html')}_t${t}.png`, page);
    const pts = await page.evaluate(() => gxl.screenPoints(0));
    let inside = 0, drawn = 0;
    for (const [x, y] of pts) {
      const xi = Math.round(x), yi = Math.round(y);
      if (xi < 2 || yi < 2 || xi >= img.width - 2 || yi >= img.height - 2) continue;
      inside++;
      let hit = false;
      for (let dy = -2; dy <= 2 && !hit; ++dy) for (let dx = -2; dx <= 2 && !hit; ++dx) hit = far(img, ((yi + dy) * img.width + xi + dx) * 3, BG, 60);
      drawn += hit;
    }
    check(inside > pts.length / 2 && drawn >= 0.9 * inside, `${file}#t=${t}: ${drawn} of ${inside} on-screen joints lie on drawn pixels`);
    const orange = orangePixels(img);
    check(orange > 400, `${file}#t=${t}: ${orange} pixels of the main agent's colour`);
    if (t === 1) {
      for (const { fig, npy } of figuresAndNpy) {
        const ref = readNpy(path.join(work, npy));
        const [T, N] = ref.shape;
        check(state.figures[fig].nodes === N && state.figures[fig].frames === T, `${file} figure ${fig}: ${state.figures[fig].nodes} nodes, ${state.figures[fig].frames} frames (bvh positions: ${N}, ${T})`);
        let worst = 0;
        for (const k of [0, 1, Math.floor(T / 3), Math.floor(T / 2), T - 1]) {
          const p = await page.evaluate(([f, k]) => gxl.jointPositions(f, k), [fig, k]);
          for (let i = 0; i < N * 3; ++i) worst = Math.max(worst, Math.abs(p[i] - ref.data[k * N * 3 + i]));
        }
        check(worst <= 1e-3, `${file} figure ${fig}: max |page - bvh positions| = ${worst.toExponential(3)} cm`);
      }
      const after = await page.evaluate(() => gxl.time());
      check(after === state.time, `${file}: jointPositions leaves the time at ${after}`);
    }
    check(errors.length === 0, `${file}#t=${t}: no console errors${errors.length ? ': ' + errors.join(' | ') : ''}`);
    imgs.push(img);
    await page.close();
  }
  let diff = 0;
  for (let i = 0; i < imgs[0].px.length; i += 3) diff += far(imgs[0], i, [imgs[1].px[i], imgs[1].px[i + 1], imgs[1].px[i + 2]], 30);
  check(diff > 300, `${file}: ${diff} pixels differ between #t=1 and #t=5`);
}

try {
  await pageCase('genea.html', [{ fig: 0, npy: 'sample1.npy' }, { fig: 1, npy: 'sample2.npy' }]);
  await pageCase('zeggs.html', [{ fig: 0, npy: 'zeggs.npy' }]);
  // Playing moves the clock (wall clock or audio) and pausing stops it.
  const { page, errors } = await open('genea.html', '#t=2');
  await page.evaluate(() => gxl.play());
  await page.waitForTimeout(700);
  const t1 = await page.evaluate(() => { gxl.pause(); return gxl.time(); });
  await page.waitForTimeout(300);
  const t2 = await page.evaluate(() => gxl.time());
  check(t1 > 2.2 && t1 < 4 && t2 === t1, `play from 2 s for 0.7 s reached ${t1.toFixed(3)} s; paused stays at ${t2.toFixed(3)} s`);
  check(errors.length === 0, `play/pause: no console errors${errors.length ? ': ' + errors.join(' | ') : ''}`);
} finally {
  await browser.close();
}
console.log(failures ? `${failures} check(s) failed` : 'all browser checks passed');
process.exit(failures ? 1 : 0);
