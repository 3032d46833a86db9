// Browser tests of the page as a new user meets it (issue 12): layout, state,
// typed styles, keyboard, the character, serving. Each failed on the page
// before these features.
import test from 'node:test';
import assert from 'node:assert/strict';
import { mkdirSync } from 'node:fs';
import { request } from 'node:http';
import { startServer, launch, openPage, until } from './browser.mjs';

const web = process.env.MG_WEB, src = process.env.MG_SRC, art = process.env.MG_ARTIFACTS || '/tmp';
mkdirSync(art, { recursive: true });
const srv = await startServer(web, src);
const browser = await launch();
test.after(async () => { await browser.close(); srv.stop(); });

const box = (page, sel) => page.locator(sel).boundingBox();
// Page pixel of ground point [x, z] on the path canvas (+x right, +z down, 7 m to each side).
async function pathPx(page, x, z) {
  const b = await box(page, '#path');
  return [b.x + (x / 7 + 1) / 2 * b.width, b.y + (z / 7 + 1) / 2 * b.height];
}
async function openWith(path, viewport) {
  const { page, errors } = await openPage(browser, srv.url, viewport);
  const hash = await page.evaluate((p) => '#' + window.__mgCore.urlEncode({ model: 'default', path: p, style: 'normal', speed: 0, seed: 1, strength: 1 }), path);
  await page.evaluate((h) => { location.hash = h; }, hash);
  await until(page, (h) => window.__mg.generatedFor === h, hash, 10000);
  return { page, errors };
}

for (const [w, h] of [[1440, 900], [1280, 720]]) {
  test(`every control is in a ${w}x${h} window without scrolling, and the 3-D view keeps its size`, async () => {
    const { page, errors } = await openPage(browser, srv.url, { width: w, height: h });
    const [sh, ih] = await page.evaluate(() => [document.documentElement.scrollHeight, innerHeight]);
    assert.ok(sh <= ih, `the page is ${sh} px tall in a ${ih} px window`);
    for (const sel of ['#play', '#scrub', '#share', '#download', '#clear', '#undo', '#expr', '#path', '#speed', '#seed']) {
      const b = await box(page, sel);
      assert.ok(b && b.y >= 0 && b.y + b.height <= h && b.x >= 0 && b.x + b.width <= w, `${sel} at ${JSON.stringify(b)}`);
    }
    // The style panel scrolls inside itself to the map.
    const panel = await box(page, '#stylepanel');
    assert.ok(panel.y + panel.height <= h);
    assert.equal(await page.evaluate(() => getComputedStyle(document.getElementById('stylepanel')).overflowY), 'auto');
    const before = await box(page, '#scene');
    await page.setViewportSize({ width: 1200, height: h });
    await page.waitForTimeout(300);
    await page.setViewportSize({ width: w, height: h });
    await page.waitForTimeout(300);
    const after = await box(page, '#scene');
    assert.ok(Math.abs(after.height - before.height) <= 1 && Math.abs(after.width - before.width) <= 1,
      `3-D view ${before.width}x${before.height} before, ${after.width}x${after.height} after a resize and back`);
    assert.ok(before.height >= 0.6 * (h - 100), `3-D view ${before.height} px tall`);
    if (w === 1440) await page.screenshot({ path: `${art}/page_desktop_fit.png` });
    assert.deepEqual(errors, []);
    await page.close();
  });
}

test('canvases are drawn at the screen resolution (device pixel ratio 2)', async () => {
  const page = await browser.newPage({ viewport: { width: 1280, height: 800 }, deviceScaleFactor: 2 });
  await page.goto(srv.url);
  await until(page, () => window.__mg && window.__mg.ready, null, 30000);
  await page.waitForTimeout(300);
  for (const id of ['path', 'map', 'scene']) {
    const [w, cw] = await page.evaluate((i) => { const c = document.getElementById(i); return [c.width, c.clientWidth]; }, id);
    assert.ok(Math.abs(w - 2 * cw) <= 2, `#${id}: ${w} backing pixels for ${cw} CSS pixels`);
  }
  await page.close();
});

