// Drives Debian's Chromium (never a downloaded browser) against a running radartrack dashboard,
// for tests/tests/dashboard.rs. Usage: node dashboard-check.js URL SCREENSHOT.png
//
// It talks to the Rust test with one JSON object per line on stdout:
//   {"step": "..."}          progress, for the test's failure message
//   {"want": "restart"}      asks the test to restart the server on the same address; the test
//                            answers with the line "restarted" on stdin
//   {"ok": true, ...}        at the end (exit code 0); {"ok": false, "error": "..."} and exit 1
'use strict';

const fs = require('fs');
const os = require('os');
const path = require('path');
const readline = require('readline');
const { chromium } = require('playwright-core');

const CHROMIUM = process.env.RADARTRACK_CHROMIUM || '/usr/bin/chromium';
// Chromium as root in a container: no sandbox, no GPU, nothing that talks to the outside.
const ARGS = [
  '--no-sandbox',
  '--disable-gpu',
  '--disable-quic',
  '--no-first-run',
  '--disable-background-networking',
  '--disable-component-update',
  '--disable-sync',
  '--disable-dev-shm-usage',
];
// Generous: CI runs this beside other test processes on two cores.
const WAIT_MS = 30000;
const POLL_MS = 100;

const [url, screenshotPath, soakArg] = process.argv.slice(2);
// Optional: keep browser a watching this many seconds after the checks (the soak of issue 8).
const soakS = Number(soakArg || 0);
if (!url || !screenshotPath) {
  console.error('usage: node dashboard-check.js URL SCREENSHOT.png');
  process.exit(2);
}

function say(obj) {
  process.stdout.write(JSON.stringify(obj) + '\n');
}

// Lines from the test on stdin.
const stdinLines = [];
let stdinWaiter = null;
readline.createInterface({ input: process.stdin }).on('line', (line) => {
  if (stdinWaiter) {
    const waiter = stdinWaiter;
    stdinWaiter = null;
    waiter(line);
  } else {
    stdinLines.push(line);
  }
});
function nextLine(timeoutMs) {
  return new Promise((resolve, reject) => {
    if (stdinLines.length) return resolve(stdinLines.shift());
    const timer = setTimeout(() => reject(new Error('the test did not answer in time')), timeoutMs);
    stdinWaiter = (line) => {
      clearTimeout(timer);
      resolve(line);
    };
  });
}

const browsers = [];
async function launch(name) {
  // A fresh profile per browser: two independent browsers, not two tabs of one.
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), `radartrack-chromium-${name}-`));
  const context = await chromium.launchPersistentContext(dir, {
    executablePath: CHROMIUM,
    headless: true,
    args: ARGS,
    viewport: { width: 1280, height: 1000 },
  });
  const page = context.pages()[0] || (await context.newPage());
  const errors = [];
  page.on('pageerror', (e) => errors.push(`${name}: ${e}`));
  page.on('console', (m) => {
    if (m.type() === 'error') errors.push(`${name}: console: ${m.text()}`);
  });
  const browser = { name, dir, context, page, errors };
  browsers.push(browser);
  return browser;
}

// What the page shows and what its plots hold.
function snapshot(page) {
  return page.evaluate(() => {
    const r = window.radartrack;
    if (!r) return null;
    const count = (a) => (a || []).filter((v) => v !== null && v !== undefined).length;
    const text = (id) => document.getElementById(id).textContent;
    const speed = r.plots.speed.data;
    const times = speed[0] || [];
    return {
      runId: r.state.runId,
      infoLoaded: r.state.info !== null,
      infoFailures: r.state.infoFailures,
      received: r.state.received,
      reconnects: r.state.reconnects,
      connection: r.state.connection,
      badEvents: r.state.badEvents,
      frameGaps: r.state.frameGaps,
      framesReportedDropped: r.state.framesReportedDropped,
      jsHeapBytes: performance.memory ? performance.memory.usedJSHeapSize : null,
      speedTimes: times.length,
      speedPhase: count(speed[1]),
      speedDoppler: count(speed[2]),
      speedTruth: count(speed[3]),
      firstTime: times.length ? times[0] : null,
      lastTime: times.length ? times[times.length - 1] : null,
      rangeBins: count(r.plots.range.data[1]),
      cloudStatic: count(r.plots.cloud.data[1]),
      cloudDynamic: count(r.plots.cloud.data[2]),
      lastFrame: r.state.lastEvent ? r.state.lastEvent.frame : null,
      truthVisible: !document.getElementById('truth-readout').hidden,
      errorPhase: count(r.plots.error.data[1]),
      errorDoppler: count(r.plots.error.data[2]),
      errorVisible: !document.getElementById('error-card').hidden,
      lastErrorPhase: r.state.errPhase.length ? r.state.errPhase[r.state.errPhase.length - 1] : null,
      lastEventErrorPhase: r.state.lastEvent && r.state.lastEvent.phase_speed_mps !== null && r.state.lastEvent.truth_speed_mps !== null
        ? (r.state.lastEvent.phase_speed_mps - r.state.lastEvent.truth_speed_mps) * 1000
        : null,
      binShown: text('doppler-bin-value'),
      sceneShown: text('scene-name'),
      sceneVisible: !document.getElementById('scene-banner').hidden,
      title: text('title'),
      shown: {
        frame: text('frame-value'),
        phase: text('phase-value'),
        doppler: text('doppler-value'),
        truth: text('truth-value'),
        frames: text('stat-frames'),
        packetsLost: text('stat-packets-lost'),
        latency: text('stat-latency'),
        connection: text('connection'),
      },
    };
  });
}

