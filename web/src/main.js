// The dashboard: header, live map, charts, controls, scenario editor, training and comparison,
// wired to the twin's HTTP API (docs/api.md). Every panel degrades on its own: a route that
// answers 404 or 503 disables its panel with the API's message, the rest keeps working.
import './style.css';
import { ApiError, exactId, get, request, setToken, token } from './api.js';
import { StreamChart } from './charts.js';
import { LiveMap } from './map.js';
import { LiveFeed } from './stream.js';

const $ = (id) => document.getElementById(id);

// Shows `text` in element `id` (class ok / error).
function say(id, text, error = false) {
  const el = $(id);
  el.textContent = text;
  el.classList.toggle('error', error);
  el.classList.toggle('ok', !error && !!text);
}

// A problem's text: "detail" and, when it names one, the field.
function problemText(e) {
  if (!(e instanceof ApiError)) return String(e);
  const p = e.problem || {};
  return `${e.status ? `HTTP ${e.status}: ` : ''}${p.detail || p.title || e.message}`;
}

const fmt = (v, d = 3) => (v === null || v === undefined || Number.isNaN(v) ? '–' : Number(v).toFixed(d));

// ---- header and status ----
const app = { status: null, config: null, lastState: null, states: 0, episodes: [] };

async function refreshStatus() {
  try {
    const { json, text } = await request('GET', '/api/v1/status');
    app.status = json;
    $('h-run').textContent = exactId(text, 'run_id') ?? json.run_id;
    $('h-mode').textContent = json.mode;
    $('h-mode').dataset.mode = json.mode;
    $('h-episode').textContent = json.episode;
    $('h-step').textContent = json.step;
    const matched = json.matched_uavs.length;
    $('h-agents').textContent = `${matched}/${json.num_uavs} matched`;
    $('h-agents').classList.toggle('bad', matched < json.num_uavs);
    let policy = json.policy;
    if (json.policy_from_episode !== null && json.policy_from_episode !== undefined) {
      const playing = json.policy_confirmed && json.episode >= json.policy_from_episode;
      policy += playing ? ` (since episode ${json.policy_from_episode})` : ` (from episode ${json.policy_from_episode}, switching…)`;
    }
    $('h-policy').textContent = policy;
    training.onStatus(json);
  } catch (e) {
    $('h-mode').textContent = e.status === 0 ? 'unreachable' : `HTTP ${e.status}`;
  }
}

// ---- banner ----
function showBanner(text) {
  const b = $('banner');
  b.textContent = text;
  b.hidden = !text;
}

// ---- map and charts ----
const map = new LiveMap($('map'), $('tooltip'), (hit, text) => {
  $('details').textContent = hit ? text : 'Hover or click a UAV, target or link for its numbers.';
});
for (const layer of ['bistatic', 'decoded', 'detected', 'lost']) {
  const box = $(`show-${layer}`);
  map.setLayer(layer, box.checked);
  box.addEventListener('change', () => map.setLayer(layer, box.checked));
}

const stepChart = new StreamChart($('chart-step'), 'step', [
  { label: 'coverage' },
  { label: 'instant coverage' },
  { label: 'efficiency' },
  { label: 'reward', scale: 'r' },
], { rightLabel: 'reward', height: 170 });
const historyChart = new StreamChart($('chart-history'), 'episode', [
  { label: 'coverage' },
  { label: 'instant coverage' },
  { label: 'efficiency' },
  { label: 'discounted reward', scale: 'r' },
], { rightLabel: 'reward', height: 130 });
const latencyChart = new StreamChart($('chart-latency'), 'step (run)', [{ label: 'latency ms' }], { maxPoints: 3000, height: 130 });
const trainingChart = new StreamChart($('chart-training'), 'epoch', [
  { label: 'coverage' },
  { label: 'efficiency' },
  { label: 'discounted reward', scale: 'r' },
], { rightLabel: 'reward' });

