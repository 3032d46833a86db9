// Browser tests of the page in Debian's Chromium (headless, SwiftShader WebGL).
// Env: MG_WEB (built page folder), MG_SRC (source dir), MG_ARTIFACTS (screenshots).
import test from 'node:test';
import assert from 'node:assert/strict';
import { mkdirSync, writeFileSync, readFileSync } from 'node:fs';
import { startServer, launch, openPage, until } from './browser.mjs';

const web = process.env.MG_WEB, src = process.env.MG_SRC, art = process.env.MG_ARTIFACTS || '/tmp';
mkdirSync(art, { recursive: true });
const srv = await startServer(web, src);
const browser = await launch();
test.after(async () => { await browser.close(); srv.stop(); });

// Mean distance (m) of the walk's root track to a polyline of [x, z] points.
function meanDistance(positions, frames, joints, poly) {
  let sum = 0;
  for (let f = 0; f < frames; f++) {
    const x = positions[f * joints * 3], z = positions[f * joints * 3 + 2];
    let best = Infinity;
    for (let i = 0; i + 1 < poly.length; i++) {
      const [ax, az] = poly[i], [bx, bz] = poly[i + 1];
      const dx = bx - ax, dz = bz - az, l2 = dx * dx + dz * dz || 1e-12;
      const t = Math.max(0, Math.min(1, ((x - ax) * dx + (z - az) * dz) / l2));
      best = Math.min(best, Math.hypot(x - ax - t * dx, z - az - t * dz));
    }
    sum += best;
  }
  return sum / frames;
}

