// funphase viewer: several BVH files side by side, one clock for all (each
// file keeps its own frame rate, so all play in real time), play / pause /
// scrub / speed, a ground grid and a camera that follows each root, results
// JSON shown as tables. window.funphase is a small hook for tests and the
// console (see docs/viewer.md).
import * as THREE from 'three';
import { BVHLoader } from 'three/addons/loaders/BVHLoader.js';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { prepareBvh } from './bvh_prepare.js';

const state = { panels: [], playing: true, speed: 1, time: 0, duration: 0, errors: [], warnings: [], ready: false };
const view = { offset: new THREE.Vector3(260, 110, 380), syncing: false };
const $ = (id) => document.getElementById(id);

function message(kind, text) {
  (kind === 'error' ? state.errors : state.warnings).push(text);
  const div = document.createElement('div');
  div.className = kind;
  div.textContent = text;
  $('messages').appendChild(div);
}

// Animation tracks evaluated directly (no mixer): exact, clamped to the clip.
function bindTracks(clip, bones, joints) {
  const byName = new Map(bones.map((b) => [b.name, b]));
  const replaced = new Map(joints.filter((j) => j.positionChannels).map((j) => [j.name, j.offset]));
  const bound = [];
  for (const track of clip.tracks) {
    const dot = track.name.lastIndexOf('.');
    const bone = byName.get(track.name.slice(0, dot));
    const prop = track.name.slice(dot + 1);
    if (!bone) continue;
    if (prop === 'position' && replaced.has(bone.name)) {
      // BVHLoader added the OFFSET to the position channels; funphase reads
      // them as replacing it (bvh_prepare.js).
      const o = replaced.get(bone.name);
      for (let k = 0; k < track.values.length; k += 3) {
        track.values[k] -= o[0];
        track.values[k + 1] -= o[1];
        track.values[k + 2] -= o[2];
      }
    }
    bound.push({ bone, prop, interp: track.createInterpolant() });
  }
  return bound;
}

function makePanel(index, file) {
  const el = document.createElement('div');
  el.className = 'panel';
  el.innerHTML = '<canvas></canvas><div class="title"></div><div class="info"></div>';
  el.querySelector('.title').textContent = file.name;
  $('panels').appendChild(el);
  return { index, name: file.name, el, canvas: el.querySelector('canvas'), info: el.querySelector('.info'), ok: false };
}

function panelError(panel, text) {
  const box = document.createElement('div');
  box.className = 'error';
  box.textContent = text;
  panel.el.appendChild(box);
  message('error', text);
}

async function loadPanel(panel, file) {
  const response = await fetch(`bvh/${file.id}`);
  if (!response.ok) throw new Error(`${file.name}: the server answered ${response.status}`);
  const prepared = prepareBvh(await response.text(), file.name);
  for (const w of prepared.warnings) message('warning', `${file.name}: ${w}`);
  const loader = new BVHLoader();
  panel.scene = new THREE.Scene();
  panel.scene.background = new THREE.Color(0xffffff);
  panel.group = new THREE.Group();
  panel.scene.add(panel.group);
  panel.bones = [];
  panel.tracks = [];
  panel.roots = [];
  for (const root of prepared.roots) {
    const result = loader.parse(root.text);
    const bones = result.skeleton.bones;
    panel.group.add(bones[0]);
    const helper = new THREE.SkeletonHelper(bones[0]);
    if (helper.setColors) helper.setColors(new THREE.Color(0x1f3f7a), new THREE.Color(0xc0392b));
    panel.scene.add(helper);
    panel.roots.push(bones[0]);
    const original = new Map(root.joints.map((j) => [j.name, j.original]));
    for (const b of bones) b.userData.original = original.get(b.name) ?? b.name;
    panel.bones.push(...bones);
    panel.tracks.push(...bindTracks(result.clip, bones, root.joints));
  }
  panel.fps = 1 / prepared.frameTime;
  panel.frameTime = prepared.frameTime;
  panel.frames = prepared.frames;
  panel.duration = (prepared.frames - 1) * prepared.frameTime;
  // Ground height and body size from a few poses over the clip (each pose
  // on its own: the size of the body, not of the path walked).
  let ground = Infinity;
  panel.size = 1;
  for (let k = 0; k <= 16; k++) {
    pose(panel, (panel.duration * k) / 16);
    const box = new THREE.Box3();
    for (const b of panel.bones) {
      const p = b.getWorldPosition(new THREE.Vector3());
      ground = Math.min(ground, p.y);
      box.expandByPoint(p);
    }
    panel.size = Math.max(panel.size, box.getSize(new THREE.Vector3()).length());
  }
  panel.grid = new THREE.GridHelper(2000, 20, 0x888888, 0xcccccc);
  panel.grid.position.y = ground;
  panel.scene.add(panel.grid);
  panel.scene.add(new THREE.AxesHelper(Math.max(20, panel.size * 0.15)));
  panel.camera = new THREE.PerspectiveCamera(40, 1, 1, 100000);
  try {
    panel.renderer = new THREE.WebGLRenderer({ canvas: panel.canvas, antialias: true, preserveDrawingBuffer: true });
    panel.renderer.setPixelRatio(window.devicePixelRatio);
  } catch (e) {
    panelError(panel, `${file.name}: WebGL is unavailable (${e.message}); the motion is loaded but cannot be drawn`);
  }
  panel.controls = new OrbitControls(panel.camera, panel.canvas);
  panel.controls.addEventListener('change', () => {
    if (!view.syncing) view.offset.copy(panel.camera.position).sub(panel.controls.target);
  });
  pose(panel, 0);
  panel.start = centroid(panel);
  panel.ok = true;
}

