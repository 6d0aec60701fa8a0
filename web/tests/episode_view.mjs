// The dashboard's episode view in headless Chromium (playwright-core, Debian's /usr/bin/chromium)
// against a real isac-twin --http with a greedy isac-agent at full pace (issue 24, section 4):
// the "This episode" chart holds every step of the episode although the stream sends at most
// one state per 20 ms (checked on the paused episode: its steps 0..step, none missing, also on
// a page opened mid-episode); the
// charts' vertical axes are wide enough for their longest tick value ("10,000" no longer
// runs into the axis title); the reward-mode list is the API's (GET /api/v1/scenarios
// `choices`, sensed_targets included); the map draws the sensed links the state publishes
// (each UAV's `sensed`), not links it computed. Screenshots go to $ISAC_ARTIFACT_DIR. Run by
// tests/web/run_in_chromium.sh (CTest WebDashboard.EpisodeView).
import { mkdtempSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { chromium } from 'playwright-core';
import { check, env, eventually, failures, sleep, start as startIn, stopChildren } from './harness.mjs';

const sourceDir = env('ISAC_SOURCE_DIR');
const artifactDir = env('ISAC_ARTIFACT_DIR');
const domain = env('ISAC_DDS_DOMAIN');
const tmp = mkdtempSync(join(tmpdir(), 'isac-web-episode-'));
const start = (exe, args) => startIn(exe, args, sourceDir);

const paper = JSON.parse(readFileSync(join(sourceDir, 'config', 'paper.json'), 'utf8'));
const configPath = join(tmp, 'paper.json');
writeFileSync(configPath, JSON.stringify(paper));
const uavs = Array.from({ length: paper.uav.count }, (_, i) => i).join(',');
const twin = start(env('ISAC_TWIN_EXE'), ['--config', configPath, '--domain', domain, '--http', '127.0.0.1:0', '--data',
  join(tmp, 'data'), '--web', join(sourceDir, 'web', 'dist'), '--deadline-ms', '10000', '--join-timeout-ms', '60000']);
start(env('ISAC_AGENT_EXE'), ['--policy', 'greedy', '--uav', uavs, '--domain', domain, '--config', configPath]);
const browser = await chromium.launch({
  executablePath: env('ISAC_CHROMIUM'),
  headless: true,
  args: ['--no-sandbox', '--disable-background-networking', '--disable-component-update', '--no-first-run', '--disable-gpu'],
});
try {
  const url = await eventually(() => /HTTP API on (http:\/\/127\.0\.0\.1:\d+)/.exec(twin.err)?.[1], 30000);
  if (!url) throw new Error(`isac-twin never logged its URL:\n${twin.err}`);
  const post = (body) => fetch(url + '/api/v1/control', { method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(body) });
  const page = await browser.newPage({ viewport: { width: 1280, height: 900 } });
  const errors = [];
  page.on('pageerror', (e) => errors.push(e.message));
  await page.goto(url + '/');
  check(await eventually(async () => (await page.textContent('#h-feed')) === 'live'), 'the page streams');
  // Full pace for a while: many episodes, far more steps than states shown.
  await sleep(3000);
  const seen = await page.evaluate(() => ({ states: window.__isac.feed.received, steps: window.__isac.app.lastState?.counters.steps }));
  console.log(`at full pace: ${seen.states} states received for ${seen.steps} steps`);
  check(seen.steps > 2 * seen.states, `the stream thins the states (${seen.states} states for ${seen.steps} steps)`);
  await post({ command: 'pause' });
  const status = await eventually(async () => {
    const s = await (await fetch(url + '/api/v1/status')).json();
    return s.mode === 'paused' ? s : null;
  });
  await sleep(1000);
  const view = await page.evaluate(() => {
    const e = window.__isac.episodeSteps, st = window.__isac.app.lastState;
    return { steps: [...e.rows.keys()].sort((a, b) => a - b), episode: e.episode, stateEpisode: st.episode, stateStep: st.step, chart: window.__isac.charts.stepChart.points() };
  });
  const contiguous = view.steps.every((s, i) => s === i);
  check(view.episode === view.stateEpisode && view.steps.length === view.stateStep + 1 && contiguous && view.chart === view.steps.length,
    `paused at episode ${view.stateEpisode} step ${view.stateStep} (status step ${status?.step}): the chart has every step 0..${view.stateStep} (${view.steps.length} rows, ${view.chart} points, contiguous ${contiguous})`);
  // A page opened now, mid-episode, gets the episode's earlier steps too (the stream replays
  // the episode's steps events to a new client).
  const late = await browser.newPage({ viewport: { width: 1280, height: 900 } });
  await late.goto(url + '/');
  const lateView = await eventually(async () => {
    const v = await late.evaluate(() => ({ steps: [...window.__isac.episodeSteps.rows.keys()].sort((a, b) => a - b), step: window.__isac.app.lastState?.step }));
    return v.step !== undefined && v.steps.length === v.step + 1 ? v : null;
  }, 10000);
  check(!!lateView && lateView.steps.every((s, i) => s === i),
    `a page opened while paused at step ${view.stateStep} has steps 0..${lateView?.step} (${lateView?.steps.length} rows)`);
  await late.close();
  // Two single steps while paused: each shows up.
  await post({ command: 'step', steps: 2 });
  const stepped = await eventually(async () => {
    const v = await page.evaluate(() => ({ n: window.__isac.episodeSteps.rows.size, step: window.__isac.app.lastState.step, episode: window.__isac.app.lastState.episode }));
    // Both steps' states in (or a new episode): the steps events may come before their state.
    return v.step >= view.stateStep + 2 || v.episode !== view.stateEpisode ? v : null;
  });
  check(!!stepped && (stepped.episode !== view.stateEpisode || stepped.n === stepped.step + 1), `after step 2 the chart still has every step (${JSON.stringify(stepped)})`);

  // The map draws the state's own sensed links (once it has drawn the state it holds: it
  // computes its links at the next animation frame).
  const drawn = await eventually(async () => {
    const d = await page.evaluate(() => {
      const m = window.__isac.map, st = m.state;
      const published = st.uavs.flatMap((u) => (u.sensed || []).map((l) => ({ uav: u.id, bs: l.bs, target: l.target, snr_db: l.snr_db })));
      return { current: m.bistaticFor === st, drawn: JSON.stringify(m.bistatic), published: JSON.stringify(published), n: published.length, keys: st.uavs.every((u) => Array.isArray(u.sensed)) };
    });
    return d.current ? d : null;
  }) || { keys: false, n: 'none drawn' };
  check(drawn.keys && drawn.drawn === drawn.published, `the map's bistatic links are the state's sensed links (${drawn.n} of them)`);

  // The reward modes are the API's.
  const choices = (await (await fetch(url + '/api/v1/scenarios')).json()).choices?.['reward.mode'] || [];
  const options = await page.$$eval('[id="sc-reward.mode"] option', (os) => os.map((o) => o.value));
  check(choices.includes('sensed_targets') && JSON.stringify(options) === JSON.stringify(choices),
    `the reward-mode list is GET /api/v1/scenarios' choices (${options.join(', ')})`);

  // Long tick values fit beside the axis title.
  const fit = await page.evaluate(async () => {
    const chart = window.__isac.charts.historyChart;
    chart.set([[1, 0.2, 0.1, 0.5, 9000], [2, 0.5, 0.2, 0.6, 10000], [3, 0.9, 0.3, 0.7, 12500]]);
    await new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r)));
    const u = chart.plot;
    const out = [];
    for (const i of [1, 2]) {
      const axis = u.axes[i];
      const values = (axis._values || []).filter((v) => v !== null).map(String);
      const ctx = u.ctx;
      ctx.font = axis.font[0];
      const widest = Math.max(...values.map((v) => ctx.measureText(v).width / devicePixelRatio));
      out.push({ axis: i, values, size: axis._size, need: axis.ticks.size + axis.gap + widest });
    }
    return out;
  });
  console.log(`axes: ${JSON.stringify(fit)}`);
  check(fit.some((a) => a.values.length > 0) && fit.every((a) => a.values.length === 0 || a.need <= a.size),
    'each vertical axis is wider than its tick values (no overlap with the title)');
  check(fit.some((a) => a.values.some((v) => v.replace(/,/g, '').length >= 5)), 'the reward axis shows five-digit ticks');
  await page.screenshot({ path: join(artifactDir, 'episode-view.png'), fullPage: true });
  await page.locator('#charts-panel').screenshot({ path: join(artifactDir, 'episode-charts.png') });
  check(errors.length === 0, `no page errors (${errors.join(' | ') || 'none'})`);
  await post({ command: 'stop' });
} catch (e) {
  console.log(`FAIL ${e.stack || e}`);
  failures.push(String(e));
} finally {
  await browser.close();
  await stopChildren(500);
  rmSync(tmp, { recursive: true, force: true });
}
console.log(failures.length ? `${failures.length} check(s) failed` : 'all checks passed');
console.log(`artifacts in ${artifactDir}`);
process.exit(failures.length ? 1 : 0);
