#!/usr/bin/env node
// End-to-end tests of `swarm view` in a real browser: Debian's chromium, headless, driven by
// playwright-core (from the project's node_modules). Run by CTest through run_browser_test.sh.
//
//   node view_browser_test.js replay --swarm BIN/swarm --source SRC --out DIR
//   node view_browser_test.js live   --swarm BIN/swarm --source SRC --out DIR --domain D
//   node view_browser_test.js bench  --swarm BIN/swarm --source SRC --out DIR [--robots 1000]
//
// replay: records a run, opens `swarm view RUN_DIR`, checks that robots are drawn where the
// recording puts them (canvas pixels at known poses, in the colour the legend gives their
// state), that moving the scrubber changes the time and the positions, that play advances and
// that the message lines toggle; saves DIR/view_replay.png.
// live: starts `swarm view --live --domain D`, then a 10-agent `swarm launch --record` on D,
// checks the page follows it (time advances, 10 robots) and, once the launch is over, that
// the frames the page showed are the launch's recorded poses; saves DIR/view_live.png.
// bench: frame times in the browser while a recording of many robots plays (prints figures).
// Exit 0: passed; 1: failed (the reason on stderr); 77: cannot run here (the reason).
'use strict';

const { spawn, spawnSync } = require('child_process');
const fs = require('fs');
const path = require('path');

const mode = process.argv[2];
const opts = {};
for (let i = 3; i + 1 < process.argv.length; i += 2) opts[process.argv[i].replace(/^--/, '')] = process.argv[i + 1];
const swarm = opts.swarm;
const source = opts.source;
const out = path.resolve(opts.out || 'view-test');
const chromiumPath = opts.chromium || '/usr/bin/chromium';

function skip(why) {
  console.log(`SKIPPED: ${why}`);
  process.exit(77);
}
function fail(why) {
  console.error(`FAILED: ${why}`);
  cleanup();
  process.exit(1);
}
function check(cond, what) {
  if (!cond) fail(what);
  console.log(`ok: ${what}`);
}

let chromiumLib;
try {
  chromiumLib = require(path.join(source, 'node_modules', 'playwright-core')).chromium;
} catch (e) {
  skip(`playwright-core is not in ${source}/node_modules (deploy/install_deps.sh installs it)`);
}
if (!fs.existsSync(chromiumPath)) skip(`${chromiumPath} not found (deploy/install_deps.sh installs chromium)`);
if (!swarm || !fs.existsSync(swarm)) fail(`swarm binary not found: ${swarm}`);

// ---- processes this test started (killed by pid only) ------------------------------------------

const children = [];
let browser = null;
function cleanup() {
  for (const c of children) {
    if (c.exitCode === null && c.signalCode === null) {
      try { process.kill(c.pid, 'SIGTERM'); } catch (e) { /* gone */ }
    }
  }
}
process.on('exit', cleanup);

function start(args, name) {
  const log = fs.openSync(path.join(out, `${name}.log`), 'w');
  const child = spawn(args[0], args.slice(1), { cwd: source, stdio: ['ignore', 'pipe', log] });
  child.stdoutText = '';
  child.stdout.on('data', (d) => { child.stdoutText += d.toString(); fs.appendFileSync(path.join(out, `${name}.log`), d); });
  child.exited = new Promise((resolve) => child.on('exit', (code, sig) => resolve(code === null ? sig : code)));
  children.push(child);
  return child;
}

async function viewerUrl(child) {
  const t0 = Date.now();
  while (Date.now() - t0 < 30000) {
    const m = child.stdoutText.match(/swarm view: (http:\/\/127\.0\.0\.1:\d+\/)/);
    if (m) return m[1];
    if (child.exitCode !== null) fail(`swarm view exited (${child.exitCode}) before printing its URL`);
    await sleep(50);
  }
  fail('swarm view printed no URL within 30 s');
}

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

async function waitFor(fn, what, timeoutMs = 30000) {
  const t0 = Date.now();
  for (;;) {
    const v = await fn();
    if (v) return v;
    if (Date.now() - t0 > timeoutMs) fail(`timed out after ${timeoutMs / 1000} s waiting for ${what}`);
    await sleep(100);
  }
}

