// The live map on a canvas: base stations, targets (size by RCS; colour sensed now / sensed
// before / never), UAVs with trails, heading and power ring, the bistatic links each UAV senses
// (BS -> target -> UAV, as the twin publishes them in each UAV's `sensed` list of the state),
// and the inter-UAV radio links by status (decoded / detected / lost: Okabe-Ito colours and
// dash styles, so not red-green alone). Draws at most once per animation frame, and only when a
// new state came in or the pointer moved; records each draw's duration (frameTimes) and the
// time between draws (frameIntervals).

// Colour-blind-safe palette (Okabe & Ito).
export const colors = {
  bs: '#000000',
  uav: '#0072B2',
  targetNow: '#E69F00',
  targetEver: '#56B4E9',
  targetNever: '#BBBBBB',
  bistatic: '#CC79A7',
  decoded: '#009E73',
  detected: '#E69F00',
  lost: '#D55E00',
  trail: 'rgba(40, 40, 40, 0.4)',
};
// Dash pattern of each link status (px).
const dashes = { decoded: [], detected: [7, 4], lost: [2, 4] };
// Status code of the state's links (docs/api.md: -1 lost, 0 detected, 1 decoded) -> name.
const statusName = { 1: 'decoded', 0: 'detected', '-1': 'lost' };
// Positions kept per UAV trail.
const trailLength = 40;
// Draw durations kept (ms).
const frameSamples = 2000;

// The sensed bistatic links of `state` as the twin published them: per UAV its links in rank
// order, as [{uav, bs, target, snr_db}].
export function sensedLinks(state) {
  const out = [];
  for (const u of state.uavs) {
    for (const l of u.sensed || []) out.push({ uav: u.id, bs: l.bs, target: l.target, snr_db: l.snr_db });
  }
  return out;
}

export class LiveMap {
  constructor(canvas, tooltip, onPick) {
    this.canvas = canvas;
    this.tooltip = tooltip;
    this.onPick = onPick;
    this.ctx = canvas.getContext('2d');
    this.state = null;
    this.config = null;
    this.bistatic = [];
    this.trails = new Map();
    this.trailEpisode = null;
    this.layers = { bistatic: true, decoded: true, detected: true, lost: false };
    this.hover = null;
    this.pinned = null;
    this.dirty = true;
    this.frameTimes = [];
    this.frameIntervals = [];
    this.frames = 0;
    canvas.addEventListener('mousemove', (e) => this.pointer(e, false));
    canvas.addEventListener('mouseleave', () => {
      this.hover = null;
      this.tooltip.hidden = true;
      this.dirty = true;
    });
    canvas.addEventListener('click', (e) => this.pointer(e, true));
    new ResizeObserver(() => this.resize()).observe(canvas);
    this.resize();
    const loop = () => {
      if (this.dirty) this.draw();
      requestAnimationFrame(loop);
    };
    requestAnimationFrame(loop);
  }

  setConfig(config) {
    this.config = config;
    this.bistaticFor = null;
    this.dirty = true;
  }

  setLayer(name, on) {
    this.layers[name] = on;
    this.bistaticFor = null;
    this.dirty = true;
  }

  // A new state: trails grow (reset at each new episode), the sensed links are recomputed.
  update(state) {
    const episodeKey = `${state.run_id}/${state.episode}`;
    if (episodeKey !== this.trailEpisode) {
      this.trails.clear();
      this.trailEpisode = episodeKey;
    }
    for (const u of state.uavs) {
      let trail = this.trails.get(u.id);
      if (!trail) this.trails.set(u.id, (trail = []));
      const last = trail[trail.length - 1];
      if (!last || last.x_m !== u.position.x_m || last.y_m !== u.position.y_m) trail.push(u.position);
      if (trail.length > trailLength) trail.shift();
    }
    this.state = state;
    // Recomputed at the next draw only (states can come faster than frames).
    this.bistaticFor = null;
    this.dirty = true;
  }

