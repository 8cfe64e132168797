// The browser viewer in a headless browser (ctest Viewer.HeadlessChromium; docs/viewer.md):
// plans a small run, writes its viewer, opens the page from file:// (no network) in Debian's
// chromium driven by playwright-core, waits for window.visgraspViewer.ready, and checks the
// screenshot's pixels: each layer drawn alone covers the canvas where its geometry projects (the
// object's vertices, the contacts' centres, the centroids of the hand's convex pieces) and, with
// the layer hidden, those pixels are background. Then the same page through `visgrasp view
// --serve 0`. Exit 77 (skipped) when chromium or the npm packages are absent.
//
//   node viewer_test.mjs VISGRASP_CLI WEB_DIR WORK_DIR [SCREENSHOT.png]
import { spawn, spawnSync } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import { pathToFileURL } from 'node:url';

const [cli, webDir, workDir, screenshotOut] = process.argv.slice(2);
const SKIP = 77;
const chromiumPath = process.env.VISGRASP_CHROMIUM || '/usr/bin/chromium';
if (!fs.existsSync(chromiumPath)) {
  console.log(`SKIP: ${chromiumPath} is absent (scripts/install-deps.sh installs Debian's chromium)`);
  process.exit(SKIP);
}
const playwrightEntry = path.join(webDir, 'node_modules/playwright-core/index.mjs');
if (!fs.existsSync(playwrightEntry)) {
  console.log(`SKIP: ${playwrightEntry} is absent (scripts/install-deps.sh runs npm ci into ${webDir})`);
  process.exit(SKIP);
}
const { chromium } = await import(pathToFileURL(playwrightEntry).href);