test('the page starts with a walking default and no errors', async () => {
  const { page, errors } = await openPage(browser, srv.url);
  assert.equal(await page.evaluate(() => window.__mg.error), null);
  assert.ok(await page.evaluate(() => window.__mg.frames) > 30);
  assert.match(page.url(), /#v=1&/);
  await page.waitForTimeout(500);
  await page.screenshot({ path: `${art}/page_desktop.png` });
  assert.deepEqual(errors, []);
  await page.close();
});

test('a path drawn with the mouse is followed by the skeleton', async () => {
  const { page } = await openPage(browser, srv.url);
  await page.click('#clear');
  const box = await page.locator('#path').boundingBox();
  // +x right, +z down: the ground as a top view of the 3-D scene shows it.
  const VIEW = 7, toPx = (x, z) => [box.x + (x / VIEW + 1) / 2 * box.width, box.y + (z / VIEW + 1) / 2 * box.height];
  const poly = [];
  for (let i = 0; i <= 40; i++) { const t = i / 40; poly.push([-4 + 8 * t, 2.5 * Math.sin(t * Math.PI)]); }
  await page.mouse.move(...toPx(...poly[0]));
  await page.mouse.down();
  for (const p of poly.slice(1)) await page.mouse.move(...toPx(...p), { steps: 2 });
  await page.mouse.up();
  const upAt = await page.evaluate(() => performance.now());
  await until(page, () => window.__mg.frames > 40 && !window.__mg.error, null, 10000);
  const { positions, frames, joints } = await page.evaluate(() => ({ positions: Array.from(window.__mg.positions), frames: window.__mg.frames, joints: 21 }));
  const d = meanDistance(positions, frames, joints, poly);
  assert.ok(d < 0.25, `mean root distance to the drawn path ${d.toFixed(3)} m`);
  // Issue 12: a new stroke's walk starts at its beginning, not at the old frame.
  // (The frame of a render after the mouse went up: the one before it may still show the old frame.)
  // The frame is read in the same check that sees the render (a later read
  // would see the walk played on).
  const seen = await until(page, (t) => window.__mg.frameClock > t && { frame: window.__mg.frame }, upAt, 5000);
  const fr = (await seen.jsonValue()).frame;
  assert.ok(fr < 20, `the walk restarts at the new stroke (frame ${fr.toFixed(1)} after it)`);
  await page.close();
});

// Issue 12: the path canvas was the mirror image of the 3-D world (+z up on
// the canvas, down in a top view of three.js's right-handed y-up scene), so
// a right turn drawn became a left turn.
test('the path canvas shows the ground as the 3-D view does: a stroke to the upper right is +x, -z', async () => {
  const { page } = await openPage(browser, srv.url);
  await page.click('#clear');
  const box = await page.locator('#path').boundingBox();
  const at = (fx, fy) => [box.x + fx * box.width, box.y + fy * box.height];
  await page.mouse.move(...at(0.5, 0.5));
  await page.mouse.down();
  for (let i = 1; i <= 10; i++) await page.mouse.move(...at(0.5 + 0.03 * i, 0.5 - 0.03 * i), { steps: 2 });
  await page.mouse.up();
  await until(page, () => window.__mg.frames > 5 && !window.__mg.error, null, 10000);
  const p = await page.evaluate(() => { const pos = window.__mg.positions, J = 21, f = window.__mg.frames - 1; return [pos[f * J * 3], pos[f * J * 3 + 2]]; });
  assert.ok(p[0] > 1 && p[1] < -1, `the walk ends at x ${p[0].toFixed(2)}, z ${p[1].toFixed(2)}; wanted x > 1, z < -1`);
  // Seen from above in three.js (camera over the origin, screen-up = -z), that point is up and to the right.
  const s = await page.evaluate(async ([x, z]) => {
    const THREE = await import('./vendor/three.module.js');
    const cam = new THREE.PerspectiveCamera(45, 1, 0.1, 100);
    cam.position.set(0, 20, 0); cam.up.set(0, 0, -1); cam.lookAt(0, 0, 0); cam.updateMatrixWorld();
    const v = new THREE.Vector3(x, 0, z).project(cam);
    return [v.x, v.y];
  }, p);
  assert.ok(s[0] > 0 && s[1] > 0, `top-view screen position ${s}`);
  await page.close();
});

// Issue 12: playback advanced one model frame per rendered frame once 1/fps
// had passed (0.56-0.76x real time) and stepped at 15 fps.
test('playback runs in real time', async (t) => {
  const { page } = await openPage(browser, srv.url);
  const r = await page.evaluate(async () => {
    // The frame against the clock of the rendered frame that showed it
    // (headless rendering is slow: sampling performance.now() would add a
    // render interval of error at each end).
    const h = window.__mg, a = [h.frameClock, h.frame];
    await new Promise((res) => setTimeout(res, 5000));
    const b = [h.frameClock, h.frame];
    let df = b[1] - a[1];
    if (df < 0) df += h.frames - 1;  // looped
    return { rate: df / ((b[0] - a[0]) / 1000), fps: h.fps };
  });
  t.diagnostic(`playback over 5 s of wall time: ${(r.rate / r.fps).toFixed(3)}x real time`);
  assert.ok(Math.abs(r.rate / r.fps - 1) < 0.10, `playback at ${(r.rate / r.fps).toFixed(2)}x real time`);
  await page.close();
});

test('the mix lives in the URL and a new page restores the same motion', async () => {
  const { page } = await openPage(browser, srv.url);
  const before = page.url();
  await page.selectOption('#preset', 'zigzag');
  await page.locator('#sliders input').nth(2).fill('0.8');
  await page.locator('#sliders input').nth(2).dispatchEvent('input');
  await page.fill('#seed', '42');
  await page.locator('#seed').dispatchEvent('change');
  await until(page, (b) => location.href !== b && window.__mg.frames > 0, before);
  await until(page, () => window.__mg.generatedFor === location.hash, null, 30000);  // the last change has run
  const url = page.url();
  assert.notEqual(url, before);
  assert.match(url, /seed=42/);
  // The seed's take is shown beside it, as the core drew it.
  const take = await page.evaluate(() => ({ text: document.getElementById('take').textContent, take: window.__mg.take }));
  assert.match(take.text, /leans [+-]\d+\.\d°, arm swing ×\d\.\d\d/);
  assert.ok(take.text.includes(take.take.swing.toFixed(2)), JSON.stringify(take));
  const a = await page.evaluate(() => ({ hash: location.hash, pos: Array.from(window.__mg.positions) }));
  const { page: p2, errors } = await openPage(browser, url);
  await until(p2, () => window.__mg.generatedFor === location.hash, null, 30000);
  const b = await p2.evaluate(() => ({ hash: location.hash, pos: Array.from(window.__mg.positions) }));
  assert.equal(b.hash, a.hash);
  assert.equal(b.pos.length, a.pos.length);
  assert.deepEqual(b.pos, a.pos);
  assert.deepEqual(errors, []);
  await page.close(); await p2.close();
});

test('the default page (a preset path off the 1 cm grid) and its link give the same motion', async () => {
  const { page } = await openPage(browser, srv.url);
  const a = await page.evaluate(() => ({ hash: location.hash, pos: Array.from(window.__mg.positions) }));
  const { page: p2, errors } = await openPage(browser, page.url());
  const b = await p2.evaluate(() => ({ hash: location.hash, pos: Array.from(window.__mg.positions) }));
  assert.equal(b.hash, a.hash);
  assert.deepEqual(b.pos, a.pos);
  assert.deepEqual(errors, []);
  await page.close(); await p2.close();
});

test('hostile URLs show a message and a working default page', async () => {
  const bad = ['#v=9&p=AA', '#v=1&p=%%%', '#<script>alert(1)</script>', '#v=1&s=nonsense&p=AACIAagB', `#v=1&p=${'_'.repeat(70000)}`,
    '#v=1&sp=NaN&p=AACIAagB', '#v=1&seed=-5'];
  for (const h of bad) {
    const { page, errors } = await openPage(browser, srv.url + h);
    const msg = await page.locator('#message').textContent();
    assert.ok(await page.locator('#message').isVisible(), `no message for ${h.slice(0, 40)}`);
    assert.match(msg, /could not|no path|link/i);
    // An unreadable link says why (the decoder's reason, not an empty or stale one).
    if (/could not be read/.test(msg)) assert.match(msg, /could not be read \([^)\s][^)]*\)/);
    assert.equal(await page.evaluate(() => window.__mg.ready), true);
    assert.ok(await page.evaluate(() => window.__mg.frames) > 30, 'the default walk is shown');
    assert.deepEqual(errors, []);
    await page.close();
  }
});

