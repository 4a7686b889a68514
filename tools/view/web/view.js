// swarm view: draws the frames `swarm view` serves (see tools/view/include/swarm/view/
// view_command.h for the endpoints). Plain JS and canvas, no build step.
'use strict';

// Colours of the study-1 states, as tools/plots/render.py draws them; other states take the
// next free colour, in name order.
const STATE_COLOURS = {
  explore: '#ffd92f', go_to_source: '#1f77b4', leave_source: '#17becf', go_home: '#d62728',
  leave_home: '#ff9896', grab_item: '#2ca02c',
};
const EXTRA_COLOURS = ['#9467bd', '#8c564b', '#e377c2', '#bcbd22', '#7f7f7f', '#ff7f0e', '#aec7e8'];
const RAMP = ['#440154', '#3b528b', '#21918c', '#5ec962', '#fde725'];  // viridis, low to high

const $ = (id) => document.getElementById(id);
const canvas = $('arena');
const ctx = canvas.getContext('2d');

const view = {
  info: null,        // /api/info
  frame: null,       // the frame drawn
  playing: false,
  stream: null,      // EventSource while playing or following
  colour: 'state',   // 'state' or the index of a declared number
  stateColours: [],
  series: { columns: [], rows: [] },
  fetching: false,   // a /api/frame request in flight
  pendingTick: null, // a scrub to fetch once it returns
  dirty: true,
  transform: { scale: 1, x0: 0, y0: 0, dpr: 1 },
  // Frame times: parse (JSON of an event) and draw (canvas), ms; intervals between drawn frames.
  stats: { parse: [], draw: [], intervals: [], lastDraw: 0, framesReceived: 0, framesDrawn: 0 },
};

function hexToRgb(h) {
  const v = parseInt(h.slice(1), 16);
  return [(v >> 16) & 255, (v >> 8) & 255, v & 255];
}

function rampColour(f) {
  const x = Math.min(1, Math.max(0, Number.isFinite(f) ? f : 0)) * (RAMP.length - 1);
  const i = Math.min(RAMP.length - 2, Math.floor(x));
  const a = hexToRgb(RAMP[i]);
  const b = hexToRgb(RAMP[i + 1]);
  const t = x - i;
  // Quantised to 32 steps so robots draw in a few batches.
  const q = (c) => Math.round(c);
  return `rgb(${q(a[0] + (b[0] - a[0]) * t)},${q(a[1] + (b[1] - a[1]) * t)},${q(a[2] + (b[2] - a[2]) * t)})`;
}

function setupColours() {
  const states = view.info.states || [];
  const sorted = [...states].map((s, i) => [s, i]).sort((a, b) => (a[0] < b[0] ? -1 : 1));
  let extra = 0;
  view.stateColours = new Array(states.length);
  for (const [name, i] of sorted) {
    view.stateColours[i] = STATE_COLOURS[name] || EXTRA_COLOURS[extra++ % EXTRA_COLOURS.length];
  }
  if (states.length === 1) view.stateColours[0] = '#ffd92f';
  const sel = $('colour');
  const keep = sel.value;
  sel.innerHTML = '<option value="state">state</option>';
  (view.info.numbers || []).forEach((n, i) => {
    const o = document.createElement('option');
    o.value = String(i);
    o.textContent = n.name + (n.unit ? ` (${n.unit})` : '');
    sel.appendChild(o);
  });
  sel.value = [...sel.options].some((o) => o.value === keep) ? keep : 'state';
  view.colour = sel.value === 'state' ? 'state' : Number(sel.value);
  drawLegend();
}

// The colour scale of the chosen number: the range of the values seen so far this session
// (declared bounds are often far wider than what a run reaches), within the declared bounds.
function numberRange() {
  const n = view.info.numbers[view.colour];
  const seen = view.seen && view.seen[view.colour];
  if (!seen || !(seen.hi >= seen.lo)) return [n.min, n.max];
  const lo = Math.max(n.min, seen.lo);
  const hi = Math.min(n.max, seen.hi);
  return hi > lo ? [lo, hi] : [lo, lo + 1];
}