test('style map labels stay inside and do not overlap', async () => {
  const { page } = await openPage(browser, srv.url);
  const labels = await page.evaluate(() => window.__mg.mapLabels);
  const [W, H] = await page.evaluate(() => { const c = document.getElementById('map'); return [c.clientWidth, c.clientHeight]; });
  assert.equal(labels.length, 16);
  for (const a of labels) {
    assert.ok(a.x >= 0 && a.x + a.w <= W && a.y - a.h >= 0 && a.y <= H, `${a.name} at ${a.x},${a.y}`);
    for (const b of labels) {
      if (a === b) continue;
      const overlap = a.x < b.x + b.w && a.x + a.w > b.x && a.y - a.h < b.y && a.y > b.y - b.h;
      assert.ok(!overlap, `${a.name} overlaps ${b.name}`);
    }
  }
  await page.close();
});

test('a typed style expression drives the walk, the sliders and the link; a bad one says why inline', async () => {
  const { page } = await openPage(browser, srv.url);
  await page.fill('#expr', 'old - normal + proud');
  await until(page, () => window.__mg.generatedFor === location.hash && /old/.test(window.__mg.state.style), null, 10000);
  const slider = (name) => page.evaluate((n) => +document.querySelector(`#sliders input[aria-label="${n}"]`).value, name);
  assert.equal(await slider('old'), 1);
  assert.equal(await slider('normal'), -1);
  assert.equal(await slider('proud'), 1);
  const style = await page.evaluate(() => window.__mgCore.urlDecode(location.hash).style);
  assert.match(style, /old/);
  const framesBefore = await page.evaluate(() => window.__mg.frames), hashBefore = await page.evaluate(() => location.hash);
  await page.fill('#expr', 'happy +');
  await page.waitForTimeout(200);
  assert.notEqual(await page.textContent('#exprerr'), '');
  assert.equal(await page.getAttribute('#expr', 'aria-invalid'), 'true');
  assert.equal(await page.evaluate(() => location.hash), hashBefore, 'a bad expression changes nothing');
  assert.equal(await page.evaluate(() => window.__mg.frames), framesBefore);
  await page.fill('#expr', '0.5 old + 0.5 proud');
  await page.waitForTimeout(200);
  assert.equal(await page.textContent('#exprerr'), '');
  assert.equal(await slider('proud'), 0.5);
  // Slider ranges put 0 in the middle.
  const [mn, mx] = await page.evaluate(() => { const s = document.querySelector('#sliders input'); return [+s.min, +s.max]; });
  assert.equal(mn, -mx);
  await page.close();
});

