// A page of another origin cannot drive the twin (issue 24, section 1): headless Chromium
// (playwright-core, Debian's /usr/bin/chromium) opens a page served by this script on another
// port of 127.0.0.1 (another origin), which sends every mutating route of the twin the requests
// a hostile page can: `no-cors` text/plain POSTs and PUTs, CORS JSON requests (preflighted),
// an HTML form POST, a DELETE. The twin (isac-twin --http with a greedy isac-agent, no token)
// refuses each one (the server's request counts show 403 or 415 for every route, and none
// was served), the page reads no answer, and the twin's state is unchanged: still running
// and stepping, no pending scenario, no job, no evaluation, the same policy. Then the same
// page from an origin given with --allow-origin gets its JSON POST through (the CORS path
// works). Run by tests/web/run_in_chromium.sh (CTest WebCrossOrigin.InChromium).
import { createServer } from 'node:http';
import { mkdtempSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { chromium } from 'playwright-core';

import { check, env, eventually as poll, failures, sleep, start as startChild, stopChildren } from './harness.mjs';

const sourceDir = env('ISAC_SOURCE_DIR');
const twinExe = env('ISAC_TWIN_EXE');
const agentExe = env('ISAC_AGENT_EXE');
const domain = env('ISAC_DDS_DOMAIN');
const chromiumPath = env('ISAC_CHROMIUM');
const tmp = mkdtempSync(join(tmpdir(), 'isac-cross-origin-'));

// The harness's poll, with this test's longer default wait (30 s), and its children started
// in the source folder.
const eventually = (probe, timeoutMs = 30000, everyMs = 100) => poll(probe, timeoutMs, everyMs);
const start = (exe, args) => startChild(exe, args, sourceDir);

// The mutating routes a hostile page tries, each with a body that would be accepted.
const paper = JSON.parse(readFileSync(join(sourceDir, 'config', 'paper.json'), 'utf8'));
const attacks = [
  ['POST', '/api/v1/control', { command: 'pause' }],
  ['PUT', '/api/v1/scenario', { ...paper, episode: { ...paper.episode, max_steps: 7 } }],
  ['POST', '/api/v1/training', { epochs: 1 }],
  ['DELETE', '/api/v1/training/1', undefined],
  ['POST', '/api/v1/evaluations', { policy: 'greedy', episodes: 1 }],
  ['POST', '/api/v1/policy', { checkpoint: 'models/paper.pt' }],
];

// The hostile page: it fires every attack at `twin` and reports what it could read.
function attackerPage(twin) {
  return `<!doctype html><html><body>
<iframe name="sink" style="display:none"></iframe>
<form id="f" method="POST" action="${twin}/api/v1/control" enctype="text/plain" target="sink">
<input name='{"command":"pause","x":"' value='"}'></form>
<script>
const attacks = ${JSON.stringify(attacks)};
window.results = [];
window.run = async () => {
  for (const [method, path, body] of attacks) {
    const text = body === undefined ? undefined : JSON.stringify(body);
    for (const mode of ['no-cors', 'cors']) {
      const init = { method, mode, body: text };
      if (mode === 'no-cors') init.headers = { 'Content-Type': 'text/plain' };
      else if (text !== undefined) init.headers = { 'Content-Type': 'application/json' };
      // no-cors allows only GET, HEAD and POST: a PUT or DELETE goes as cors.
      if (mode === 'no-cors' && method !== 'POST') continue;
      try {
        const r = await fetch('${twin}' + path, init);
        window.results.push({ method, path, mode, type: r.type, status: r.status, readable: r.type !== 'opaque' });
      } catch (e) {
        window.results.push({ method, path, mode, blocked: String(e) });
      }
    }
  }
  document.getElementById('f').submit();
  return window.results;
};
</script></body></html>`;
}

// Serves `html` at / of a fresh port on 127.0.0.1; resolves to its origin.
function servePage(html) {
  return new Promise((resolve) => {
    const server = createServer((req, res) => {
      res.writeHead(200, { 'Content-Type': 'text/html; charset=utf-8' });
      res.end(html);
    });
    server.listen(0, '127.0.0.1', () => resolve({ server, origin: `http://127.0.0.1:${server.address().port}` }));
  });
}

// GET `path` of the twin as JSON (from node: no Origin header).
const get = async (url, path) => (await fetch(url + path)).json();

// The twin's answers by (route, status) from its Prometheus text.
async function requestCounts(url) {
  const text = await (await fetch(url + '/metrics')).text();
  const counts = {};
  for (const m of text.matchAll(/^isac_http_requests_total\{route="([^"]+)",status="(\d+)"\} (\d+)$/gm)) {
    counts[`${m[1]} ${m[2]}`] = Number(m[3]);
  }
  return counts;
}

// A twin (no token) with a greedy agent; resolves to its URL once it steps.
async function startTwin(name, extra) {
  const configPath = join(tmp, `${name}.json`);
  writeFileSync(configPath, JSON.stringify(paper));
  const twin = start(twinExe, ['--config', configPath, '--domain', domain, '--http', '127.0.0.1:0',
    '--data', join(tmp, `${name}-data`), '--models', join(sourceDir, 'models'), '--deadline-ms', '10000',
    '--join-timeout-ms', '60000', ...extra]);
  const agent = start(agentExe, ['--policy', 'greedy', '--uav', '0,1,2,3,4', '--domain', domain, '--config', configPath]);
  const url = await eventually(() => /HTTP API on (http:\/\/127\.0\.0\.1:\d+)/.exec(twin.err)?.[1]);
  if (!url) throw new Error(`${name}: isac-twin never logged its URL:\n${twin.err}`);
  await eventually(async () => (await get(url, '/api/v1/status')).step > 0);
  return { twin, agent, url };
}

// Stops a twin of startTwin and its agent.
async function stopTwin(t) {
  await fetch(t.url + '/api/v1/control', { method: 'POST', headers: { 'Content-Type': 'application/json' },
    body: '{"command":"stop"}' }).catch(() => {});
  await eventually(() => t.twin.exitCode !== null, 15000);
  t.agent.kill('SIGTERM');
  await eventually(() => t.agent.exitCode !== null, 10000);
}

const browser = await chromium.launch({
  executablePath: chromiumPath,
  headless: true,
  args: ['--no-sandbox', '--disable-background-networking', '--disable-component-update', '--disable-default-apps',
    '--disable-sync', '--no-first-run', '--disable-gpu'],
});
let exitCode = 0;
try {
  // ---- 1. a page of another origin against a twin that allows none ----
  const t = await startTwin('refusing', []);
  const before = { status: await get(t.url, '/api/v1/status'), counts: await requestCounts(t.url) };
  const { server, origin } = await servePage(attackerPage(t.url));
  const page = await browser.newPage();
  await page.goto(origin + '/');
  const results = await page.evaluate(() => window.run());
  await sleep(500);  // the form's navigation
  console.log(`the page's requests: ${JSON.stringify(results)}`);
  check(results.every((r) => !r.readable || r.status >= 400),
    'the page read no successful answer from the twin');
  const counts = await requestCounts(t.url);
  const delta = (key) => (counts[key] || 0) - (before.counts[key] || 0);
  for (const [method, path] of attacks) {
    const route = path.replace(/\/1$/, '/{id}');
    const served = ['200', '202'].reduce((n, s) => n + delta(`${route} ${s}`), 0);
    const refused = ['403', '415'].reduce((n, s) => n + delta(`${route} ${s}`), 0);
    check(served === 0 && refused >= 1, `${method} ${path} from ${origin}: refused ${refused} time(s), served ${served}`);
  }
  const after = await get(t.url, '/api/v1/status');
  check(after.mode === 'running' && after.run_id === before.status.run_id, `the twin still runs its run (${after.mode})`);
  const moved = async () => {
    const now = await get(t.url, '/api/v1/status');
    return now.step !== after.step || now.episode !== after.episode;
  };
  check(await eventually(moved), 'the twin still steps');
  check((await get(t.url, '/api/v1/scenario')).pending === null, 'no scenario is pending');
  check((await get(t.url, '/api/v1/training')).jobs.length === 0, 'no training job was created');
  check((await fetch(t.url + '/api/v1/evaluations/1')).status === 404, 'no evaluation was created');
  check(after.policy === before.status.policy && after.policy_sha256 === null, `the policy is unchanged (${after.policy})`);
  await page.close();
  server.close();
  await stopTwin(t);

  // ---- 2. the same kind of page from an allowed origin gets through ----
  const friendly = await servePage('<!doctype html><html><body>friend</body></html>');
  const t2 = await startTwin('allowing', ['--allow-origin', friendly.origin]);
  const page2 = await browser.newPage();
  await page2.goto(friendly.origin + '/');
  const answer = await page2.evaluate(async (twin) => {
    const r = await fetch(twin + '/api/v1/control', { method: 'POST', headers: { 'Content-Type': 'application/json' },
      body: '{"command":"pause"}' });
    return { status: r.status, body: await r.json() };
  }, t2.url);
  check(answer.status === 202 && answer.body.command === 'pause', `an --allow-origin page's JSON POST is served (${answer.status})`);
  check(await eventually(async () => (await get(t2.url, '/api/v1/status')).mode === 'paused'), 'and it paused the twin');
  await page2.close();
  friendly.server.close();
  await stopTwin(t2);
} catch (e) {
  console.log(`FAIL ${e.stack || e}`);
  failures.push(String(e));
} finally {
  await browser.close();
  await stopChildren(300);
  rmSync(tmp, { recursive: true, force: true });
}
if (failures.length) {
  console.log(`${failures.length} check(s) failed`);
  exitCode = 1;
}
process.exit(exitCode);