// "This episode": every step of the episode, from the stream's `steps` events (all of them)
// and the states (the newest of each interval), redrawn at most once per frame.
const episodeSteps = {
  run: null,
  episode: null,
  rows: new Map(),
  scheduled: false,
  // Rows of `episode` of `run` by step: [step, coverage, instant, efficiency, reward]; rows
  // of an earlier episode of the same run (a batch sent after the next episode began) are
  // dropped.
  add(run, episode, rows) {
    if (run === this.run && episode < this.episode) return;
    if (run !== this.run || episode !== this.episode) {
      this.run = run;
      this.episode = episode;
      this.rows.clear();
    }
    for (const r of rows) this.rows.set(r[0], r);
    if (this.scheduled) return;
    this.scheduled = true;
    requestAnimationFrame(() => {
      this.scheduled = false;
      stepChart.set([...this.rows.values()].sort((a, b) => a[0] - b[0]));
    });
  },
  // A `steps` event: columns step, coverage, instant_coverage, efficiency, reward.
  onSteps(e) {
    this.add(e.run_id, e.episode, e.step.map((step, i) => [step, e.coverage[i], e.instant_coverage[i], e.efficiency[i], e.reward[i]]));
  },
  // The number of steps shown.
  points() {
    return this.rows.size;
  },
};

function onState(state) {
  app.lastState = state;
  app.states++;
  const m = state.metrics;
  const efficiency = m.transmitted > 0 ? m.decoded / m.transmitted : null;
  episodeSteps.add(state.run_id, state.episode, [[state.step, m.episode_coverage, m.instant_coverage, efficiency, m.reward]]);
  if (m.step_latency_ms >= 0) latencyChart.push(state.counters.steps, [m.step_latency_ms]);
  map.update(state);
  $('h-episode').textContent = state.episode;
  $('h-step').textContent = state.step;
}

function onEpisode(e) {
  if (e.kind && e.kind !== 'episode_finished' && e.coverage === undefined) return;
  app.episodes.push(e);
  historyChart.push(app.episodes.length, [e.coverage, e.instant_coverage_mean, e.efficiency, e.discounted_reward]);
}

async function loadEpisodes() {
  try {
    const head = await get('/api/v1/episodes?limit=1');
    const limit = 1000;
    const offset = Math.max(0, head.total - limit);
    if (head.total === app.episodesTotal) return;
    const page = await get(`/api/v1/episodes?limit=${limit}&offset=${offset}`);
    app.episodesTotal = head.total;
    app.episodes = [];
    historyChart.clear();
    for (const e of page.episodes) onEpisode(e);
  } catch {
    // The chart stays as it is.
  }
}

const feed = new LiveFeed(
  (event, data) => {
    if (event === 'state') onState(data);
    else if (event === 'steps') episodeSteps.onSteps(data);
    else if (event === 'episode') {
      onEpisode(data);
      app.episodesTotal = (app.episodesTotal || 0) + 1;
    } else if (event === 'training') training.onJob(data);
  },
  (mode, text) => {
    $('h-feed').textContent = mode === 'stream' ? 'live' : mode;
    $('h-feed').dataset.mode = mode;
    showBanner(mode === 'down' ? `Live stream lost: ${text}` : '');
    if (mode === 'stream') loadEpisodes();
  },
);

// ---- controls ----
async function control(body) {
  try {
    const { json } = await request('POST', '/api/v1/control', body);
    say('control-msg', `accepted: ${json.command}${json.steps ? ` ${json.steps}` : ''}${json.seed !== undefined ? ` seed ${json.seed}` : ''}`);
    setTimeout(refreshStatus, 100);
  } catch (e) {
    say('control-msg', problemText(e), true);
  }
}
$('btn-start').onclick = () => control({ command: 'start' });
$('btn-pause').onclick = () => control({ command: 'pause' });
$('btn-resume').onclick = () => control({ command: 'resume' });
$('btn-stop').onclick = () => {
  if (confirm('Stop the twin? It exits and the page loses it.')) control({ command: 'stop' });
};
$('btn-step').onclick = () => control({ command: 'step', steps: Number($('step-n').value) });
$('btn-reset').onclick = () => control({ command: 'reset', seed: Number($('reset-seed').value) });

