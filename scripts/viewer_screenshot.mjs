// A screenshot of a run's viewer page in Debian's headless chromium (docs/viewer.md):
//   node scripts/viewer_screenshot.mjs RUN_DIR OUT.png [FRAME] [WIDTHxHEIGHT]
// RUN_DIR/viewer/ must exist (visgrasp view RUN_DIR). FRAME: the hand's frame (default 0, -1 the
// last). Uses playwright-core from build/web (scripts/install-deps.sh), VISGRASP_WEB_DIR to
// override, and VISGRASP_CHROMIUM for another browser than /usr/bin/chromium.
import path from 'node:path';
import { fileURLToPath, pathToFileURL } from 'node:url';

const [runDir, out, frameArg = '0', size = '1200x800'] = process.argv.slice(2);
if (!runDir || !out) {
  console.error('usage: node scripts/viewer_screenshot.mjs RUN_DIR OUT.png [FRAME] [WIDTHxHEIGHT]');
  process.exit(2);
}
const root = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '..');
const web = process.env.VISGRASP_WEB_DIR || path.join(root, 'build/web');
const { chromium } = await import(pathToFileURL(path.join(web, 'node_modules/playwright-core/index.mjs')).href);
const [width, height] = size.split('x').map(Number);
const browser = await chromium.launch({
  executablePath: process.env.VISGRASP_CHROMIUM || '/usr/bin/chromium',
  args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader',
    '--disable-background-networking', '--disable-component-update', '--disable-sync', '--no-first-run'],
});
const page = await browser.newPage({ viewport: { width, height }, deviceScaleFactor: 1 });
await page.goto(pathToFileURL(path.join(path.resolve(runDir), 'viewer/index.html')).href);
await page.waitForFunction(() => window.visgraspViewer && (window.visgraspViewer.ready || window.visgraspViewer.error));
const error = await page.evaluate((frame) => {
  const v = window.visgraspViewer;
  if (!v.ready) return v.error;
  v.setFrame(frame < 0 ? v.frames + frame : frame);
  v.render();
  return '';
}, Number(frameArg));
if (error) {
  console.error(`viewer_screenshot: ${error}`);
  process.exit(1);
}
await page.screenshot({ path: out });
await browser.close();
console.log(out);