// ---- the recording, read independently of the viewer -------------------------------------------

// The recording's poses from its CSV form (`swarm export --csv` when --record wrote only
// recording.mcap): the test's own reading, independent of the viewer's.
function readRecording(dir) {
  if (!fs.existsSync(path.join(dir, 'recording.csv'))) runSwarm(['export', dir, '--csv'], 'swarm export --csv');
  const lines = fs.readFileSync(path.join(dir, 'recording.csv'), 'utf8').trim().split('\n');
  const header = lines[0].split(',');
  const col = Object.fromEntries(header.map((h, i) => [h, i]));
  const ticks = new Map();
  for (let i = 1; i < lines.length; ++i) {
    const c = lines[i].split(',');
    const t = Number(c[col.tick]);
    if (!ticks.has(t)) ticks.set(t, []);
    ticks.get(t)[Number(c[col.robot])] = {
      x: Number(c[col.x_m]), y: Number(c[col.y_m]), theta: Number(c[col.theta_rad]), state: c[col.state],
    };
  }
  return ticks;
}

function runSwarm(args, what) {
  const r = spawnSync(swarm, args, { cwd: source, encoding: 'utf8' });
  if (r.status !== 0) fail(`${what} failed (exit ${r.status}): ${r.stderr}`);
}

// ---- pixel checks ------------------------------------------------------------------------------

// The canvas pixel (device pixels, RGB) at world point (x, y), by the transform the canvas
// states (CSS pixels of the origin, per metre).
async function pixelAt(page, x, y) {
  return page.evaluate(([wx, wy]) => {
    const c = document.getElementById('arena');
    const dpr = window.devicePixelRatio || 1;
    const px = (Number(c.dataset.x0) + wx * Number(c.dataset.scale)) * dpr;
    const py = (Number(c.dataset.y0) - wy * Number(c.dataset.scale)) * dpr;
    const d = c.getContext('2d').getImageData(Math.round(px), Math.round(py), 1, 1).data;
    return [d[0], d[1], d[2]];
  }, [x, y]);
}

function hexRgb(h) {
  const v = parseInt(h.slice(1), 16);
  return [(v >> 16) & 255, (v >> 8) & 255, v & 255];
}
const close = (a, b) => Math.abs(a[0] - b[0]) + Math.abs(a[1] - b[1]) + Math.abs(a[2] - b[2]) <= 24;

// Robots of `poses` at least `gap` m from every other robot and from the nest and sources
// (so nothing else is drawn over their body), at most `count` of them.
function isolated(poses, info, gap, count) {
  const picked = [];
  poses.forEach((p, i) => {
    const near = poses.some((q, j) => j !== i && Math.hypot(p.x - q.x, p.y - q.y) < gap);
    const onFloor = [info.nest, ...info.sources].some((a) => Math.hypot(p.x - a.x_m, p.y - a.y_m) < a.radius_m + gap);
    if (!near && !onFloor && picked.length < count) picked.push(i);
  });
  return picked;
}

// Checks that each chosen robot of `poses` is drawn at its pose in its state's colour: the
// pixel half a radius behind its centre (away from the heading line).
async function checkDrawnAt(page, poses, ids, info, label) {
  const colours = await page.evaluate(() => Object.fromEntries(
    [...document.querySelectorAll('#legend .legend-state')].map((d) => [d.dataset.state, d.dataset.colour])));
  const r = info.robot_radius_m;
  for (const i of ids) {
    const p = poses[i];
    const bx = p.x - 0.5 * r * Math.cos(p.theta);
    const by = p.y - 0.5 * r * Math.sin(p.theta);
    const got = await pixelAt(page, bx, by);
    const want = hexRgb(colours[p.state]);
    if (!close(got, want)) {
      fail(`${label}: robot ${i} at (${p.x.toFixed(3)}, ${p.y.toFixed(3)}) state ${p.state}: pixel ${got} is not its colour ${want}`);
    }
  }
  console.log(`ok: ${label}: ${ids.length} robots drawn at their recorded poses in their states' colours`);
}