// ---- scenario ----
const scenario = {
  documents: new Map(),
  // Fills the fields from `doc`.
  fill(doc) {
    this.current = doc;
    $('sc-uav.count').value = doc.uav.count;
    $('sc-targets.count').value = doc.targets.count;
    $('sc-uav.q_max').value = doc.uav.q_max;
    const mode = $('sc-reward.mode');
    if (![...mode.options].some((o) => o.value === doc.reward.mode)) mode.add(new Option(doc.reward.mode, doc.reward.mode));
    mode.value = doc.reward.mode;
    const rcs = $('sc-rcs');
    rcs.innerHTML = '';
    rcs.add(new Option(`mix of ${doc.targets.models.length} (as in the file)`, ''));
    for (const m of doc.targets.models) rcs.add(new Option(`${m.name} only`, m.name));
    this.clearErrors();
  },
  // The lists of choices (a select per config key, e.g. reward.mode) as the API names them.
  fillChoices(choices) {
    for (const select of document.querySelectorAll('#scenario-form select[data-choices]')) {
      const names = choices[select.dataset.choices];
      if (!Array.isArray(names)) continue;
      const chosen = select.value;
      select.innerHTML = '';
      for (const name of names) select.add(new Option(name, name));
      if (names.includes(chosen)) select.value = chosen;
    }
  },
  clearErrors() {
    for (const el of document.querySelectorAll('#scenario-form .err')) el.textContent = '';
    for (const el of document.querySelectorAll('#scenario-form [aria-invalid]')) el.removeAttribute('aria-invalid');
    say('sc-msg', '');
  },
  // The edited document.
  edited() {
    const doc = structuredClone(this.current);
    const int = (id) => (($(id).value.trim() === '') ? $(id).value : Number($(id).value));
    doc.uav.count = int('sc-uav.count');
    doc.targets.count = int('sc-targets.count');
    doc.uav.q_max = int('sc-uav.q_max');
    doc.reward.mode = $('sc-reward.mode').value;
    const only = $('sc-rcs').value;
    if (only) doc.targets.models = doc.targets.models.filter((m) => m.name === only).map((m) => ({ ...m, share: 1 }));
    return doc;
  },
  // The problem shown next to the field it names (or its closest parent), else below.
  showProblem(e) {
    const field = e.problem?.field || '';
    const text = problemText(e);
    let slot = null;
    for (let f = field; f && !slot; f = f.includes('.') ? f.slice(0, f.lastIndexOf('.')) : '') {
      slot = document.querySelector(`#scenario-form .err[data-field="${CSS.escape(f.replace(/\[\d+\]$/, ''))}"]`);
    }
    if (slot) {
      slot.textContent = e.problem.detail || text;
      const input = slot.previousElementSibling?.querySelector('input, select');
      if (input) input.setAttribute('aria-invalid', 'true');
      say('sc-msg', `refused: ${field}`, true);
    } else {
      say('sc-msg', text, true);
    }
  },
  async load() {
    try {
      const current = await get('/api/v1/scenario');
      this.documents.set('(running)', current.config);
      const select = $('sc-file');
      select.innerHTML = '';
      select.add(new Option('the running scenario', '(running)'));
      try {
        const catalog = await get('/api/v1/scenarios');
        this.fillChoices(catalog.choices || {});
        for (const s of catalog.scenarios) {
          if (!s.config) continue;
          this.documents.set(s.name, s.config);
          select.add(new Option(s.file, s.name));
        }
      } catch (e) {
        say('sc-msg', `no scenario list: ${problemText(e)}`, true);
      }
      this.fill(current.config);
      app.config = current.config;
      map.setConfig(current.config);
    } catch (e) {
      say('sc-msg', problemText(e), true);
    }
  },
};
$('sc-file').onchange = () => scenario.fill(scenario.documents.get($('sc-file').value));
$('scenario-form').onsubmit = async (ev) => {
  ev.preventDefault();
  scenario.clearErrors();
  try {
    const doc = scenario.edited();
    await request('PUT', '/api/v1/scenario', doc);
    say('sc-msg', 'accepted: it applies at the next episode (or reset)');
    pendingConfig = doc;
  } catch (e) {
    scenario.showProblem(e);
  }
};
// A scenario put: the map takes its geometry when the run it starts shows up.
let pendingConfig = null;
let configRun = null;
async function followScenario() {
  if (!app.lastState) return;
  const run = app.lastState.run_id;
  if (configRun === null) configRun = run;
  if (run !== configRun) {
    configRun = run;
    try {
      const current = await get('/api/v1/scenario');
      app.config = current.config;
      map.setConfig(current.config);
    } catch {
      if (pendingConfig) map.setConfig(pendingConfig);
    }
    pendingConfig = null;
  }
}

