// Node tests of the wasm module: node --no-experimental-fetch tests/wasm/test_wasm.mjs <mg_wasm.mjs> <source dir>
import test from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { pathToFileURL } from 'node:url';
import { createRequire } from 'node:module';
import { dirname } from 'node:path';

const [modulePath, src] = process.argv.slice(2);
// Emscripten 3.1.6's ES6 output reads these CommonJS globals under node.
globalThis.__dirname = dirname(modulePath);
globalThis.require = createRequire(pathToFileURL(modulePath).href);
const createMg = (await import(pathToFileURL(modulePath).href)).default;
const mg = await createMg({ wasmBinary: readFileSync(modulePath.replace(/\.mjs$/, '.wasm')) });
const bytes = (rel) => new Uint8Array(readFileSync(`${src}/${rel}`));

// Minimal safetensors reader for the golden file (independent of the core).
function safetensors(buf) {
  const n = Number(new DataView(buf.buffer, buf.byteOffset).getBigUint64(0, true));
  const header = JSON.parse(new TextDecoder().decode(buf.subarray(8, 8 + n)));
  const out = {};
  for (const [k, v] of Object.entries(header)) {
    if (k === '__metadata__' || v.dtype !== 'F32') continue;
    const [b, e] = v.data_offsets;
    out[k] = new Float32Array(buf.slice(8 + n + b, 8 + n + e).buffer);
  }
  return out;
}

test('bad model bytes give an error message', () => {
  assert.equal(mg.load('not a model'), false);
  assert.match(mg.lastError(), /header|bytes|safetensors/);
  const truncated = bytes('models/tiny.safetensors').subarray(0, 1000);
  assert.equal(mg.load(truncated), false);
  assert.ok(mg.lastError().length > 0);
});

// The loaded model's forward pass on each golden case against the trainer's
// output: max error over the output range.
function checkGolden(file, tolerance) {
  const g = safetensors(bytes(file));
  const rows = JSON.parse(mg.configJson()).phase ? 6 : 3;  // path rows, and the gait phase rows
  for (const c of ['case0', 'case1']) {
    const feat = g[`${c}.features`], w = g[`${c}.w`], ref = g[`${c}.output`];
    const y = mg.forward(Array.from(feat), feat.length / rows, Array.from(w));
    assert.ok(y, mg.lastError());
    let scale = 0, worst = 0;
    for (const r of ref) scale = Math.max(scale, Math.abs(r));
    for (let i = 0; i < ref.length; i++) worst = Math.max(worst, Math.abs(y[i] - ref[i]) / scale);
    assert.ok(worst <= tolerance, `${file} ${c}: max relative error ${worst}`);
  }
}

test('loads the tiny model and matches the golden vectors', () => {
  // embind copies a Uint8Array into std::string byte for byte.
  assert.equal(mg.load(bytes('models/tiny.safetensors')), true, mg.lastError());
  assert.equal(mg.styles().length, 16);
  checkGolden('models/tiny.golden.safetensors', 1e-4);
});

test('a layer mix parses to both sides and a split, and walks differently from either style', () => {
  const s = mg.styleParse('coarse=old;fine=happy:0.5,sad:0.5;split=1');
  assert.ok(s, mg.lastError());
  const names = Array.from(mg.styles());
  assert.equal(s.coarse[names.indexOf('old')], 1);
  assert.equal(s.fine[names.indexOf('sad')], 0.5);
  assert.equal(s.split, 1);
  assert.equal(s.fineText, 'happy:0.5,sad:0.5');
  assert.equal(s.text, 'coarse=old:1;fine=happy:0.5,sad:0.5;split=1');
  const plain = mg.styleParse('old');
  assert.equal(plain.fine, null);
  assert.equal(plain.split, 0);
  assert.equal(mg.styleParse('coarse=old;fine=happy;split=9'), null);
  assert.match(mg.lastError(), /split/);
  const path = [0, 0, 4, 0];
  const walk = (style) => { assert.ok(mg.generate(path, style, 1.1, 2, 1, true) > 0, mg.lastError()); return Array.from(mg.positions()); };
  const old = walk('old'), happy = walk('happy'), mixed = walk('coarse=old;fine=happy');
  assert.equal(mixed.length, old.length);
  const dist = (a, b) => a.reduce((m, v, i) => Math.max(m, Math.abs(v - b[i])), 0), ab = dist(old, happy);
  assert.ok(ab > 0 && dist(mixed, old) > 0.05 * ab && dist(mixed, happy) > 0.05 * ab, `${dist(mixed, old)} ${dist(mixed, happy)} of ${ab}`);
  assert.equal(mg.naturalSpeed('coarse=old;fine=happy', 2, 1), mg.naturalSpeed('old', 2, 1), 'the gait is the coarse side\'s');
});