async function openBrowser() {
  browser = await chromiumLib.launch({
    executablePath: chromiumPath,
    headless: true,
    args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking',
      '--disable-component-update', '--disable-sync', '--disable-dev-shm-usage'],
  });
  const page = await browser.newPage({ viewport: { width: 1280, height: 820 } });
  page.on('pageerror', (e) => fail(`page error: ${e}`));
  return page;
}

const pageTick = (page) => page.evaluate(() => Number(document.getElementById('time').dataset.tick));

// ---- replay ------------------------------------------------------------------------------------

async function replay() {
  const run = path.join(out, 'replay_run');
  fs.rmSync(run, { recursive: true, force: true });
  runSwarm(['run', 'scenarios/random_walk.yaml', '--set', 'robots.count=30', '--set', 'robots.placement.radius_m=2.5', '--duration', '20', '--seed', '3',
    '--record', '--out', run], 'swarm run --record');
  const rec = readRecording(run);
  const viewer = start([swarm, 'view', run], 'replay_viewer');
  const url = await viewerUrl(viewer);
  check(/^http:\/\/127\.0\.0\.1:\d+\/$/.test(url), `swarm view printed its URL ${url} (127.0.0.1, a free port)`);
  const page = await openBrowser();
  await page.goto(url);
  await page.waitForSelector('body[data-ready="1"]', { timeout: 30000 });
  const info = await page.evaluate(() => window.swarmView.info());
  check(info.robots === 30 && info.first_tick === 0 && info.last_tick === 200, 'the page knows the run: 30 robots, ticks 0..200');
  check(await pageTick(page) === 0, 'the page opens at tick 0');
  check((await page.textContent('#time')).includes('t = 0.0 s'), 'the time label says t = 0.0 s');
  await page.uncheck('#messages');
  await sleep(200);
  const ids0 = isolated(rec.get(0), info, 3 * info.robot_radius_m, 8);
  check(ids0.length >= 4, `at least 4 isolated robots at tick 0 to check (${ids0.length})`);
  await checkDrawnAt(page, rec.get(0), ids0, info, 'tick 0');

  // The scrubber: a click at 3/4 of its width.
  const box = await page.locator('#scrubber').boundingBox();
  await page.mouse.click(box.x + box.width * 0.75, box.y + box.height / 2);
  const t1 = await waitFor(async () => { const t = await pageTick(page); return t > 100 ? t : 0; }, 'the scrubbed frame');
  await sleep(300);
  const label = await page.textContent('#time');
  check(label.includes(`t = ${(t1 * 0.1).toFixed(1)} s`) && label.includes(`tick ${t1}`), `the scrubber moved time to tick ${t1} (${label})`);
  const poses1 = rec.get(t1);
  const moved = ids0.filter((i) => Math.hypot(poses1[i].x - rec.get(0)[i].x, poses1[i].y - rec.get(0)[i].y) > 0.2);
  check(moved.length > 0, `robots moved between tick 0 and ${t1} in the recording (${moved.length} checked ones)`);
  const ids1 = isolated(poses1, info, 3 * info.robot_radius_m, 8);
  await checkDrawnAt(page, poses1, ids1, info, `tick ${t1}`);
  // Where a robot was at tick 0 and no robot is now, the floor shows.
  const gone = moved.filter((i) => poses1.every((q) => Math.hypot(q.x - rec.get(0)[i].x, q.y - rec.get(0)[i].y) > 3 * info.robot_radius_m));
  for (const i of gone) {
    const p = rec.get(0)[i];
    const px = await pixelAt(page, p.x - 0.5 * info.robot_radius_m * Math.cos(p.theta), p.y - 0.5 * info.robot_radius_m * Math.sin(p.theta));
    if (close(px, [255, 255, 255]) === false) fail(`robot ${i}'s place at tick 0 is not floor at tick ${t1}: ${px}`);
  }
  check(gone.length > 0, `${gone.length} places robots left show the floor again`);

  // Message lines: the frame has deliveries and turning them on changes the drawing.
  const msgs = await page.evaluate(() => window.swarmView.frame().msgs.length / 2);
  const snap = () => page.evaluate(() => {
    const c = document.getElementById('arena');
    return Array.from(c.getContext('2d').getImageData(0, 0, c.width, c.height).data.filter((_, i) => i % 16 === 0));
  });
  const off = await snap();
  await page.check('#messages');
  await sleep(300);
  const on = await snap();
  const changed = off.reduce((n, v, i) => n + (v !== on[i] ? 1 : 0), 0);
  check(msgs > 0 && changed > 0, `${msgs} messages delivered at tick ${t1} are drawn as lines (${changed} sampled values changed)`);

  // Play: time advances; pause: it stops.
  // At 1x (10 ticks/s) the 49 ticks left take 4.9 s: a loaded machine's late timers do not run
  // the playback to its end.
  await page.selectOption('#speed', '1');
  await page.click('#play');
  await sleep(1500);
  await page.click('#play');
  const t2 = await pageTick(page);
  check(t2 > t1 + 5 && t2 < info.last_tick, `play at 1x advanced from tick ${t1} to ${t2} in 1.5 s`);
  await sleep(500);
  check(await pageTick(page) === t2, 'pause holds the frame');
  const rowsShown = await page.evaluate(() => document.querySelectorAll('#metrics .metric').length);
  check(rowsShown >= 3, `the metrics panel plots the run's time series (${rowsShown} columns)`);
  await page.screenshot({ path: path.join(out, 'view_replay.png') });
  console.log(`screenshot: ${path.join(out, 'view_replay.png')}`);
  await browser.close();
  process.kill(viewer.pid, 'SIGTERM');
  const code = await viewer.exited;
  check(code === 0, `swarm view exits 0 on SIGTERM (${code})`);
}

