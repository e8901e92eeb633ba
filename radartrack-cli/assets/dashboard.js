/* radartrack dashboard: reads /info, follows /events (Server-Sent Events), plots with uPlot.
 * No build step: this file is served as it is. The fields read are listed in
 * radartrack-cli/src/dashboard.rs ("Event fields"); absent values are null. */
(function () {
  'use strict';

  const HISTORY_LEN = 3000; // speed samples kept: 5 min at 10 frames/s
  const LATENCY_WINDOW = 100; // frames in the latency median/max
  const RENDER_INTERVAL_MS = 100; // plots are redrawn at most this often
  const RECONNECT_MS = 3000; // after the server refused the stream (EventSource gave up)
  const STALE_MS = 3000; // "no data for" shown after this

  const $ = (id) => document.getElementById(id);
  const css = (name) => getComputedStyle(document.documentElement).getPropertyValue(name).trim();
  const num = (v) => (typeof v === 'number' && Number.isFinite(v) ? v : null);
  const fmt = (v, digits) => {
    const n = num(v);
    return n === null ? '—' : n.toFixed(digits);
  };
  const setText = (id, text) => {
    const el = $(id);
    if (el && el.textContent !== text) el.textContent = text;
  };

  const state = {
    runId: null,
    info: null,
    infoFailures: 0, // /info requests that failed (each is retried after RECONNECT_MS)
    received: 0,
    badEvents: 0,
    frameGaps: 0, // frames missing between consecutive events of one run that the program did not report dropping
    framesReportedDropped: 0, // frames missing that the program reported dropping (estimator or feed behind)
    opens: 0,
    reconnects: 0,
    lastEvent: null,
    lastEventId: null,
    lastEventAt: 0,
    connection: 'connecting',
    time: [],
    phase: [],
    doppler: [],
    truth: [],
    errPhase: [], // mm/s, against the truth
    errDoppler: [],
    latencies: [],
    range: [[], []],
    cloud: [[], [], []],
    cloudRangeM: 10,
    truthShown: false,
  };

  /* ---- plots ---- */

  const PLOT_HEIGHT = 260;
  const widthOf = (el) => Math.max(240, Math.floor(el.clientWidth));
  const speedEl = $('speed-plot');
  const rangeEl = $('range-plot');
  const cloudEl = $('cloud-plot');
  const valueFmt = (digits) => (u, v) => (v == null ? '—' : v.toFixed(digits));

  const speedPlot = new uPlot({
    width: widthOf(speedEl),
    height: PLOT_HEIGHT,
    scales: { x: { time: false } },
    axes: [{ label: 'time (s)' }, { label: 'speed (m/s)' }],
    series: [
      { label: 'time (s)', value: valueFmt(1) },
      { label: 'phase', stroke: css('--phase'), width: 2, value: valueFmt(3) },
      { label: 'Doppler', stroke: css('--doppler'), width: 2, value: valueFmt(3) },
      { label: 'truth', stroke: css('--truth'), width: 1.5, dash: [6, 4], show: false, value: valueFmt(3) },
    ],
  }, [[], [], [], []], speedEl);

  const errorEl = $('error-plot');
  const errorPlot = new uPlot({
    width: widthOf(errorEl),
    height: PLOT_HEIGHT,
    scales: { x: { time: false } },
    axes: [{ label: 'time (s)' }, { label: 'error (mm/s)' }],
    series: [
      { label: 'time (s)', value: valueFmt(1) },
      { label: 'phase − truth', stroke: css('--phase'), width: 2, value: valueFmt(1) },
      { label: 'Doppler − truth', stroke: css('--doppler'), width: 2, value: valueFmt(1) },
    ],
  }, [[], [], []], errorEl);

  const rangePlot = new uPlot({
    width: widthOf(rangeEl),
    height: PLOT_HEIGHT,
    scales: { x: { time: false } },
    axes: [{ label: 'range (m)' }, { label: 'power (dB)' }],
    series: [
      { label: 'range (m)', value: valueFmt(2) },
      { label: 'power', stroke: css('--phase'), width: 1.5, fill: 'rgba(31, 111, 209, 0.12)', value: valueFmt(1) },
    ],
    legend: { show: false },
  }, [[], []], rangeEl);

  const noLine = () => null;
  const dotSeries = (label, color) => ({
    label,
    stroke: color,
    fill: color,
    paths: noLine,
    points: { show: true, size: 7, width: 1, stroke: color, fill: color },
    value: valueFmt(2),
  });
  const cloudPlot = new uPlot({
    width: widthOf(cloudEl),
    height: PLOT_HEIGHT,
    scales: {
      x: { time: false, range: () => [-state.cloudRangeM, state.cloudRangeM] },
      y: { range: () => [0, state.cloudRangeM] },
    },
    axes: [{ label: 'x, right (m)' }, { label: 'y, forward (m)' }],
    series: [{ label: 'x (m)', value: valueFmt(2) }, dotSeries('static', css('--static')), dotSeries('dynamic', css('--dynamic'))],
    legend: { show: false },
  }, [[], [], []], cloudEl);

  window.addEventListener('resize', () => {
    speedPlot.setSize({ width: widthOf(speedEl), height: PLOT_HEIGHT });
    rangePlot.setSize({ width: widthOf(rangeEl), height: PLOT_HEIGHT });
    cloudPlot.setSize({ width: widthOf(cloudEl), height: PLOT_HEIGHT });
    errorPlot.setSize({ width: widthOf(errorEl), height: PLOT_HEIGHT });
  });

  /* ---- data ---- */

  function resetData() {
    state.time = [];
    state.phase = [];
    state.doppler = [];
    state.truth = [];
    state.errPhase = [];
    state.errDoppler = [];
    state.latencies = [];
    state.range = [[], []];
    state.cloud = [[], [], []];
    state.lastEvent = null;
  }

  function ingest(ev) {
    state.received += 1;
    const frame = num(ev.frame);
    const previous = state.lastEvent ? num(state.lastEvent.frame) : null;
    if (frame !== null && previous !== null && frame > previous + 1) {
      // A frame the capture or the feed dropped (and counted) is not one lost on the way here.
      const dropped = (e) => (num(e.stats && e.stats.frames_dropped) ?? 0) + (num(e.stats && e.stats.updates_dropped) ?? 0);
      const missing = frame - previous - 1;
      const reported = Math.min(missing, Math.max(0, dropped(ev) - dropped(state.lastEvent)));
      state.framesReportedDropped += reported;
      state.frameGaps += missing - reported;
    }
    state.lastEvent = ev;
    state.lastEventAt = Date.now();
    const t = num(ev.timestamp_s) ?? num(ev.frame);
    if (t !== null) {
      const n = state.time.length;
      if (n > 0 && t < state.time[n - 1]) {
        // The source's clock went back (a new run without a new server): start the plot again.
        state.time = [];
        state.phase = [];
        state.doppler = [];
        state.truth = [];
        state.errPhase = [];
        state.errDoppler = [];
      }
      state.time.push(t);
      state.phase.push(num(ev.phase_speed_mps));
      state.doppler.push(num(ev.doppler_speed_mps));
      state.truth.push(num(ev.truth_speed_mps));
      const errMm = (v) => (num(v) === null || num(ev.truth_speed_mps) === null ? null : (v - ev.truth_speed_mps) * 1000);
      state.errPhase.push(errMm(ev.phase_speed_mps));
      state.errDoppler.push(errMm(ev.doppler_speed_mps));
      if (state.time.length > HISTORY_LEN) {
        state.errPhase.shift();
        state.errDoppler.shift();
        state.time.shift();
        state.phase.shift();
        state.doppler.shift();
        state.truth.shift();
      }
    }
    if (num(ev.truth_speed_mps) !== null) showTruth();
    const latency = num(ev.latency_ms);
    if (latency !== null) {
      state.latencies.push(latency);
      if (state.latencies.length > LATENCY_WINDOW) state.latencies.shift();
    }
    if (Array.isArray(ev.range_profile_db)) {
      const binM = num(ev.range_bin_m) ?? 1;
      const db = ev.range_profile_db.map(num);
      state.range = [db.map((_, i) => i * binM), db];
      if (db.length > 1) state.cloudRangeM = binM * db.length;
    }
    if (Array.isArray(ev.points)) {
      const pts = ev.points
        .filter((p) => p && num(p.x_m) !== null && num(p.y_m) !== null)
        .sort((a, b) => a.x_m - b.x_m);
      state.cloud = [
        pts.map((p) => p.x_m),
        pts.map((p) => (p.static ? p.y_m : null)),
        pts.map((p) => (p.static ? null : p.y_m)),
      ];
      if (state.range[0].length < 2 && pts.length > 0) {
        const far = Math.max(...pts.map((p) => Math.max(Math.abs(p.x_m), p.y_m)));
        state.cloudRangeM = Math.max(5, Math.ceil(far * 1.2));
      }
    }
    scheduleRender();
  }

  function showTruth() {
    if (state.truthShown) return;
    state.truthShown = true;
    speedPlot.setSeries(3, { show: true });
    $('truth-readout').hidden = false;
    $('error-card').hidden = false;
    errorPlot.setSize({ width: widthOf(errorEl), height: PLOT_HEIGHT });
  }

  /* ---- rendering ---- */

  /* An event is drawn at once, and then at most every RENDER_INTERVAL_MS. An event leaves the
   * program just after its frame's estimate, when the host has the most time before the next frame;
   * waiting the interval before drawing would draw just as the next frame is being estimated, which
   * on the radar's own machine delayed that estimate (issue 15). Events that come faster (the
   * backlog at connection) are drawn together. */
  let renderTimer = null;
  let lastRenderAt = -Infinity;
  function scheduleRender() {
    if (renderTimer !== null) return;
    const waitMs = Math.max(0, lastRenderAt + RENDER_INTERVAL_MS - performance.now());
    renderTimer = setTimeout(render, waitMs);
  }

  function render() {
    renderTimer = null;
    lastRenderAt = performance.now();
    speedPlot.setData([state.time, state.phase, state.doppler, state.truth]);
    rangePlot.setData(state.range);
    cloudPlot.setData(state.cloud);
    errorPlot.setData([state.time, state.errPhase, state.errDoppler]);
    renderReadouts();
  }

  function renderReadouts() {
    const ev = state.lastEvent || {};
    setText('phase-value', fmt(ev.phase_speed_mps, 3));
    setText('phase-sigma', fmt(ev.phase_sigma_mps, 4));
    setText('doppler-value', fmt(ev.doppler_speed_mps, 3));
    setText('doppler-sigma', fmt(ev.doppler_sigma_mps, 4));
    setText('truth-value', fmt(ev.truth_speed_mps, 3));
    setText('heading-value', fmt(ev.heading_deg, 1));
    setText('frame-value', num(ev.frame) === null ? '—' : String(ev.frame));
    setText('doppler-bin-value', num(ev.doppler_bin_mps) === null ? '—' : (ev.doppler_bin_mps * 1000).toFixed(1));
    const lastOf = (a) => (a.length ? a[a.length - 1] : null);
    setText('phase-error-value', fmt(lastOf(state.errPhase), 1));
    setText('doppler-error-value', fmt(lastOf(state.errDoppler), 1));
    $('scene-banner').hidden = typeof ev.scene !== 'string';
    if (typeof ev.scene === 'string') {
      setText('scene-name', ev.scene);
      setText('scene-note', typeof ev.scene_note === 'string' ? ev.scene_note : '');
    }
    $('complete-badge').hidden = ev.complete !== false;
    const stats = ev.stats || {};
    setText('stat-frames', fmt(stats.frames, 0));
    setText('stat-incomplete', fmt(stats.incomplete_frames, 0));
    setText('stat-packets-lost', fmt(stats.packets_lost, 0));
    setText('stat-frames-dropped', fmt(stats.frames_dropped, 0));
    setText('stat-latency', fmt(ev.latency_ms, 1));
    const sorted = state.latencies.slice().sort((a, b) => a - b);
    setText('stat-latency-median', sorted.length ? sorted[Math.floor(sorted.length / 2)].toFixed(1) : '—');
    setText('stat-latency-max', sorted.length ? sorted[sorted.length - 1].toFixed(1) : '—');
    setText('stat-static', fmt(ev.static_points, 0));
    setText('stat-dynamic', fmt(ev.dynamic_points, 0));
    setText('stat-received', String(state.received));
    setText('stat-reconnects', String(state.reconnects));
  }

  function setConnection(kind, text) {
    state.connection = kind;
    const el = $('connection');
    el.className = 'connection ' + kind;
    el.textContent = text;
  }

  setInterval(() => {
    if (state.connection !== 'live' || state.lastEventAt === 0) return;
    const ageMs = Date.now() - state.lastEventAt;
    setText('connection', ageMs > STALE_MS ? 'live, no data for ' + Math.round(ageMs / 1000) + ' s' : 'live');
  }, 1000);

  /* ---- server ---- */

  function loadInfo() {
    fetch('/info', { cache: 'no-store' })
      .then((r) => (r.ok ? r.json() : Promise.reject(new Error('status ' + r.status))))
      .then((info) => {
        state.info = info;
        setText('title', info.title || 'radartrack');
        setText('source', info.source || '');
        document.title = info.title || 'radartrack';
        if (info.truth_available) showTruth();
      })
      .catch(() => {
        // The page works without the header text meanwhile; a busy or restarting server is asked again.
        state.infoFailures += 1;
        setTimeout(() => {
          if (state.info === null) loadInfo();
        }, RECONNECT_MS);
      });
  }

  function connect() {
    setConnection('connecting', 'connecting…');
    const source = new EventSource('/events');
    source.addEventListener('open', () => {
      state.opens += 1;
      if (state.opens > 1) state.reconnects += 1;
      setConnection('live', 'live');
      renderReadouts();
    });
    source.addEventListener('hello', (m) => {
      let hello;
      try {
        hello = JSON.parse(m.data);
      } catch (e) {
        return;
      }
      if (hello.run_id !== state.runId) {
        // A new run (first load, or the program was restarted): its backlog follows.
        if (state.runId !== null) resetData();
        state.runId = hello.run_id;
        loadInfo();
        scheduleRender();
      }
    });
    source.addEventListener('message', (m) => {
      let ev;
      try {
        ev = JSON.parse(m.data);
      } catch (e) {
        state.badEvents += 1;
        return;
      }
      if (ev === null || typeof ev !== 'object') {
        state.badEvents += 1;
        return;
      }
      state.lastEventId = m.lastEventId;
      ingest(ev);
    });
    source.addEventListener('error', () => {
      if (source.readyState === EventSource.CLOSED) {
        // Refused (e.g. 503 when full): EventSource does not retry by itself, so we do.
        setConnection('lost', 'disconnected, retrying…');
        source.close();
        setTimeout(connect, RECONNECT_MS);
      } else {
        setConnection('connecting', 'reconnecting…');
      }
    });
  }

  window.radartrack = { state, plots: { speed: speedPlot, range: rangePlot, cloud: cloudPlot, error: errorPlot } };
  loadInfo();
  connect();
})();