// The camera follows the mean of the bones, not the ROOT joint: Bandai
// Namco's joint_Root stays at the origin while Hips carries the motion.
function centroid(panel) {
  const c = new THREE.Vector3();
  for (const b of panel.bones) c.add(b.getWorldPosition(new THREE.Vector3()));
  return c.divideScalar(Math.max(1, panel.bones.length));
}

function pose(panel, t) {
  const time = Math.min(Math.max(t, 0), panel.duration);
  for (const { bone, prop, interp } of panel.tracks) {
    const v = interp.evaluate(time);
    if (prop === 'position') bone.position.set(v[0], v[1], v[2]);
    else if (prop === 'quaternion') bone.quaternion.set(v[0], v[1], v[2], v[3]);
  }
  panel.group.updateMatrixWorld(true);
  return time;
}

function applyTime(t) {
  state.time = t;
  for (const panel of state.panels) {
    if (!panel.ok) continue;
    const local = pose(panel, t);
    const frame = Math.min(panel.frames - 1, Math.round(local / panel.frameTime));
    // 0.0333333 s frames are 30 fps: rates within 0.01% of an integer are shown as it.
    const fps = Math.abs(panel.fps - Math.round(panel.fps)) < 1e-4 * panel.fps ? String(Math.round(panel.fps)) : panel.fps.toFixed(2);
    panel.info.textContent = `frame ${frame + 1} / ${panel.frames} · ${fps} fps · ${local.toFixed(2)} s`;
  }
  $('clock').textContent = `${t.toFixed(2)} s / ${state.duration.toFixed(2)} s`;
  $('scrub').value = state.duration > 0 ? t / state.duration : 0;
}

function drawPanels() {
  const follow = $('follow').checked;
  view.syncing = true;
  for (const panel of state.panels) {
    if (!panel.ok || !panel.renderer) continue;
    const w = panel.canvas.clientWidth, h = panel.canvas.clientHeight;
    if (panel.canvas.width !== Math.floor(w * devicePixelRatio) || panel.canvas.height !== Math.floor(h * devicePixelRatio)) {
      panel.renderer.setSize(w, h, false);
      panel.camera.aspect = w / Math.max(1, h);
      panel.camera.updateProjectionMatrix();
    }
    const root = centroid(panel);
    const target = follow ? new THREE.Vector3(root.x, panel.start.y, root.z) : panel.start.clone();
    // The grid moves in whole cells under the root, so it looks endless.
    panel.grid.position.x = Math.round(target.x / 100) * 100;
    panel.grid.position.z = Math.round(target.z / 100) * 100;
    panel.controls.target.copy(target);
    panel.camera.position.copy(target).add(view.offset);
    panel.controls.update();
    panel.renderer.render(panel.scene, panel.camera);
  }
  view.syncing = false;
}

function loop(last) {
  requestAnimationFrame((now) => {
    const dt = Math.min(0.1, (now - last) / 1000);
    if (state.playing && state.duration > 0) applyTime((state.time + dt * state.speed) % state.duration);
    drawPanels();
    loop(now);
  });
}

function setPlaying(playing) {
  state.playing = playing;
  $('play').textContent = playing ? 'Pause' : 'Play';
}

const fmt = (v) => (typeof v === 'number' ? (Number.isInteger(v) ? String(v) : v.toPrecision(4)) : typeof v === 'object' && v !== null ? JSON.stringify(v).slice(0, 80) : String(v));

