// The MotionGAN page. All motion logic lives in the wasm core (mg_wasm.mjs);
// this file does input, drawing and the URL. State is the URL hash.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import createMg from './mg_wasm.mjs';

const $ = (id) => document.getElementById(id);
const MODEL_URL = 'models/default.safetensors';
const MODEL_ID = 'default';
const VIEW_M = 7;  // the path canvas shows [-VIEW_M, VIEW_M] metres

const state = { path: [], style: 'normal', speed: 0, seed: 1, strength: 1 };  // speed 0: the mix's natural speed
let mg, styles = [], weights = [], frames = 0, fps = 15, positions = null, parents = [];
let undoStack = [], frame = 0, playing = true, pending = false;  // frame: fractional while playing
const hook = window.__mg = { ready: false, error: null, generateMs: 0, state, frames: 0 };

let linkNote = '';  // a problem with the opened link: stays until the user changes something
function showMessage(text) {
  if (!text && linkNote) text = linkNote;
  const m = $('message');
  m.textContent = text;
  m.hidden = !text;
}

// ---- presets ---------------------------------------------------------------
const presets = {
  'line': () => [[-4, 0], [4, 0]],
  'circle': () => Array.from({ length: 17 }, (_, i) => [3 * Math.sin(i * Math.PI / 8), 3 - 3 * Math.cos(i * Math.PI / 8) - 3]),
  'figure eight': () => Array.from({ length: 33 }, (_, i) => { const t = i * Math.PI / 16; return [3.5 * Math.sin(t), 2.2 * Math.sin(2 * t)]; }),
  'zigzag': () => [[-5, -1], [-3, 1], [-1, -1], [1, 1], [3, -1], [5, 1]],
};
const flat = (pts) => pts.flat();
const pairs = (xz) => { const p = []; for (let i = 0; i + 1 < xz.length; i += 2) p.push([xz[i], xz[i + 1]]); return p; };

// ---- style mix <-> sliders ---------------------------------------------------
function mixText() {
  const parts = [];
  weights.forEach((w, i) => { if (Math.abs(w) > 1e-3) parts.push(`${styles[i]}:${+w.toFixed(3)}`); });
  return parts.join(',') || styles[0];
}
function setWeightsFromText(text) {
  const w = mg.styleParse(text);
  if (!w) return false;
  weights = Array.from(w);
  state.style = text;
  return true;
}
function buildSliders() {
  const box = $('sliders');
  box.innerHTML = '';
  styles.forEach((name, i) => {
    const l = document.createElement('label');
    l.innerHTML = `<span>${name}</span><input type="range" min="-1" max="1.5" step="0.05" data-i="${i}" aria-label="${name}"><output></output>`;
    box.appendChild(l);
  });
  box.addEventListener('input', (e) => {
    const i = +e.target.dataset.i;
    if (Number.isNaN(i)) return;
    weights[i] = +e.target.value;
    if (weights.every((w) => Math.abs(w) < 1e-3)) weights[i] = 0.05;
    state.style = mixText();
    changed();
  });
  for (const id of ['ia', 'ib']) $(id).innerHTML = styles.map((s) => `<option>${s}</option>`).join('');
  $('ia').value = styles.includes('old') ? 'old' : styles[0];
  $('ib').value = styles.includes('happy') ? 'happy' : styles[styles.length - 1];
}
function syncSliders() {
  document.querySelectorAll('#sliders input').forEach((s) => {
    const i = +s.dataset.i;
    s.value = weights[i];
    s.nextElementSibling.textContent = weights[i].toFixed(2);
  });
  // Speed 0 is the mix's natural speed: the slider shows it, the box says it is in use.
  const natural = mg.naturalSpeed(state.style, state.seed, state.strength);
  const shown = state.speed > 0 ? state.speed : natural > 0 ? natural : 1.3;
  $('speed').value = shown; $('speedv').textContent = shown.toFixed(2);
  $('natural').checked = !(state.speed > 0);
  $('natural').parentElement.title = natural > 0 ? `the mix's own speed, ${natural.toFixed(2)} m/s, from the real takes` : 'this model stores no natural speed: 1.3 m/s';
  $('strength').value = state.strength; $('strengthv').textContent = state.strength.toFixed(2);
  $('seed').value = state.seed;
}