  resize() {
    const rect = this.canvas.getBoundingClientRect();
    const ratio = window.devicePixelRatio || 1;
    this.canvas.width = Math.max(1, Math.round(rect.width * ratio));
    this.canvas.height = Math.max(1, Math.round(rect.height * ratio));
    this.ratio = ratio;
    this.dirty = true;
  }

  // Area metres -> canvas pixels (y up).
  transform() {
    const w = this.config?.area?.width_m || 1000, h = this.config?.area?.height_m || 1000;
    const pad = 12 * this.ratio;
    const scale = Math.min((this.canvas.width - 2 * pad) / w, (this.canvas.height - 2 * pad) / h);
    const ox = (this.canvas.width - scale * w) / 2, oy = (this.canvas.height + scale * h) / 2;
    return { scale, w, h, x: (p) => ox + p.x_m * scale, y: (p) => oy - p.y_m * scale, ox, oy };
  }

  targetRadius(t) {
    const rcs = t.rcs_dbsm === null ? -30 : t.rcs_dbsm;
    return Math.min(7, Math.max(1.5, 2 + (rcs + 25) / 5)) * this.ratio;
  }

  draw() {
    const t0 = performance.now();
    this.dirty = false;
    const st = this.state;
    const T = this.transform();
    this.drawArea(T);
    if (!st) return this.record(t0);
    if (this.bistaticFor !== st) {
      this.bistatic = this.layers.bistatic ? sensedLinks(st) : [];
      this.bistaticFor = st;
    }
    const uavById = new Map(st.uavs.map((u) => [u.id, u]));
    this.drawBistatic(T, st, uavById);
    this.drawRadioLinks(T, st, uavById);
    this.drawTargets(T, st);
    this.drawBaseStations(T, st);
    this.drawTrails(T);
    this.drawUavs(T, st);
    this.drawSelection();
    this.record(t0);
  }

  // The area's background and border.
  drawArea(T) {
    const ctx = this.ctx;
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.clearRect(0, 0, this.canvas.width, this.canvas.height);
    ctx.fillStyle = '#fafafa';
    ctx.fillRect(T.ox, T.oy - T.h * T.scale, T.w * T.scale, T.h * T.scale);
    ctx.strokeStyle = '#ccc';
    ctx.lineWidth = this.ratio;
    ctx.strokeRect(T.ox, T.oy - T.h * T.scale, T.w * T.scale, T.h * T.scale);
  }

  // Bistatic links BS -> target -> UAV (under everything else).
  drawBistatic(T, st, uavById) {
    if (!this.layers.bistatic || !this.bistatic.length) return;
    const ctx = this.ctx;
    ctx.strokeStyle = colors.bistatic;
    ctx.globalAlpha = 0.45;
    ctx.lineWidth = this.ratio;
    ctx.setLineDash([]);
    ctx.beginPath();
    for (const l of this.bistatic) {
      const b = st.base_stations[l.bs]?.position, tg = st.targets[l.target]?.position, u = uavById.get(l.uav)?.position;
      if (!b || !tg || !u) continue;
      ctx.moveTo(T.x(b), T.y(b));
      ctx.lineTo(T.x(tg), T.y(tg));
      ctx.lineTo(T.x(u), T.y(u));
    }
    ctx.stroke();
    ctx.globalAlpha = 1;
  }

  // Inter-UAV links: each directed link drawn from its sender to the midpoint.
  drawRadioLinks(T, st, uavById) {
    const ctx = this.ctx, r = this.ratio;
    for (const name of ['lost', 'detected', 'decoded']) {
      if (!this.layers[name]) continue;
      ctx.strokeStyle = colors[name];
      ctx.lineWidth = (name === 'lost' ? 1 : 1.6) * r;
      ctx.setLineDash(dashes[name].map((d) => d * r));
      ctx.globalAlpha = name === 'lost' ? 0.5 : 0.85;
      ctx.beginPath();
      for (const l of st.links) {
        if (statusName[l.status] !== name) continue;
        const a = uavById.get(l.tx)?.position, b = uavById.get(l.rx)?.position;
        if (!a || !b) continue;
        ctx.moveTo(T.x(a), T.y(a));
        ctx.lineTo((T.x(a) + T.x(b)) / 2, (T.y(a) + T.y(b)) / 2);
      }
      ctx.stroke();
    }
    ctx.setLineDash([]);
    ctx.globalAlpha = 1;
  }