// A shared style mix without a path walked the default style (normal,
// seed 1): the link's style and seed were dropped.
test('a link with a style and no path walks that style on the default path', async () => {
  const { page: ref } = await openPage(browser, srv.url);
  const def = await ref.evaluate(() => ({ path: window.__mg.state.path.slice(), pos: Array.from(window.__mg.positions) }));
  await ref.close();
  const { page, errors } = await openPage(browser, srv.url + '#v=1&s=sad&seed=3');
  assert.match(await page.locator('#message').textContent(), /no path; walking its style/);
  const got = await page.evaluate(() => ({ style: window.__mg.state.style, seed: window.__mg.state.seed, path: window.__mg.state.path.slice(),
    pos: Array.from(window.__mg.positions), hash: location.hash }));
  assert.equal(got.style, 'sad');
  assert.equal(got.seed, 3);
  assert.deepEqual(got.path, def.path);
  assert.notDeepEqual(got.pos, def.pos);
  assert.match(got.hash, /s=sad/);
  assert.match(got.hash, /&p=/);
  assert.deepEqual(errors, []);
  await page.close();
});

// Issue 14 (13): a readable link whose walk cannot be made (3 km at 5 m/s,
// past the frame limit) showed the error and no skeleton; a bad link opened
// by hashchange said "showing the default walk instead" while the previous
// walk played on.
test('a link whose walk cannot be made, and a bad link by hashchange, show the default walk as they say', async () => {
  const { page: ref } = await openPage(browser, srv.url);
  const def = await ref.evaluate(() => ({ hash: location.hash, pos: Array.from(window.__mg.positions) }));
  await ref.close();
  const { page, errors } = await openPage(browser, srv.url + '#v=1&sp=5&p=AADAzyQA');
  assert.match(await page.locator('#message').textContent(), /could not be made.*default walk instead/);
  assert.deepEqual(await page.evaluate(() => Array.from(window.__mg.positions)), def.pos);
  assert.equal(await page.evaluate(() => location.hash), def.hash);
  // Now a good, different walk, then a bad link by hashchange.
  await page.selectOption('#preset', 'zigzag');
  await until(page, () => window.__mg.generatedFor === location.hash, null, 30000);
  assert.notDeepEqual(await page.evaluate(() => Array.from(window.__mg.positions)), def.pos);
  for (const bad of ['#v=9&p=AA', '#v=1&sp=5&p=AADAzyQA']) {
    await page.evaluate((h) => { location.hash = h; }, bad);
    await until(page, (d) => window.__mg.generatedFor === d, def.hash, 30000);
    assert.match(await page.locator('#message').textContent(), /default walk instead/);
    assert.deepEqual(await page.evaluate(() => Array.from(window.__mg.positions)), def.pos, `after ${bad} the default walk plays`);
    await page.selectOption('#preset', 'zigzag');  // a change by the user clears the note
    await until(page, () => window.__mg.generatedFor === location.hash, null, 30000);
    assert.equal(await page.locator('#message').isVisible(), false);
  }
  assert.deepEqual(errors, []);
  await page.close();
});

