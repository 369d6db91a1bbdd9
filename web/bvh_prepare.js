// BVH text -> what three.js's BVHLoader can play, plus readable problems.
//
// What BVHLoader (three r187) does by itself, and what this file changes:
// - It reads ONE root: a file with several ROOTs is misparsed. Here each
//   root becomes its own BVH text with its own columns, played together.
// - A joint's translation channels are ADDED to its OFFSET. Bandai Namco
//   files give every joint 6 channels whose positions equal the OFFSET, so
//   bones would be drawn twice as long. funphase (and Blender) read position
//   channels as REPLACING the offset; prepareBvh lists the joints with
//   position channels so the viewer subtracts the offset from their tracks.
// - Rotation channels are composed in file order (R = R1 R2 R3), any order,
//   which is funphase's convention (docs/bvh.md); nothing to change.
// - Joint names are used as animation-track names, so names with the
//   characters . : / [ ] or duplicates would bind to the wrong bone: they are
//   renamed (sanitised, made unique) and the original kept for display.
// - Unknown channel names (e.g. Xscale) shift every later column: reported.

const KNOWN = new Set(['Xposition', 'Yposition', 'Zposition', 'Xrotation', 'Yrotation', 'Zrotation']);

export class BvhProblem extends Error {}

function tokenize(text) {
  // Tokens with their line numbers, for messages.
  const tokens = [];
  const lines = text.split(/\r\n|\r|\n/);
  for (let i = 0; i < lines.length; i++) {
    for (const t of lines[i].split(/\s+/)) if (t.length) tokens.push({ t, line: i + 1 });
  }
  return tokens;
}

// Returns { roots: [{ text, joints: [{ name, original, offset, positionChannels }] }],
//           frames, frameTime, warnings: [] }; throws BvhProblem with a
// readable message for a file that cannot be played.
export function prepareBvh(text, fileName = 'file') {
  const tok = tokenize(text);
  let i = 0;
  const warnings = [];
  // The line of the token just read (the one a message is about).
  const where = () => `${fileName}:${tok[Math.max(0, Math.min(i, tok.length) - 1)]?.line ?? 0}`;
  const next = () => {
    if (i >= tok.length) throw new BvhProblem(`${fileName}: ends early (truncated file?)`);
    return tok[i++].t;
  };
  const expect = (word) => {
    const got = next();
    if (got.toUpperCase() !== word.toUpperCase()) throw new BvhProblem(`${where()}: expected ${word}, found '${got}'`);
  };
  const number = () => {
    const s = next();
    const v = Number(s);
    if (!Number.isFinite(v)) throw new BvhProblem(`${where()}: '${s}' is not a number`);
    return v;
  };
  if (next().toUpperCase() !== 'HIERARCHY') throw new BvhProblem(`${fileName}: not a BVH file (no HIERARCHY)`);
  const used = new Set();
  const safeName = (name) => {
    let base = name.replace(/[\[\]\.:\/\s]/g, '_') || 'joint';
    let n = base, k = 2;
    while (used.has(n)) n = `${base}_${k++}`;
    used.add(n);
    return n;
  };
  const roots = [];
  const readJoint = (kind, name, depth, root) => {
    const node = { kind, name: kind === 'End' ? 'End Site' : safeName(name), original: name, children: [], channels: [] };
    if (kind !== 'End' && node.name !== name) warnings.push(`joint '${name}' renamed '${node.name}' for three.js`);
    expect('{');
    expect('OFFSET');
    node.offset = [number(), number(), number()];
    if (kind !== 'End') {
      if (tok[i]?.t.toUpperCase() === 'CHANNELS') {
        i++;
        const n = number();
        if (!Number.isInteger(n) || n < 0) throw new BvhProblem(`${where()}: bad channel count ${n}`);
        for (let c = 0; c < n; c++) {
          const ch = next();
          if (!KNOWN.has(ch)) throw new BvhProblem(`${where()}: channel '${ch}' of joint '${name}' is not one three.js plays (X/Y/Z position or rotation)`);
          node.channels.push(ch);
        }
      }
      root.columns += node.channels.length;
      root.joints.push(node);
    }
    for (;;) {
      const t = next();
      const u = t.toUpperCase();
      if (t === '}') return node;
      if (u === 'JOINT') node.children.push(readJoint('JOINT', next(), depth + 1, root));
      else if (u === 'END') { expect('Site'); node.children.push(readJoint('End', '', depth + 1, root)); }
      else throw new BvhProblem(`${where()}: unexpected '${t}' in the hierarchy`);
    }
  };
  for (;;) {
    const t = next();
    const u = t.toUpperCase();
    if (u === 'MOTION') break;
    if (u !== 'ROOT') throw new BvhProblem(`${where()}: expected ROOT or MOTION, found '${t}'`);
    const root = { joints: [], columns: 0 };
    root.node = readJoint('ROOT', next(), 0, root);
    roots.push(root);
  }
  if (!roots.length) throw new BvhProblem(`${fileName}: no ROOT joint`);
  expect('Frames:');
  const frames = number();
  expect('Frame');
  expect('Time:');
  const frameTime = number();
  if (!Number.isInteger(frames) || frames < 1) throw new BvhProblem(`${fileName}: ${frames} frames, nothing to play`);
  if (!(frameTime > 0)) throw new BvhProblem(`${fileName}: frame time ${frameTime} must be positive`);
  const columns = roots.reduce((s, r) => s + r.columns, 0);
  const values = tok.length - i;
  if (values < frames * columns) {
    throw new BvhProblem(`${fileName}: ${frames} frames of ${columns} channels need ${frames * columns} values, the file has ${values}`);
  }
  if (values > frames * columns) warnings.push(`${values - frames * columns} values after the last frame ignored`);
  if (roots.length > 1) warnings.push(`${roots.length} ROOTs: each is played as its own skeleton`);

  const serialise = (node, indent, out) => {
    const pad = '\t'.repeat(indent);
    if (node.kind === 'End') out.push(`${pad}End Site`);
    else out.push(`${pad}${node.kind} ${node.name}`);
    out.push(`${pad}{`, `${pad}\tOFFSET ${node.offset.join(' ')}`);
    if (node.kind !== 'End') out.push(`${pad}\tCHANNELS ${node.channels.length}${node.channels.length ? ' ' + node.channels.join(' ') : ''}`);
    for (const c of node.children) serialise(c, indent + 1, out);
    out.push(`${pad}}`);
  };
  const result = { roots: [], frames, frameTime, warnings };
  let first = i, column = 0;
  for (const r of roots) {
    // BVHLoader skips empty lines, so a root without channels would read the
    // next root's rows: give it position channels holding its offset.
    const padded = r.columns === 0;
    if (padded) r.node.channels = ['Xposition', 'Yposition', 'Zposition'];
    const out = ['HIERARCHY'];
    serialise(r.node, 0, out);
    out.push('MOTION', `Frames: ${frames}`, `Frame Time: ${frameTime}`);
    for (let f = 0; f < frames; f++) {
      const row = [];
      const base = first + f * columns + column;
      for (let c = 0; c < r.columns; c++) row.push(tok[base + c].t);
      out.push(padded ? r.node.offset.join(' ') : row.join(' '));
    }
    column += r.columns;
    result.roots.push({
      text: out.join('\n') + '\n',
      joints: r.joints.map((j) => ({
        name: j.name,
        original: j.original,
        offset: j.offset,
        positionChannels: j.channels.some((c) => c.endsWith('position')),
      })),
      channels: r.columns,
    });
  }
  return result;
}
