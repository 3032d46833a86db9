// The MotionGAN page. All motion logic lives in the wasm core (mg_wasm.mjs);
// this file does input, drawing and the URL. State is the URL hash.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import createMg from './mg_wasm.mjs';

const $ = (id) => document.getElementById(id);
// The models this page has (models/index.json, written by the build); the link's m= picks one.
let modelIds = ['default'], modelId = 'default';
const VIEW_M = 7;  // the path canvas shows [-VIEW_M, VIEW_M] metres

const state = { path: [], style: 'normal', speed: 0, seed: 1, strength: 1 };  // speed 0: the mix's natural speed
let mg, styles = [], weights = [], frames = 0, fps = 30, modelFps = 15, positions = null, parents = [], jointNames = [], contacts = null;
let undoStack = [], redoStack = [], frame = 0, playing = true, pending = false;  // frame: fractional while playing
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
// Layer mixing: the fine layers' style ('' : the mix above everywhere) and the split level.
let fineText = '', split = 2;
function styleText() { return fineText ? `coarse=${mixText()};fine=${fineText};split=${split}` : mixText(); }
function setWeightsFromText(text) {
  const s = mg.styleParse(text);
  if (!s) return false;
  weights = Array.from(s.coarse);
  fineText = s.fine ? s.fineText : '';
  if (s.fine) split = s.split;
  $('split').max = s.levels;
  state.style = text;
  return true;
}
function syncLayers() {
  const sel = $('fine');
  const known = fineText === '' || styles.some((n) => `${n}:1` === fineText);
  sel.innerHTML = '<option value="">none: one style</option>' + styles.map((n) => `<option value="${n}:1">${n}</option>`).join('') +
    (known ? '' : `<option value="${fineText}">${fineText}</option>`);
  sel.value = fineText;
  $('split').value = split; $('splitv').textContent = split;
  $('split').disabled = !fineText;
}
function buildSliders() {
  const box = $('sliders');
  box.innerHTML = '';
  styles.forEach((name, i) => {
    const l = document.createElement('label');
    l.innerHTML = `<span>${name}</span><input type="range" min="-1.5" max="1.5" step="0.05" data-i="${i}" aria-label="${name}"><output></output>`;
    box.appendChild(l);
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
  if (document.activeElement !== $('expr')) { $('expr').value = state.style; setExprError(''); }
  syncLayers();
}
function setExprError(text) {
  $('exprerr').textContent = text;
  $('expr').setAttribute('aria-invalid', text ? 'true' : 'false');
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
// A canvas drawn in CSS pixels at the screen's resolution: its backing store
// follows its displayed size times devicePixelRatio.
function hidpi(c, cssW, cssH) {
  const dpr = window.devicePixelRatio || 1, w = Math.round(cssW * dpr), h = Math.round(cssH * dpr);
  if (c.width !== w || c.height !== h) { c.width = w; c.height = h; }
  const g = c.getContext('2d');
  g.setTransform(w / cssW, 0, 0, h / cssH, 0, 0);
  return g;
}
let mapFocus = -1;  // the style the keyboard is on
let MAP_W = 320, MAP_H = 220;  // the map's displayed size in CSS pixels
function drawMap() {
  const c = $('map');
  MAP_W = Math.max(c.clientWidth, 200); MAP_H = Math.round(Math.min(MAP_W * 0.62, 260));
  c.style.height = `${MAP_H}px`;
  const g = hidpi(c, MAP_W, MAP_H);
  g.clearRect(0, 0, MAP_W, MAP_H);
  const xs = mapPts.map((p) => p[0]), ys = mapPts.map((p) => p[1]);
  const [x0, x1, y0, y1] = [Math.min(...xs), Math.max(...xs), Math.min(...ys), Math.max(...ys)];
  const px = (p) => [14 + (p[0] - x0) / (x1 - x0 || 1) * (MAP_W - 28), 14 + (p[1] - y0) / (y1 - y0 || 1) * (MAP_H - 40)];
  hook.mapPixel = (i) => px(mapPts[i]);
  g.font = '11px system-ui';
  const placed = [], boxes = [];
  mapPts.forEach((p, i) => {
    const [x, y] = px(p);
    const w = weights[i] || 0;
    g.fillStyle = w > 0 ? `rgba(31,119,180,${0.35 + 0.65 * Math.min(w, 1)})` : w < 0 ? '#d62728' : '#7a8494';
    g.beginPath(); g.arc(x, y, 4 + 5 * Math.min(Math.abs(w), 1), 0, 7); g.fill();
    if (i === mapFocus) { g.strokeStyle = '#1f5f99'; g.lineWidth = 2; g.beginPath(); g.arc(x, y, 11, 0, 7); g.stroke(); }
  });
  // Labels: the first of right, left, above, below that stays inside and overlaps no label placed before.
  mapPts.forEach((p, i) => {
    const [x, y] = px(p), tw = g.measureText(styles[i]).width, th = 11;
    const spots = [[x + 8, y + 4], [x - 8 - tw, y + 4], [x - tw / 2, y - 9], [x - tw / 2, y + 17]];
    const hit = (a) => a[0] < 1 || a[0] + tw > MAP_W - 1 || a[1] - th < 1 || a[1] > MAP_H - 16 ||
      boxes.some((b) => a[0] < b[0] + b[2] && a[0] + tw > b[0] && a[1] - th < b[1] && a[1] > b[1] - b[3]);
    const at = spots.find((a) => !hit(a)) || spots.map((a) => [Math.min(Math.max(a[0], 1), MAP_W - 1 - tw), a[1]]).find((a) => !hit(a)) || spots[0];
    boxes.push([at[0], at[1], tw, th]);
    placed.push({ name: styles[i], x: at[0], y: at[1], w: tw, h: th });
    g.fillStyle = '#1d2430'; g.fillText(styles[i], at[0], at[1]);
  });
  hook.mapLabels = placed;
  hook.mapCaptionColor = '#4a5260';  // 7.7:1 on the map's #fbfcfd
  g.fillStyle = hook.mapCaptionColor; g.fillText('style map: PCA of w (click a dot, or between dots to blend)', 6, MAP_H - 4);
}
function mapPick(ev) {
  const c = $('map'), r = c.getBoundingClientRect();
  const x = (ev.clientX - r.left) * MAP_W / r.width, y = (ev.clientY - r.top) * MAP_H / r.height;
  // Inverse-distance weights over the three nearest styles: a click on a dot is that style.
  const d = mapPts.map((_, i) => { const [px, py] = hook.mapPixel(i); return [Math.hypot(px - x, py - y), i]; }).sort((a, b) => a[0] - b[0]);
  weights = new Array(styles.length).fill(0);
  if (d[0][0] < 8) weights[d[0][1]] = 1;
  else {
    const near = d.slice(0, 3), inv = near.map(([dist]) => 1 / dist), s = inv.reduce((a, b) => a + b, 0);
    near.forEach(([, i], k) => { weights[i] = +(inv[k] / s).toFixed(2); });
  }
  state.style = styleText();
  changed();
}

// ---- path canvas ------------------------------------------------------------
const pathCanvas = $('path');
// The canvas is the ground seen from above as the 3-D view (three.js, y up,
// right-handed) shows it: +x to the right and +z down the canvas, so a right
// turn drawn here is a right turn of the skeleton.
let PATH_PX = 480;  // the path canvas's displayed size in CSS pixels
const toPx = ([x, z]) => [(x / VIEW_M + 1) / 2 * PATH_PX, (z / VIEW_M + 1) / 2 * PATH_PX];
const toM = (ev) => {
  const r = pathCanvas.getBoundingClientRect();
  const px = (ev.clientX - r.left) / r.width, py = (ev.clientY - r.top) / r.height;
  return [+(((px * 2) - 1) * VIEW_M).toFixed(2), +(((py * 2) - 1) * VIEW_M).toFixed(2)];
};
function drawPath() {
  PATH_PX = pathCanvas.clientWidth || 480;
  const W = PATH_PX, H = PATH_PX, g = hidpi(pathCanvas, W, H);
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
  // The path as the walk follows it: the spline through the points (while drawing, the points themselves).
  const line = !drag && curvePts ? curvePts : pts;
  g.strokeStyle = '#1f77b4'; g.lineWidth = 1.5; g.beginPath();
  line.forEach((p, i) => { const [x, y] = toPx(p); i ? g.lineTo(x, y) : g.moveTo(x, y); });
  g.stroke();
  g.fillStyle = '#1f77b4';
  pts.forEach((p) => { const [x, y] = toPx(p); g.beginPath(); g.arc(x, y, 3.5, 0, 7); g.fill(); });
}
let drag = null, curvePts = null;  // curvePts: the spline of the path walked, [x, z] pairs
function pushUndo() { undoStack.push(state.path.slice()); redoStack = []; }
pathCanvas.addEventListener('pointerdown', (ev) => {
  pathCanvas.setPointerCapture(ev.pointerId);
  const m = toM(ev), pts = pairs(state.path);
  pushUndo();
  // The nearest point within 30 cm is dragged; elsewhere a new stroke starts.
  let near = -1, best = 0.3;
  pts.forEach((p, i) => { const d = Math.hypot(p[0] - m[0], p[1] - m[1]); if (d < best) { best = d; near = i; } });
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
  changed();  // a single click leaves one point: no path, no walk
};
pathCanvas.addEventListener('pointerup', endDrag);
pathCanvas.addEventListener('pointercancel', endDrag);

// ---- 3-D view ---------------------------------------------------------------
const sceneCanvas = $('scene');
const renderer = new THREE.WebGLRenderer({ canvas: sceneCanvas, antialias: true, preserveDrawingBuffer: true });
renderer.shadowMap.enabled = true;
renderer.shadowMap.type = THREE.PCFShadowMap;  // soft by sun.shadow.radius
const scene = new THREE.Scene();
scene.background = new THREE.Color(0xdfe6ee);
const camera = new THREE.PerspectiveCamera(40, 1, 0.05, 200);
camera.position.set(2.6, 1.7, 3.6);
const controls = new OrbitControls(camera, sceneCanvas);
controls.target.set(0, 0.9, 0);
scene.add(new THREE.HemisphereLight(0xffffff, 0x8a96a8, 1.6));
const sun = new THREE.DirectionalLight(0xffffff, 2.2);
sun.position.set(2, 6, 3);
sun.castShadow = true;
sun.shadow.mapSize.set(1024, 1024);
Object.assign(sun.shadow.camera, { left: -3, right: 3, top: 3, bottom: -3, near: 0.5, far: 20 });
sun.shadow.radius = 4;
scene.add(sun, sun.target);
const floor = new THREE.Mesh(new THREE.PlaneGeometry(60, 60), new THREE.MeshStandardMaterial({ color: 0xe9edf2, roughness: 0.95 }));
floor.rotation.x = -Math.PI / 2;
floor.receiveShadow = true;
scene.add(floor);
const grid = new THREE.GridHelper(60, 60, 0x9aa6b6, 0xc9d0da);  // 1 m squares
grid.position.y = 0.001;
scene.add(grid);
// The character: a capsule per bone and a sphere per joint, shaded, casting shadows.
const limbMat = new THREE.MeshStandardMaterial({ color: 0x3b6ea5, roughness: 0.55 });
const jointMat = limbMat;
const figure = new THREE.Group();  // shown only while there is a walk
scene.add(figure);
let limbs = [], jointR = [];  // limbs: [mesh, child joint, parent joint]; jointR: each joint's sphere radius
const jointMesh = new THREE.InstancedMesh(new THREE.SphereGeometry(1, 14, 10), jointMat, 64);
jointMesh.frustumCulled = false;  // its bounding sphere would stay at the first pose, and the walker leave it
jointMesh.castShadow = true;
figure.add(jointMesh);
function buildFigure() {
  limbs.forEach(([m]) => { figure.remove(m); m.geometry.dispose(); });
  limbs = [];
  for (let j = 1; j < parents.length; j++) {
    // Radius by the bone's child joint: torso thick, limbs tapering.
    const n = (jointNames[j] || '').replace(/^(Left|Right)/, '');
    const r = { Spine: 0.1, Chest: 0.11, Neck: 0.045, Head: 0.05, Shoulder: 0.055, Arm: 0.05, ForeArm: 0.045, Hand: 0.038,
      UpLeg: 0.075, Leg: 0.068, Foot: 0.052, Toe: 0.038 }[n] ?? 0.045;
    const m = new THREE.Mesh(new THREE.CylinderGeometry(r, r, 1, 14), limbMat);  // unit length: scaled per frame; joint spheres round it off
    m.castShadow = true;
    m.frustumCulled = false;
    m.userData.r = r;
    figure.add(m);
    limbs.push([m, j, parents[j]]);
  }
  jointR = parents.map(() => 0.03);
  for (const [m, j, p] of limbs) { jointR[j] = Math.max(jointR[j], m.userData.r); jointR[p] = Math.max(jointR[p], m.userData.r); }
}
const headMesh = new THREE.Mesh(new THREE.SphereGeometry(0.095, 18, 14), limbMat);
headMesh.castShadow = true; headMesh.frustumCulled = false;
figure.add(headMesh);
const pathLine = new THREE.Line(new THREE.BufferGeometry(), new THREE.LineBasicMaterial({ color: 0xe0701a }));
scene.add(pathLine);
const drawnLine = new THREE.Line(new THREE.BufferGeometry(), new THREE.LineBasicMaterial({ color: 0x1f77b4 }));
scene.add(drawnLine);
// Footprints where the walk plants a foot (its contact flags): one per contact.
const printGeom = new THREE.CircleGeometry(1, 16);
const printMats = [new THREE.MeshBasicMaterial({ color: 0x3b6ea5, transparent: true, opacity: 0.35 }),
  new THREE.MeshBasicMaterial({ color: 0xc0504d, transparent: true, opacity: 0.35 })];
const prints = new THREE.Group();
scene.add(prints);
const dummy = new THREE.Object3D();

function resize() {
  const w = sceneCanvas.clientWidth, h = sceneCanvas.clientHeight, dpr = window.devicePixelRatio || 1;
  if (renderer.getPixelRatio() !== dpr) renderer.setPixelRatio(dpr);
  if (sceneCanvas.width !== Math.round(w * dpr) || sceneCanvas.height !== Math.round(h * dpr)) {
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
const up = new THREE.Vector3(0, 1, 0), va = new THREE.Vector3(), vb = new THREE.Vector3();
function poseFrame(fr) {
  if (!positions) return;
  const J = parents.length, pose = posesAt(fr);
  for (const [m, j, p] of limbs) {
    va.set(pose[3 * p], pose[3 * p + 1], pose[3 * p + 2]);
    vb.set(pose[3 * j], pose[3 * j + 1], pose[3 * j + 2]);
    const len = va.distanceTo(vb);
    m.position.copy(va).add(vb).multiplyScalar(0.5);
    m.quaternion.setFromUnitVectors(up, vb.sub(va).normalize());
    m.scale.set(1, Math.max(len, 1e-3), 1);
  }
  jointMesh.count = J;
  for (let j = 0; j < J; j++) {
    dummy.position.set(pose[3 * j], pose[3 * j + 1], pose[3 * j + 2]);
    dummy.scale.setScalar(/Head/.test(jointNames[j]) ? 0.001 : jointR[j] || 0.03);
    dummy.updateMatrix();
    jointMesh.setMatrixAt(j, dummy.matrix);
  }
  jointMesh.instanceMatrix.needsUpdate = true;
  const head = jointNames.indexOf('Head');
  if (head >= 0) headMesh.position.set(pose[3 * head], pose[3 * head + 1] + 0.07, pose[3 * head + 2]);
  sun.position.set(pose[0] + 2, 6, pose[2] + 3);
  sun.target.position.set(pose[0], 0, pose[2]);
  hook.root = [pose[0], pose[1], pose[2]];
}
// The camera follows the hips smoothly (a critically damped lag of about 0.3 s).
let followAt = null;
function follow(dt) {
  if (!positions || !$('follow').checked || !hook.root) { followAt = null; return; }
  const goal = new THREE.Vector3(hook.root[0], 0.9, hook.root[2]);
  if (!followAt || followAt.distanceTo(goal) > 1.5) followAt = goal.clone();  // a jump (scrubbing, a new walk): cut, not glide
  followAt.lerp(goal, 1 - Math.exp(-dt / 300));
  camera.position.add(followAt.clone().sub(controls.target));
  controls.target.copy(followAt);
}
// Screen position of a joint at the current frame, [-1, 1] inside the view (for tests).
hook.screenOf = (j) => {
  if (!positions) return null;
  const pose = posesAt(frame), v = new THREE.Vector3(pose[3 * j], pose[3 * j + 1], pose[3 * j + 2]).project(camera);
  return [v.x, v.y, v.z];
};
function buildPrints() {
  prints.clear();
  if (!contacts || !positions) return;
  const J = parents.length, toes = ['LeftToe', 'RightToe'].map((n) => jointNames.indexOf(n));
  let count = 0;
  for (let side = 0; side < 2; side++) {
    if (toes[side] < 0) continue;
    for (let f = 0; f < frames;) {
      if (!contacts[2 * f + side]) { f++; continue; }
      let e = f, x = 0, z = 0;
      while (e < frames && contacts[2 * e + side]) { x += positions[(e * J + toes[side]) * 3]; z += positions[(e * J + toes[side]) * 3 + 2]; e++; }
      const m = new THREE.Mesh(printGeom, printMats[side]);
      m.rotation.x = -Math.PI / 2; m.scale.set(0.07, 0.07, 1);
      m.position.set(x / (e - f), 0.003, z / (e - f));
      prints.add(m);
      count++;
      f = e;
    }
  }
  hook.footprints = count;
}
// Playback in real time: the frame follows the clock (fractional frames are
// interpolated), whatever the display's refresh rate.
let playStart = null;  // [clock ms, frame] when playing (re)started
let lastT = null;
function loop(t) {
  requestAnimationFrame(loop);
  resize();
  const dt = lastT === null ? 16 : Math.min(t - lastT, 200);
  lastT = t;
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
  follow(dt);
  controls.update();
  renderer.render(scene, camera);
}

// ---- generate + URL ------------------------------------------------------
// Generates the walk of the current state; false (the message shown) when it cannot.
// No walk (an empty path, a single click, a path the core refuses): nothing
// plays, nothing can be downloaded or shared, and the page says why.
function showNoWalk() {
  positions = null; frames = 0; curvePts = null;
  hook.frames = 0; hook.positions = null;
  figure.visible = false;
  pathLine.geometry.setAttribute('position', new THREE.Float32BufferAttribute([], 3));
  drawnLine.geometry.setAttribute('position', new THREE.Float32BufferAttribute([], 3));
  prints.clear(); hook.footprints = 0;
  $('empty').hidden = state.path.length >= 4;
  $('download').disabled = true; $('share').disabled = true;
  $('ms').textContent = '';
  drawPath();
}
function regenerate() {
  pending = false;
  if (state.path.length < 4) { showMessage(''); hook.error = null; showNoWalk(); return false; }
  const t0 = performance.now();
  const n = mg.generate(state.path, state.style, state.speed, state.seed, state.strength, true);
  const ms = performance.now() - t0;
  if (n < 0) { showMessage(mg.lastError()); hook.error = mg.lastError(); showNoWalk(); return false; }
  showMessage('');
  hook.error = null;
  figure.visible = true;
  $('empty').hidden = true;
  $('download').disabled = false; $('share').disabled = false;
  frames = n;
  positions = new Float32Array(mg.positions());
  contacts = new Uint8Array(mg.contacts());
  hook.frames = n; hook.positions = positions; hook.generateMs = ms;
  hook.generatedFor = location.hash;  // the state (link) these positions belong to
  const take = mg.lastTake();
  hook.take = take;
  $('ms').textContent = `${n} frames (${((n - 1) / fps).toFixed(1)} s) generated in ${ms.toFixed(1)} ms${take.knee > 1 ? `; swinging knees bent ×${take.knee.toFixed(2)}, faster than the style was trained up to` : ''}`;
  $('take').textContent = state.seed === 0 ? ' the mean take' : ` leans ${take.lean >= 0 ? '+' : ''}${take.lean.toFixed(1)}°, arm swing ×${take.swing.toFixed(2)}${take.held > 0 ? ` (×${take.held.toFixed(2)} as walked: hands held to the fastest real take's acceleration)` : ''}`;
  $('scrub').max = n - 1;
  frame = Math.min(frame, n - 1);
  playStart = null;  // the clock restarts at this frame of the new walk
  const pl = [];
  for (let f = 0; f < n; f++) pl.push(positions[f * parents.length * 3], 0.005, positions[f * parents.length * 3 + 2]);
  pathLine.geometry.setAttribute('position', new THREE.Float32BufferAttribute(pl, 3));
  const sp = mg.spline(state.path);
  curvePts = sp ? pairs(Array.from(sp)) : null;
  const dl = [];
  for (const [x, z] of curvePts || pairs(state.path)) dl.push(x, 0.004, z);
  drawnLine.geometry.setAttribute('position', new THREE.Float32BufferAttribute(dl, 3));
  buildPrints();
  poseFrame(frame);
  drawPath();
  drawMap();
  return true;
}
function writeUrl() {
  const hash = '#' + mg.urlEncode({ model: modelId, path: state.path, style: state.style, speed: state.speed, seed: state.seed, strength: state.strength });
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
const defaultPath = () => flat(presets['figure eight']());
// s: the link's state as decoded once by openLink (null when it could not
// be, decodeError saying why).
function readUrl(s, decodeError) {
  const h = location.hash;
  if (!h || h === '#') return false;
  const note = (t) => { linkNote = t; showMessage(t); return false; };
  if (!s) return note(`This link could not be read (${decodeError}); showing the default walk instead.`);
  // A model this page does not have: said, and the walk made with the one it has.
  const missing = s.model !== modelId && !modelIds.includes(s.model) ? `This link names model '${s.model}', which this page does not have (it has ${modelIds.join(', ')}); using '${modelId}'. ` : '';
  if (!setWeightsFromText(s.style)) return note(`${missing}This link's style could not be used (${mg.lastError()}); showing the default walk instead.`);
  // Keys this page does not read (a newer page's, or a typo such as 'speed' for 'sp'): said, and the rest used.
  const ignored = s.ignored.length ? `This link's ${s.ignored.map((k) => `'${k}'`).join(', ')} ${s.ignored.length > 1 ? 'are' : 'is'} not known to this page and ignored (it reads v, m, p, s, sp, seed, k). ` : '';
  // A link without a path (a shared style mix): its style, speed and seed on the default path.
  const noPath = s.path.length < 4;
  if (noPath || missing || ignored) note(`${missing}${ignored}${noPath ? 'This link has no path; walking its style on the figure eight.' : ''}`.trim());
  Object.assign(state, { path: noPath ? defaultPath() : Array.from(s.path), speed: s.speed, seed: s.seed, strength: s.strength });
  return true;
}
function useDefault() {
  Object.assign(state, { path: defaultPath(), speed: 0, seed: 1, strength: 1 });
  setWeightsFromText(styles.includes('normal') ? 'normal' : styles[0]);
}
// Shows what the link holds (at start and on every hashchange). A link that
// cannot be read, or whose walk cannot be made (a path longer than the
// frame limit), gives the default walk, so "showing the default walk
// instead" is always what the page then does.
async function openLink() {
  linkNote = '';
  // A link for another model this page has: that model first.
  const want = mg.urlDecode(location.hash || '#');
  const decodeError = want ? '' : mg.lastError();
  if (want && want.model !== modelId && modelIds.includes(want.model)) {
    try { await loadModel(want.model); } catch (e) { linkNote = `Model '${want.model}' could not be loaded (${e.message || e}); using '${modelId}'.`; }
  }
  let ok = readUrl(want, decodeError);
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
  const undo = () => { if (undoStack.length) { redoStack.push(state.path.slice()); state.path = undoStack.pop(); frame = 0; changed(); } };
  const redo = () => { if (redoStack.length) { undoStack.push(state.path.slice()); state.path = redoStack.pop(); frame = 0; changed(); } };
  $('undo').onclick = undo;
  $('redo').onclick = redo;
  $('clear').onclick = () => { pushUndo(); state.path = []; changed(); };
  $('preset').onchange = (e) => { if (presets[e.target.value]) { pushUndo(); state.path = flat(presets[e.target.value]()); frame = 0; changed(); } e.target.value = ''; };
  document.addEventListener('keydown', (e) => {
    const typing = e.target instanceof HTMLInputElement && e.target.type === 'text';
    const mod = e.ctrlKey || e.metaKey, key = e.key.toLowerCase();
    if (!mod || typing) return;
    if (key === 'z' && !e.shiftKey) { e.preventDefault(); undo(); }
    else if ((key === 'z' && e.shiftKey) || key === 'y') { e.preventDefault(); redo(); }
  });
  // The path from the keyboard: arrows move the last point, Enter adds one 1 m on, Backspace drops the last.
  pathCanvas.addEventListener('keydown', (e) => {
    const n = state.path.length, step = e.shiftKey ? 0.1 : 0.5;
    const moves = { ArrowLeft: [-step, 0], ArrowRight: [step, 0], ArrowUp: [0, -step], ArrowDown: [0, step] };
    if (moves[e.key]) {
      e.preventDefault(); pushUndo();
      if (n < 2) state.path = [0, 0];
      const k = state.path.length;
      state.path[k - 2] = +(state.path[k - 2] + moves[e.key][0]).toFixed(2);
      state.path[k - 1] = +(state.path[k - 1] + moves[e.key][1]).toFixed(2);
      changed();
    } else if (e.key === 'Enter') {
      e.preventDefault(); pushUndo();
      if (n < 2) state.path = [0, 0];
      const k = state.path.length, [x, z] = [state.path[k - 2], state.path[k - 1]];
      const [dx, dz] = k >= 4 ? [x - state.path[k - 4], z - state.path[k - 3]] : [1, 0], len = Math.hypot(dx, dz) || 1;
      state.path.push(+(x + dx / len).toFixed(2), +(z + dz / len).toFixed(2));
      changed();
    } else if (e.key === 'Backspace' && n >= 2) {
      e.preventDefault(); pushUndo(); state.path = state.path.slice(0, n - 2); changed();
    }
  });
  // The style as text: applied as it parses, the parser's message inline while it does not.
  $('expr').addEventListener('input', (e) => {
    const text = e.target.value.trim();
    if (!text) { setExprError('type a style, e.g. "old - normal + proud"'); return; }
    if (!setWeightsFromText(text)) { setExprError(mg.lastError()); return; }
    setExprError('');
    changed();
  });
  $('expr').addEventListener('blur', () => { $('expr').value = state.style; setExprError(''); });
  $('map').addEventListener('keydown', (e) => {
    const order = mapPts.map((p, i) => [p[0], i]).sort((a, b) => a[0] - b[0]).map((q) => q[1]);
    const at = Math.max(order.indexOf(mapFocus), 0);
    if (['ArrowRight', 'ArrowDown'].includes(e.key)) { e.preventDefault(); mapFocus = order[(at + 1) % order.length]; drawMap(); }
    else if (['ArrowLeft', 'ArrowUp'].includes(e.key)) { e.preventDefault(); mapFocus = order[(at + order.length - 1) % order.length]; drawMap(); }
    else if ((e.key === 'Enter' || e.key === ' ') && mapFocus >= 0) {
      e.preventDefault();
      weights = new Array(styles.length).fill(0); weights[mapFocus] = 1;
      state.style = styleText(); changed();
    }
  });
  $('map').addEventListener('focus', () => { if (mapFocus < 0) { mapFocus = Math.max(weights.indexOf(Math.max(...weights)), 0); drawMap(); } });
  $('speed').oninput = (e) => { state.speed = +e.target.value; changed(); };
  $('natural').onchange = (e) => {
    state.speed = e.target.checked ? 0 : +$('speed').value;
    changed();
  };
  $('strength').oninput = (e) => { state.strength = +e.target.value; changed(); };
  $('fine').onchange = (e) => { fineText = e.target.value; state.style = styleText(); changed(); };
  $('split').oninput = (e) => { split = +e.target.value; state.style = styleText(); changed(); };
  $('seed').onchange = (e) => { state.seed = Math.max(0, Math.min(4294967295, Math.floor(+e.target.value) || 0)); changed(); };
  $('reroll').onclick = () => { state.seed = 1 + Math.floor(Math.random() * 1e9); changed(); };
  const interp = () => {
    const t = +$('ib-t').value;
    weights = new Array(styles.length).fill(0);
    weights[styles.indexOf($('ia').value)] += +(1 - t).toFixed(2);
    weights[styles.indexOf($('ib').value)] += +t.toFixed(2);
    state.style = styleText();
    changed();
  };
  $('ib-t').oninput = interp; $('ia').onchange = interp; $('ib').onchange = interp;
  $('arith').onclick = () => {
    const want = ['old', 'normal', 'proud'].every((s) => styles.includes(s)) ? 'old - normal + proud' : `${styles[0]} - ${styles[1]} + ${styles[2]}`;
    if (setWeightsFromText(want)) { state.style = styleText(); changed(); }
  };
  // Click a dot for that style; drag across the map to blend the nearest ones.
  let mapDrag = false;
  $('map').addEventListener('pointerdown', (e) => { mapDrag = true; $('map').setPointerCapture(e.pointerId); mapPick(e); });
  $('map').addEventListener('pointermove', (e) => { if (mapDrag) mapPick(e); });
  $('map').addEventListener('pointerup', () => { mapDrag = false; });
  $('map').addEventListener('pointercancel', () => { mapDrag = false; });
  $('play').onclick = () => { playing = !playing; $('play').textContent = playing ? 'pause' : 'play'; };
  $('scrub').oninput = (e) => { playing = false; $('play').textContent = 'play'; frame = +e.target.value; poseFrame(frame); drawPath(); };
  let copiedTimer = 0;
  $('share').onclick = async () => {
    const note = (t) => { $('copied').textContent = t; clearTimeout(copiedTimer); copiedTimer = setTimeout(() => { $('copied').textContent = ''; }, 4000); };
    try { await navigator.clipboard.writeText(location.href); note('link copied'); }
    catch { note('copy the address bar to share'); }
  };
  $('download').onclick = () => {
    if (!positions) return;
    const bvh = mg.bvh(30);
    if (bvh === null) { showMessage(mg.lastError()); return; }
    hook.lastBvh = bvh;
    const a = document.createElement('a');
    a.href = URL.createObjectURL(new Blob([bvh], { type: 'text/plain' }));
    a.download = `walk_${state.style.replace(/[^a-z0-9]+/gi, '_').slice(0, 40)}.bvh`;
    document.body.appendChild(a); a.click(); a.remove();
  };
  $('sliders').addEventListener('input', (e) => {
    const i = +e.target.dataset.i;
    if (Number.isNaN(i)) return;
    weights[i] = +e.target.value;
    if (weights.every((w) => Math.abs(w) < 1e-3)) weights[i] = 0.05;
    state.style = styleText();
    changed();
  });
  // Another model: its styles replace the sliders; the style text stays if it names styles the model has.
  $('model').onchange = async (e) => {
    const keep = state.style, id = e.target.value;
    try { await loadModel(id); } catch (err) { showMessage(`Model '${id}' could not be loaded: ${err.message || err}`); $('model').value = modelId; return; }
    if (!setWeightsFromText(keep)) {
      const was = mg.lastError();
      setWeightsFromText(styles.includes('normal') ? 'normal' : styles[0]);
      linkNote = `'${keep}' is not a style of model '${id}' (${was}); showing ${state.style}.`;
      syncSliders(); writeUrl(); regenerate(); showMessage(linkNote);
      return;
    }
    changed();
  };
  window.addEventListener('hashchange', openLink);
  window.addEventListener('resize', () => { drawPath(); drawMap(); });
}

// Loads models/<id>.safetensors into the core and rebuilds what depends on
// the model: the figure, the sliders, the map, the status and the licence.
async function loadModel(id) {
  const url = `models/${id}.safetensors`;
  const res = await fetch(url);
  if (!res.ok) throw new Error(`cannot fetch ${url} (${res.status})`);
  const bytes = new Uint8Array(await res.arrayBuffer());
  if (!mg.load(bytes)) {
    const err = mg.lastError();
    if (loadedBytes) mg.load(loadedBytes);  // the page keeps the model it had
    throw new Error(err);
  }
  loadedBytes = bytes;
  modelId = id;
  styles = Array.from(mg.styles()); parents = Array.from(mg.parents()); modelFps = mg.fps(); fps = mg.showFps(); jointNames = Array.from(mg.joints());
  buildFigure();
  hook.fps = fps; hook.model = id;
  weights = new Array(styles.length).fill(0);
  buildSliders();
  mapPts = pca2(Array.from(mg.styleVectors(), (v) => Array.from(v)));
  mapFocus = -1;
  const info = mg.modelInfo();
  $('status').textContent = `model ${id}: ${styles.length} styles, ${parents.length} joints, generated at ${modelFps} fps, shown at ${fps}`;
  $('licence').textContent = $('licence').title = `Model '${id}': ${info.license || 'no licence stated in the file'}`;
  $('model').value = id;
  // Each slider says where its style comes from, when the model file says.
  document.querySelectorAll('#sliders label').forEach((l, i) => { if (info.sources[i]) l.title = `${styles[i]}: ${info.sources[i]}`; });
}
let loadedBytes = null;

async function main() {
  try {
    mg = await createMg();
    window.__mgCore = mg;  // the core's API, for tests and the console
    try {  // the models the build put here; without the list, just the default
      const r = await fetch('models/index.json');
      if (r.ok) { const ids = await r.json(); if (Array.isArray(ids) && ids.length && ids.every((x) => typeof x === 'string')) modelIds = ids; }
    } catch { /* the default alone */ }
    $('model').innerHTML = modelIds.map((m) => `<option>${m}</option>`).join('');
    await loadModel(modelIds[0]);
    wire();
    await openLink();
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
  const frames = mg.passFrames(Math.ceil(10 * modelFps));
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