function noteNumbers(f) {
  if (view.colour === 'state' || !f.v) return;
  view.seen = view.seen || {};
  const s = view.seen[view.colour] || (view.seen[view.colour] = { lo: Infinity, hi: -Infinity });
  const before = [s.lo, s.hi];
  for (const v of f.v) {
    if (v === null) continue;
    if (v < s.lo) s.lo = v;
    if (v > s.hi) s.hi = v;
  }
  if (before[0] !== s.lo || before[1] !== s.hi) drawLegend();
}

function drawLegend() {
  const el = $('legend');
  el.innerHTML = '';
  if (view.colour === 'state') {
    (view.info.states || []).forEach((s, i) => {
      const d = document.createElement('div');
      d.className = 'legend-state';
      d.dataset.state = s;
      d.dataset.colour = view.stateColours[i];
      d.innerHTML = `<span class="swatch" style="background:${view.stateColours[i]}"></span>${s}`;
      el.appendChild(d);
    });
  } else {
    const n = view.info.numbers[view.colour];
    const [lo, hi] = numberRange();
    const d = document.createElement('div');
    d.id = 'ramp-legend';
    d.title = `${n.meaning || n.name}; declared ${n.min} to ${n.max}`;
    d.innerHTML = `${formatNumber(lo)} <canvas class="ramp" width="120" height="10"></canvas> ${formatNumber(hi)} ${n.unit || ''}`;
    el.appendChild(d);
    const rc = d.querySelector('canvas').getContext('2d');
    for (let x = 0; x < 120; ++x) {
      rc.fillStyle = rampColour(x / 119);
      rc.fillRect(x, 0, 1, 10);
    }
  }
  const c = document.createElement('div');
  c.innerHTML = '<span class="swatch" style="background:#fff;border:3px solid #5a3a10"></span>carrying an item';
  el.appendChild(c);
}

// ---- drawing ------------------------------------------------------------------------------------

function resize() {
  const dpr = window.devicePixelRatio || 1;
  const w = canvas.clientWidth;
  const h = canvas.clientHeight;
  canvas.width = Math.max(1, Math.round(w * dpr));
  canvas.height = Math.max(1, Math.round(h * dpr));
  const span = view.info && view.info.arena ? (view.info.arena.radius_m || 5) * 1.05 : 5;
  const scale = Math.min(w, h) / (2 * span);
  view.transform = { scale, x0: w / 2, y0: h / 2, dpr };
  // For tests and tools: CSS pixels of the world origin and per metre.
  canvas.dataset.scale = String(scale);
  canvas.dataset.x0 = String(w / 2);
  canvas.dataset.y0 = String(h / 2);
  view.dirty = true;
}

function worldToCanvas(x, y) {
  const t = view.transform;
  return [t.x0 + x * t.scale, t.y0 - y * t.scale];
}

function circle(x, y, r) {
  const [px, py] = worldToCanvas(x, y);
  ctx.moveTo(px + r * view.transform.scale, py);
  ctx.arc(px, py, r * view.transform.scale, 0, 2 * Math.PI);
}