// ---- style map: PCA of the per-style mean w -------------------------------
let mapPts = [];
function pca2(vectors) {
  const n = vectors.length, d = vectors[0].length;
  const mean = new Array(d).fill(0);
  vectors.forEach((v) => v.forEach((x, k) => { mean[k] += x / n; }));
  const X = vectors.map((v) => v.map((x, k) => x - mean[k]));
  const comps = [];
  for (let c = 0; c < 2; c++) {
    let u = Array.from({ length: d }, (_, k) => Math.sin(k * 1.7 + c));
    for (let it = 0; it < 200; it++) {
      const s = X.map((x) => x.reduce((a, b, k) => a + b * u[k], 0));
      let nu = new Array(d).fill(0);
      X.forEach((x, i) => x.forEach((v, k) => { nu[k] += v * s[i]; }));
      comps.forEach((q) => { const p = nu.reduce((a, b, k) => a + b * q[k], 0); nu = nu.map((v, k) => v - p * q[k]); });
      const norm = Math.hypot(...nu) || 1;
      u = nu.map((v) => v / norm);
    }
    comps.push(u);
  }
  return X.map((x) => comps.map((q) => x.reduce((a, b, k) => a + b * q[k], 0)));
}
function drawMap() {
  const c = $('map'), g = c.getContext('2d');
  g.clearRect(0, 0, c.width, c.height);
  const xs = mapPts.map((p) => p[0]), ys = mapPts.map((p) => p[1]);
  const [x0, x1, y0, y1] = [Math.min(...xs), Math.max(...xs), Math.min(...ys), Math.max(...ys)];
  const px = (p) => [20 + (p[0] - x0) / (x1 - x0 || 1) * (c.width - 90), 15 + (p[1] - y0) / (y1 - y0 || 1) * (c.height - 30)];
  hook.mapPixel = (i) => px(mapPts[i]);
  mapPts.forEach((p, i) => {
    const [x, y] = px(p);
    const w = weights[i] || 0;
    g.fillStyle = w > 0 ? `rgba(31,119,180,${0.35 + 0.65 * Math.min(w, 1)})` : w < 0 ? '#d62728' : '#99a';
    g.beginPath(); g.arc(x, y, 4 + 5 * Math.min(Math.abs(w), 1), 0, 7); g.fill();
    g.fillStyle = '#333'; g.font = '11px system-ui'; g.fillText(styles[i], x + 7, y + 4);
  });
  g.fillStyle = '#889'; g.fillText('style map: PCA of w', 6, c.height - 4);
}
function mapPick(ev) {
  const c = $('map'), r = c.getBoundingClientRect();
  const x = (ev.clientX - r.left) * c.width / r.width, y = (ev.clientY - r.top) * c.height / r.height;
  // Inverse-distance weights over the three nearest styles: a click on a dot is that style.
  const d = mapPts.map((_, i) => { const [px, py] = hook.mapPixel(i); return [Math.hypot(px - x, py - y), i]; }).sort((a, b) => a[0] - b[0]);
  weights = new Array(styles.length).fill(0);
  if (d[0][0] < 8) weights[d[0][1]] = 1;
  else {
    const near = d.slice(0, 3), inv = near.map(([dist]) => 1 / dist), s = inv.reduce((a, b) => a + b, 0);
    near.forEach(([, i], k) => { weights[i] = +(inv[k] / s).toFixed(2); });
  }
  state.style = mixText();
  changed();
}