async function waitFor(browser, what, done) {
  const deadline = Date.now() + WAIT_MS;
  let last = null;
  for (;;) {
    last = await snapshot(browser.page);
    if (last && done(last)) return last;
    if (Date.now() > deadline) {
      throw new Error(`${browser.name}: timed out waiting until ${what}; last state ${JSON.stringify(last)}`);
    }
    await new Promise((r) => setTimeout(r, POLL_MS));
  }
}

function check(condition, message) {
  if (!condition) throw new Error(message);
}

const hasData = (s) =>
  s.connection === 'live' &&
  s.received >= 5 &&
  s.speedPhase >= 2 &&
  s.speedDoppler >= 2 &&
  s.rangeBins >= 2 &&
  s.cloudStatic + s.cloudDynamic >= 1;

async function main() {
  const a = await launch('a');
  say({ step: 'loading the page in browser a' });
  await a.page.goto(url, { waitUntil: 'load' });
  // The header comes from /info, fetched beside the event stream: it may land after the first events.
  const a1 = await waitFor(a, 'the plots hold points and /info has been read', (s) => hasData(s) && s.infoLoaded);
  // Speeds with mm/s resolution (three decimals of m/s): the phase method's sub-cm/s advantage shows.
  check(/^-?\d+\.\d{3}$/.test(a1.shown.phase), `phase speed shown as ${JSON.stringify(a1.shown.phase)}`);
  check(/^-?\d+\.\d{3}$/.test(a1.shown.doppler), `Doppler speed shown as ${JSON.stringify(a1.shown.doppler)}`);
  check(/^-?\d+\.\d{3}$/.test(a1.shown.truth), `true speed shown as ${JSON.stringify(a1.shown.truth)}`);
  check(/^\d+$/.test(a1.shown.frame), `frame shown as ${JSON.stringify(a1.shown.frame)}`);
  check(a1.truthVisible && a1.speedTruth >= 2, 'ground truth is neither shown nor plotted');
  check(a1.title === 'radartrack demo', `title shown as ${JSON.stringify(a1.title)}`);

  // The story (issue 17): each method's error against the truth in mm/s, the Doppler bin, the scene.
  say({ step: 'finding the error plot, the Doppler bin and the scene' });
  const ae = await waitFor(a, 'the error plot holds points', (s) => s.errorPhase >= 2 && s.errorDoppler >= 2);
  check(ae.errorVisible, 'the error plot is hidden although the truth is known');
  check(/^\d+\.\d$/.test(ae.binShown), `Doppler bin shown as ${JSON.stringify(ae.binShown)}`);
  check(ae.sceneVisible && ae.sceneShown === 'walk', `scene shown as ${JSON.stringify(ae.sceneShown)}`);
  const ae2 = await waitFor(a, 'the error plot is up to date', (s) => s.lastEventErrorPhase !== null && s.lastErrorPhase !== null);
  check(Math.abs(ae2.lastErrorPhase - ae2.lastEventErrorPhase) < 1e-9,
    `the error plot's last phase point ${ae2.lastErrorPhase} mm/s is not phase − truth ${ae2.lastEventErrorPhase} mm/s`);

  say({ step: 'waiting for the displayed values to update' });
  const a2 = await waitFor(a, 'the shown frame changes', (s) => s.shown.frame !== a1.shown.frame && s.received > a1.received);
  check(a2.speedTimes > a1.speedTimes, 'the speed plot did not grow');

  say({ step: 'opening browser b while a is connected' });
  const b = await launch('b');
  const aAtB = await snapshot(a.page);
  await b.page.goto(url, { waitUntil: 'load' });
  const b1 = await waitFor(b, 'the plots hold points', hasData);
  check(b1.firstTime < aAtB.lastTime, `b did not get the backlog: its first point at ${b1.firstTime} s, a was at ${aAtB.lastTime} s`);
  const aNow = await snapshot(a.page);
  await waitFor(a, 'a keeps updating beside b', (s) => s.lastFrame > aNow.lastFrame);
  await waitFor(b, 'b keeps updating beside a', (s) => s.lastFrame > b1.lastFrame);

  say({ step: 'reloading browser b' });
  const aAtReload = await snapshot(a.page);
  await b.page.reload({ waitUntil: 'load' });
  const b2 = await waitFor(b, 'the reloaded page holds points', hasData);
  check(b2.firstTime < aAtReload.lastTime, 'the reloaded page did not get the backlog');

  say({ step: 'restarting the server' });
  say({ want: 'restart' });
  const answer = await nextLine(30000);
  check(answer.trim() === 'restarted', `unexpected answer from the test: ${answer}`);
  for (const browser of [a, b]) {
    const before = browser === a ? a2 : b2;
    await waitFor(browser, 'the page reconnected by itself to the new run', (s) => s.runId !== before.runId && s.reconnects >= 1 && hasData(s));
  }

  say({ step: 'taking the screenshot' });
  await new Promise((r) => setTimeout(r, 1500));
  const final = await waitFor(a, 'the page is live', hasData);
  await a.page.screenshot({ path: screenshotPath, fullPage: true });
  const errors = browsers.flatMap((br) => br.errors);
  check(errors.length === 0, `page errors: ${errors.join('; ')}`);
  check(final.badEvents === 0, `${final.badEvents} events could not be parsed`);
  check(final.frameGaps === 0, `${final.frameGaps} frames never reached the page (and ${final.framesReportedDropped} the program reported dropping)`);
  const soak = soakS > 0 ? await soakWatch(a, soakS) : null;
  say({ ok: true, final, soak });
}