function draw() {
  const t0 = performance.now();
  const info = view.info;
  const t = view.transform;
  ctx.setTransform(t.dpr, 0, 0, t.dpr, 0, 0);
  ctx.fillStyle = '#ffffff';
  ctx.fillRect(0, 0, canvas.width, canvas.height);
  if (!info || !info.ready) return;
  // Floor: sources (grey), nest (black), wall.
  for (const s of info.sources) {
    ctx.beginPath();
    circle(s.x_m, s.y_m, s.radius_m);
    ctx.fillStyle = s.type === 'items' ? '#d9d9d9' : '#a0a0a0';
    ctx.fill();
  }
  ctx.beginPath();
  circle(info.nest.x_m, info.nest.y_m, info.nest.radius_m);
  ctx.fillStyle = '#000000';
  ctx.fill();
  if (info.arena.shape === 'circle') {
    ctx.beginPath();
    circle(0, 0, info.arena.radius_m);
    ctx.lineWidth = 2.5;
    ctx.strokeStyle = '#404040';
    ctx.stroke();
  }
  const f = view.frame;
  if (f) {
    const n = f.x.length;
    const r = info.robot_radius_m;
    // Items on the ground.
    ctx.beginPath();
    for (let i = 0; i + 2 < f.items.length; i += 3) {
      if (f.items[i + 2] === 1) continue;
      circle(f.items[i], f.items[i + 1], info.item_radius_m);
    }
    ctx.fillStyle = '#8c510a';
    ctx.fill();
    // Robots, one path per colour.
    const groups = new Map();
    const numbers = view.colour !== 'state' && f.v ? f.v : null;
    const [lo, hi] = numbers ? numberRange() : [0, 1];
    for (let i = 0; i < n; ++i) {
      let colour;
      if (numbers) {
        const q = Math.round(((numbers[i] - lo) / (hi - lo)) * 31) / 31;
        colour = rampColour(q);
      } else {
        colour = view.stateColours[f.s[i]] || '#7f7f7f';
      }
      let g = groups.get(colour);
      if (!g) groups.set(colour, (g = []));
      g.push(i);
    }
    for (const [colour, ids] of groups) {
      ctx.beginPath();
      for (const i of ids) circle(f.x[i], f.y[i], r);
      ctx.fillStyle = colour;
      ctx.fill();
    }
    // Outlines (thick brown when carrying) and headings.
    ctx.beginPath();
    for (let i = 0; i < n; ++i) if (!f.c[i]) circle(f.x[i], f.y[i], r);
    ctx.lineWidth = 0.75;
    ctx.strokeStyle = '#333333';
    ctx.stroke();
    ctx.beginPath();
    for (let i = 0; i < n; ++i) if (f.c[i]) circle(f.x[i], f.y[i], r);
    ctx.lineWidth = Math.max(2, 0.3 * r * t.scale);
    ctx.strokeStyle = '#5a3a10';
    ctx.stroke();
    ctx.beginPath();
    for (let i = 0; i < n; ++i) {
      const [px, py] = worldToCanvas(f.x[i], f.y[i]);
      ctx.moveTo(px, py);
      ctx.lineTo(px + Math.cos(f.th[i]) * r * t.scale, py - Math.sin(f.th[i]) * r * t.scale);
    }
    ctx.lineWidth = Math.max(1, 0.2 * r * t.scale);
    ctx.strokeStyle = '#000000';
    ctx.stroke();
    // Messages delivered this tick, sender to receiver.
    if ($('messages').checked && f.msgs.length) {
      ctx.beginPath();
      for (let k = 0; k + 1 < f.msgs.length; k += 2) {
        const a = f.msgs[k];
        const b = f.msgs[k + 1];
        if (a >= n || b >= n) continue;
        const [ax, ay] = worldToCanvas(f.x[a], f.y[a]);
        const [bx, by] = worldToCanvas(f.x[b], f.y[b]);
        ctx.moveTo(ax, ay);
        ctx.lineTo(bx, by);
      }
      ctx.lineWidth = 1;
      ctx.strokeStyle = 'rgba(30, 90, 220, 0.45)';
      ctx.stroke();
    }
  }
  const t1 = performance.now();
  const s = view.stats;
  s.draw.push(t1 - t0);
  if (s.lastDraw) s.intervals.push(t1 - s.lastDraw);
  s.lastDraw = t1;
  s.framesDrawn++;
  for (const k of ['draw', 'intervals', 'parse']) if (s[k].length > 2000) s[k].splice(0, 1000);
}

function loop() {
  if (view.dirty) {
    view.dirty = false;
    draw();
    drawMetrics();
  }
  requestAnimationFrame(loop);
}

// ---- metrics ------------------------------------------------------------------------------------

const metricCanvases = new Map();

function buildMetrics() {
  const el = $('metrics');
  el.innerHTML = '';
  metricCanvases.clear();
  view.series.columns.forEach((name, c) => {
    if (name === 'time_s' || name === 'tick') return;
    const d = document.createElement('div');
    d.className = 'metric';
    d.dataset.column = name;
    d.innerHTML = `<div class="label"><span>${name}</span><span class="value"></span></div><canvas></canvas>`;
    el.appendChild(d);
    metricCanvases.set(c, d);
  });
  if (!metricCanvases.size) el.textContent = 'no timeseries.csv in this run';
}