// ---- training ----
const training = {
  job: null,
  available: true,
  async probe() {
    try {
      const list = await get('/api/v1/training');
      const running = list.jobs.find((j) => j.state === 'running' || j.state === 'queued') || list.jobs[0];
      if (running) this.follow(running.id);
    } catch (e) {
      this.available = false;
      $('tr-start').disabled = true;
      say('tr-msg', `training is not available here: ${problemText(e)}`, true);
    }
  },
  async follow(id) {
    try {
      this.onJob(await get(`/api/v1/training/${id}`));
    } catch (e) {
      say('tr-msg', problemText(e), true);
    }
  },
  onJob(job) {
    if (this.job && job.id !== this.job.id && job.id < this.job.id) return;
    const wasDone = this.job && this.job.id === job.id && this.job.state === job.state;
    this.job = { ...this.job?.id === job.id ? this.job : {}, ...job };
    const j = this.job;
    const live = j.state === 'running' || j.state === 'queued';
    $('tr-cancel').disabled = !live;
    $('tr-job').textContent = `job ${j.id}: ${j.state}, epoch ${j.epoch}/${j.epochs}` +
      (j.eta_s !== null && j.eta_s !== undefined ? `, ETA ${Math.round(j.eta_s)} s` : '') +
      (j.checkpoint ? `, checkpoint ${j.checkpoint}` : '') + (j.error ? `, error: ${j.error}` : '');
    $('tr-job').dataset.state = j.state;
    if (Array.isArray(j.curve)) {
      trainingChart.set(j.curve.map((p) => [p.epoch, p.coverage, p.efficiency, p.discounted_reward]));
    }
    if (!live && !wasDone) checkpoints.load();
  },
  onStatus(status) {
    if (!this.activation) return;
    const a = this.activation;
    if (status.policy_sha256 === a.sha256 && status.policy_confirmed && status.episode >= a.from_episode) {
      say('ckpt-msg', `the swarm plays ${a.checkpoint} since episode ${a.from_episode}`);
      this.activation = null;
      checkpoints.load();
    }
  },
  async tick() {
    if (!this.job || !this.available) return;
    if (this.job.state === 'running' || this.job.state === 'queued') await this.follow(this.job.id);
  },
};
function clearTrainingErrors() {
  for (const el of document.querySelectorAll('#train-form .err')) el.textContent = '';
}
$('train-form').onsubmit = async (ev) => {
  ev.preventDefault();
  clearTrainingErrors();
  say('tr-msg', '');
  let overrides;
  try {
    overrides = $('tr-config').value.trim() ? JSON.parse($('tr-config').value) : {};
  } catch (e) {
    document.querySelector('#train-form .err[data-field="config"]').textContent = `not JSON: ${e.message}`;
    return;
  }
  try {
    const { json } = await request('POST', '/api/v1/training', {
      config: overrides,
      epochs: Number($('tr-epochs').value),
      seed: Number($('tr-seed').value),
    });
    training.job = null;
    trainingChart.clear();
    training.onJob(json);
    say('tr-msg', `job ${json.id} accepted`);
  } catch (e) {
    const field = e.problem?.field || '';
    const slot = document.querySelector(`#train-form .err[data-field="${CSS.escape(field.split('.')[0])}"]`);
    if (slot) slot.textContent = e.problem.detail;
    say('tr-msg', problemText(e), true);
  }
};
$('tr-cancel').onclick = async () => {
  if (!training.job) return;
  try {
    training.onJob(await (await request('DELETE', `/api/v1/training/${training.job.id}`)).json);
    say('tr-msg', `job ${training.job.id} cancelled`);
  } catch (e) {
    say('tr-msg', problemText(e), true);
  }
};

// ---- checkpoints ----
const checkpoints = {
  async load() {
    const body = $('ckpt-table').tBodies[0];
    try {
      const list = await get('/api/v1/checkpoints');
      body.innerHTML = '';
      // The comparison evaluates a checkpoint by its path (as isac eval takes it).
      const choice = $('cmp-policy');
      const chosen = choice.value;
      choice.innerHTML = '';
      for (const c of list.checkpoints) choice.add(new Option(c.id, c.path));
      const preferred = list.checkpoints.find((c) => c.path === chosen) || list.checkpoints.find((c) => c.active) ||
        list.checkpoints.find((c) => c.id === 'models/paper.pt');
      if (preferred) choice.value = preferred.path;
      for (const c of list.checkpoints) {
        const row = body.insertRow();
        row.dataset.id = c.id;
        row.insertCell().textContent = c.id + (c.active ? ' (active)' : '');
        row.insertCell().textContent = (c.bytes / 1024).toFixed(0);
        row.insertCell().textContent = (c.modified || '').replace('T', ' ').replace('Z', '');
        const button = document.createElement('button');
        button.textContent = 'Activate';
        button.className = 'activate';
        button.onclick = () => this.activate(c.id);
        row.insertCell().append(button);
      }
    } catch (e) {
      say('ckpt-msg', problemText(e), true);
    }
  },
  async activate(id) {
    try {
      const { json } = await request('POST', '/api/v1/policy', { checkpoint: id });
      training.activation = { ...json, checkpoint: id };
      say('ckpt-msg', `activated ${id}: the swarm switches at episode ${json.from_episode}`);
    } catch (e) {
      say('ckpt-msg', problemText(e), true);
    }
  },
};