test('the downloaded BVH parses with three.js BVHLoader', async () => {
  const { page } = await openPage(browser, srv.url);
  const [dl] = await Promise.all([page.waitForEvent('download'), page.click('#download')]);
  const file = `${art}/download.bvh`;
  await dl.saveAs(file);
  const text = readFileSync(file, 'utf8');
  const { BVHLoader } = await import(`${src}/node_modules/three/examples/jsm/loaders/BVHLoader.js`);
  const result = new BVHLoader().parse(text);
  assert.equal(result.skeleton.bones.filter((b) => !b.name.startsWith('ENDSITE')).length, 21);
  assert.ok(result.clip.duration > 1, `clip duration ${result.clip.duration}`);
  await page.close();
});

test('phone-sized layout and in-page benchmark', async () => {
  const { page, errors } = await openPage(browser, srv.url, { width: 390, height: 844 });
  await page.waitForTimeout(500);
  await page.screenshot({ path: `${art}/page_phone.png`, fullPage: true });
  const overflow = await page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
  assert.ok(overflow <= 2, `horizontal overflow ${overflow}px`);
  const ms = await page.evaluate(() => window.__mg.bench(10));
  const b = await page.evaluate(() => window.__mg.benchBackends(10));
  const report = `ms per 10 s walk in Chromium (generate with solve + cleanup, median of 10): ${ms.toFixed(2)}\n` +
    `network pass, portable SIMD128: ${b.portable.ms.toFixed(2)} ms, ${b.portable.gflops.toFixed(1)} GFLOP/s\n` +
    `network pass, Eigen baseline:   ${b.eigen.ms.toFixed(2)} ms, ${b.eigen.gflops.toFixed(1)} GFLOP/s\n` +
    `portable / Eigen speed-up: ${b.speedup.toFixed(2)}x (network pass of ${b.frames} frames, interleaved)\n` +
    b.gemm.map((g) => `GEMM alone ${g.M}x${g.N}x${g.K}: portable ${g.portable.toFixed(1)} GFLOP/s, Eigen ${g.eigen.toFixed(1)} GFLOP/s, ${g.speedup.toFixed(2)}x\n`).join('');
  writeFileSync(`${art}/bench.txt`, report);
  console.log(report.replace(/^/gm, '# '));
  assert.ok(ms > 0 && b.portable.ms > 0 && b.eigen.ms > 0);
  assert.deepEqual(errors, []);
  await page.close();
});

