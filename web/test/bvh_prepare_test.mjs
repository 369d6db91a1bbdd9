// Unit test of bvh_prepare.js with three.js's BVHLoader in node (no
// browser): several roots split into their own columns, position channels
// flagged, unplayable files rejected with readable messages.
//   node web/test/bvh_prepare_test.mjs      exit 0 passed, 1 failed, 77 skipped (three missing)
import assert from 'node:assert/strict';

let BVHLoader;
try {
  ({ BVHLoader } = await import('three/addons/loaders/BVHLoader.js'));
} catch (e) {
  console.log(`SKIPPED: three.js not installed in web/node_modules (run scripts/setup.sh): ${e.message}`);
  process.exit(77);
}
const { prepareBvh, BvhProblem } = await import('../bvh_prepare.js');
console.warn = () => {};

const joint = (name, offset, channels, inner = '') =>
  `JOINT ${name}\n{\nOFFSET ${offset}\nCHANNELS ${channels.length} ${channels.join(' ')}\n${inner}}\n`;
const end = 'End Site\n{\nOFFSET 0 10 0\n}\n';

// Two roots: A (6 channels) with child A1 (3), B (3 positions) with child B1 (3).
const two = `HIERARCHY
ROOT A
{
OFFSET 0 0 0
CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
${joint('A1', '0 50 0', ['Zrotation', 'Xrotation', 'Yrotation'], end)}}
ROOT B
{
OFFSET 100 0 0
CHANNELS 3 Xposition Yposition Zposition
${joint('B1', '0 40 0', ['Yrotation', 'Xrotation', 'Zrotation'], end)}}
MOTION
Frames: 2
Frame Time: 0.5
1 2 3 4 5 6 7 8 9 10 11 12 13 14 15
16 17 18 19 20 21 22 23 24 25 26 27 28 29 30
`;
const p = prepareBvh(two, 'two.bvh');
assert.equal(p.roots.length, 2);
assert.equal(p.frames, 2);
assert.equal(p.frameTime, 0.5);
assert.equal(p.roots[0].channels, 9);
assert.equal(p.roots[1].channels, 6);
const a = new BVHLoader().parse(p.roots[0].text), b = new BVHLoader().parse(p.roots[1].text);
const track = (clip, name) => clip.tracks.find((t) => t.name === name);
// Root B's columns are 10..15 of each row: its position track starts at 10 11 12 (+ offset, before the viewer subtracts it).
assert.deepEqual(Array.from(track(b.clip, 'B.position').values.slice(0, 3)), [110, 11, 12]);
assert.deepEqual(Array.from(track(b.clip, 'B.position').values.slice(3, 6)), [125, 26, 27]);
assert.deepEqual(Array.from(track(a.clip, 'A.position').values.slice(3, 6)), [16, 17, 18]);
assert.equal(p.roots[1].joints[0].positionChannels, true);
assert.equal(p.roots[1].joints[1].positionChannels, false);
assert.ok(p.warnings.some((w) => w.includes('2 ROOTs')));

// Names three.js would misbind are renamed, originals kept.
const odd = `HIERARCHY\nROOT mix:Hips\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n${joint('mix:Hips', '0 1 0', ['Xrotation'], end)}}\nMOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0 0\n`;
const q = prepareBvh(odd, 'odd.bvh');
assert.deepEqual(q.roots[0].joints.map((j) => j.name), ['mix_Hips', 'mix_Hips_2']);
assert.deepEqual(q.roots[0].joints.map((j) => j.original), ['mix:Hips', 'mix:Hips']);

// Unplayable files: readable messages naming the file and line.
const problem = (text, pattern) => assert.throws(() => prepareBvh(text, 'bad.bvh'), (e) => e instanceof BvhProblem && pattern.test(e.message));
problem('HIERARCHY\nROOT H\n{\nOFFSET 0 0 0\nCHANNELS 1 Xscale\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n1\n', /^bad\.bvh:5: channel 'Xscale'/);
problem(two.slice(0, two.length - 20), /2 frames of 15 channels need 30 values, the file has 2[0-9]/);
problem(two.split('\n').slice(0, 6).join('\n'), /ends early/);
problem('MOTION\n', /not a BVH file/);
problem(two.replace('Frame Time: 0.5', 'Frame Time: 0'), /frame time 0 must be positive/);
console.log('bvh_prepare test passed');