test('the layer control gives the fine layers another style, keeps it in the link, and a link with a layer mix sets it back', async () => {
  const { page, errors } = await openWith([-4, 0, 4, 0]);
  assert.equal(await page.inputValue('#fine'), '');
  assert.equal(await page.isDisabled('#split'), true, 'no split without a fine style');
  const walk = () => page.evaluate(() => Array.from(window.__mgCore.positions()));
  const plain = await walk();
  await page.selectOption('#fine', 'happy:1');
  await until(page, () => window.__mg.generatedFor === location.hash && /fine=/.test(location.hash), null, 10000);
  const hash = await page.evaluate(() => location.hash);
  assert.match(hash, /s=coarse=normal:1;fine=happy:1;split=2/);
  assert.equal(await page.inputValue('#expr'), 'coarse=normal:1;fine=happy:1;split=2');
  const mixed = await walk();
  assert.equal(mixed.length, plain.length, 'the coarse style keeps its cadence and speed: the same number of frames');
  assert.ok(mixed.some((v, i) => Math.abs(v - plain[i]) > 0.01), 'the fine layers change the walk');
  await page.locator('#split').fill('1');
  await until(page, () => window.__mg.generatedFor === location.hash && /split=1/.test(location.hash), null, 10000);
  assert.equal(await page.textContent('#splitv'), '1');
  await page.locator('#stylepanel').screenshot({ path: `${art}/page_layer_mix.png` });
  // The link opens with the layer mix in the controls.
  const link = await page.evaluate(() => location.hash);
  await page.close();  // one page drawing at a time
  const { page: p2, errors: e2 } = await openPage(browser, srv.url + link);
  await until(p2, (h) => window.__mg.generatedFor === h, link, 10000);
  assert.equal(await p2.inputValue('#fine'), 'happy:1');
  assert.equal(await p2.inputValue('#split'), '1');
  assert.equal(await p2.isDisabled('#split'), false);
  // A typed layer mix with a blend on the fine side shows it in the select; back to one style for all layers.
  await p2.fill('#expr', 'coarse=old;fine=happy:0.5,sad:0.5;split=3');
  await until(p2, () => window.__mg.generatedFor === location.hash && /split=3/.test(location.hash), null, 10000);
  assert.equal(await p2.inputValue('#fine'), 'happy:0.5,sad:0.5');
  await p2.selectOption('#fine', '');
  await until(p2, () => window.__mg.generatedFor === location.hash && !/fine=/.test(location.hash), null, 10000);
  assert.equal(await p2.isDisabled('#split'), true);
  // A layer mix the model cannot read says why, inline.
  await p2.fill('#expr', 'coarse=old;fine=grumpy');
  await p2.waitForTimeout(200);
  assert.match(await p2.textContent('#exprerr'), /fine: unknown style 'grumpy'/);
  assert.deepEqual(errors, []);
  assert.deepEqual(e2, []);
  await p2.close();
});

test('clear and a single click leave no walk to play, download or share, and say so; undo and redo by keyboard', async () => {
  const { page } = await openPage(browser, srv.url);
  await page.click('#clear');
  await until(page, () => window.__mg.frames === 0, null, 5000);
  assert.equal(await page.isDisabled('#download'), true);
  assert.equal(await page.isDisabled('#share'), true);
  assert.equal(await page.isVisible('#empty'), true);
  await page.keyboard.press('Control+z');
  await until(page, () => window.__mg.frames > 30, null, 10000);
  assert.equal(await page.isDisabled('#download'), false);
  assert.equal(await page.isVisible('#empty'), false);
  await page.keyboard.press('Control+Shift+z');
  await until(page, () => window.__mg.frames === 0, null, 10000);
  await page.keyboard.press('Control+z');
  await until(page, () => window.__mg.frames > 30, null, 10000);
  // A single click is one point: no path.
  await page.mouse.click(...(await pathPx(page, 4, 4)));
  await until(page, () => window.__mg.frames === 0, null, 5000);
  assert.equal(await page.isVisible('#empty'), true);
  await page.close();
});

test('dragging moves the nearest point, not the first one within reach', async () => {
  const { page } = await openWith([0, 0, 0.25, 0, 3, 0]);
  const from = await pathPx(page, 0.22, 0), to = await pathPx(page, 0.22, 2);
  await page.mouse.move(...from); await page.mouse.down(); await page.mouse.move(...to, { steps: 4 }); await page.mouse.up();
  await page.waitForTimeout(300);
  const p = await page.evaluate(() => window.__mg.state.path);
  assert.deepEqual([p[0], p[1]], [0, 0], `the first point moved: ${p}`);
  assert.ok(Math.abs(p[3] - 2) < 0.1, `the second point is at z ${p[3]}`);
  await page.close();
});