// Issue 13 (3): the model picker. The page offers every shipped model, the
// link keeps the choice (m=), a link names a model the page has not: said,
// and the walk made with the default.
test('the model picker switches models, the link keeps it, an unknown model falls back', async () => {
  const { page, errors } = await openPage(browser, srv.url);
  const ids = await page.evaluate(() => Array.from(document.querySelectorAll('#model option'), (o) => o.value));
  assert.deepEqual(ids, ['default', 'wide'], 'the page offers both shipped models');
  const before = await page.evaluate(() => document.querySelectorAll('#sliders input').length);
  await page.evaluate(() => { location.hash = window.__mgCore.urlEncode({ model: 'default', path: [0, 0, 6, 0], style: 'happy', speed: 0, seed: 1, strength: 1 }); });
  await until(page, () => window.__mg.generatedFor && window.__mg.generatedFor.includes('s=happy'), null, 10000);
  await page.selectOption('#model', 'wide');
  await until(page, () => window.__mg.model === 'wide' && /m=wide/.test(location.hash) && window.__mg.generatedFor === location.hash, null, 20000);
  const after = await page.evaluate(() => ({
    sliders: document.querySelectorAll('#sliders input').length, style: window.__mg.state.style, status: document.getElementById('status').textContent,
    licence: document.getElementById('licence').textContent, title: document.querySelector('#sliders label').title,
  }));
  assert.equal(before, 16);
  assert.equal(after.sliders, 24, 'the wide model has 24 styles');
  assert.equal(after.style, 'happy', 'a style both models have stays');
  assert.match(after.status, /model wide: 24 styles/);
  assert.match(after.licence, /non-commercial/);
  assert.match(after.title, /bandai-namco-(1|2) \(/, 'a slider names where its style comes from');
  assert.ok(await page.evaluate(() => window.__mg.frames) > 30);
  await page.waitForTimeout(300);
  await page.screenshot({ path: `${art}/page_model_picker.png` });
  // A wide-only style, then the link in a fresh page opens the wide model with it.
  await page.fill('#expr', 'catwalk');
  await until(page, () => /s=catwalk/.test(location.hash) && window.__mg.generatedFor === location.hash, null, 10000);
  const link = await page.evaluate(() => location.href);
  const fresh = await openPage(browser, link);
  await until(fresh.page, () => window.__mg.model === 'wide' && window.__mg.generatedFor === location.hash, null, 20000);
  assert.equal(await fresh.page.evaluate(() => window.__mg.state.style), 'catwalk');
  assert.equal(await fresh.page.evaluate(() => document.getElementById('model').value), 'wide');
  // Back to the default: catwalk is not one of its styles, so it says so and walks normal.
  await fresh.page.selectOption('#model', 'default');
  await until(fresh.page, () => window.__mg.model === 'default' && window.__mg.generatedFor === location.hash, null, 20000);
  assert.equal(await fresh.page.evaluate(() => window.__mg.state.style), 'normal');
  assert.match(await fresh.page.locator('#message').textContent(), /'catwalk' is not a style of model 'default'/);
  await fresh.page.close();
  // A link naming a model this page does not have.
  const bad = link.replace('m=wide', 'm=huge');
  const other = await openPage(browser, srv.url);
  await other.page.evaluate((h) => { location.href = h; }, bad);
  await until(other.page, () => /this page does not have/.test(document.getElementById('message').textContent), null, 20000);
  const msg = await other.page.locator('#message').textContent();
  assert.match(msg, /model 'huge', which this page does not have \(it has default, wide\); using 'default'/);
  assert.equal(await other.page.evaluate(() => window.__mg.model), 'default');
  assert.match(await other.page.evaluate(() => location.hash), /m=default/);
  assert.deepEqual(other.errors, []);
  await other.page.close();
  // A key the page does not read (a typo for 'sp'): named, and the rest of the link used.
  const typo = await openPage(browser, srv.url);
  await typo.page.evaluate((h) => { location.href = h; }, link.replace(/&sp=[^&]*/, '') + '&speed=1.8');
  await until(typo.page, () => /not known to this page/.test(document.getElementById('message').textContent), null, 20000);
  assert.match(await typo.page.locator('#message').textContent(), /This link's 'speed' is not known to this page and ignored \(it reads v, m, p, s, sp, seed, k\)/);
  assert.equal(await typo.page.evaluate(() => window.__mg.model), 'wide');
  assert.deepEqual(typo.errors, []);
  await typo.page.close();
  // A slow style walked fast says its swinging knees bend further than the
  // network's (wide sad at 1.8 m/s: x (1.8 / 0.90)^0.31 = 1.24).
  const fast = await openPage(browser, srv.url);
  await fast.page.evaluate(() => { location.href = '#v=1&m=wide&s=sad&sp=1.8'; });
  await until(fast.page, () => /knees bent/.test(document.getElementById('ms').textContent), null, 30000);
  assert.match(await fast.page.locator('#ms').textContent(), /swinging knees bent ×1\.2[34], faster than the style was trained up to/);
  assert.deepEqual(fast.errors, []);
  await fast.page.close();
  assert.deepEqual(errors, []);
  assert.deepEqual(fresh.errors, []);
  await page.close();
});