// Watches the page for `seconds`: it must stay live and miss no frame.
async function soakWatch(browser, seconds) {
  say({ step: 'soak', seconds });
  const start = await snapshot(browser.page);
  const endAt = Date.now() + seconds * 1000;
  let samples = 0;
  while (Date.now() < endAt) {
    await new Promise((r) => setTimeout(r, Math.min(5000, Math.max(0, endAt - Date.now()))));
    const s = await snapshot(browser.page);
    check(s.connection === 'live', `the page left the live state during the soak: ${JSON.stringify(s.shown)}`);
    samples += 1;
  }
  const end = await waitFor(browser, 'the page is live after the soak', hasData);
  check(end.frameGaps === 0, `${end.frameGaps} frames never reached the page during the soak`);
  check(end.lastFrame > start.lastFrame, 'no frame arrived during the soak');
  check(end.reconnects === start.reconnects, 'the page had to reconnect during the soak');
  const figures = {
    seconds,
    samples,
    frames_seen: end.received - start.received,
    first_frame: start.lastFrame,
    last_frame: end.lastFrame,
    js_heap_bytes_start: start.jsHeapBytes,
    js_heap_bytes_end: end.jsHeapBytes,
  };
  say({ step: 'soak done', figures });
  return figures;
}

async function closeAll() {
  for (const browser of browsers) {
    await browser.context.close().catch(() => {});
    fs.rmSync(browser.dir, { recursive: true, force: true });
  }
}

main()
  .then(async () => {
    await closeAll();
    process.exit(0);
  })
  .catch(async (error) => {
    const first = browsers[0];
    if (first) {
      const failurePath = screenshotPath.replace(/\.png$/, '-failure.png');
      await first.page.screenshot({ path: failurePath, fullPage: true }).catch(() => {});
    }
    say({ ok: false, error: String(error && error.stack ? error.stack : error) });
    await closeAll();
    process.exit(1);
  });