// ---- path canvas ------------------------------------------------------------
const pathCanvas = $('path');
// The canvas is the ground seen from above as the 3-D view (three.js, y up,
// right-handed) shows it: +x to the right and +z down the canvas, so a right
// turn drawn here is a right turn of the skeleton.
const toPx = ([x, z]) => [(x / VIEW_M + 1) / 2 * pathCanvas.width, (z / VIEW_M + 1) / 2 * pathCanvas.height];
const toM = (ev) => {
  const r = pathCanvas.getBoundingClientRect();
  const px = (ev.clientX - r.left) / r.width, py = (ev.clientY - r.top) / r.height;
  return [+(((px * 2) - 1) * VIEW_M).toFixed(2), +(((py * 2) - 1) * VIEW_M).toFixed(2)];
};
function drawPath() {
  const g = pathCanvas.getContext('2d'), W = pathCanvas.width, H = pathCanvas.height;
  g.clearRect(0, 0, W, H);
  g.strokeStyle = '#e3e7ec'; g.lineWidth = 1;
  for (let m = -VIEW_M; m <= VIEW_M; m++) {
    const [x] = toPx([m, 0]), [, y] = toPx([0, m]);
    g.beginPath(); g.moveTo(x, 0); g.lineTo(x, H); g.stroke();
    g.beginPath(); g.moveTo(0, y); g.lineTo(W, y); g.stroke();
  }
  const pts = pairs(state.path);
  if (positions && frames > 1) {  // the generated root track
    g.strokeStyle = '#ff7f0e'; g.lineWidth = 2; g.beginPath();
    const J = parents.length;
    for (let f = 0; f < frames; f++) {
      const [x, y] = toPx([positions[f * J * 3], positions[f * J * 3 + 2]]);
      f ? g.lineTo(x, y) : g.moveTo(x, y);
    }
    g.stroke();
    const root = posesAt(frame), [x, y] = toPx([root[0], root[2]]);
    g.fillStyle = '#ff7f0e'; g.beginPath(); g.arc(x, y, 6, 0, 7); g.fill();
  }
  g.strokeStyle = '#1f77b4'; g.lineWidth = 1.5; g.beginPath();
  pts.forEach((p, i) => { const [x, y] = toPx(p); i ? g.lineTo(x, y) : g.moveTo(x, y); });
  g.stroke();
  g.fillStyle = '#1f77b4';
  pts.forEach((p) => { const [x, y] = toPx(p); g.beginPath(); g.arc(x, y, 3.5, 0, 7); g.fill(); });
}
let drag = null;
pathCanvas.addEventListener('pointerdown', (ev) => {
  pathCanvas.setPointerCapture(ev.pointerId);
  const m = toM(ev), pts = pairs(state.path);
  undoStack.push(state.path.slice());
  const near = pts.findIndex((p) => Math.hypot(p[0] - m[0], p[1] - m[1]) < 0.3);
  if (near >= 0) drag = { kind: 'move', i: near };
  else { drag = { kind: 'draw' }; state.path = m.slice(); }
  drawPath();
});
pathCanvas.addEventListener('pointermove', (ev) => {
  if (!drag) return;
  const m = toM(ev);
  if (drag.kind === 'move') { state.path[2 * drag.i] = m[0]; state.path[2 * drag.i + 1] = m[1]; changed(); }
  else {
    const n = state.path.length;
    if (Math.hypot(m[0] - state.path[n - 2], m[1] - state.path[n - 1]) >= 0.25) { state.path.push(m[0], m[1]); if (state.path.length >= 4) changed(); }
  }
  drawPath();
});
const endDrag = () => {
  if (!drag) return;
  if (drag.kind === 'draw') { frame = 0; playStart = null; }  // a new stroke: its walk from the start
  drag = null;
  if (state.path.length >= 4) changed(); else drawPath();
};
pathCanvas.addEventListener('pointerup', endDrag);
pathCanvas.addEventListener('pointercancel', endDrag);

// ---- 3-D view ---------------------------------------------------------------
const sceneCanvas = $('scene');
const renderer = new THREE.WebGLRenderer({ canvas: sceneCanvas, antialias: true, preserveDrawingBuffer: true });
const scene = new THREE.Scene();
scene.background = new THREE.Color(0xdfe6ee);
const camera = new THREE.PerspectiveCamera(45, 1, 0.05, 200);
camera.position.set(4.2, 2.4, 6.2);
const controls = new OrbitControls(camera, sceneCanvas);
controls.target.set(0, 0.8, 0);
scene.add(new THREE.HemisphereLight(0xffffff, 0x778899, 2.5));
const grid = new THREE.GridHelper(40, 40, 0x8899aa, 0xc4ccd6);
scene.add(grid);
const boneGeom = new THREE.BufferGeometry();
const bones = new THREE.LineSegments(boneGeom, new THREE.LineBasicMaterial({ color: 0x1d2430 }));
scene.add(bones);
const jointMesh = new THREE.InstancedMesh(new THREE.SphereGeometry(0.035, 10, 8), new THREE.MeshStandardMaterial({ color: 0x1f77b4 }), 64);
jointMesh.frustumCulled = false;  // its bounding sphere would stay at the first pose, and the walker leave it
scene.add(jointMesh);
const pathLine = new THREE.Line(new THREE.BufferGeometry(), new THREE.LineBasicMaterial({ color: 0x1f77b4 }));
scene.add(pathLine);
const dummy = new THREE.Object3D();

