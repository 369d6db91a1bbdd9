// Browser test of the viewer: Debian's chromium (headless, no sandbox, no
// background networking) driven by playwright-core loads the page served by
// `funphase view`, checks that every skeleton loads and moves between two
// moments, that Bandai Namco's 6-channel joints keep their bone lengths, that
// a several-ROOT file plays and a broken file gives a readable message, that
// no request leaves 127.0.0.1, and saves a screenshot.
//
//   node web/test/viewer_test.mjs FUNPHASE_EXE OUT_DIR [SHARED_DATA]
// Exit 0 passed, 1 failed, 77 skipped (chromium or playwright-core missing:
// the reason is printed; ctest shows the test as skipped, not passed).
import { spawn, spawnSync } from 'node:child_process';
import { existsSync, mkdirSync, mkdtempSync, readdirSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

const SKIP = 77;
const here = dirname(fileURLToPath(import.meta.url));
const [exe, outDir, sharedData] = process.argv.slice(2);
if (!exe || !outDir) {
  console.error('usage: viewer_test.mjs FUNPHASE_EXE OUT_DIR [SHARED_DATA]');
  process.exit(1);
}
const chromiumPath = process.env.FUNPHASE_CHROMIUM || '/usr/bin/chromium';
if (!existsSync(chromiumPath)) {
  console.log(`SKIPPED: ${chromiumPath} not found (install Debian's chromium: scripts/setup.sh)`);
  process.exit(SKIP);
}
let chromium;
try {
  ({ chromium } = await import('playwright-core'));
} catch (e) {
  console.log(`SKIPPED: playwright-core not installed in web/node_modules (run scripts/setup.sh): ${e.message}`);
  process.exit(SKIP);
}

const failures = [];
const check = (ok, what) => {
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}`);
  if (!ok) failures.push(what);
};

mkdirSync(outDir, { recursive: true });
const data = join(outDir, 'viewer_input');
rmSync(data, { recursive: true, force: true });
mkdirSync(data, { recursive: true });

// Inputs: our own writer's output (synth, 30 fps and 60 fps), a two-ROOT
// file, a broken file, a Bandai Namco clip when the shared data is there, and
// a results JSON beside them.
for (const [style, fps] of [['walk', 30], ['jog', 60]]) {
  const r = spawnSync(exe, ['synth', '--style', style, '--seconds', '2', '--fps', String(fps), '--out', join(data, `${style}.bvh`)], { encoding: 'utf8' });
  if (r.status !== 0) {
    console.error(`funphase synth failed: ${r.stderr}`);
    process.exit(1);
  }
}
const twoRoots = `HIERARCHY
ROOT A
{
	OFFSET 0 0 0
	CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
	JOINT A1
	{
		OFFSET 0 50 0
		CHANNELS 3 Zrotation Xrotation Yrotation
		End Site
		{
			OFFSET 0 50 0
		}
	}
}
ROOT B
{
	OFFSET 100 0 0
	CHANNELS 3 Xposition Yposition Zposition
	JOINT B1
	{
		OFFSET 0 40 0
		CHANNELS 3 Yrotation Xrotation Zrotation
		End Site
		{
			OFFSET 0 40 0
		}
	}
}
MOTION
Frames: 3
Frame Time: 0.5
0 0 0 0 0 0 0 0 0   100 0 0  0 0 0
10 0 0 0 0 0 0 0 90   120 0 0  0 0 0
20 0 0 0 0 0 0 0 0   140 0 0  0 0 0
`;
writeFileSync(join(data, 'two_roots.bvh'), twoRoots);
writeFileSync(join(data, 'broken.bvh'), 'HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 3 Xscale Yscale Zscale\n}\nMOTION\nFrames: 1\nFrame Time: 0.033\n1 1 1\n');
writeFileSync(join(data, 'results.json'), JSON.stringify({ method: 'test', position_error_cm: 1.5, rows: [{ name: 'a', value: 1 }, { name: 'b', value: 2 }] }));
const files = ['walk.bvh', 'jog.bvh', 'two_roots.bvh', 'broken.bvh'].map((f) => join(data, f));
let bandai = null;
if (sharedData) {
  const dir = join(sharedData, 'bandai_namco', 'dataset-2', 'data');
  if (existsSync(dir)) {
    const name = readdirSync(dir).filter((f) => f.endsWith('.bvh')).sort()[0];
    if (name) files.push((bandai = join(dir, name)));
  }
}
if (!bandai) console.log('note: Bandai Namco data not found; its 6-channel check is left out');

// Serve.
const server = spawn(exe, ['view', ...files, '--port', '0'], { stdio: ['ignore', 'pipe', 'pipe'] });
let serverOutput = '';
const url = await new Promise((resolveUrl, reject) => {
  const timer = setTimeout(() => reject(new Error(`no URL from funphase view: ${serverOutput}`)), 60000);
  const onData = (chunk) => {
    serverOutput += chunk;
    const m = serverOutput.match(/http:\/\/127\.0\.0\.1:\d+\//);
    if (m) { clearTimeout(timer); resolveUrl(m[0]); }
  };
  server.stdout.on('data', onData);
  server.stderr.on('data', onData);
  server.on('exit', (code) => reject(new Error(`funphase view exited (${code}): ${serverOutput}`)));
}).catch((e) => { console.error(e.message); process.exit(1); });
console.log(`viewer at ${url}`);

const profile = mkdtempSync(join(tmpdir(), 'funphase-chromium-'));
let context;
try {
  context = await chromium.launchPersistentContext(profile, {
    executablePath: chromiumPath,
    headless: true,
    viewport: { width: 1600, height: 900 },
    args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking',
      '--disable-component-update', '--disable-sync', '--disable-default-apps', '--disable-extensions',
      '--use-angle=swiftshader', '--enable-unsafe-swiftshader'],
  });
  const page = context.pages()[0] ?? await context.newPage();
  const foreign = [];
  const consoleErrors = [];
  page.on('request', (r) => { if (!r.url().startsWith(url)) foreign.push(r.url()); });
  page.on('console', (m) => { if (m.type() === 'error') consoleErrors.push(m.text()); });
  page.on('pageerror', (e) => consoleErrors.push(e.message));
  await page.goto(url);
  await page.waitForFunction(() => window.funphase && window.funphase.ready, null, { timeout: 60000 });
  const panels = await page.evaluate(() => window.funphase.panels());
  const errors = await page.evaluate(() => window.funphase.errors);
  const warnings = await page.evaluate(() => window.funphase.warnings);
  console.log('panels:', JSON.stringify(panels));
  console.log('messages:', JSON.stringify({ errors, warnings }));
  const byName = Object.fromEntries(panels.map((p, i) => [p.name, { ...p, i }]));
  check(byName['walk.bvh']?.ok && byName['jog.bvh']?.ok, 'our writer\'s BVH files load');
  check(Math.abs(byName['walk.bvh']?.fps - 30) < 1e-6 && Math.abs(byName['jog.bvh']?.fps - 60) < 1e-6, '30 and 60 fps files keep their rates');
  check(byName['two_roots.bvh']?.ok && byName['two_roots.bvh'].roots === 2, 'a two-ROOT file plays both roots');
  check(!byName['broken.bvh']?.ok && errors.some((e) => e.includes('broken.bvh') && e.includes('Xscale')), 'an unplayable file gives a readable message naming it');
  check(panels.filter((p) => p.ok).every((p) => p.drawn), 'every loaded panel has a WebGL renderer');

  await page.evaluate(() => window.funphase.pause());
  const at = async (t) => page.evaluate((t) => { window.funphase.setTime(t); return [0, 1, 2, 3, 4].map((i) => window.funphase.bonePositions(i)); }, t);
  const a = await at(0.2), b = await at(0.9);
  const moved = (i) => Math.max(...a[i].map((bone, k) => Math.hypot(...bone.position.map((v, d) => v - b[i][k].position[d]))));
  check(moved(byName['walk.bvh'].i) > 5, `walk skeleton moves between 0.2 s and 0.9 s (${moved(byName['walk.bvh'].i).toFixed(1)} cm)`);
  check(moved(byName['jog.bvh'].i) > 5, `jog skeleton (60 fps) moves (${moved(byName['jog.bvh'].i).toFixed(1)} cm)`);
  // Same time, same clock: the 60 fps clip is at frame 2t*30 of its own.
  const info = await page.evaluate(() => { window.funphase.setTime(0.5); return [...document.querySelectorAll('.panel .info')].map((e) => e.textContent); });
  check(info[byName['walk.bvh'].i].startsWith('frame 16 / 60') && info[byName['jog.bvh'].i].startsWith('frame 31 / 120'), `frame counters at 0.5 s: ${info[byName['walk.bvh'].i]} | ${info[byName['jog.bvh'].i]}`);
  // Two roots: at t = 0.5 s (frame 1) root A is at x = 10, B at 120 and A1 turned 90 degrees about Y.
  const two = await page.evaluate(() => { window.funphase.setTime(0.5); return window.funphase.bonePositions(2); });
  const pos = Object.fromEntries(two.map((b) => [b.name, b.position]));
  check(Math.abs(pos.A?.[0] - 10) < 1e-6 && Math.abs(pos.B?.[0] - 120) < 1e-6, `two-ROOT file: root positions at frame 1 (A x=${pos.A?.[0]}, B x=${pos.B?.[0]})`);
  if (bandai) {
    const i = panels.findIndex((p) => bandai.endsWith(p.name));
    check(panels[i]?.ok, 'Bandai Namco clip (6 channels on every joint) loads');
    const bones = await page.evaluate((i) => { window.funphase.setTime(0); return window.funphase.bonePositions(i); }, i);
    const p = Object.fromEntries(bones.map((x) => [x.name, x.position]));
    const len = Math.hypot(...p.Spine.map((v, d) => v - p.Hips[d]));
    // The file's Spine OFFSET is 15.7357 cm; three.js alone would draw 31.5.
    check(Math.abs(len - 15.7357) < 0.05, `Bandai Namco Hips-Spine bone keeps its length (${len.toFixed(3)} cm, file OFFSET 15.736)`);
  }
  const tables = await page.evaluate(() => [...document.querySelectorAll('#results table')].map((t) => t.innerText));
  check(tables.some((t) => t.includes('position_error_cm') && t.includes('1.5')) && tables.some((t) => t.includes('value')), 'results.json shown as tables');
  check(foreign.length === 0, `no request leaves the viewer's server (${foreign.slice(0, 3).join(', ')})`);
  check(consoleErrors.length === 0, `no errors in the browser console (${consoleErrors.slice(0, 3).join(' | ')})`);

  await page.evaluate(() => window.funphase.setTime(0.6));
  await page.waitForTimeout(300);
  const shot = resolve(outDir, 'viewer.png');
  await page.screenshot({ path: shot });
  console.log(`screenshot: ${shot}`);
} catch (e) {
  failures.push(`browser run: ${e.message}`);
  console.log(`FAIL browser run: ${e.stack}`);
} finally {
  if (context) await context.close();
  server.kill('SIGTERM');
  rmSync(profile, { recursive: true, force: true });
}
if (failures.length) {
  console.log(`${failures.length} check(s) failed`);
  process.exit(1);
}
console.log('viewer test passed');