let failures = 0;
function check(ok, what) {
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}`);
  if (!ok) ++failures;
}
function run(args) {
  const r = spawnSync(cli, args, { encoding: 'utf8' });
  if (r.status !== 0) {
    console.log(`FAIL: visgrasp ${args.join(' ')} exited ${r.status}\n${r.stdout}${r.stderr}`);
    process.exit(1);
  }
  return r.stdout;
}

// A small run: a box, 8 views, the 3-finger hand, snapshots for the slider.
fs.rmSync(workDir, { recursive: true, force: true });
const runDir = path.join(workDir, 'run');
run(['run', '--object', 'box', '--num-views', '8', '--hand', 'radial3', '--snapshots', '40',
  '--no-dense-hull', '--quiet', '--out', runDir]);
console.log(run(['view', runDir]).trim());
const result = JSON.parse(fs.readFileSync(path.join(runDir, 'result.json'), 'utf8'));

const browser = await chromium.launch({
  executablePath: chromiumPath,
  // As root the sandbox cannot start; software WebGL (SwiftShader); no background traffic.
  args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader',
    '--disable-background-networking', '--disable-component-update', '--disable-sync',
    '--no-first-run', '--disable-quic'],
});
const width = 960, height = 640;
const page = await browser.newPage({ viewport: { width, height }, deviceScaleFactor: 1 });
const errors = [];
const requests = [];
page.on('pageerror', (e) => errors.push(e.message));
page.on('request', (r) => requests.push(r.url()));

async function open(url) {
  await page.goto(url);
  await page.waitForFunction(() => window.visgraspViewer &&
    (window.visgraspViewer.ready || window.visgraspViewer.error), null, { timeout: 60000 });
  return page.evaluate(() => ({ ready: window.visgraspViewer.ready, error: window.visgraspViewer.error,
    layers: window.visgraspViewer.layers, frames: window.visgraspViewer.frames,
    surfaces: window.visgraspViewer.surfaces }));
}

// The screenshot's RGB at CSS pixels `pts` (decoded in the page: no image library needed here),
// and how many of its pixels fall in each colour class.
async function shoot() {
  const png = await page.screenshot();
  return page.evaluate(async (b64) => {
    const img = new Image();
    img.src = 'data:image/png;base64,' + b64;
    await img.decode();
    const c = document.createElement('canvas');
    c.width = img.width;
    c.height = img.height;
    const ctx = c.getContext('2d');
    ctx.drawImage(img, 0, 0);
    window.__shot = { w: c.width, h: c.height, d: ctx.getImageData(0, 0, c.width, c.height).data };
    return { w: c.width, h: c.height };
  }, png.toString('base64')).then(() => png);
}
async function rgbAt(pts) {
  return page.evaluate((pts) => {
    const s = window.__shot;
    return pts.map(([x, y]) => {
      const u = Math.round(x), v = Math.round(y);
      if (u < 0 || v < 0 || u >= s.w || v >= s.h) return null;
      const i = 4 * (v * s.w + u);
      return [s.d[i], s.d[i + 1], s.d[i + 2]];
    });
  }, pts);
}
// Colour classes of the page's colours under its lights (viewer.js COLOURS).
const is = {
  background: (c) => c[0] > 236 && c[1] > 236 && c[2] > 236,
  red: (c) => c[0] > 180 && c[1] < 90 && c[2] < 90,
  grey: (c) => Math.abs(c[0] - c[1]) < 14 && Math.abs(c[1] - c[2]) < 14 && c[0] < 236 && c[0] > 40,
  tan: (c) => c[0] > c[1] + 12 && c[1] > c[2] + 12 && c[0] > 90,
  blue: (c) => c[2] > c[0] + 40 && c[2] > c[1] + 10,
};
async function counts() {
  return page.evaluate((src) => {
    const f = {};
    for (const [k, v] of Object.entries(src)) f[k] = new Function('c', 'return (' + v + ')(c)');
    const s = window.__shot, out = {};
    for (const k of Object.keys(f)) out[k] = 0;
    for (let i = 0; i < s.d.length; i += 4) {
      const c = [s.d[i], s.d[i + 1], s.d[i + 2]];
      for (const k of Object.keys(f)) if (f[k](c)) ++out[k];
    }
    return out;
  }, Object.fromEntries(Object.entries(is).map(([k, v]) => [k, v.toString()])));
}

// 1. From file://, with no network.
const index = path.join(runDir, 'viewer', 'index.html');
const info = await open(pathToFileURL(index).href);
check(info.ready && !info.error, `the page is drawn from file:// (error: "${info.error}")`);
check(errors.length === 0, `no script errors (${errors.join('; ')})`);
const remote = requests.filter((u) => !u.startsWith('file:') && !u.startsWith('data:'));
check(remote.length === 0, `no request leaves the run folder (${remote.slice(0, 3).join(', ')})`);
for (const l of ['object', 'reconstruction', 'contacts', 'cones', 'plane', 'traces', 'hand', 'cameras'])
  check(info.layers.includes(l), `layer ${l} is there`);
const snaps = fs.readdirSync(path.join(runDir, 'snapshots')).filter((f) => f.endsWith('.ply')).length;
check(info.surfaces === snaps, `the surface slider has every snapshot (${info.surfaces} of ${snaps})`);
const trajPoints = JSON.parse(fs.readFileSync(path.join(runDir, 'trajectory.json'), 'utf8')).points.length;
check(info.frames === trajPoints, `the hand has every trajectory point (${info.frames} of ${trajPoints})`);

// 2. Everything drawn: every colour is on the screenshot.
await page.evaluate(() => { window.visgraspViewer.setFrame(0); window.visgraspViewer.render(); });
const png = await shoot();
if (screenshotOut) fs.writeFileSync(screenshotOut, png);
const all = await counts();
console.log(`pixels: ${JSON.stringify(all)}`);
check(all.grey > 2000, `the true object is drawn (${all.grey} grey pixels)`);
check(all.blue > 2000, `the reconstruction is drawn (${all.blue} blue pixels)`);
check(all.tan > 2000, `the hand is drawn (${all.tan} tan pixels)`);
check(all.red > 20, `the contacts are drawn (${all.red} red pixels)`);