function resize() {
  const w = sceneCanvas.clientWidth, h = sceneCanvas.clientHeight;
  if (sceneCanvas.width !== w || sceneCanvas.height !== h) {
    renderer.setSize(w, h, false);
    camera.aspect = w / Math.max(h, 1);
    camera.updateProjectionMatrix();
  }
}
// Positions at a fractional frame: linear between the two model frames.
let poseBuf = new Float32Array(0);
function posesAt(f) {
  const J = parents.length, a = Math.min(Math.floor(f), frames - 1), b = Math.min(a + 1, frames - 1), t = f - a;
  if (poseBuf.length !== J * 3) poseBuf = new Float32Array(J * 3);
  for (let k = 0; k < J * 3; k++) poseBuf[k] = positions[a * J * 3 + k] * (1 - t) + positions[b * J * 3 + k] * t;
  return poseBuf;
}
function poseFrame(fr) {
  if (!positions) return;
  const J = parents.length, pose = posesAt(fr);
  const seg = new Float32Array((J - 1) * 6);
  for (let j = 1; j < J; j++) {
    const p = parents[j];
    seg.set(pose.subarray(3 * j, 3 * j + 3), (j - 1) * 6);
    seg.set(pose.subarray(3 * p, 3 * p + 3), (j - 1) * 6 + 3);
  }
  boneGeom.setAttribute('position', new THREE.BufferAttribute(seg, 3));
  boneGeom.computeBoundingSphere();
  jointMesh.count = J;
  for (let j = 0; j < J; j++) {
    dummy.position.set(pose[3 * j], pose[3 * j + 1], pose[3 * j + 2]);
    dummy.updateMatrix();
    jointMesh.setMatrixAt(j, dummy.matrix);
  }
  jointMesh.instanceMatrix.needsUpdate = true;
  if ($('follow').checked) {
    const root = new THREE.Vector3(pose[0], 0.8, pose[2]);
    camera.position.add(root.clone().sub(controls.target));
    controls.target.copy(root);
  }
}
// Playback in real time: the frame follows the clock (fractional frames are
// interpolated), whatever the display's refresh rate.
let playStart = null;  // [clock ms, frame] when playing (re)started
function loop(t) {
  requestAnimationFrame(loop);
  resize();
  if (playing && frames > 1) {
    if (playStart === null) playStart = [t, frame];
    let f = playStart[1] + (t - playStart[0]) * fps / 1000;
    if (f > frames - 1) {
      if ($('loop').checked) { f %= frames - 1; playStart = [t, f]; } else f = frames - 1;
    }
    frame = f;
    hook.frame = f; hook.frameClock = t;  // the frame shown and the clock it was drawn for
    $('scrub').value = Math.round(f);
    poseFrame(f);
    drawPath();
  } else {
    playStart = null;
  }
  controls.update();
  renderer.render(scene, camera);
}

