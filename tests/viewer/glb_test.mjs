// The GLB scene of a run (ctest Formats.GlbIsValidGltf; docs/formats.md "GLB scene"): plans a
// small run, writes `visgrasp view --glb`, and checks it with the Khronos glTF validator (npm
// gltf-validator, from build/web): no error and no warning, one draw per part (the object, the
// reconstruction, each hand piece, each contact). Exit 77 (skipped) when the validator is absent.
//
//   node glb_test.mjs VISGRASP_CLI WEB_DIR WORK_DIR
import { spawnSync } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import { pathToFileURL } from 'node:url';

const [cli, webDir, workDir] = process.argv.slice(2);
const entry = path.join(webDir, 'node_modules/gltf-validator/index.js');
if (!fs.existsSync(entry)) {
  console.log(`SKIP: ${entry} is absent (scripts/install-deps.sh runs npm ci into ${webDir})`);
  process.exit(77);
}
const validator = (await import(pathToFileURL(entry).href)).default;
function run(args) {
  const r = spawnSync(cli, args, { encoding: 'utf8' });
  if (r.status !== 0) {
    console.log(`FAIL: visgrasp ${args.join(' ')} exited ${r.status}\n${r.stdout}${r.stderr}`);
    process.exit(1);
  }
}
fs.rmSync(workDir, { recursive: true, force: true });
const runDir = path.join(workDir, 'run'), glb = path.join(workDir, 'scene.glb');
run(['plan', '--object', 'box', '--num-views', '8', '--hand', 'radial3', '--quiet', '--out', runDir]);
run(['view', runDir, '--glb', glb, '--quiet']);
const report = await validator.validateBytes(new Uint8Array(fs.readFileSync(glb)));
const result = JSON.parse(fs.readFileSync(path.join(runDir, 'result.json'), 'utf8'));
let failures = 0;
function check(ok, what) {
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}`);
  if (!ok) ++failures;
}
for (const m of report.issues.messages) console.log(`  ${m.severity} ${m.code} ${m.pointer || ''}: ${m.message}`);
check(report.issues.numErrors === 0, `glTF validator: ${report.issues.numErrors} errors`);
check(report.issues.numWarnings === 0, `glTF validator: ${report.issues.numWarnings} warnings`);
// 13 pieces of radial3 (the palm, 3 fingers x 4 shapes), the object, the reconstruction, the contacts.
const expected = 1 + 1 + 13 + result.grasp.contacts.length;
check(report.info.drawCallCount === expected, `${report.info.drawCallCount} draws, ${expected} parts`);
check(report.info.materialCount === 4, `${report.info.materialCount} materials`);
console.log(failures ? `${failures} check(s) failed` : 'all checks passed');
process.exit(failures ? 1 : 0);
