// What the browser tests and the benchmark share: a real covplan-server started on free loopback
// ports with its own data directory, Debian's chromium driven headless by playwright-core, and a
// session's event stream read from Node (to check what the page shows against the frames).
//
//   const server = await startServer({dataDir});  const browser = await launchBrowser();
//   const frames = watchFrames(server.url, sessionId);  ...  frames.close();  await server.stop();

import {spawn} from 'node:child_process';
import {mkdtempSync, rmSync} from 'node:fs';
import {tmpdir} from 'node:os';
import path from 'node:path';
import {fileURLToPath} from 'node:url';
import {chromium} from 'playwright-core';

export const kRepo = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '../..');
export const kServerPath = process.env.COVPLAN_SERVER || path.join(kRepo, 'build/server/covplan-server');
export const kChromium = process.env.COVPLAN_CHROMIUM || '/usr/bin/chromium';

export function tempDir(prefix) {
  const dir = mkdtempSync(path.join(tmpdir(), prefix));
  return {dir, remove: () => rmSync(dir, {recursive: true, force: true})};
}

// Starts covplan-server; resolves once it prints that it is ready. httpPort 0: a free port.
export function startServer({dataDir, httpPort = 0, args = []}) {
  return new Promise((resolve, reject) => {
    const proc = spawn(kServerPath, ['--host', '127.0.0.1', '--grpc-port', '0', '--http-port', String(httpPort),
                                     '--data-dir', dataDir, '--log-level', 'warn', ...args],
                       {stdio: ['ignore', 'pipe', 'pipe']});
    let out = '';
    const timer = setTimeout(() => { proc.kill('SIGKILL'); reject(new Error(`covplan-server did not start:\n${out}`)); }, 60000);
    const onData = (d) => {
      out += d;
      // "ready" (not "listening"): the example region is loaded and the stored sessions resumed.
      const m = out.match(/covplan-server ready: .*REST on http:\/\/127\.0\.0\.1:(\d+)/);
      if (m) {
        clearTimeout(timer);
        proc.stdout.off('data', onData);
        const port = Number(m[1]);
        resolve({
          proc, port, url: `http://127.0.0.1:${port}`,
          // SIGTERM drains; resolves with the exit code.
          stop: (signal = 'SIGTERM') => new Promise((done) => {
            if (proc.exitCode !== null) return done(proc.exitCode);
            proc.once('exit', (code) => done(code));
            proc.kill(signal);
          }),
        });
      }
    };
    proc.stdout.on('data', onData);
    proc.stderr.on('data', (d) => { out += d; });
    proc.once('exit', (code) => { clearTimeout(timer); reject(new Error(`covplan-server exited ${code}:\n${out}`)); });
  });
}

export async function launchBrowser() {
  // The flags keep chromium off the network it would otherwise try (this machine has none).
  return chromium.launch({
    executablePath: kChromium, headless: true,
    args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking',
           '--disable-component-update', '--disable-sync', '--disable-default-apps', '--mute-audio'],
  });
}

// A page that records every console error and uncaught exception in `errors`.
export async function openPage(browser, viewport = {width: 1500, height: 1000}) {
  const context = await browser.newContext({viewport});
  const page = await context.newPage();
  const errors = [];
  page.on('console', (m) => { if (m.type() === 'error') errors.push(`console: ${m.text()}`); });
  page.on('pageerror', (e) => errors.push(`page: ${e.message}`));
  return {page, errors, context};
}

// A test's directory, a server on its store (args from argsFor(dir), which may write files there)
// and a page in a fresh browser; tearDown undoes it.
export async function setUp(prefix, argsFor = () => []) {
  const data = tempDir(prefix);
  const server = await startServer({dataDir: storeDir(data), args: argsFor(data.dir)});
  const browser = await launchBrowser();
  const {page, errors} = await openPage(browser);
  return {data, server, browser, page, errors};
}
export function storeDir(data) { return path.join(data.dir, 'store'); }
export async function tearDown({data, server, browser}) {
  if (browser) await browser.close();
  if (server) await server.stop();
  if (data) data.remove();
}

export async function api(url, method, p, body) {
  const res = await fetch(url + p, {method, headers: body ? {'Content-Type': 'application/json'} : {},
                                    body: body === undefined ? undefined : typeof body === 'string' ? body : JSON.stringify(body)});
  const json = await res.json();
  if (!res.ok) throw new Error(`${method} ${p}: ${res.status} ${JSON.stringify(json)}`);
  return json;
}

// The session's frames as Node receives them from the same API: frames.byTick.get(tick).
export function watchFrames(url, sessionId) {
  const byTick = new Map();
  const controller = new AbortController();
  const state = {byTick, last: null, count: 0, close: () => controller.abort()};
  (async () => {
    try {
      const res = await fetch(`${url}/v1/sessions/${sessionId}/events`, {signal: controller.signal});
      const decoder = new TextDecoder();
      let buffer = '';
      for await (const chunk of res.body) {
        buffer += decoder.decode(chunk, {stream: true});
        let cut;
        while ((cut = buffer.indexOf('\n\n')) >= 0) {
          const block = buffer.slice(0, cut);
          buffer = buffer.slice(cut + 2);
          const data = block.split('\n').filter((l) => l.startsWith('data: ')).map((l) => l.slice(6)).join('\n');
          if (!block.includes('event: frame') || !data) continue;
          const f = JSON.parse(data);
          byTick.set(Number(f.tick), f);
          state.last = f;
          ++state.count;
        }
      }
    } catch { /* closed */ }
  })();
  return state;
}

export async function until(what, fn, timeoutMs = 15000, everyMs = 50) {
  const t0 = Date.now();
  let last;
  for (;;) {
    try {
      last = await fn();
      if (last) return last;
    } catch (e) { last = e; }
    if (Date.now() - t0 > timeoutMs) throw new Error(`timed out after ${timeoutMs} ms waiting for ${what} (last: ${last})`);
    await new Promise((r) => setTimeout(r, everyMs));
  }
}

export function percentile(values, q) {
  if (!values.length) return NaN;
  const s = [...values].sort((a, b) => a - b);
  return s[Math.min(s.length - 1, Math.floor(q * s.length))];
}