// ---- generate + URL ------------------------------------------------------
// Generates the walk of the current state; false (the message shown) when it cannot.
function regenerate() {
  pending = false;
  if (state.path.length < 4) return false;
  const t0 = performance.now();
  const n = mg.generate(state.path, state.style, state.speed, state.seed, state.strength, true);
  const ms = performance.now() - t0;
  if (n < 0) { showMessage(mg.lastError()); hook.error = mg.lastError(); return false; }
  showMessage('');
  hook.error = null;
  frames = n;
  positions = new Float32Array(mg.positions());
  hook.frames = n; hook.positions = positions; hook.generateMs = ms;
  hook.generatedFor = location.hash;  // the state (link) these positions belong to
  $('ms').textContent = `${n} frames (${((n - 1) / fps).toFixed(1)} s) generated in ${ms.toFixed(1)} ms`;
  $('scrub').max = n - 1;
  frame = Math.min(frame, n - 1);
  playStart = null;  // the clock restarts at this frame of the new walk
  const pl = [];
  for (let f = 0; f < n; f++) pl.push(positions[f * parents.length * 3], 0.005, positions[f * parents.length * 3 + 2]);
  pathLine.geometry.setAttribute('position', new THREE.Float32BufferAttribute(pl, 3));
  poseFrame(frame);
  drawPath();
  drawMap();
  return true;
}
function writeUrl() {
  const hash = '#' + mg.urlEncode({ model: MODEL_ID, path: state.path, style: state.style, speed: state.speed, seed: state.seed, strength: state.strength });
  // The page runs exactly what its link holds (path points to 1 cm, speed
  // and strength to 3 digits), so that opening the link gives this motion.
  const held = mg.urlDecode(hash);
  if (held) Object.assign(state, { path: Array.from(held.path), speed: held.speed, strength: held.strength });
  history.replaceState(null, '', hash);
  hook.hash = hash;
}
function changed() {
  linkNote = '';
  syncSliders();
  writeUrl();
  if (!pending) { pending = true; requestAnimationFrame(regenerate); }
}
function readUrl() {
  const h = location.hash;
  if (!h || h === '#') return false;
  const note = (t) => { linkNote = t; showMessage(t); return false; };
  const s = mg.urlDecode(h);
  if (!s) return note(`This link could not be read (${mg.lastError()}); showing the default walk instead.`);
  if (!setWeightsFromText(s.style)) return note(`This link's style could not be used (${mg.lastError()}); showing the default walk instead.`);
  if (s.path.length < 4) return note('This link has no path; showing the default walk instead.');
  if (s.model !== MODEL_ID) note(`This link was made with model '${s.model}'; this page has '${MODEL_ID}', so the motion may differ.`);
  Object.assign(state, { path: Array.from(s.path), speed: s.speed, seed: s.seed, strength: s.strength });
  return true;
}
function useDefault() {
  Object.assign(state, { path: flat(presets['figure eight']()), speed: 0, seed: 1, strength: 1 });
  setWeightsFromText(styles.includes('normal') ? 'normal' : styles[0]);
}
// Shows what the link holds (at start and on every hashchange). A link that
// cannot be read, or whose walk cannot be made (a path longer than the
// frame limit), gives the default walk, so "showing the default walk
// instead" is always what the page then does.
function openLink() {
  linkNote = '';
  let ok = readUrl();
  if (ok) {
    syncSliders();
    writeUrl();
    ok = regenerate();
    if (!ok) linkNote = `This link's walk could not be made (${mg.lastError()}); showing the default walk instead.`;
  }
  if (!ok) {
    useDefault();
    syncSliders();
    writeUrl();
    regenerate();
  }
}

// ---- controls ---------------------------------------------------------------
function wire() {
  $('undo').onclick = () => { if (undoStack.length) { state.path = undoStack.pop(); changed(); } };
  $('clear').onclick = () => { undoStack.push(state.path.slice()); state.path = []; positions = null; frames = 0; writeUrl(); drawPath(); };
  $('preset').onchange = (e) => { if (presets[e.target.value]) { undoStack.push(state.path.slice()); state.path = flat(presets[e.target.value]()); changed(); } e.target.value = ''; };
  $('speed').oninput = (e) => { state.speed = +e.target.value; changed(); };
  $('natural').onchange = (e) => {
    state.speed = e.target.checked ? 0 : +$('speed').value;
    changed();
  };
  $('strength').oninput = (e) => { state.strength = +e.target.value; changed(); };
  $('seed').onchange = (e) => { state.seed = Math.max(0, Math.min(4294967295, Math.floor(+e.target.value) || 0)); changed(); };
  $('reroll').onclick = () => { state.seed = 1 + Math.floor(Math.random() * 1e9); changed(); };
  const interp = () => {
    const t = +$('ib-t').value;
    weights = new Array(styles.length).fill(0);
    weights[styles.indexOf($('ia').value)] += +(1 - t).toFixed(2);
    weights[styles.indexOf($('ib').value)] += +t.toFixed(2);
    state.style = mixText();
    changed();
  };
  $('ib-t').oninput = interp; $('ia').onchange = interp; $('ib').onchange = interp;
  $('arith').onclick = () => {
    const want = ['old', 'normal', 'proud'].every((s) => styles.includes(s)) ? 'old - normal + proud' : `${styles[0]} - ${styles[1]} + ${styles[2]}`;
    if (setWeightsFromText(want)) { state.style = mixText(); changed(); }
  };
  // Click a dot for that style; drag across the map to blend the nearest ones.
  let mapDrag = false;
  $('map').addEventListener('pointerdown', (e) => { mapDrag = true; $('map').setPointerCapture(e.pointerId); mapPick(e); });
  $('map').addEventListener('pointermove', (e) => { if (mapDrag) mapPick(e); });
  $('map').addEventListener('pointerup', () => { mapDrag = false; });
  $('map').addEventListener('pointercancel', () => { mapDrag = false; });
  $('play').onclick = () => { playing = !playing; $('play').textContent = playing ? 'pause' : 'play'; };
  $('scrub').oninput = (e) => { playing = false; $('play').textContent = 'play'; frame = +e.target.value; poseFrame(frame); drawPath(); };
  $('share').onclick = async () => {
    try { await navigator.clipboard.writeText(location.href); $('status').textContent = 'link copied'; }
    catch { $('status').textContent = 'copy the address bar to share'; }
  };
  $('download').onclick = () => {
    const bvh = mg.bvh(30);
    if (bvh === null) { showMessage(mg.lastError()); return; }
    hook.lastBvh = bvh;
    const a = document.createElement('a');
    a.href = URL.createObjectURL(new Blob([bvh], { type: 'text/plain' }));
    a.download = `walk_${state.style.replace(/[^a-z0-9]+/gi, '_').slice(0, 40)}.bvh`;
    document.body.appendChild(a); a.click(); a.remove();
  };
  window.addEventListener('hashchange', openLink);
}