  // Targets, by sensed now / before / never.
  drawTargets(T, st) {
    const ctx = this.ctx;
    for (const [color, pick] of [
      [colors.targetNever, (t) => !t.covered && !t.sensed_now],
      [colors.targetEver, (t) => t.covered && !t.sensed_now],
      [colors.targetNow, (t) => t.sensed_now],
    ]) {
      ctx.fillStyle = color;
      ctx.beginPath();
      for (const t of st.targets) {
        if (!pick(t)) continue;
        const x = T.x(t.position), y = T.y(t.position), rad = this.targetRadius(t);
        ctx.moveTo(x + rad, y);
        ctx.arc(x, y, rad, 0, 2 * Math.PI);
      }
      ctx.fill();
    }
  }

  // Base stations: squares.
  drawBaseStations(T, st) {
    const ctx = this.ctx, s = 5 * this.ratio;
    ctx.fillStyle = colors.bs;
    for (const b of st.base_stations) ctx.fillRect(T.x(b.position) - s, T.y(b.position) - s, 2 * s, 2 * s);
  }

  // The UAVs' trails.
  drawTrails(T) {
    const ctx = this.ctx;
    ctx.strokeStyle = colors.trail;
    ctx.lineWidth = 1.5 * this.ratio;
    for (const trail of this.trails.values()) {
      if (trail.length < 2) continue;
      ctx.beginPath();
      ctx.moveTo(T.x(trail[0]), T.y(trail[0]));
      for (const p of trail) ctx.lineTo(T.x(p), T.y(p));
      ctx.stroke();
    }
  }

  // The UAVs: a heading triangle, a ring whose width is the power level, the id.
  drawUavs(T, st) {
    const ctx = this.ctx, r = this.ratio;
    const levels = this.config?.uav?.power_levels_dbm?.length || 4;
    for (const u of st.uavs) {
      const x = T.x(u.position), y = T.y(u.position);
      const trail = this.trails.get(u.id) || [];
      let heading = -Math.PI / 2;
      if (trail.length >= 2) {
        const a = trail[trail.length - 2], b = trail[trail.length - 1];
        heading = Math.atan2(-(b.y_m - a.y_m), b.x_m - a.x_m);
      }
      const size = 7 * r;
      ctx.save();
      ctx.translate(x, y);
      ctx.rotate(heading);
      ctx.fillStyle = u.agent_answered ? colors.uav : '#777';
      ctx.beginPath();
      ctx.moveTo(size, 0);
      ctx.lineTo(-size * 0.7, size * 0.6);
      ctx.lineTo(-size * 0.7, -size * 0.6);
      ctx.closePath();
      ctx.fill();
      ctx.restore();
      if (u.transmitting) {
        ctx.strokeStyle = colors.uav;
        ctx.lineWidth = (1 + (3 * (u.power_index + 1)) / levels) * r;
        ctx.beginPath();
        ctx.arc(x, y, size + 4 * r, 0, 2 * Math.PI);
        ctx.stroke();
      }
      ctx.fillStyle = '#222';
      ctx.font = `${10 * r}px sans-serif`;
      ctx.fillText(String(u.id), x + size + 5 * r, y - size);
    }
  }

  // A ring around the pinned or hovered item.
  drawSelection() {
    const sel = this.pinned || this.hover;
    if (!sel) return;
    const ctx = this.ctx;
    ctx.strokeStyle = '#000';
    ctx.lineWidth = 2 * this.ratio;
    ctx.beginPath();
    ctx.arc(sel.px, sel.py, 11 * this.ratio, 0, 2 * Math.PI);
    ctx.stroke();
  }

