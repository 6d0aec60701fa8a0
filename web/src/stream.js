// The live feed: GET /api/v1/stream (server-sent events read through fetch, so the bearer
// token can be sent), with Last-Event-ID on reconnection; while the stream route is missing
// (404/503) or down, the state is polled from GET /api/v1/state instead. Calls back with
// ('state' | 'episode' | 'training', data) and reports the feed's condition via onStatus.
import { authHeaders } from './api.js';

// Milliseconds between state polls while there is no stream, and before a reconnection.
const pollMs = 250;
const retryMs = 2000;

export class LiveFeed {
  constructor(onEvent, onStatus) {
    this.onEvent = onEvent;
    this.onStatus = onStatus;
    this.lastId = null;
    this.mode = 'connecting';
    this.lastStep = null;
    this.pollTimer = null;
    this.stopped = false;
    this.pendingState = null;
    this.stateScheduled = false;
    // States read from the stream (shown or not).
    this.received = 0;
  }

  start() {
    this.connect();
  }

  // One stream connection; on its end a banner, polling meanwhile, and a new try later.
  async connect() {
    if (this.stopped) return;
    const headers = authHeaders({ Accept: 'text/event-stream' });
    if (this.lastId !== null) headers['Last-Event-ID'] = this.lastId;
    let res;
    try {
      res = await fetch('/api/v1/stream', { headers, cache: 'no-store' });
    } catch (e) {
      return this.lost(`the twin cannot be reached (${e.message})`);
    }
    if (res.status === 404 || res.status === 503) {
      // No stream on this twin (yet): poll the state, look again now and then.
      this.setMode('polling', `no live stream (HTTP ${res.status}): polling /api/v1/state`);
      this.startPolling();
      return setTimeout(() => this.connect(), 10 * retryMs);
    }
    if (!res.ok || !res.body) return this.lost(`the stream answered HTTP ${res.status}`);
    this.stopPolling();
    this.setMode('stream', 'live stream');
    try {
      await this.read(res.body.getReader());
      this.lost('the stream ended');
    } catch (e) {
      this.lost(`the stream dropped (${e.message})`);
    }
  }

  // Parses SSE blocks ("id:", "event:", "data:" lines, a blank line ends one).
  async read(reader) {
    const decoder = new TextDecoder();
    let buffer = '';
    for (;;) {
      const { value, done } = await reader.read();
      if (done) return;
      // Only the new text is searched for block ends (a state of q = 1000 is ~170 kB).
      const searchFrom = Math.max(0, buffer.length - 1);
      buffer += decoder.decode(value, { stream: true });
      let start = 0, end = buffer.indexOf('\n\n', searchFrom);
      while (end >= 0) {
        this.block(buffer.slice(start, end));
        start = end + 2;
        end = buffer.indexOf('\n\n', start);
      }
      if (start > 0) buffer = buffer.slice(start);
    }
  }

  // States are parsed and handed on once per animation frame, the newest only: the stream
  // already drops states for a slow client, and the page never parses one it cannot show.
  deliverState(data) {
    this.pendingState = data;
    if (this.stateScheduled) return;
    this.stateScheduled = true;
    const run = () => {
      this.stateScheduled = false;
      const text = this.pendingState;
      this.pendingState = null;
      if (text === null) return;
      let parsed;
      try {
        parsed = JSON.parse(text);
      } catch {
        return;
      }
      this.onEvent('state', parsed, text);
    };
    // A hidden tab gets no animation frames: a timer then.
    if (document.hidden) setTimeout(run, 100);
    else requestAnimationFrame(run);
  }

  block(block) {
    let id = null, event = 'message', data = '';
    for (const line of block.split('\n')) {
      if (line.startsWith(':')) continue;
      const colon = line.indexOf(':');
      const field = colon < 0 ? line : line.slice(0, colon);
      const value = colon < 0 ? '' : line.slice(colon + 1).replace(/^ /, '');
      if (field === 'id') id = value;
      else if (field === 'event') event = value;
      else if (field === 'data') data += (data ? '\n' : '') + value;
    }
    if (id !== null) this.lastId = id;
    if (!data) return;
    if (event === 'state') {
      this.received++;
      return this.deliverState(data);
    }
    let parsed;
    try {
      parsed = JSON.parse(data);
    } catch {
      return;
    }
    this.onEvent(event, parsed, data);
  }

  lost(why) {
    if (this.stopped) return;
    this.setMode('down', `${why}; reconnecting…`);
    this.startPolling();
    setTimeout(() => this.connect(), retryMs);
  }

  setMode(mode, text) {
    this.mode = mode;
    this.onStatus(mode, text);
  }

  startPolling() {
    if (this.pollTimer) return;
    const poll = async () => {
      try {
        const res = await fetch('/api/v1/state', { headers: authHeaders(), cache: 'no-store' });
        if (res.ok) {
          const text = await res.text();
          const state = JSON.parse(text);
          const key = `${state.run_id}/${state.episode}/${state.step}`;
          if (key !== this.lastStep) {
            this.lastStep = key;
            this.onEvent('state', state, text);
          }
          if (this.mode === 'down') this.onStatus('down', 'the stream is down; showing polled states, reconnecting…');
        }
      } catch {
        // The banner already says the twin is unreachable.
      }
    };
    this.pollTimer = setInterval(poll, pollMs);
    poll();
  }

  stopPolling() {
    if (this.pollTimer) clearInterval(this.pollTimer);
    this.pollTimer = null;
  }
}