test('generates a walk along a path, exports BVH, round-trips URL state', () => {
  const path = [0, 0, 2, 0, 2, 2, 0, 2];
  const frames = mg.generate(path, 'happy:0.7,sad:0.3', 1.3, 5, 1.0, true);
  assert.ok(frames > 10, mg.lastError());
  const p = mg.positions();
  assert.equal(p.length, frames * mg.joints().length * 3);
  assert.ok(p.every(Number.isFinite));
  const bvh = mg.bvh(30);
  assert.match(bvh, /^HIERARCHY\nROOT Hips/);
  // The page plays the frames the BVH holds (the export's cleanup runs on them), not the model's 15 fps ones.
  assert.equal(mg.showFps(), 30);
  assert.equal(Number(/Frames: (\d+)/.exec(bvh)[1]), frames);
  const root0 = /MOTION\nFrames: \d+\nFrame Time: [\d.]+\n(\S+) (\S+) (\S+)/.exec(bvh).slice(1).map(Number);
  for (let k = 0; k < 3; k++) assert.ok(Math.abs(root0[k] / 100 - p[k]) < 1e-4, `frame 0 root ${root0} cm against ${Array.from(p.slice(0, 3))} m`);
  assert.ok(mg.bvh(60).includes(`Frames: ${2 * frames - 1}\n`), 'other rates resample the generated walk');
  const c = mg.contacts();
  assert.equal(c.length, frames * 2);
  assert.ok(c.some((x) => x === 1), 'some feet are planted');
  const sp = Array.from(mg.spline(path));
  assert.ok(sp.length > 20 && sp.every(Number.isFinite));
  assert.deepEqual(sp.slice(0, 2), [0, 0]);  // the spline starts and ends at the path's ends
  assert.deepEqual(sp.slice(-2), [0, 2]);
  assert.equal(mg.spline([0, 0]), null);
  assert.match(mg.lastError(), /two distinct points/);
  assert.equal(mg.generate([0, 0], 'happy', 1.3, 1, 1, true), -1);
  assert.match(mg.lastError(), /two distinct points/);
  assert.equal(mg.generate(path, 'nonsense', 1.3, 1, 1, true), -1);
  assert.match(mg.lastError(), /unknown style/);
  const state = { model: 'tiny', path, style: 'happy:0.7,sad:0.3', speed: 1.3, seed: 5, strength: 1 };
  const enc = mg.urlEncode(state);
  const dec = mg.urlDecode('#' + enc);
  assert.deepEqual(dec.path, path);
  assert.equal(dec.style, state.style);
  assert.deepEqual(dec.ignored, []);
  // Keys it does not read are ignored and named (cut, odd characters as '?').
  assert.deepEqual(mg.urlDecode('#v=1&speed=1.8&s=sad&%3Cb%3E=1&' + 'x'.repeat(40) + '=2').ignored, ['speed', '?3Cb?3E', 'x'.repeat(24)]);
  assert.equal(mg.urlDecode('#v=1&p=%%%'), null);
  assert.match(mg.lastError(), /escape/);
});

// Issue 14 (15): bvh(1e9), bvh(Infinity) and benchBackends(-64, 1) threw a
// bare number across the boundary (leaking the exception); bvh(1e4) took 4.9 s.
test('bad arguments are errors returned as values, never throws', () => {
  assert.equal(mg.load(bytes('models/tiny.safetensors')), true, mg.lastError());
  const path = [0, 0, 3, 0, 3, 3];
  assert.ok(mg.generate(path, 'happy', 1.3, 1, 1, true) > 10, mg.lastError());
  const cases = [
    ['bvh(1e9)', () => mg.bvh(1e9), null, /fps/],
    ['bvh(Infinity)', () => mg.bvh(Infinity), null, /fps/],
    ['bvh(1e4)', () => mg.bvh(1e4), null, /fps/],
    ['bvh(NaN)', () => mg.bvh(NaN), null, /fps/],
    ['bvh("30")', () => mg.bvh('30'), null, /fps/],
    ['benchBackends(-64, 1)', () => mg.benchBackends(-64, 1), null, /frames/],
    ['benchBackends(1e9, 1)', () => mg.benchBackends(1e9, 1), null, /frames/],
    ['benchBackends(64, 1e9)', () => mg.benchBackends(64, 1e9), null, /reps/],
    ['benchGemm(-1, 2, 2, 1)', () => mg.benchGemm(-1, 2, 2, 1), null, /M, N and K/],
    ['forward([], -8, [])', () => mg.forward([], -8, []), null, /frames/],
    ['forward(bad lengths)', () => mg.forward([1, 2, 3], 64, [1]), null, /features/],
    ['passFrames(-5)', () => mg.passFrames(-5), -1, /path frames/],
    ['macs(1e12)', () => mg.macs(1e12), -1, /frames/],
    ['generate(path "abc")', () => mg.generate('abc', 'happy', 1.3, 1, 1, true), -1, /path/],
    ['generate(path of NaN)', () => mg.generate([0, 0, NaN, 1], 'happy', 1.3, 1, 1, true), -1, /path/],
    ['generate(a million points)', () => mg.generate(new Float64Array(2e6), 'happy', 1.3, 1, 1, true), -1, /path/],
    ['generate(style 5)', () => mg.generate(path, 5, 1.3, 1, 1, true), -1, /style/],
    ['generate(speed 1e9)', () => mg.generate(path, 'happy', 1e9, 1, 1, true), -1, /speed/],
    ['generate(seed -1)', () => mg.generate(path, 'happy', 1.3, -1, 1, true), -1, /seed/],
    ['generate(strength NaN)', () => mg.generate(path, 'happy', 1.3, 1, NaN, true), -1, /strength/],
    ['naturalSpeed(null)', () => mg.naturalSpeed(null, 1, 1), -1, /style/],
    ['styleParse({})', () => mg.styleParse({}), null, /style/],
    ['urlDecode(7)', () => mg.urlDecode(7), null, /link state/],
    ['urlEncode({})', () => mg.urlEncode({}), null, /model/],
    ['urlEncode(null)', () => mg.urlEncode(null), null, /state object/],
    ['urlEncode(seed 1.5)', () => mg.urlEncode({ model: 'tiny', path, style: 'happy', speed: 1, seed: 1.5, strength: 1 }), null, /seed/],
    ['load(42)', () => mg.load(42), false, /Uint8Array/],
  ];
  for (const [name, call, want, msg] of cases) {
    let got;
    assert.doesNotThrow(() => { got = call(); }, name);
    assert.equal(got, want, name);
    assert.match(mg.lastError(), msg, name);
  }
  // The model stays usable after all of them, except the failed load.
  assert.equal(mg.load(bytes('models/tiny.safetensors')), true, mg.lastError());
  assert.ok(mg.generate(path, 'happy', 1.3, 1, 1, true) > 10, mg.lastError());
  assert.match(mg.bvh(30), /^HIERARCHY/);
});