// ---- live --------------------------------------------------------------------------------------

async function live() {
  const domain = opts.domain;
  if (!domain) fail('live needs --domain');
  const run = path.join(out, 'live_run');
  fs.rmSync(run, { recursive: true, force: true });
  const viewer = start([swarm, 'view', '--live', '--domain', domain], 'live_viewer');
  const url = await viewerUrl(viewer);
  const page = await openBrowser();
  await page.goto(url);
  await page.waitForSelector('#status');
  const launch = start([swarm, 'launch', 'scenarios/random_walk.yaml', '--set', 'robots.count=10', '--set', 'clock.mode=realtime',
    '--duration', '25', '--seed', '5', '--record', '--domain', domain, '--out', run], 'live_launch');
  await waitFor(async () => {
    const status = await page.textContent('#status');
    if (status.startsWith('error')) fail(`the page says: ${status}`);
    return page.evaluate(() => document.body.dataset.ready === '1');
  }, 'the first live frame on the page', 90000);
  const seen = [];  // frames the page showed: tick -> poses
  const grab = async () => {
    const f = await page.evaluate(() => window.swarmView.frame());
    seen.push(f);
    return f;
  };
  const f1 = await grab();
  check(f1.x.length === 10, `the page follows the launch: ${f1.x.length} robots at tick ${f1.tick}`);
  const info = await page.evaluate(() => window.swarmView.info());
  check(info.live === true && info.robots === 10, 'the page says live, 10 robots');
  await sleep(2000);
  const f2 = await grab();
  check(f2.tick > f1.tick, `time advances live: tick ${f1.tick} -> ${f2.tick}`);
  const label = await page.textContent('#time');
  check(label.includes(`tick ${f2.tick}`) || Number(await pageTick(page)) >= f2.tick, `the time label follows (${label})`);
  await sleep(1500);
  await grab();
  await page.screenshot({ path: path.join(out, 'view_live.png') });
  console.log(`screenshot: ${path.join(out, 'view_live.png')}`);
  const metrics = await page.evaluate(() => document.querySelectorAll('#metrics .metric').length);
  check(metrics >= 3, `the metrics panel plots the live metrics (${metrics} columns)`);
  const code = await Promise.race([launch.exited, sleep(120000).then(() => 'timeout')]);
  check(code === 0, `the launch ended normally (${code})`);
  // What the page drew live is what the launch recorded.
  const rec = readRecording(run);
  for (const f of seen) {
    const poses = rec.get(f.tick);
    if (!poses) fail(`tick ${f.tick} is not in the launch's recording`);
    for (let i = 0; i < 10; ++i) {
      if (Math.abs(poses[i].x - f.x[i]) > 0.0011 || Math.abs(poses[i].y - f.y[i]) > 0.0011) {
        fail(`tick ${f.tick} robot ${i}: page (${f.x[i]}, ${f.y[i]}) but recorded (${poses[i].x}, ${poses[i].y})`);
      }
    }
  }
  check(true, `the ${seen.length} frames the page showed live are the launch's recorded poses (ticks ${seen.map((f) => f.tick).join(', ')})`);
  // The poses it shows are drawn where they are.
  const last = await page.evaluate(() => window.swarmView.frame());
  await page.uncheck('#messages');
  await sleep(300);
  const poses = last.x.map((x, i) => ({ x, y: last.y[i], theta: last.th[i], state: info.states[last.s[i]] }));
  await checkDrawnAt(page, poses, isolated(poses, info, 3 * info.robot_radius_m, 10), info, `live tick ${last.tick}`);
  await browser.close();
  process.kill(viewer.pid, 'SIGTERM');
  const vcode = await viewer.exited;
  check(vcode === 0, `swarm view --live exits 0 on SIGTERM (${vcode})`);
  const base = 7400 + 1000 * Number(domain);  // the domain's RTPS ports: base .. base + 999
  const left = fs.readdirSync('/dev/shm').filter((n) => {
    const port = n.match(/^fastrtps_port(\d+)/);
    return n.includes(`swarmsim_domain${domain}_`) || (port && Number(port[1]) >= base && Number(port[1]) < base + 1000);
  });
  check(left.length === 0, `nothing of domain ${domain} is left in /dev/shm (${left.join(' ')})`);
}