async function main() {
  try {
    mg = await createMg();
    const res = await fetch(MODEL_URL);
    if (!res.ok) throw new Error(`cannot fetch ${MODEL_URL} (${res.status})`);
    if (!mg.load(new Uint8Array(await res.arrayBuffer()))) throw new Error(mg.lastError());
    styles = Array.from(mg.styles()); parents = Array.from(mg.parents()); fps = mg.fps();
    hook.fps = fps;
    weights = new Array(styles.length).fill(0);
    buildSliders();
    mapPts = pca2(Array.from(mg.styleVectors(), (v) => Array.from(v)));
    wire();
    openLink();
    $('status').textContent = `model ${MODEL_ID}: ${styles.length} styles, ${parents.length} joints, ${fps} fps`;
    hook.ready = true;
    requestAnimationFrame(loop);
  } catch (e) {
    hook.error = String(e.message || e);
    showMessage(`The page could not start: ${hook.error}`);
    $('status').textContent = 'error';
  }
}
// Network pass of a 10 s walk in this browser: portable SIMD128 kernel vs the
// same layers through Eigen (the baseline), interleaved pass by pass;
// GFLOP/s from the MACs each executes (portable's Winograd layers fewer).
hook.benchBackends = (reps = 20) => {
  const frames = mg.passFrames(Math.ceil(10 * fps));
  const m = mg.benchBackends(frames, reps);
  if (!m) throw new Error('benchmark failed');
  const r = { frames };
  for (const b of ['portable', 'eigen']) r[b] = { ms: m[b], gflops: 2 * m.macs[b] / 1e9 / (m[b] / 1e3) };
  r.speedup = r.eigen.ms / r.portable.ms;
  // The kernels alone on plain GEMMs: the largest layer's shape (dec1's up
  // half, one row block per output channel) and a square 256^3.
  const cfg = JSON.parse(mg.configJson()), c0 = cfg.widths[0], h0 = 3 * cfg.joint_up.reduce((a, b) => a * b, 1);
  r.gemm = [[c0, h0 * frames, c0 * 3 * cfg.kernel], [256, 256, 256]].map(([M, N, K]) => {
    const g = mg.benchGemm(M, N, K, reps), f = 2 * M * N * K / 1e9;
    return { M, N, K, portable: f / (g.portable / 1e3), eigen: f / (g.eigen / 1e3), speedup: g.eigen / g.portable };
  });
  return r;
};
hook.bench = (reps = 20) => {  // ms per 10 s walk (generate: network + solve + cleanup), median
  const path = [0, 0, 13, 0], t = [];
  for (let i = 0; i < reps; i++) { const a = performance.now(); mg.generate(path, state.style, 1.3, 1, 1, true); t.push(performance.now() - a); }
  t.sort((a, b) => a - b);
  regenerate();
  return t[t.length >> 1];
};
main();
