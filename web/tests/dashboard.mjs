// The dashboard in headless Chromium (playwright-core, Debian's /usr/bin/chromium) against a
// real isac-twin --http with a greedy isac-agent: no console errors; the UAVs and the moving targets
// (config/moving.json) move on the map;
// start, pause, step, resume and reset do what they say, on the page and through the API; a
// bad parameter shows the API's message next to its field; a short training job's curve grows
// and its checkpoint is activated (skipped, saying so, while /api/v1/training answers 404);
// the map's frame time at M = 20, q = 1000 is recorded (p50, p95; not asserted). Screenshots
// and frame times go to $ISAC_ARTIFACT_DIR. Run by tests/web/run_in_chromium.sh (CTest
// WebDashboard.InChromium), which reserves the DDS domain and sets the environment.
import { mkdtempSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { chromium } from 'playwright-core';
import { check, env, eventually, failures, sleep, start as startIn, stopChildren } from './harness.mjs';

const sourceDir = env('ISAC_SOURCE_DIR');
const twinExe = env('ISAC_TWIN_EXE');
const agentExe = env('ISAC_AGENT_EXE');
const artifactDir = env('ISAC_ARTIFACT_DIR');
const domain = env('ISAC_DDS_DOMAIN');
const chromiumPath = env('ISAC_CHROMIUM');
const webDir = join(sourceDir, 'web', 'dist');
const tmp = mkdtempSync(join(tmpdir(), 'isac-web-test-'));

// Starts `exe args` in the source folder, keeping its stderr; killed at the end.
const start = (exe, args) => startIn(exe, args, sourceDir);

// A twin with `config` and a greedy agent serving every UAV; resolves to its base URL.
async function startTwin(name, config, extra = []) {
  const uavs = Array.from({ length: config.uav.count }, (_, i) => i).join(',');
  const configPath = join(tmp, `${name}.json`);
  writeFileSync(configPath, JSON.stringify(config));
  const twin = start(twinExe, ['--config', configPath, '--domain', domain, '--http', '127.0.0.1:0', '--data', join(tmp, `${name}-data`),
    '--web', webDir, '--models', join(sourceDir, 'models'), '--deadline-ms', '10000', '--join-timeout-ms', '60000', ...extra]);
  const agent = start(agentExe, ['--policy', 'greedy', '--uav', uavs, '--domain', domain, '--config', configPath]);
  const url = await eventually(() => /HTTP API on (http:\/\/127\.0\.0\.1:\d+)/.exec(twin.err)?.[1], 30000);
  if (!url) throw new Error(`${name}: isac-twin never logged its URL:\n${twin.err}`);
  return { twin, agent, url };
}

// Resolves when `child` has exited (SIGKILL after `ms`).
async function exited(child, ms) {
  if (child.exitCode !== null || child.signalCode !== null) return;
  const done = new Promise((r) => child.once('exit', r));
  const timer = setTimeout(() => child.kill('SIGKILL'), ms);
  await done;
  clearTimeout(timer);
}

// Stops a twin of startTwin (the stop command, then its exit) and its agent, so the next twin
// has the domain to itself.
async function stopTwin(t, token = '') {
  const headers = { 'Content-Type': 'application/json', ...(token ? { Authorization: `Bearer ${token}` } : {}) };
  await fetch(t.url + '/api/v1/control', { method: 'POST', headers, body: '{"command":"stop"}' }).catch(() => {});
  await exited(t.twin, 15000);
  t.agent.kill('SIGTERM');
  await exited(t.agent, 10000);
}

async function api(url, method, path, body) {
  const res = await fetch(url + path, {
    method,
    headers: body === undefined ? {} : { 'Content-Type': 'application/json' },
    body: body === undefined ? undefined : JSON.stringify(body),
  });
  const text = await res.text();
  let json = null;
  try {
    json = JSON.parse(text);
  } catch {
    json = null;
  }
  return { status: res.status, json, text };
}
const status = async (url) => (await api(url, 'GET', '/api/v1/status')).json;

function percentile(values, p) {
  const s = [...values].sort((a, b) => a - b);
  return s.length ? s[Math.min(s.length - 1, Math.floor((p / 100) * s.length))] : null;
}

const paper = JSON.parse(readFileSync(join(sourceDir, 'config', 'paper.json'), 'utf8'));
// The paper's scenario with random-waypoint targets: the first twin's, so the map must show them moving.
const moving = JSON.parse(readFileSync(join(sourceDir, 'config', 'moving.json'), 'utf8'));
const browser = await chromium.launch({
  executablePath: chromiumPath,
  headless: true,
  args: ['--no-sandbox', '--disable-background-networking', '--disable-component-update', '--disable-default-apps',
    '--disable-sync', '--no-first-run', '--disable-gpu'],
});
let exitCode = 0;
try {
  // ---- 1. the page against a paused twin of the paper scenario with moving targets ----
  const paperTwin = await startTwin('moving', moving, ['--paused', '--seed', '5']);
  const { url } = paperTwin;
  const context = await browser.newContext({ viewport: { width: 1280, height: 800 } });
  const page = await context.newPage();
  const consoleErrors = [];
  page.on('console', (m) => {
    if (m.type() === 'error') consoleErrors.push({ text: m.text(), url: m.location()?.url || '' });
  });
  page.on('pageerror', (e) => consoleErrors.push({ text: `page error: ${e.message}`, url: '' }));
  await page.goto(url + '/');
  check((await page.title()) === 'isac-twin dashboard', 'the twin serves the dashboard at /');
  check(await eventually(async () => (await page.textContent('#h-mode')) === 'paused'), 'the header shows mode paused');

  // Start, then pause: the API says running, then paused, and the step count moved.
  await page.click('#btn-start');
  check(await eventually(async () => (await status(url)).mode === 'running'), 'Start: the API reports running');
  const s0 = await eventually(async () => {
    const s = await status(url);
    return s.step >= 3 || s.episode > 0 ? s : null;
  });
  const before = await page.evaluate(() => window.__isac.map.state?.uavs.map((u) => u.position));
  const targetsBefore = await page.evaluate(() => window.__isac.map.state?.targets.map((t) => t.position));
  await eventually(async () => (await status(url)).step !== s0.step, 5000);
  await page.click('#btn-pause');
  check(await eventually(async () => (await status(url)).mode === 'paused'), 'Pause: the API reports paused');
  check(await eventually(async () => (await page.textContent('#h-mode')) === 'paused'), 'Pause: the header shows paused');
  await sleep(400);
  const paused = await status(url);
  await sleep(600);
  check((await status(url)).step === paused.step, `paused: the step stays at ${paused.step}`);
  const after = await eventually(async () => {
    const p = await page.evaluate(() => window.__isac.map.state?.uavs.map((u) => u.position));
    return p && JSON.stringify(p) !== JSON.stringify(before) ? p : null;
  });
  check(!!before && !!after, 'the UAVs moved on the map (positions of the drawn state changed)');
  const targetsAfter = await eventually(async () => {
    const p = await page.evaluate(() => window.__isac.map.state?.targets.map((t) => t.position));
    return p && JSON.stringify(p) !== JSON.stringify(targetsBefore) ? p : null;
  });
  check(!!targetsBefore && targetsBefore.length === moving.targets.count && !!targetsAfter,
    'the moving targets moved on the map (target positions of the drawn state changed)');
  check(await page.evaluate(() => window.__isac.map.frames > 1), 'the map was drawn more than once');

  // Step 3 while paused: the run's step count (GET /api/v1/metrics) grows by exactly 3.
  const stepsBefore = (await api(url, 'GET', '/api/v1/metrics')).json.steps;
  await page.fill('#step-n', '3');
  await page.click('#btn-step');
  const stepsAfter = await eventually(async () => {
    const n = (await api(url, 'GET', '/api/v1/metrics')).json.steps;
    return n >= stepsBefore + 3 ? n : null;
  });
  await sleep(500);
  const stepped = await status(url);
  check(stepsAfter === stepsBefore + 3 && (await api(url, 'GET', '/api/v1/metrics')).json.steps === stepsBefore + 3,
    `Step 3: the API's step count went from ${stepsBefore} to ${stepsAfter} and stays (mode ${stepped.mode})`);
  check(await eventually(async () => Number(await page.textContent('#h-step')) === stepped.step), `Step 3: the header shows step ${stepped.step}`);
  check((await page.textContent('#control-msg')).includes('accepted: step 3'), 'Step 3: the page says it was accepted');

  // Resume: running again, steps advance; then pause for the reset.
  await page.click('#btn-resume');
  check(await eventually(async () => (await status(url)).mode === 'running'), 'Resume: the API reports running');
  check(await eventually(async () => {
    const s = await status(url);
    return s.step !== stepped.step || s.episode !== stepped.episode;
  }), 'Resume: the step advances');
  await page.click('#btn-pause');
  await eventually(async () => (await status(url)).mode === 'paused');

  // Reset with seed 11: a new episode with that seed, at step 0.
  await page.fill('#reset-seed', '11');
  await page.click('#btn-reset');
  const reset = await eventually(async () => {
    const s = await status(url);
    return s.seed === 11 && s.step === 0 ? s : null;
  });
  check(!!reset, `Reset seed 11: the API reports seed 11 at step 0 (${JSON.stringify(await status(url)).slice(0, 120)})`);

  // A bad parameter: M = 0 is refused, and the API's message stands next to the M field.
  await page.fill('[id="sc-uav.count"]', '0');
  await page.click('#sc-apply');
  const shown = await eventually(async () => (await page.textContent('.err[data-field="uav.count"]')) || null, 5000);
  const bad = structuredClone(paper);
  bad.uav.count = 0;
  const refusal = await api(url, 'PUT', '/api/v1/scenario', bad);
  check(refusal.status === 400 && refusal.json?.field === 'uav.count', `the API refuses uav.count = 0 naming uav.count (${refusal.status})`);
  check(shown === refusal.json?.detail, `the page shows the API's message next to M: "${shown}"`);
  await page.fill('[id="sc-uav.count"]', String(paper.uav.count));

  // Live map screenshot (running, 1280x800) and a phone-sized one.
  await page.click('#btn-resume');
  await eventually(async () => (await status(url)).mode === 'running');
  await sleep(1500);
  await page.screenshot({ path: join(artifactDir, 'dashboard-live-map.png') });
  const phone = await browser.newPage({ viewport: { width: 390, height: 844 }, deviceScaleFactor: 2, isMobile: true });
  await phone.goto(url + '/');
  await sleep(1500);
  await phone.screenshot({ path: join(artifactDir, 'dashboard-phone.png') });
  check(await phone.evaluate(() => document.documentElement.scrollWidth <= window.innerWidth + 1), 'phone viewport: no horizontal scrolling');
  await phone.close();

  // ---- 2. training: a short job's curve grows, its checkpoint is activated ----
  const missing = new Set();
  for (const path of ['/api/v1/stream', '/api/v1/training', '/api/v1/evaluations/1']) {
    const r = await fetch(url + path, { signal: AbortSignal.timeout(3000) }).catch(() => null);
    if (r && (r.status === 404 || r.status === 503)) missing.add(path);
    r?.body?.cancel().catch(() => {});
  }
  const trainingList = await api(url, 'GET', '/api/v1/training');
  if (trainingList.status === 404 || trainingList.status === 503) {
    console.log(`SKIP training part: GET /api/v1/training answers ${trainingList.status} on this build (the jobs routes of issue 10 are not merged); the page says: "${await page.textContent('#tr-msg')}"`);
    check((await page.textContent('#tr-msg')).includes('not available'), 'training unavailable: the page says so');
  } else {
    // Epochs long enough (50 episodes) that the page sees the curve between them (25 were
    // too few once the world model got faster: a CI run saw only sizes 0 and 4).
    const epochs = 4;
    await page.fill('#tr-epochs', String(epochs));
    await page.fill('#tr-config', JSON.stringify({ train: { episodes_per_epoch: 50, batch_episodes: 5 } }));
    await page.click('#tr-start');
    const sizes = [];
    // The curve's size and the job's state read in one evaluation: the final update (last
    // points and 'finished' together) cannot fall between two reads.
    const finished = await eventually(async () => {
      const seen = await page.evaluate(() => ({
        points: window.__isac.charts.trainingChart.points(),
        state: document.querySelector('#tr-job').dataset.state,
      }));
      sizes.push(seen.points);
      return seen.state === 'finished' || seen.state === 'failed' || seen.state === 'cancelled' ? seen.state : null;
    }, 400000, 200);
    check(finished === 'finished', `the training job finished (${finished}: ${await page.textContent('#tr-job')})`);
    const grew = sizes.filter((n, i) => i > 0 && n > sizes[i - 1]).length;
    const intermediate = sizes.some((n) => n > 0 && n < epochs);
    check(grew >= 2 && intermediate && sizes[sizes.length - 1] === epochs,
      `the curve grew while the job ran (sizes seen: ${[...new Set(sizes)].join(', ')})`);
    await page.screenshot({ path: join(artifactDir, 'dashboard-training.png'), fullPage: true });
    const job = JSON.parse(await page.evaluate(() => JSON.stringify(window.__isac.training?.job || null)) || 'null');
    const ckpts = (await api(url, 'GET', '/api/v1/checkpoints')).json?.checkpoints || [];
    const mine = ckpts.find((c) => String(c.job_id) === String(job?.id)) || ckpts.find((c) => c.id.startsWith('jobs/'));
    check(!!mine, `the job's checkpoint is listed (${mine?.id})`);
    if (mine) {
      await page.click(`#ckpt-table tr[data-id="${mine.id}"] button.activate`);
      const active = await eventually(async () => {
        const s = await status(url);
        return s.policy_confirmed && s.policy_from_episode !== null && s.episode >= s.policy_from_episode ? s : null;
      }, 120000, 250);
      check(!!active, `the swarm switched to the checkpoint at episode ${active?.policy_from_episode}`);
      check(await eventually(async () => (await page.textContent('#ckpt-msg')).includes('plays'), 10000), 'the page says the swarm plays it');
    }
  }
  // ---- comparison: a short evaluation of every row (the jobs routes) ----
  const evaluation = await api(url, 'POST', '/api/v1/evaluations', {});
  if (evaluation.status === 404 || evaluation.status === 503) {
    console.log(`SKIP comparison part: POST /api/v1/evaluations answers ${evaluation.status} on this build`);
  } else {
    await page.fill('#cmp-episodes', '1');
    await page.click('#cmp-run');
    const rows = await eventually(async () => {
      const states = await page.$$eval('#cmp-table tbody tr td:last-child', (tds) => tds.map((td) => td.textContent));
      return states.length === 7 && states.every((t) => t === 'finished' || t === 'failed' || t.includes('error')) ? states : null;
    }, 300000, 500);
    const table = await page.$$eval('#cmp-table tbody tr', (trs) => trs.map((tr) => [...tr.cells].map((c) => c.textContent)));
    console.log(`comparison table: ${JSON.stringify(table)}`);
    check(!!rows && rows.every((t) => t === 'finished'), `every comparison row finished (${rows})`);
    check(table.length === 7 && table.every((r) => r[3] !== '–'), 'every comparison row shows a coverage');
    await page.screenshot({ path: join(artifactDir, 'dashboard-comparison.png'), fullPage: true });
  }
  const unexpected = consoleErrors.filter((e) => {
    if (!e.text.startsWith('Failed to load resource')) return true;
    // The deliberate 400 of the bad parameter, and routes this build does not have (yet).
    const path = e.url.replace(url, '').split('?')[0];
    return !(path === '/api/v1/scenario' || [...missing].some((m) => path === m || (m.endsWith('/1') && path.startsWith(m.slice(0, -1)))));
  });
  check(unexpected.length === 0, `no console errors (${unexpected.map((e) => `${e.text} ${e.url}`).join(' | ') || 'none'}; ${consoleErrors.length - unexpected.length} expected resource errors)`);
  await context.close();
  await stopTwin(paperTwin);

  // ---- token: a twin with --api-token-file refuses the page's commands until the token is given ----
  const tokenPath = join(tmp, 'token');
  writeFileSync(tokenPath, 'web-test-t0ken\n');
  const tokenTwin = await startTwin('token', paper, ['--paused', '--api-token-file', tokenPath]);
  const tokenUrl = tokenTwin.url;
  const tokenPage = await browser.newPage({ viewport: { width: 1280, height: 800 } });
  const tokenErrors = [];
  tokenPage.on('pageerror', (e) => tokenErrors.push(e.message));
  await tokenPage.goto(tokenUrl + '/');
  await eventually(async () => (await tokenPage.textContent('#h-mode')) === 'paused');
  await tokenPage.click('#btn-start');
  check(await eventually(async () => (await tokenPage.textContent('#control-msg')).includes('HTTP 401'), 5000),
    `without the token Start shows the 401 ("${await tokenPage.textContent('#control-msg')}")`);
  check((await status(tokenUrl)).mode === 'paused', 'without the token the twin stays paused');
  await tokenPage.fill('#token', 'web-test-t0ken');
  await tokenPage.click('#token-save');
  await tokenPage.click('#btn-start');
  check(await eventually(async () => (await status(tokenUrl)).mode === 'running'), 'with the token Start runs the twin');
  const stored = await tokenPage.evaluate(() => ({ session: sessionStorage.getItem('isac-api-token'), local: JSON.stringify(localStorage), cookie: document.cookie }));
  check(stored.session === 'web-test-t0ken' && !stored.local.includes('t0ken') && !stored.cookie.includes('t0ken'),
    'the token is kept in sessionStorage only');
  check(await eventually(async () => ['live', 'polling'].includes(await tokenPage.textContent('#h-feed')), 10000),
    `with the token the page gets states (feed ${await tokenPage.textContent('#h-feed')})`);
  check(tokenErrors.length === 0, `no page errors with a token (${tokenErrors.join(' | ')})`);
  await tokenPage.close();
  await stopTwin(tokenTwin, 'web-test-t0ken');

  // ---- 3. frame time at M = 20, q = 1000, the twin at full pace ----
  const big = structuredClone(paper);
  big.uav.count = 20;
  big.targets.count = 1000;
  big.episode.max_steps = 1000;
  const bigTwin = await startTwin('m20-q1000', big, ['--seed', '3']);
  const bigUrl = bigTwin.url;
  const bigPage = await browser.newPage({ viewport: { width: 1280, height: 800 } });
  await bigPage.goto(bigUrl + '/');
  await eventually(async () => bigPage.evaluate(() => window.__isac.app.states > 5), 30000);
  await bigPage.evaluate(() => {
    window.__isac.map.frameTimes.length = 0;
    window.__isac.map.frameIntervals.length = 0;
    window.__isac.mark = { received: window.__isac.feed.received, states: window.__isac.app.states, frames: window.__isac.map.frames, t: performance.now() };
  });
  const m1 = (await api(bigUrl, 'GET', '/api/v1/metrics')).json;
  await sleep(10000);
  const m = await bigPage.evaluate(() => {
    const i = window.__isac;
    return { times: i.map.frameTimes.slice(), intervals: i.map.frameIntervals.slice(), states: i.app.states - i.mark.states, received: i.feed.received - i.mark.received, frames: i.map.frames - i.mark.frames, s: (performance.now() - i.mark.t) / 1000, feed: i.feed.mode };
  });
  const m2 = (await api(bigUrl, 'GET', '/api/v1/metrics')).json;
  await bigPage.screenshot({ path: join(artifactDir, 'dashboard-m20-q1000.png') });
  const twinSteps = m2.steps - m1.steps;
  const report = {
    uavs: 20, targets: 1000, feed: m.feed, seconds: Number(m.s.toFixed(2)),
    map_draws: m.frames, states_received: m.received, states_shown: m.states, twin_steps: twinSteps,
    draw_ms_p50: Number(percentile(m.times, 50)?.toFixed(3)), draw_ms_p95: Number(percentile(m.times, 95)?.toFixed(3)),
    draw_ms_max: Number(Math.max(...m.times).toFixed(3)),
    between_draws_ms_p50: Number(percentile(m.intervals, 50)?.toFixed(1)),
    between_draws_ms_p95: Number(percentile(m.intervals, 95)?.toFixed(1)),
  };
  writeFileSync(join(artifactDir, 'frame_times.json'), JSON.stringify(report, null, 2) + '\n');
  console.log(`frame times at M = 20, q = 1000: ${JSON.stringify(report)}`);
  check(m.frames > 10, `the map kept drawing at M = 20, q = 1000 (${m.frames} draws in ${report.seconds} s)`);
  await stopTwin(bigTwin);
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
console.log(`artifacts in ${artifactDir}`);
process.exit(exitCode);