// ---- bench -------------------------------------------------------------------------------------

async function bench() {
  const robots = Number(opts.robots || 1000);
  const run = path.join(out, `bench_run_${robots}`);
  if (!fs.existsSync(path.join(run, 'recording.csv'))) {
    runSwarm(['run', 'scenarios/random_walk.yaml', '--set', `robots.count=${robots}`, '--set', 'arena.radius_m=12',
      '--set', 'robots.placement.radius_m=10', '--duration', '60', '--threads', '2', '--record', '--out', run], 'swarm run --record');
  }
  const viewer = start([swarm, 'view', run], 'bench_viewer');
  const url = await viewerUrl(viewer);
  const page = await openBrowser();
  await page.goto(url);
  await page.waitForSelector('body[data-ready="1"]', { timeout: 120000 });
  const results = {};
  for (const speed of ['1', '4']) {
    await page.evaluate(() => window.swarmView.resetStats());
    await page.selectOption('#speed', speed);
    await page.click('#play');
    await sleep(10000);
    await page.click('#play');
    results[`${speed}x`] = await page.evaluate(() => window.swarmView.stats());
    // back to the start for the next speed
    const box = await page.locator('#scrubber').boundingBox();
    await page.mouse.click(box.x + 2, box.y + box.height / 2);
    await sleep(500);
  }
  await page.screenshot({ path: path.join(out, `view_bench_${robots}.png`) });
  const fmt = (s) => (s ? `mean ${s.mean.toFixed(2)} p95 ${s.p95.toFixed(2)} max ${s.max.toFixed(2)}` : '-');
  console.log(`swarm view frame times, ${robots} robots, headless chromium (${await browser.version()}), ms:`);
  for (const [k, s] of Object.entries(results)) {
    const fps = s.interval_ms ? 1000 / s.interval_ms.mean : 0;
    console.log(`  ${k}: frames received ${s.framesReceived}, drawn ${s.framesDrawn} (${fps.toFixed(1)} fps); ` +
      `parse ${fmt(s.parse_ms)}; draw ${fmt(s.draw_ms)}; interval ${fmt(s.interval_ms)}`);
  }
  fs.writeFileSync(path.join(out, `view_bench_${robots}.json`), JSON.stringify(results, null, 2));
  await browser.close();
  process.kill(viewer.pid, 'SIGTERM');
  await viewer.exited;
}

(async () => {
  fs.mkdirSync(out, { recursive: true });
  if (mode === 'replay') await replay();
  else if (mode === 'live') await live();
  else if (mode === 'bench') await bench();
  else fail(`unknown mode ${mode} (replay, live or bench)`);
  console.log('PASSED');
  process.exit(0);
})().catch((e) => fail(e.stack || String(e)));
