// A static server for the built page, on 127.0.0.1 only, with the COOP/COEP
// headers that let browsers use wasm threads. Text, wasm and model files go
// gzip-compressed to browsers that accept it; every response carries an ETag,
// and a request that names the current one gets 304 without a body.
//   node web/serve.mjs [folder=build/web] [port=8080]   (port 0: any free port)
import { createServer } from 'node:http';
import { createHash } from 'node:crypto';
import { readFile, stat } from 'node:fs/promises';
import { extname, join, normalize, resolve } from 'node:path';
import { gzipSync } from 'node:zlib';

const root = resolve(process.argv[2] || 'build/web');
const port = +(process.argv[3] ?? 8080);
const types = { '.html': 'text/html; charset=utf-8', '.js': 'text/javascript', '.mjs': 'text/javascript', '.css': 'text/css',
  '.wasm': 'application/wasm', '.json': 'application/json', '.safetensors': 'application/octet-stream', '.png': 'image/png', '.svg': 'image/svg+xml' };
const compressible = new Set(['.html', '.js', '.mjs', '.css', '.wasm', '.json', '.svg', '.safetensors']);
const cache = new Map();  // file -> { mtime, body, gz, etag }

async function load(file) {
  const st = await stat(file);
  if (!st.isFile()) throw new Error('not a file');
  const hit = cache.get(file);
  if (hit && hit.mtime === st.mtimeMs) return hit;
  const body = await readFile(file);
  const entry = { mtime: st.mtimeMs, body, gz: compressible.has(extname(file)) ? gzipSync(body, { level: 9 }) : null,
    etag: '"' + createHash('sha256').update(body).digest('base64url').slice(0, 22) + '"' };
  cache.set(file, entry);
  return entry;
}

const server = createServer(async (req, res) => {
  try {
    const url = new URL(req.url, 'http://127.0.0.1');
    let rel = normalize(decodeURIComponent(url.pathname)).replace(/^([/\\])+/, '');
    if (rel === '' || rel.endsWith('/')) rel += 'index.html';
    const file = join(root, rel);
    if (!file.startsWith(root)) { res.writeHead(403).end('forbidden'); return; }
    const f = await load(file);
    const headers = { 'Content-Type': types[extname(file)] || 'application/octet-stream', 'Cross-Origin-Opener-Policy': 'same-origin',
      'Cross-Origin-Embedder-Policy': 'require-corp', 'Cache-Control': 'no-cache', ETag: f.etag, Vary: 'Accept-Encoding' };
    if (req.headers['if-none-match'] === f.etag) { res.writeHead(304, headers).end(); return; }
    const gzip = f.gz && /\bgzip\b/.test(req.headers['accept-encoding'] || '');
    if (gzip) headers['Content-Encoding'] = 'gzip';
    const body = gzip ? f.gz : f.body;
    headers['Content-Length'] = body.length;
    res.writeHead(200, headers);
    res.end(req.method === 'HEAD' ? undefined : body);
  } catch {
    res.writeHead(404, { 'Content-Type': 'text/plain' }).end('not found');
  }
});
server.listen(port, '127.0.0.1', () => {
  const { port: p } = server.address();
  console.log(`serving ${root} at http://127.0.0.1:${p}/`);
});