function table(rows, columns) {
  const t = document.createElement('table');
  const head = t.insertRow();
  for (const c of columns) {
    const th = document.createElement('th');
    th.textContent = c;
    head.appendChild(th);
  }
  for (const r of rows.slice(0, 500)) {
    const tr = t.insertRow();
    for (const c of columns) tr.insertCell().textContent = r[c] === undefined ? '' : fmt(r[c]);
  }
  return t;
}

// A results JSON as tables: scalars as key / value rows, every array of
// objects as its own table (one row per object).
function renderResults(name, json) {
  const section = document.createElement('div');
  const h = document.createElement('h3');
  h.textContent = name;
  section.appendChild(h);
  const scalars = [];
  const walk = (v, path) => {
    if (Array.isArray(v) && v.length && v.every((x) => x && typeof x === 'object' && !Array.isArray(x))) {
      const columns = [...new Set(v.flatMap((x) => Object.keys(x)))];
      const cap = document.createElement('p');
      cap.textContent = path || '(list)';
      section.appendChild(cap);
      section.appendChild(table(v, columns));
    } else if (v && typeof v === 'object' && !Array.isArray(v)) {
      for (const [k, x] of Object.entries(v)) walk(x, path ? `${path}.${k}` : k);
    } else if (Array.isArray(v)) {
      scalars.push({ key: path, value: v.length > 12 ? `[${v.slice(0, 12).map(fmt).join(', ')}, … ${v.length} items]` : `[${v.map(fmt).join(', ')}]` });
    } else {
      scalars.push({ key: path, value: v });
    }
  };
  walk(json, '');
  if (scalars.length) section.insertBefore(table(scalars, ['key', 'value']), section.children[1] ?? null);
  $('results').appendChild(section);
}

async function main() {
  const files = await (await fetch('api/files')).json();
  document.title = `funphase viewer: ${files.bvh.map((f) => f.name).join(', ')}`;
  for (const [i, f] of files.bvh.entries()) state.panels.push(makePanel(i, f));
  await Promise.all(files.bvh.map(async (f, i) => {
    try {
      await loadPanel(state.panels[i], f);
    } catch (e) {
      panelError(state.panels[i], `${f.name} cannot be played: ${e.message}`);
    }
  }));
  const ok = state.panels.filter((p) => p.ok);
  state.duration = Math.max(0, ...ok.map((p) => p.duration));
  const size = Math.max(100, ...ok.map((p) => p.size));
  view.offset.set(size * 0.6, size * 0.25, size * 0.9);
  for (const r of files.results) {
    try {
      renderResults(r.name, await (await fetch(`results/${r.id}`)).json());
    } catch (e) {
      message('warning', `${r.name}: not shown (${e.message})`);
    }
  }
  $('play').onclick = () => setPlaying(!state.playing);
  $('speed').onchange = (e) => { state.speed = Number(e.target.value); };
  $('scrub').oninput = (e) => { setPlaying(false); applyTime(Number(e.target.value) * state.duration); };
  window.addEventListener('keydown', (e) => {
    if (e.code === 'Space' && e.target.tagName !== 'INPUT') { e.preventDefault(); setPlaying(!state.playing); }
  });
  applyTime(0);
  drawPanels();
  state.ready = true;
  loop(performance.now());
}

window.funphase = {
  get ready() { return state.ready; },
  get errors() { return [...state.errors]; },
  get warnings() { return [...state.warnings]; },
  get duration() { return state.duration; },
  get time() { return state.time; },
  play() { setPlaying(true); },
  pause() { setPlaying(false); },
  // Shows time t (seconds) in every panel at once and draws it.
  setTime(t) { applyTime(t); drawPanels(); },
  panels() {
    return state.panels.map((p) => ({ name: p.name, ok: p.ok, fps: p.fps, frames: p.frames, duration: p.duration,
      roots: p.roots?.length ?? 0, bones: p.bones?.length ?? 0, drawn: !!p.renderer }));
  },
  // World positions (cm) of every bone of panel i at the current time.
  bonePositions(i) {
    const p = state.panels[i];
    if (!p?.ok) return [];
    return p.bones.map((b) => {
      const v = b.getWorldPosition(new THREE.Vector3());
      return { name: b.userData.original ?? b.name, position: [v.x, v.y, v.z] };
    });
  },
};

main().catch((e) => message('error', `viewer failed to start: ${e.message}`)).finally(() => { state.ready = true; });
