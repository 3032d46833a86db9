// Shared helpers for the browser tests: serve build/web on 127.0.0.1 and
// drive Debian's Chromium through playwright-core.
import { spawn } from 'node:child_process';
import { chromium } from 'playwright-core';

export async function startServer(root, src) {
  const proc = spawn(process.execPath, [`${src}/web/serve.mjs`, root, '0'], { stdio: ['ignore', 'pipe', 'inherit'] });
  const url = await new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error('server did not start in 10 s')), 10000);
    proc.stdout.on('data', (d) => {
      const m = /http:\/\/127\.0\.0\.1:\d+\//.exec(String(d));
      if (m) { clearTimeout(timer); resolve(m[0]); }
    });
  });
  return { url, stop: () => proc.kill() };
}

export async function launch() {
  return chromium.launch({
    executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
    args: ['--headless=new', '--no-sandbox', '--enable-unsafe-swiftshader', '--use-angle=swiftshader', '--disable-gpu-sandbox',
      '--disable-background-networking', '--disable-component-update', '--disable-sync', '--no-first-run', '--disable-quic'],
  });
}

// Waits until fn(arg) is true in the page, checked every 100 ms by a timer:
// Playwright's default checks once per drawn frame, and the software-rendered
// 3-D view draws a few frames a second here, far fewer on a loaded machine
// (in CI a condition already true went unseen for 10 s).
export function until(page, fn, arg = null, timeout = 30000) {
  return page.waitForFunction(fn, arg, { timeout, polling: 100 });
}

export async function openPage(browser, url, viewport = { width: 1280, height: 860 }) {
  const page = await browser.newPage({ viewport, acceptDownloads: true });
  const errors = [];
  page.on('pageerror', (e) => errors.push(String(e)));
  await page.goto(url);
  await until(page, () => window.__mg && (window.__mg.ready || window.__mg.error), null, 30000);
  return { page, errors };
}