test('the path can be edited from the keyboard', async () => {
  const { page } = await openPage(browser, srv.url);
  await page.click('#clear');
  await page.focus('#path');
  for (let i = 0; i < 3; i++) await page.keyboard.press('Enter');
  await page.keyboard.press('ArrowDown');
  await until(page, () => window.__mg.frames > 10, null, 10000);
  const p = await page.evaluate(() => window.__mg.state.path);
  assert.equal(p.length, 8);
  assert.ok(Math.abs(p[7] - 0.5) < 1e-6, `last point ${p.slice(6)}`);
  await page.focus('#map');
  await page.keyboard.press('ArrowRight');
  await page.keyboard.press('Enter');
  await until(page, () => !/^normal$/.test(window.__mg.state.style), null, 5000);
  await page.close();
});

test('"link copied" shows next to the button', async () => {
  const ctx = await browser.newContext({ viewport: { width: 1280, height: 800 }, permissions: ['clipboard-read', 'clipboard-write'] });
  const page = await ctx.newPage();
  await page.goto(srv.url);
  await until(page, () => window.__mg && window.__mg.ready, null, 30000);
  await page.click('#share');
  await until(page, () => document.getElementById('copied').textContent !== '', null, 5000);
  const b = await box(page, '#share'), c = await box(page, '#copied');
  assert.ok(Math.abs(c.y - b.y) < 20 && c.x - (b.x + b.width) < 40, `notice at ${JSON.stringify(c)}, button at ${JSON.stringify(b)}`);
  await ctx.close();
});

test('the character is drawn, on screen at the start, middle and end of a walk, with footprints', async () => {
  const { page } = await openWith([-4, 0, 4, 0, 4, 4]);
  await page.click('#play');  // pause
  const n = await page.evaluate(() => window.__mg.frames);
  for (const f of [0, n - 1, Math.floor(n / 2)]) {  // the middle last: the screenshot below is mid-walk
    await page.evaluate((k) => { const s = document.getElementById('scrub'); s.value = k; s.dispatchEvent(new Event('input')); }, f);
    await page.waitForTimeout(700);  // the camera follows with a lag of about 0.3 s
    for (const j of [0, 4, 16, 20]) {  // hips, head, toes
      const s = await page.evaluate((i) => window.__mg.screenOf(i), j);
      assert.ok(s && Math.abs(s[0]) < 0.95 && Math.abs(s[1]) < 0.95 && s[2] < 1, `frame ${f}, joint ${j} at ${s}`);
    }
  }
  // Framed at a useful size: head to toes covers a quarter of the view's height or more.
  const head = await page.evaluate(() => window.__mg.screenOf(4)), toe = await page.evaluate(() => window.__mg.screenOf(16));
  assert.ok((head[1] - toe[1]) / 2 >= 0.25, `the character spans ${((head[1] - toe[1]) / 2 * 100).toFixed(0)} % of the view's height`);
  assert.ok(await page.evaluate(() => window.__mg.footprints) >= 6);
  await page.screenshot({ path: `${art}/page_character_page.png` });
  await page.locator('#scene').screenshot({ path: `${art}/page_character.png` });  // the 3-D view alone
  await page.close();
});

test('text on the page and the map caption have a contrast of at least 4.5:1', async () => {
  const { page } = await openPage(browser, srv.url);
  const lum = (rgb) => { const c = rgb.map((v) => { v /= 255; return v <= 0.03928 ? v / 12.92 : ((v + 0.055) / 1.055) ** 2.4; }); return 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]; };
  const ratio = (a, b) => { const [x, y] = [lum(a), lum(b)].sort((p, q) => q - p); return (x + 0.05) / (y + 0.05); };
  const rgb = (css) => css.match(/\d+(\.\d+)?/g).slice(0, 3).map(Number);
  for (const [sel, bgSel] of [['.hint', '#pathpanel'], ['.licence', 'body'], ['#help', '#stylepanel'], ['#sliders label', '#stylepanel']]) {
    const [fg, bg] = await page.evaluate(([a, b]) => [getComputedStyle(document.querySelector(a)).color, getComputedStyle(document.querySelector(b)).backgroundColor], [sel, bgSel]);
    assert.ok(ratio(rgb(fg), rgb(bg)) >= 4.5, `${sel}: ${fg} on ${bg} is ${ratio(rgb(fg), rgb(bg)).toFixed(2)}:1`);
  }
  const cap = await page.evaluate(() => window.__mg.mapCaptionColor);
  assert.ok(cap, 'the map says its caption colour');
  const hex = (h) => [1, 3, 5].map((i) => parseInt(h.slice(i, i + 2), 16));
  assert.ok(ratio(hex(cap), hex('#fbfcfd')) >= 4.5, `map caption ${cap}: ${ratio(hex(cap), hex('#fbfcfd')).toFixed(2)}:1`);
  await page.close();
});