  // Keeps the draw's duration and the time since the previous draw (ms).
  record(t0) {
    const now = performance.now();
    this.frames++;
    this.frameTimes.push(now - t0);
    if (this.lastDraw !== undefined) this.frameIntervals.push(now - this.lastDraw);
    this.lastDraw = now;
    if (this.frameTimes.length > frameSamples) this.frameTimes.shift();
    if (this.frameIntervals.length > frameSamples) this.frameIntervals.shift();
  }

  // The UAV, target or base station nearest the pointer (within 12 px), or null.
  pick(e) {
    const st = this.state;
    if (!st) return null;
    const rect = this.canvas.getBoundingClientRect();
    const px = (e.clientX - rect.left) * this.ratio, py = (e.clientY - rect.top) * this.ratio;
    const T = this.transform();
    let best = null, bestD = 12 * this.ratio;
    const consider = (kind, item) => {
      const x = T.x(item.position), y = T.y(item.position);
      const d = Math.hypot(x - px, y - py);
      if (d < bestD) {
        bestD = d;
        best = { kind, item, px: x, py: y };
      }
    };
    st.uavs.forEach((u) => consider('uav', u));
    st.base_stations.forEach((b) => consider('bs', b));
    st.targets.forEach((t) => consider('target', t));
    return best;
  }

  pointer(e, click) {
    const hit = this.pick(e);
    if (click) this.pinned = hit;
    else this.hover = hit;
    this.dirty = true;
    if (!hit) {
      this.tooltip.hidden = true;
      if (click) this.onPick(null);
      return;
    }
    const text = this.describe(hit);
    this.tooltip.textContent = text;
    this.tooltip.hidden = false;
    this.tooltip.style.left = `${hit.px / this.ratio + 14}px`;
    this.tooltip.style.top = `${hit.py / this.ratio + 14}px`;
    if (click) this.onPick(hit, text);
  }

  // The numbers of a picked item, as text.
  describe(hit) {
    const st = this.state, it = hit.item;
    const fmt = (v, d = 1) => (v === null || v === undefined ? '–' : Number(v).toFixed(d));
    if (hit.kind === 'uav') {
      const sensed = this.bistatic.filter((l) => l.uav === it.id);
      const out = st.links.filter((l) => l.tx === it.id);
      const inc = st.links.filter((l) => l.rx === it.id);
      const sinrs = inc.filter((l) => l.sinr_db !== null).map((l) => `${l.tx}→${fmt(l.sinr_db)} dB (${statusName[l.status]})`);
      return [
        `UAV ${it.id} at (${fmt(it.position.x_m, 0)}, ${fmt(it.position.y_m, 0)}) m`,
        `power ${it.transmitting ? `level ${it.power_index}, ${fmt(it.tx_power_dbm)} dBm` : 'silent'}`,
        `senses ${it.sensed_count} links` + (sensed.length ? `, best SNR ${fmt(sensed[0].snr_db)} dB` : ''),
        `sends to ${out.length}: ${out.filter((l) => l.status === 1).length} decoded`,
        `SINR in: ${sinrs.slice(0, 6).join(', ') || '–'}`,
        `agent ${it.agent_answered ? 'answered' : 'missed'}`,
      ].join('\n');
    }
    if (hit.kind === 'target') {
      const idx = st.targets.indexOf(it);
      const links = this.bistatic.filter((l) => l.target === idx);
      return [
        `target ${it.id} (${this.config?.targets?.models?.[it.rcs_model]?.name ?? `model ${it.rcs_model}`})`,
        `RCS ${fmt(it.rcs_dbsm)} dBsm`,
        `sensed ${it.sensed_now ? 'now' : it.covered ? 'before' : 'never'}`,
        links.length ? `SNR ${links.map((l) => `UAV ${l.uav} via BS ${l.bs}: ${fmt(l.snr_db)} dB`).join(', ')}` : '',
      ]
        .filter(Boolean)
        .join('\n');
    }
    return `base station ${it.id} at (${fmt(it.position.x_m, 0)}, ${fmt(it.position.y_m, 0)}, ${fmt(it.position.z_m, 0)}) m`;
  }
}