// 3. Each layer alone: it covers its own points; hidden, those points are background.
async function alone(layer, frame, pick, colour, share) {
  await page.evaluate(([layer, frame]) => {
    const v = window.visgraspViewer;
    for (const l of v.layers) v.setLayer(l, l === layer);
    v.setFrame(frame);
    v.render();
  }, [layer, frame]);
  const pts = await page.evaluate((pick) => {
    const v = window.visgraspViewer;
    return v.points()[pick].map((p) => v.project(p)).filter((q) => q.inside).map((q) => [q.x, q.y]);
  }, pick);
  await shoot();
  const on = await rgbAt(pts);
  const hits = on.filter((c) => c && is[colour](c)).length;
  check(pts.length > 0 && hits >= share * pts.length,
    `${layer} alone at frame ${frame}: ${hits} of ${pts.length} of its points are ${colour}`);
  await page.evaluate((layer) => { window.visgraspViewer.setLayer(layer, false); window.visgraspViewer.render(); }, layer);
  await shoot();
  const off = await rgbAt(pts);
  const bg = off.filter((c) => c && is.background(c)).length;
  check(bg === pts.length, `${layer} hidden: ${bg} of ${pts.length} of those points are background`);
}
const last = info.frames - 1;
await alone('object', 0, 'object', 'grey', 0.9);
await alone('contacts', 0, 'contacts', 'red', 1.0);
await alone('hand', 0, 'hand', 'tan', 1.0);
await alone('hand', last, 'hand', 'tan', 1.0);

// 4. The hand moves along the trajectory: at the last frame each used fingertip is at its contact
// (the guarded close ends at most --guard-overshoot past it), at the first it is away.
const tips = await page.evaluate((last) => {
  const v = window.visgraspViewer;
  const at = (f) => { v.setFrame(f); return v.points().hand; };
  return { first: at(0), last: at(last), contacts: v.points().contacts };
}, last);
const near = (pts, c) => Math.min(...pts.map((p) => Math.hypot(p[0] - c[0], p[1] - c[1], p[2] - c[2])));
const tipRadius = Math.max(...result.grasp.hand.fingers.map((f) => f.tip_radius_m));
for (let i = 0; i < tips.contacts.length; ++i) {
  const d0 = near(tips.first, tips.contacts[i]), d1 = near(tips.last, tips.contacts[i]);
  // A tip sphere's centroid lies one tip radius off the contact, plus the overshoot (2 cm at most).
  check(d1 <= tipRadius + 0.021 && d1 < d0,
    `contact ${i}: nearest hand piece ${(1e3 * d1).toFixed(1)} mm at the end, ${(1e3 * d0).toFixed(1)} mm at the start`);
}

// 5. The same page served by visgrasp view --serve 0 (a free port on 127.0.0.1).
const server = spawn(cli, ['view', runDir, '--serve', '0', '--quiet']);
const url = await new Promise((resolve, reject) => {
  let out = '';
  server.stdout.on('data', (d) => {
    out += d;
    const m = out.match(/serving (http:\/\/127\.0\.0\.1:\d+\/)/);
    if (m) resolve(m[1]);
  });
  server.on('exit', (code) => reject(new Error(`visgrasp view --serve exited ${code}: ${out}`)));
  setTimeout(() => reject(new Error('visgrasp view --serve printed no address in 30 s')), 30000);
});
const served = await open(url);
check(served.ready && !served.error, `the page is drawn from ${url}`);
const missing = await page.evaluate(async (u) => (await fetch(u + '../result.json')).status, url);
check(missing === 404, `the server serves only the viewer folder (../result.json: ${missing})`);
const stopped = new Promise((resolve) => server.on('exit', (code, signal) => resolve([code, signal])));
server.kill('SIGINT');
const [code] = await stopped;
check(code === 0, `visgrasp view --serve stops on Ctrl-C with exit code 0 (${code})`);

await browser.close();
console.log(failures ? `${failures} check(s) failed` : 'all checks passed');
process.exit(failures ? 1 : 0);
