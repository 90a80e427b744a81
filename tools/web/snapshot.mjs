// The viewer page's first frame as a PNG, through headless Chromium's DevTools protocol over a
// pipe (no extra npm package): node tools/web/snapshot.mjs BROWSER PAGE.html OUT.png [SECONDS]
// Opens PAGE.html?snapshot, waits (real time, up to SECONDS, default 120) until the page's
// title is "ready", and writes the PNG the page put into <pre id="snapshot"> (make_viewer.mjs).
// Chromium's own --screenshot / --virtual-time-budget can fire before the texture is decoded.
import { spawn } from 'node:child_process';
import { mkdtempSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, resolve } from 'node:path';
import { pathToFileURL } from 'node:url';

const [browser, page, out, seconds = '120'] = process.argv.slice(2);
if (!browser || !page || !out) {
  console.error('usage: node tools/web/snapshot.mjs BROWSER PAGE.html OUT.png [SECONDS]');
  process.exit(2);
}
const profile = mkdtempSync(join(tmpdir(), 'surftex-chromium-'));
const child = spawn(browser, ['--headless=new', '--no-sandbox', '--disable-gpu', '--use-angle=swiftshader',
  '--enable-unsafe-swiftshader', '--remote-debugging-pipe', `--user-data-dir=${profile}`, '--window-size=480,480',
  'about:blank'], { stdio: ['ignore', 'ignore', 'ignore', 'pipe', 'pipe'] });
let finishing = false;
const finish = (code, message) => {
  if (finishing) return;
  finishing = true;
  if (message) console.log(message);
  const done = () => {
    try { rmSync(profile, { recursive: true, force: true }); } catch {}  // Chromium may still be writing there
    process.exit(code);
  };
  if (child.exitCode !== null || child.signalCode !== null) return done();
  child.once('exit', done);
  try { child.kill('SIGKILL'); } catch { done(); }
};
child.stdio[3].on('error', () => {});  // EPIPE once Chromium is gone
setTimeout(() => finish(1, `timed out after ${seconds} s waiting for the page`), Number(seconds) * 1000);
child.on('error', (e) => finish(1, `cannot start ${browser}: ${e.message}`));

let next = 0, buffer = '';
const pending = new Map();
child.stdio[4].on('data', (chunk) => {
  buffer += chunk.toString();
  for (let i; (i = buffer.indexOf('\0')) >= 0;) {
    const msg = JSON.parse(buffer.slice(0, i));
    buffer = buffer.slice(i + 1);
    if (msg.id && pending.has(msg.id)) { pending.get(msg.id)(msg); pending.delete(msg.id); }
  }
});
const send = (method, params = {}, sessionId) => new Promise((res) => {
  const m = { id: ++next, method, params };
  if (sessionId) m.sessionId = sessionId;
  pending.set(m.id, res);
  child.stdio[3].write(JSON.stringify(m) + '\0');
});
const evaluate = async (expression, sessionId) => (await send('Runtime.evaluate', { expression }, sessionId)).result?.result?.value;

const url = pathToFileURL(resolve(page)).href + '?snapshot';
const { result: { targetId } } = await send('Target.createTarget', { url });
const { result: { sessionId } } = await send('Target.attachToTarget', { targetId, flatten: true });
for (;;) {
  const title = await evaluate('document.title', sessionId);
  if (title === 'ready') break;
  if (typeof title === 'string' && title.startsWith('error')) finish(1, `the page failed: ${title}`);
  await new Promise((r) => setTimeout(r, 250));
}
const data = await evaluate("(document.getElementById('snapshot') || {}).textContent || ''", sessionId);
if (!data.startsWith('data:image/png;base64,')) finish(1, 'the page wrote no snapshot');
writeFileSync(out, Buffer.from(data.slice('data:image/png;base64,'.length), 'base64'));
finish(0, `wrote ${out}`);