function drawMetrics() {
  const cols = view.series.columns;
  const rows = view.series.rows;
  if (!cols.length || !view.info || !view.info.ready) return;
  const ti = cols.indexOf('time_s');
  const now = view.frame ? view.frame.time_s : 0;
  const tEnd = view.info.live
    ? Math.max(10, rows.length ? rows[rows.length - 1][ti] : 0)
    : Math.max(1e-9, view.info.ticks_total * view.info.dt_s);
  const tStart = view.info.live && rows.length ? rows[0][ti] : 0;
  let upto = 0;  // rows with time <= now
  while (upto < rows.length && rows[upto][ti] <= now + 1e-9) ++upto;
  for (const [c, d] of metricCanvases) {
    const cv = d.querySelector('canvas');
    const dpr = window.devicePixelRatio || 1;
    const w = cv.clientWidth;
    const h = cv.clientHeight;
    if (cv.width !== Math.round(w * dpr)) {
      cv.width = Math.round(w * dpr);
      cv.height = Math.round(h * dpr);
    }
    const g = cv.getContext('2d');
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    g.clearRect(0, 0, w, h);
    let lo = Infinity;
    let hi = -Infinity;
    for (const row of rows) {
      const v = row[c];
      if (v === null || !Number.isFinite(v)) continue;
      lo = Math.min(lo, v);
      hi = Math.max(hi, v);
    }
    if (!(hi >= lo)) continue;
    if (hi === lo) { hi += 1; lo -= 1; }
    const X = (tt) => ((tt - tStart) / Math.max(1e-9, tEnd - tStart)) * (w - 2) + 1;
    const Y = (v) => h - 3 - ((v - lo) / (hi - lo)) * (h - 6);
    g.beginPath();
    let started = false;
    for (let i = 0; i < upto; ++i) {
      const v = rows[i][c];
      if (v === null) continue;
      if (started) g.lineTo(X(rows[i][ti]), Y(v));
      else { g.moveTo(X(rows[i][ti]), Y(v)); started = true; }
    }
    g.strokeStyle = '#1f77b4';
    g.lineWidth = 1.5;
    g.stroke();
    g.fillStyle = '#999';
    g.fillRect(X(now), 0, 1, h);
    const last = upto > 0 ? rows[upto - 1][c] : null;
    d.querySelector('.value').textContent = last === null ? '' : formatNumber(last);
  }
}

function formatNumber(v) {
  if (Math.abs(v) >= 1000 || Number.isInteger(v)) return String(Math.round(v));
  return v.toPrecision(3);
}

// ---- playback -----------------------------------------------------------------------------------

function numberParam() {
  return view.colour === 'state' ? -1 : view.colour;
}

function showFrame(f) {
  view.frame = f;
  noteNumbers(f);
  view.dirty = true;
  const sc = $('scrubber');
  if (!view.scrubbing) sc.value = String(f.tick);
  $('time').textContent = `t = ${f.time_s.toFixed(1)} s (tick ${f.tick})`;
  $('time').dataset.tick = String(f.tick);
  $('time').dataset.timeS = String(f.time_s);
}

function onFrameEvent(e) {
  const t0 = performance.now();
  const f = JSON.parse(e.data);
  view.stats.parse.push(performance.now() - t0);
  view.stats.framesReceived++;
  showFrame(f);
}

function stopStream() {
  if (view.stream) view.stream.close();
  view.stream = null;
}

function setPlaying(on) {
  view.playing = on;
  $('play').innerHTML = on ? (view.info.live ? '&#10074;&#10074; following' : '&#10074;&#10074; pause')
                           : (view.info.live ? '&#9654; follow' : '&#9654; play');
  stopStream();
  if (!on) return;
  if (view.info.live) {
    openLiveStream();
    return;
  }
  let from = view.frame ? view.frame.tick : view.info.first_tick;
  if (from >= view.info.last_tick) from = view.info.first_tick;  // play again from the start
  const es = new EventSource(`api/stream?from=${from}&speed=${$('speed').value}&number=${numberParam()}`);
  es.addEventListener('frame', onFrameEvent);
  es.addEventListener('end', () => setPlaying(false));
  es.onerror = () => { if (view.stream === es) setPlaying(false); };
  view.stream = es;
}

