// Serves the built site (dist/) on http://localhost:PORT (default 8080). A few lines of node:http
// rather than a server dependency: static files only, correct MIME types (application/wasm for
// streaming compilation), no path may leave dist/.
import { createServer } from 'node:http';
import { readFile, stat } from 'node:fs/promises';
import { extname, join, normalize, resolve, sep } from 'node:path';
import { fileURLToPath } from 'node:url';

const root = resolve(fileURLToPath(new URL('../dist', import.meta.url)));
const port = Number(process.env.PORT ?? 8080);
const types = {
  '.html': 'text/html; charset=utf-8',
  '.js': 'text/javascript; charset=utf-8',
  '.css': 'text/css; charset=utf-8',
  '.wasm': 'application/wasm',
  '.json': 'application/json',
  '.png': 'image/png',
  '.svg': 'image/svg+xml',
  '.trc': 'text/plain; charset=utf-8',
  '.txt': 'text/plain; charset=utf-8',
  '.ico': 'image/x-icon',
};

export function startServer(p = port, quiet = false) {
  const server = createServer(async (req, res) => {
    try {
      const url = new URL(req.url ?? '/', 'http://localhost');
      let path = normalize(join(root, decodeURIComponent(url.pathname)));
      if (path !== root && !path.startsWith(root + sep)) {
        res.writeHead(403).end('forbidden');
        return;
      }
      if ((await stat(path).catch(() => null))?.isDirectory()) path = join(path, 'index.html');
      const body = await readFile(path);
      const headers = {
        'content-type': types[extname(path)] ?? 'application/octet-stream',
        'cache-control': 'no-cache',
      };
      // pages may not be framed by other sites, except the embeddable player (frame-ancestors cannot be
      // set by a <meta> CSP: it is a header)
      if (extname(path) === '.html')
        headers['content-security-policy'] = path.endsWith(`${sep}embed.html`)
          ? 'frame-ancestors *'
          : "frame-ancestors 'self'";
      res.writeHead(200, headers);
      res.end(body);
    } catch {
      res.writeHead(404, { 'content-type': 'text/plain' }).end('not found');
    }
  });
  return new Promise((ok, fail) => {
    server.once('error', fail);
    server.listen(p, '127.0.0.1', () => {
      if (!quiet) console.log(`facedyn is served at http://localhost:${server.address().port}/  (Ctrl+C to stop)`);
      ok(server);
    });
  });
}

if (process.argv[1] && resolve(process.argv[1]) === fileURLToPath(import.meta.url)) {
  await stat(join(root, 'index.html')).catch(() => {
    console.error('dist/index.html is missing: run `npm run build` (or `npm start`) first');
    process.exit(1);
  });
  await startServer().catch((e) => {
    console.error(`could not listen on port ${port}: ${e.message} (set PORT=... to use another)`);
    process.exit(1);
  });
}