test('the shipped models match their golden vectors in WebAssembly (Winograd layers included)', () => {
  // F16 weights against the trainer's F32 outputs: the tolerance of the
  // native shipped-model test, 1e-2 of the output range.
  for (const name of ['default', 'wide']) {
    assert.equal(mg.load(bytes(`models/${name}.safetensors`)), true, mg.lastError());
    checkGolden(`models/${name}.golden.safetensors`, 1e-2);
    // What the page's model picker shows: the name, the licence, each style's sources.
    const info = mg.modelInfo();
    assert.equal(info.name, name);
    assert.match(info.license, /non-commercial/);
    assert.equal(info.sources.length, mg.styles().length);
    assert.match(info.sources[Array.from(mg.styles()).indexOf('normal')], /bandai-namco-1 \(normal\)/);
  }
  assert.equal(mg.styles().length, 24);
});

test('a seed walks as one take: lastTake says its lean and arm swing, seed 0 the mean take', () => {
  assert.equal(mg.load(bytes('models/default.safetensors')), true, mg.lastError());
  const path = [0, 0, 6, 0];
  const take = (seed) => { assert.ok(mg.generate(path, 'old', 0, seed, 1, true) > 0, mg.lastError()); return mg.lastTake(); };
  assert.deepEqual(take(0), { lean: 0, swing: 1, held: 0, knee: 1 });
  const a = take(3), b = take(3), c = take(4);
  assert.deepEqual(a, b, 'the same seed, the same take');
  assert.ok(a.lean !== 0 && a.swing > 0.29 && a.swing < 1.51, JSON.stringify(a));
  assert.notDeepEqual(a, c);
  // The native CLI prints the same take for old, seed 3: lean +2.8 degrees, arm swing x 0.57.
  assert.ok(Math.abs(a.lean - 2.77) < 0.05 && Math.abs(a.swing - 0.574) < 0.005, JSON.stringify(a));
  assert.equal(a.held, 0, 'a narrower swing is not held');
  // A wider take whose hands were held to the fastest real take's
  // acceleration says how wide it walked; the CLI, angry seed 4 on the 12 m
  // line: arm swing x 1.28 (x 1.02 as walked).
  assert.ok(mg.generate([0, 0, 12, 0], 'angry', 0, 4, 1, true) > 0, mg.lastError());
  const h = mg.lastTake();
  assert.ok(Math.abs(h.swing - 1.28) < 0.005 && Math.abs(h.held - 1.02) < 0.01, JSON.stringify(h));
  assert.equal(h.knee, 1, 'angry at its natural speed: the network\'s knees');
  // Past the fastest it was trained at (sad: 0.90 m/s), the swinging knees
  // bend further; the CLI, sad at 1.8 m/s: x (1.8 / 0.90)^0.19 = 1.14.
  assert.ok(mg.generate([0, 0, 12, 0], 'sad', 1.8, 1, 1, true) > 0, mg.lastError());
  assert.ok(Math.abs(mg.lastTake().knee - 1.14) < 0.01, JSON.stringify(mg.lastTake()));
});