function openLiveStream() {
  const es = new EventSource(`api/stream?number=${numberParam()}`);
  es.addEventListener('info', (e) => {
    const info = JSON.parse(e.data);
    const fresh = info.ready && info.name !== view.configured;
    view.info = info;
    $('status').textContent = info.status || '';
    if (fresh) {  // a (new) world session: its colours, a fresh timeline and metrics
      view.configured = info.name;
      view.seen = {};
      $('scrubber').min = '0';
      $('name').textContent = info.name;
      setupColours();
      view.series = { columns: [], rows: [] };
      resize();
    }
  });
  es.addEventListener('frame', (e) => {
    onFrameEvent(e);
    const sc = $('scrubber');
    if (view.info) {
      view.info.last_tick = view.frame.tick;
      if (view.info.first_tick === undefined) view.info.first_tick = view.frame.tick;
    }
    sc.max = String(view.frame.tick);
    if (sc.min === '0' && view.info && view.info.first_tick) sc.min = String(view.info.first_tick);
    sc.value = String(view.frame.tick);
    document.body.dataset.ready = '1';
  });
  es.addEventListener('metrics', (e) => {
    const m = JSON.parse(e.data);
    if (!view.series.columns.length || m.from === 0) {
      view.series = { columns: m.columns, rows: [] };
      buildMetrics();
    }
    view.series.rows.push(...m.rows);
    view.dirty = true;
  });
  view.stream = es;
}

async function fetchFrame(tick) {
  if (view.fetching) {
    view.pendingTick = tick;
    return;
  }
  view.fetching = true;
  try {
    const r = await fetch(`api/frame?tick=${tick}&number=${numberParam()}`);
    if (r.ok) onFrameEvent({ data: await r.text() });
  } finally {
    view.fetching = false;
  }
  if (view.pendingTick !== null) {
    const t = view.pendingTick;
    view.pendingTick = null;
    fetchFrame(t);
  }
}

async function start() {
  view.info = await (await fetch('api/info')).json();
  window.addEventListener('resize', resize);
  $('play').addEventListener('click', () => setPlaying(!view.playing));
  document.addEventListener('keydown', (e) => {
    if (e.code === 'Space' && e.target.tagName !== 'SELECT') {
      e.preventDefault();
      setPlaying(!view.playing);
    }
  });
  $('speed').addEventListener('change', () => { if (view.playing && !view.info.live) setPlaying(true); });
  $('messages').addEventListener('change', () => { view.dirty = true; });
  $('colour').addEventListener('change', () => {
    view.colour = $('colour').value === 'state' ? 'state' : Number($('colour').value);
    drawLegend();
    if (view.playing) setPlaying(true);
    else if (view.frame) fetchFrame(view.frame.tick);
  });
  const sc = $('scrubber');
  sc.addEventListener('input', () => {
    const wasPlaying = view.playing;
    if (wasPlaying) setPlaying(false);
    view.resumeAfterScrub = view.resumeAfterScrub || (wasPlaying && !view.info.live);
    fetchFrame(Number(sc.value));
  });
  sc.addEventListener('change', () => {
    if (view.resumeAfterScrub) {
      view.resumeAfterScrub = false;
      // Resume from the tick scrubbed to once it is shown.
      const wait = () => (view.fetching ? setTimeout(wait, 20) : setPlaying(true));
      wait();
    }
  });
  resize();
  requestAnimationFrame(loop);
  if (view.info.live) {
    $('speed').disabled = true;
    $('name').textContent = `live, DDS domain`;
    $('status').textContent = view.info.status || '';
    setPlaying(true);
    return;
  }
  $('name').textContent = view.info.name;
  setupColours();
  sc.min = String(view.info.first_tick);
  sc.max = String(view.info.last_tick);
  view.series = await (await fetch('api/timeseries')).json();
  buildMetrics();
  await fetchFrame(view.info.first_tick);
  document.body.dataset.ready = '1';
}

// For tests and tools: the transform, the frame drawn and the frame-time figures.
window.swarmView = {
  worldToCanvas,
  frame: () => view.frame,
  info: () => view.info,
  stats: () => {
    const s = view.stats;
    const summary = (a) => {
      if (!a.length) return null;
      const b = [...a].sort((x, y) => x - y);
      return { n: b.length, mean: b.reduce((p, q) => p + q, 0) / b.length,
               p50: b[Math.floor(b.length * 0.5)], p95: b[Math.floor(b.length * 0.95)], max: b[b.length - 1] };
    };
    return { framesReceived: s.framesReceived, framesDrawn: s.framesDrawn, parse_ms: summary(s.parse),
             draw_ms: summary(s.draw), interval_ms: summary(s.intervals) };
  },
  resetStats: () => {
    Object.assign(view.stats, { parse: [], draw: [], intervals: [], lastDraw: 0, framesReceived: 0, framesDrawn: 0 });
  },
};

start().catch((e) => { $('status').textContent = `error: ${e}`; });