// ---- comparison ----
// The rows of the table: the learned swarm, the scripted baselines and the ablations.
function comparisonRows(checkpoint) {
  return [
    { swarm: 'learned', policy: checkpoint, comm: 'channel', power: 'learned' },
    { swarm: 'random', policy: 'random' },
    { swarm: 'greedy', policy: 'greedy' },
    { swarm: 'lawnmower', policy: 'lawnmower' },
    { swarm: 'learned, no comm', policy: checkpoint, comm: 'none', power: 'learned' },
    { swarm: 'learned, perfect comm', policy: checkpoint, comm: 'perfect', power: 'learned' },
    { swarm: 'learned, max power', policy: checkpoint, comm: 'channel', power: 'max' },
  ];
}
// localStorage key of the latest comparison's evaluation ids (no secret in it).
const comparisonKey = 'isac-last-comparison';
const comparison = {
  rows: [],
  render() {
    const body = $('cmp-table').tBodies[0];
    body.innerHTML = '';
    for (const r of this.rows) {
      const row = body.insertRow();
      const res = r.view?.result;
      for (const v of [r.swarm, r.comm || 'channel', r.power || '–', fmt(res?.coverage_mean), fmt(res?.discounted_reward_mean, 2), fmt(res?.efficiency_mean), r.view?.error || r.view?.state || r.error || '…']) {
        row.insertCell().textContent = v;
      }
    }
  },
  async run() {
    const episodes = Number($('cmp-episodes').value), seed = Number($('cmp-seed').value);
    const checkpoint = $('cmp-policy').value;
    if (!checkpoint) return say('cmp-msg', 'no checkpoint to evaluate (GET /api/v1/checkpoints lists none)', true);
    this.rows = comparisonRows(checkpoint);
    say('cmp-msg', 'queued…');
    for (const r of this.rows) {
      const body = { policy: r.policy, episodes, seed };
      if (r.comm) body.comm = r.comm;
      if (r.power) body.power = r.power;
      try {
        r.view = (await request('POST', '/api/v1/evaluations', body)).json;
      } catch (e) {
        r.error = problemText(e);
        if (e.status === 404 || e.status === 503) {
          say('cmp-msg', `evaluations are not available here: ${problemText(e)}`, true);
          break;
        }
      }
    }
    localStorage.setItem(comparisonKey, JSON.stringify(this.rows.map(({ view, error, ...r }) => ({ ...r, id: view?.id }))));
    this.render();
  },
  restore() {
    try {
      this.rows = JSON.parse(localStorage.getItem(comparisonKey) || '[]').map((r) => ({ ...r, view: r.id ? { id: r.id, state: 'queued' } : null }));
    } catch {
      this.rows = [];
    }
    this.render();
  },
  async tick() {
    let changed = false;
    for (const r of this.rows) {
      if (!r.view || !r.view.id || r.view.state === 'finished' || r.view.state === 'failed') continue;
      try {
        r.view = await get(`/api/v1/evaluations/${r.view.id}`);
        changed = true;
      } catch (e) {
        r.view = { ...r.view, state: 'failed', error: problemText(e) };
        changed = true;
      }
    }
    if (changed) {
      this.render();
      const done = this.rows.filter((r) => r.view && (r.view.state === 'finished' || r.view.state === 'failed')).length;
      if (this.rows.length) say('cmp-msg', `${done} of ${this.rows.length} evaluations done`);
    }
  },
};
$('cmp-run').onclick = () => comparison.run();

// ---- login ----
$('token').value = token();
$('login').onsubmit = (ev) => {
  ev.preventDefault();
  setToken($('token').value.trim());
  say('control-msg', token() ? 'token kept for this tab' : 'no token');
};

// ---- start ----
window.__isac = { map, feed, app, training, checkpoints, comparison, episodeSteps, charts: { stepChart, historyChart, latencyChart, trainingChart } };
await scenario.load();
refreshStatus();
loadEpisodes();
feed.start();
training.probe();
checkpoints.load();
comparison.restore();
setInterval(refreshStatus, 1000);
// A running job is asked for every half second (the stream's training events come sooner).
setInterval(() => training.tick(), 500);
setInterval(() => {
  followScenario();
  comparison.tick();
  if (feed.mode !== 'stream') loadEpisodes();
}, 1000);