test('the server sends gzip and ETags, and a repeat request gets 304', async () => {
  const get = (path, headers) => new Promise((resolve, reject) => {
    const u = new URL(path, srv.url);
    request({ hostname: '127.0.0.1', port: u.port, path: u.pathname, headers }, (res) => {
      let n = 0;
      res.on('data', (d) => { n += d.length; });
      res.on('end', () => resolve({ status: res.statusCode, headers: res.headers, bytes: n }));
    }).on('error', reject).end();
  });
  const plain = await get('vendor/three.core.js', {}), gz = await get('vendor/three.core.js', { 'accept-encoding': 'gzip, br' });
  assert.equal(gz.headers['content-encoding'], 'gzip');
  assert.ok(gz.bytes < plain.bytes / 3, `${gz.bytes} gzip bytes of ${plain.bytes}`);
  assert.ok(gz.headers.etag);
  const again = await get('vendor/three.core.js', { 'accept-encoding': 'gzip', 'if-none-match': gz.headers.etag });
  assert.equal(again.status, 304);
  assert.equal(again.bytes, 0);
});

test('a right turn drawn is a right turn in the world and in the downloaded BVH', async () => {
  // Up the canvas (-z), then right (+x): seen from above (y up, right-handed), a clockwise turn.
  const { page } = await openWith([0, 3, 0, -1, 4, -1]);
  await page.click('#download');
  const bvh = await page.evaluate(() => window.__mg.lastBvh);
  const lines = bvh.split('\n'), at = lines.findIndex((l) => l.startsWith('Frame Time'));
  const roots = lines.slice(at + 1).filter((l) => l.trim()).map((l) => l.trim().split(/\s+/).slice(0, 3).map(Number));
  const first = roots[0], mid = roots[Math.floor(roots.length * 0.35)], last = roots[roots.length - 1];
  const d1 = [mid[0] - first[0], mid[2] - first[2]], d2 = [last[0] - mid[0], last[2] - mid[2]];
  assert.ok(d1[1] < -100 && Math.abs(d1[0]) < 60, `first leg ${d1} cm: along -z`);
  assert.ok(d2[0] > 100, `second leg ${d2} cm: along +x`);
  const turn = d1[0] * d2[1] - d1[1] * d2[0];  // (d1 x d2) . -y: positive for a clockwise turn seen from above
  assert.ok(turn > 0, 'clockwise seen from above (a right turn)');
  await page.close();
});

test('the page loads one minified script bundle, not three.js whole', async (t) => {
  const { readFileSync } = await import('node:fs');
  if (/from\s*['"]three['"]/.test(readFileSync(`${web}/app.js`, 'utf8'))) {
    t.skip('app.js is not bundled here (rollup and terser missing: scripts/deps.sh installs them)');
    return;
  }
  const page = await browser.newPage();
  const urls = [];
  page.on('request', (r) => urls.push(new URL(r.url()).pathname));
  await page.goto(srv.url);
  await until(page, () => window.__mg && window.__mg.ready, null, 30000);
  assert.ok(!urls.some((u) => u.includes('/vendor/')), `requested ${urls.join(', ')}`);
  const js = urls.filter((u) => /\.m?js$/.test(u));
  assert.deepEqual(js.sort(), ['/app.js', '/mg_wasm.mjs']);
  await page.close();
});
