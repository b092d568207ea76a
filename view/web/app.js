// d3p view: the page. Everything comes from the JSON API of the d3p binary that served it
// (docs/view.md); nothing is fetched from elsewhere. Plots use uPlot when the binary embeds it
// (make deps), else the small canvas plotter below (also chosen with #...?plotlib=builtin).
'use strict';

const PALETTE = ['#1f77b4', '#ff7f0e', '#2ca02c', '#d62728', '#9467bd', '#8c564b'];
const FLAG_COLORS = ['#e53935', '#fb8c00', '#8e24aa', '#3949ab', '#00897b', '#6d4c41', '#c0ca33'];
const state = { info: null, useUplot: false, timers: [], keyHandler: null };

// ---- small helpers ----
function el(tag, attrs, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (k === 'class') e.className = v;
    else if (k === 'text') e.textContent = v;
    else if (k.startsWith('on')) e.addEventListener(k.slice(2), v);
    else e.setAttribute(k, v);
  }
  for (const c of children) if (c != null) e.append(c);
  return e;
}
async function api(path) {
  const r = await fetch(path);
  const body = await r.json().catch(() => ({}));
  if (!r.ok) throw new Error(body.error || (path + ': HTTP ' + r.status));
  return body;
}
function fmt(v, digits = 4) {
  if (v === null || v === undefined) return '-';
  if (typeof v !== 'number') return String(v);
  if (Number.isInteger(v)) return String(v);
  return Math.abs(v) >= 1e4 || (Math.abs(v) < 1e-3 && v !== 0) ? v.toExponential(3) : v.toFixed(digits);
}
function hashParts() {
  const h = location.hash.replace(/^#/, '') || '/';
  const [path, query] = h.split('?');
  return { parts: path.split('/').filter(Boolean), params: new URLSearchParams(query || '') };
}
function later(fn, ms) { const id = setTimeout(fn, ms); state.timers.push(id); return id; }
function clearPage() {
  for (const id of state.timers) clearTimeout(id);
  state.timers = [];
  if (state.keyHandler) document.removeEventListener('keydown', state.keyHandler);
  state.keyHandler = null;
  const main = document.getElementById('main');
  main.replaceChildren();
  return main;
}
function successText(s) { return s === 1 ? 'yes' : s === 0 ? 'no' : '?'; }
function loadScript(src) {
  return new Promise((ok, fail) => {
    const s = el('script', { src });
    s.onload = ok; s.onerror = () => fail(new Error(src + ' did not load'));
    document.head.append(s);
  });
}

// ---- charts: uPlot or the built-in canvas plotter, one interface ----
// makeChart(parent, {title, xs, series: [{label, ys}], width, height, xLabel})
// returns {setCursor(i), setData(xs, ysList), root}; the root carries the cursor's frame and
// the plotted values at it (data-cursor-frame, data-cursor-values) for readers and tests.
function niceTicks(lo, hi, n) {
  if (!(hi > lo)) { hi = lo + 1; lo = lo - 1; }
  const raw = (hi - lo) / n, mag = Math.pow(10, Math.floor(Math.log10(raw)));
  const step = [1, 2, 5, 10].map(m => m * mag).find(s => s >= raw) || raw;
  const ticks = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + step * 1e-9; v += step) ticks.push(+v.toPrecision(12));
  return ticks;
}
function builtinChart(box, opt) {
  const W = opt.width, H = opt.height, L = 48, R = 8, T = 8, B = 22;
  const canvas = el('canvas', { width: W, height: H, class: 'builtin-plot' });
  box.append(canvas);
  const c = { xs: opt.xs, ys: opt.series.map(s => s.ys), cursor: -1 };
  function draw() {
    const g = canvas.getContext('2d');
    g.fillStyle = '#fff'; g.fillRect(0, 0, W, H);
    let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
    for (const x of c.xs) if (Number.isFinite(x)) { x0 = Math.min(x0, x); x1 = Math.max(x1, x); }
    for (const ys of c.ys) for (const y of ys) if (Number.isFinite(y)) { y0 = Math.min(y0, y); y1 = Math.max(y1, y); }
    if (!Number.isFinite(x0)) { x0 = 0; x1 = 1; }
    if (!Number.isFinite(y0)) { y0 = 0; y1 = 1; }
    if (x1 === x0) x1 = x0 + 1;
    if (y1 === y0) { y0 -= 0.5; y1 += 0.5; }
    const pad = (y1 - y0) * 0.05; y0 -= pad; y1 += pad;
    const px = x => L + (x - x0) / (x1 - x0) * (W - L - R);
    const py = y => T + (1 - (y - y0) / (y1 - y0)) * (H - T - B);
    g.strokeStyle = '#000'; g.lineWidth = 1; g.strokeRect(L, T, W - L - R, H - T - B);
    g.fillStyle = '#333'; g.font = '10px sans-serif';
    g.textAlign = 'right'; g.textBaseline = 'middle';
    for (const v of niceTicks(y0, y1, 4)) { g.fillText(String(+v.toPrecision(4)), L - 3, py(v)); g.fillRect(L - 3, py(v), 3, 1); }
    g.textAlign = 'center'; g.textBaseline = 'top';
    for (const v of niceTicks(x0, x1, 5)) { g.fillText(String(+v.toPrecision(4)), px(v), H - B + 3); g.fillRect(px(v), H - B, 1, 3); }
    c.ys.forEach((ys, k) => {
      g.strokeStyle = PALETTE[k % PALETTE.length]; g.lineWidth = 1.5; g.beginPath();
      let pen = false;
      ys.forEach((y, i) => {
        if (!Number.isFinite(y) || !Number.isFinite(c.xs[i])) { pen = false; return; }
        if (pen) g.lineTo(px(c.xs[i]), py(y)); else g.moveTo(px(c.xs[i]), py(y));
        pen = true;
      });
      g.stroke();
      if (ys.length <= 40) {
        g.fillStyle = PALETTE[k % PALETTE.length];
        ys.forEach((y, i) => {
          if (Number.isFinite(y) && Number.isFinite(c.xs[i])) g.fillRect(px(c.xs[i]) - 2, py(y) - 2, 4, 4);
        });
      }
    });
    g.textAlign = 'left'; g.textBaseline = 'top';
    opt.series.forEach((s, k) => {
      g.fillStyle = PALETTE[k % PALETTE.length]; g.fillRect(L + 6 + k * 70, T + 4, 10, 3);
      g.fillStyle = '#333'; g.fillText(s.label, L + 20 + k * 70, T + 1);
    });
    if (c.cursor >= 0 && c.cursor < c.xs.length) {
      g.strokeStyle = '#000'; g.setLineDash([3, 2]); g.beginPath();
      g.moveTo(px(c.xs[c.cursor]), T); g.lineTo(px(c.xs[c.cursor]), H - B); g.stroke(); g.setLineDash([]);
    }
  }
  draw();
  return { draw, set: (xs, ys) => { c.xs = xs; c.ys = ys; draw(); }, cursor: i => { c.cursor = i; draw(); } };
}
// Tick labels with enough digits to tell neighbours apart (4 significant).
function tickText(u, vals) { return vals.map(v => (v == null ? '' : String(+v.toPrecision(4)))); }
function uplotChart(box, opt) {
  let cursor = -1;
  const cursorPlugin = {
    hooks: {
      draw: [u => {
        if (cursor < 0 || cursor >= u.data[0].length) return;
        const x = Math.round(u.valToPos(u.data[0][cursor], 'x', true));
        const g = u.ctx; g.save(); g.strokeStyle = '#000'; g.setLineDash([4, 3]); g.lineWidth = 1;
        g.beginPath(); g.moveTo(x, u.bbox.top); g.lineTo(x, u.bbox.top + u.bbox.height); g.stroke(); g.restore();
      }],
    },
  };
  const u = new uPlot({
    width: opt.width, height: opt.height, plugins: [cursorPlugin],
    scales: { x: { time: false } },
    axes: [{ label: opt.xLabel || '', size: 30, labelSize: 14, values: tickText },
      { size: 66, values: tickText }],
    // uPlot's default points: dots where the data is sparse (a validation curve), none else.
    series: [{ label: opt.xLabel || 'x' }].concat(opt.series.map((s, k) => ({
      label: s.label, stroke: PALETTE[k % PALETTE.length], width: 1.5 }))),
    legend: { show: true },
  }, [opt.xs].concat(opt.series.map(s => s.ys)), box);
  return { set: (xs, ys) => u.setData([xs].concat(ys)), cursor: i => { cursor = i; u.redraw(false); } };
}
function makeChart(parent, opt) {
  const root = el('div', { class: 'chart' });
  const title = el('div', { class: 'title', text: opt.title });
  const readout = el('div', { class: 'readout' });
  const box = el('div', { class: 'plot' });
  root.append(title, box, readout);
  parent.append(root);
  const impl = state.useUplot ? uplotChart(box, opt) : builtinChart(box, opt);
  root.dataset.plotlib = state.useUplot ? 'uplot' : 'builtin';
  let xs = opt.xs, ysList = opt.series.map(s => s.ys);
  const chart = {
    root,
    setCursor(i) {
      const values = {};
      opt.series.forEach((s, k) => { values[s.label] = i >= 0 && i < ysList[k].length ? ysList[k][i] : null; });
      root.dataset.cursorFrame = String(i);
      root.dataset.cursorValues = JSON.stringify(values);
      readout.textContent = 'at ' + fmt(xs[i], 2) + ': ' +
        opt.series.map(s => s.label + ' ' + fmt(values[s.label])).join(', ');
      impl.cursor(i);
    },
    setData(newXs, newYs) {
      xs = newXs; ysList = newYs; impl.set(newXs, newYs);
      const n = newXs.length;
      root.dataset.points = String(n);
      if (n) {
        readout.textContent = 'last (' + fmt(newXs[n - 1]) + '): ' +
          opt.series.map((s, k) => s.label + ' ' + fmt(newYs[k][n - 1])).join(', ');
        root.dataset.lastX = String(newXs[n - 1]);
        root.dataset.lastValues = JSON.stringify(newYs.map(ys => ys[n - 1]));
      }
    },
  };
  root.dataset.points = String(xs.length);
  return chart;
}

// ---- dataset: episodes table ----
async function lintReport(onUpdate) {
  const poll = async () => {
    let lint;
    try { lint = await api('/api/lint'); } catch (e) { return; }
    onUpdate(lint);
    if (lint.status === 'running') later(poll, 1000);
  };
  await poll();
}
function flagSummary(flags) {
  const n = {};
  for (const f of flags) n[f.rule] = (n[f.rule] || 0) + 1;
  return Object.entries(n).map(([r, k]) => k > 1 ? r + ' x' + k : r).join(', ');
}
async function episodesPage(main) {
  const { episodes } = await api('/api/episodes');
  const lintBy = {};
  const status = el('span', { class: 'muted', id: 'lint-status' });
  const filterText = el('input', { type: 'search', id: 'filter', placeholder: 'filter: source, flag, split' });
  const filterSuccess = el('select', { id: 'filter-success' },
    el('option', { value: 'any', text: 'success: any' }), el('option', { value: '1', text: 'succeeded' }),
    el('option', { value: '0', text: 'failed' }), el('option', { value: '-1', text: 'unknown' }));
  const minScore = el('input', { type: 'number', id: 'min-score', min: 0, max: 100, placeholder: 'min score', style: 'width:90px' });
  const shown = el('span', { class: 'muted', id: 'shown' });
  const cols = [['episode', 'episode', true], ['length', 'length', true], ['success', 'success', false],
    ['split', 'split', false], ['score', 'lint score', true], ['flags', 'lint flags', false], ['source', 'source', false]];
  let sortKey = 'episode', sortDir = 1;
  const thead = el('tr');
  const tbody = el('tbody', { id: 'episodes' });
  const value = (e, key) => key === 'score' ? (lintBy[e.episode] ? lintBy[e.episode].score : -1)
    : key === 'flags' ? (lintBy[e.episode] ? flagSummary(lintBy[e.episode].flags) : '') : e[key];
  function render() {
    const q = filterText.value.toLowerCase(), s = filterSuccess.value, m = Number(minScore.value || 0);
    const rows = episodes.filter(e => {
      if (s !== 'any' && String(e.success) !== s) return false;
      if (minScore.value !== '' && value(e, 'score') < m) return false;
      if (!q) return true;
      return [e.source, e.split, value(e, 'flags'), String(e.episode)].join(' ').toLowerCase().includes(q);
    });
    rows.sort((a, b) => {
      const x = value(a, sortKey), y = value(b, sortKey);
      return (x < y ? -1 : x > y ? 1 : a.episode - b.episode) * sortDir;
    });
    tbody.replaceChildren(...rows.map(e => el('tr', { 'data-episode': e.episode },
      el('td', { class: 'num' }, el('a', { href: '#/episode/' + e.episode, text: String(e.episode) })),
      el('td', { class: 'num', text: String(e.length) }),
      el('td', { text: successText(e.success) }),
      el('td', { text: e.split || '' }),
      el('td', { class: 'num', text: lintBy[e.episode] ? String(lintBy[e.episode].score) : '...' }),
      el('td', { text: value(e, 'flags') }),
      el('td', { text: e.source }))));
    shown.textContent = rows.length + ' of ' + episodes.length + ' episodes shown';
    for (const th of thead.children) {
      th.classList.remove('sorted-asc', 'sorted-desc');
      if (th.dataset.key === sortKey) th.classList.add(sortDir > 0 ? 'sorted-asc' : 'sorted-desc');
    }
  }
  for (const [key, label] of cols)
    thead.append(el('th', { class: 'sortable', 'data-key': key, text: label,
      onclick: () => { sortDir = sortKey === key ? -sortDir : 1; sortKey = key; render(); } }));
  for (const c of [filterText, filterSuccess, minScore]) c.addEventListener('input', render);
  main.append(el('h2', { text: 'Episodes' }),
    el('div', { class: 'controls' }, filterText, filterSuccess, minScore, shown, status),
    el('table', {}, el('thead', {}, thead), tbody));
  render();
  lintReport(lint => {
    for (const e of lint.episodes) lintBy[e.episode] = e;
    status.textContent = lint.status === 'running' ? 'lint running: ' + lint.done + ' / ' + lint.total + ' frames'
      : lint.status === 'failed' ? 'lint failed: ' + lint.error : 'lint done';
    render();
  });
}

// ---- dataset: one episode ----
async function episodePage(main, n, params) {
  const info = state.info.info;
  const ep = await api('/api/episode/' + n);
  const L = ep.length;
  let t = Math.max(0, Math.min(L - 1, Number(params.get('t') || 0) | 0));
  let playing = false, speed = 1, fmtSel = params.get('fmt') === 'png' ? 'png' : 'jpg';
  const frameIndex = el('span', { id: 'frame-index', text: '0' });
  const frameTime = el('span', { id: 'frame-time' });
  const scrub = el('input', { type: 'range', id: 'scrubber', min: 0, max: L - 1, value: t });
  const playBtn = el('button', { id: 'play', text: 'play' });
  const speedSel = el('select', { id: 'speed' }, ...[0.25, 0.5, 1, 2, 4].map(s =>
    el('option', s === 1 ? { value: s, text: s + 'x', selected: '' } : { value: s, text: s + 'x' })));
  const fmtBox = el('select', { id: 'format' }, el('option', { value: 'jpg', text: 'JPEG' }), el('option', { value: 'png', text: 'PNG' }));
  fmtBox.value = fmtSel;
  const timeline = el('div', { class: 'timeline', id: 'timeline', title: 'lint flags on the timeline' });
  const nowMark = el('div', { class: 'now' });
  timeline.append(nowMark);
  const flagList = el('ul', { id: 'flags', class: 'muted' });
  const cams = el('div', { class: 'cams' });
  const canvases = ep.cameras.map(c => {
    const cv = el('canvas', { width: c.width, height: c.height, 'data-camera': c.name, 'data-frame': '-1' });
    cams.append(el('div', { class: 'cam' }, cv, el('div', { text: c.name + ' ' + c.width + 'x' + c.height })));
    return cv;
  });
  const nav = el('div', { class: 'controls' },
    n > 0 ? el('a', { href: '#/episode/' + (n - 1), text: '< episode ' + (n - 1) }) : null,
    n + 1 < info.episodes ? el('a', { href: '#/episode/' + (n + 1), text: 'episode ' + (n + 1) + ' >' }) : null);
  main.append(
    el('h2', { text: 'Episode ' + n }),
    el('div', { class: 'muted', text: L + ' frames at ' + ep.fps + ' Hz, success ' + successText(ep.success) +
      ', source ' + (ep.source || '-') + ', frames ' + ep.start + '..' + (ep.start + L - 1) + ' of the file' }),
    nav,
    el('div', { class: 'controls' }, playBtn, speedSel, scrub,
      el('span', {}, 'frame ', frameIndex, ' / ' + (L - 1) + ' ', frameTime), fmtBox,
      el('span', { class: 'muted', text: 'keys: <- -> step, space play/pause, Home/End, PgUp/PgDn 10' })),
    timeline, flagList, cams);

  // T_r pair of the window at the current frame.
  const seedBox = el('input', { type: 'number', id: 'seed', min: 0, value: params.get('seed') || '0', style: 'width:90px' });
  const pairInfo = el('div', { id: 'pair-info', class: 'muted' });
  const pairBox = el('div', { class: 'pair', id: 'pair' });
  main.append(el('h3', { text: 'Window pair (I_t, I_t+h) and T_r' }),
    el('div', { class: 'controls' }, el('label', {}, 'T_r seed ', seedBox), pairInfo), pairBox);

  // Plots: per qpos dim (with the action of the same dim when the dims match), extra action dims.
  const xs = ep.t_s.map((_, i) => i);
  const col = (rows, d) => rows.map(r => (r[d] === null ? NaN : r[d]));
  main.append(el('h3', { text: 'qpos and action per dimension (cursor at the current frame)' }));
  const charts = el('div', { class: 'charts', id: 'charts' });
  main.append(charts);
  const plotList = [];
  const same = ep.qpos.length && ep.action_names.length === ep.qpos_names.length;
  ep.qpos_names.forEach((name, d) => {
    const series = [{ label: 'qpos', ys: col(ep.qpos, d) }];
    if (same) series.push({ label: 'action', ys: col(ep.action, d) });
    const c = makeChart(charts, { title: name, xs, series, width: 300, height: 140, xLabel: 'frame' });
    c.root.dataset.kind = 'qpos'; c.root.dataset.dim = String(d);
    plotList.push(c);
  });
  if (!same) ep.action_names.forEach((name, d) => {
    const c = makeChart(charts, { title: name, xs, series: [{ label: 'action', ys: col(ep.action, d) }], width: 300, height: 140, xLabel: 'frame' });
    c.root.dataset.kind = 'action'; c.root.dataset.dim = String(d);
    plotList.push(c);
  });

  // Lint flags.
  lintReport(lint => {
    const mine = lint.episodes.find(e => e.episode === n);
    timeline.querySelectorAll('.flag').forEach(f => f.remove());
    if (lint.status !== 'done') { flagList.replaceChildren(el('li', { text: 'lint ' + lint.status + ' (' + lint.done + ' / ' + lint.total + ' frames)' })); return; }
    if (!mine || !mine.flags.length) { flagList.replaceChildren(el('li', { text: 'lint score ' + (mine ? mine.score : '?') + ', no flags' })); return; }
    const rules = [...new Set(mine.flags.map(f => f.rule))];
    flagList.replaceChildren(el('li', { text: 'lint score ' + mine.score }), ...mine.flags.map(f => el('li', {},
      el('span', { style: 'color:' + FLAG_COLORS[rules.indexOf(f.rule) % FLAG_COLORS.length], text: '\u25A0 ' }),
      f.rule + (f.camera ? ' ' + f.camera : '') + ' frames ' + f.first + '-' + f.last + ': ' + f.detail)));
    for (const f of mine.flags) {
      const left = f.first / L * 100, width = Math.max(0.5, (f.last - f.first + 1) / L * 100);
      timeline.append(el('div', { class: 'flag', 'data-rule': f.rule, title: f.rule + ' ' + f.first + '-' + f.last,
        style: 'left:' + left + '%;width:' + width + '%;background:' + FLAG_COLORS[rules.indexOf(f.rule) % FLAG_COLORS.length] }));
    }
  });

  let drawSeq = 0;
  function loadImage(src) {
    return new Promise((ok, fail) => { const im = new Image(); im.onload = () => ok(im); im.onerror = () => fail(new Error(src)); im.src = src; });
  }
  function updatePair() {
    const w = ep.window_at[t];
    const seed = Math.max(0, Number(seedBox.value) | 0);
    if (w < 0) { pairInfo.textContent = 'no window starts at frame ' + t + ' (the last h = ' + ep.horizon + ' frames)'; pairBox.replaceChildren(); return; }
    api('/api/pair/' + w + '?seed=' + seed).then(p => {
      if (ep.window_at[t] !== w) return;
      pairInfo.textContent = 'window ' + w + ': frames ' + p.t + ' and ' + (p.t + p.horizon) + ' of the episode; draw ' + p.draw.text;
      pairBox.replaceChildren(...ep.cameras.map(c => el('div', { class: 'pairrow' }, el('span', { text: c.name, style: 'width:50px' }),
        ...[['now', 0, 'I_t'], ['ahead', 0, 'I_t+h'], ['now', 1, 'T_r(I_t)'], ['ahead', 1, 'T_r(I_t+h)']].map(([which, aug, label]) =>
          el('img', { alt: label, title: label, src: '/api/pair/' + w + '/' + c.name + '/' + which + '.' + fmtSel + '?seed=' + seed + '&aug=' + aug })))));
    }).catch(e => { pairInfo.textContent = e.message; });
  }
  async function show(k) {
    t = Math.max(0, Math.min(L - 1, k));
    const seq = ++drawSeq;
    frameIndex.textContent = String(t);
    frameTime.textContent = 't = ' + ep.t_s[t].toFixed(3) + ' s';
    scrub.value = String(t);
    nowMark.style.left = (t / L * 100) + '%';
    for (const c of plotList) c.setCursor(t);
    const images = await Promise.all(ep.cameras.map(c =>
      loadImage('/api/frame/' + encodeURIComponent(c.name) + '/' + (ep.start + t) + '.' + fmtSel))).catch(() => null);
    if (seq !== drawSeq || !images) return;  // a newer frame was asked for meanwhile
    images.forEach((im, i) => {
      const g = canvases[i].getContext('2d');
      g.drawImage(im, 0, 0);
      canvases[i].dataset.frame = String(t);
      canvases[i].dataset.format = fmtSel;
    });
    if (!playing) updatePair();
  }
  async function play() {
    playing = true; playBtn.textContent = 'pause';
    if (t >= L - 1) await show(0);
    while (playing && t < L - 1) {
      const t0 = performance.now();
      await show(t + 1);
      const wait = 1000 / (ep.fps * speed) - (performance.now() - t0);
      await new Promise(ok => later(ok, Math.max(0, wait)));
    }
    pause();
  }
  function pause() { if (!playing) return; playing = false; playBtn.textContent = 'play'; updatePair(); }
  playBtn.onclick = () => (playing ? pause() : play());
  speedSel.onchange = () => { speed = Number(speedSel.value); };
  fmtBox.onchange = () => { fmtSel = fmtBox.value; show(t); };
  scrub.oninput = () => { pause(); show(Number(scrub.value)); };
  seedBox.onchange = updatePair;
  state.keyHandler = ev => {
    if (ev.target && ev.target.tagName === 'INPUT' && ev.target.type !== 'range') return;
    const steps = { ArrowRight: 1, ArrowLeft: -1, '.': 1, ',': -1, PageDown: 10, PageUp: -10 };
    if (ev.key in steps) { pause(); show(t + steps[ev.key]); }
    else if (ev.key === 'Home') { pause(); show(0); }
    else if (ev.key === 'End') { pause(); show(L - 1); }
    else if (ev.key === ' ') { playing ? pause() : play(); }
    else return;
    ev.preventDefault();
  };
  document.addEventListener('keydown', state.keyHandler);
  await show(t);
}

// ---- dataset: stats ----
function histogram(parent, dim) {
  const W = 260, H = 110;
  const cv = el('canvas', { width: W, height: H });
  const g = cv.getContext('2d');
  g.fillStyle = '#fff'; g.fillRect(0, 0, W, H);
  const max = Math.max(1, ...dim.counts), n = dim.counts.length, span = dim.max - dim.min || 1;
  g.fillStyle = PALETTE[0];
  dim.counts.forEach((k, i) => { const h = k / max * (H - 24); g.fillRect(4 + i * (W - 8) / n, H - 16 - h, (W - 8) / n - 1, h); });
  const px = v => 4 + (v - dim.min) / span * (W - 8);
  g.fillStyle = '#d62728';
  for (const v of [dim.stats.p02, dim.stats.p98]) if (v !== null) g.fillRect(px(v), 4, 1, H - 20);
  g.fillStyle = '#333'; g.font = '10px sans-serif'; g.textBaseline = 'top';
  g.textAlign = 'left'; g.fillText(fmt(dim.min, 3), 2, H - 12);
  g.textAlign = 'right'; g.fillText(fmt(dim.max, 3), W - 2, H - 12);
  g.fillText('max bin ' + max, W - 2, 2);
  parent.append(el('div', { class: 'chart', 'data-dim': dim.name }, el('div', { class: 'title', text: dim.name }), cv,
    el('div', { class: 'readout', text: 'p02 ' + fmt(dim.stats.p02) + ' p98 ' + fmt(dim.stats.p98) + ' mean ' + fmt(dim.stats.mean) + ' std ' + fmt(dim.stats.std) })));
}
async function statsPage(main) {
  const s = await api('/api/stats?bins=40');
  main.append(el('h2', { text: 'Per-dimension histograms' }),
    el('div', { class: 'muted', text: s.qpos.frames + ' frames, ' + s.bins + ' bins between min and max; red lines: p02 and p98 (the D3P normalisation range)' }));
  for (const stream of ['qpos', 'action']) {
    const box = el('div', { class: 'charts', id: 'hist-' + stream });
    main.append(el('h3', { text: stream }), box);
    for (const d of s[stream].dims) histogram(box, d);
  }
}

// ---- run folder ----
async function runPage(main) {
  const info = state.info;
  const rowsEl = el('span', { id: 'run-rows', text: '0' });
  const lastEl = el('span', { id: 'run-last-step', text: '-' });
  const status = el('span', { class: 'muted', id: 'run-status' });
  const charts = el('div', { class: 'charts', id: 'charts' });
  main.append(el('h2', { text: 'Training run' }),
    el('div', { class: 'controls' }, el('span', {}, 'logged steps: ', rowsEl, ', last step ', lastEl), status),
    el('div', { class: 'muted', text: 'every numeric key of log.jsonl over the step; the page reads new lines every second' }),
    charts);
  if (info.config_yaml !== null) main.append(el('h3', { text: 'config.yaml' }), el('pre', { id: 'config', text: info.config_yaml }));
  if (info.has_curves_png) main.append(el('h3', { text: 'curves.png (written by d3p train)' }), el('img', { src: '/api/run/curves.png', alt: 'curves.png' }));
  const rows = [];
  const byKey = new Map();
  let since = 0;
  const order = k => (k === 'loss' ? 0 : k.startsWith('val') ? 2 : k === 'lr' ? 3 : /_s$/.test(k) ? 4 : 1);
  function redraw() {
    const keys = new Set();
    for (const r of rows) for (const k of Object.keys(r)) if (k !== 'step') keys.add(k);
    const sorted = [...keys].sort((a, b) => order(a) - order(b) || a.localeCompare(b));
    for (const k of sorted) {
      const pts = rows.filter(r => typeof r[k] === 'number');
      const xs = pts.map(r => r.step), ys = pts.map(r => r[k]);
      if (!byKey.has(k)) {
        const c = makeChart(charts, { title: k, xs, series: [{ label: k, ys }], width: 340, height: 170, xLabel: 'step' });
        c.root.dataset.key = k;
        byKey.set(k, c);
      }
      byKey.get(k).setData(xs, [ys]);
    }
    rowsEl.textContent = String(rows.length);
    lastEl.textContent = rows.length ? String(rows[rows.length - 1].step) : '-';
  }
  async function poll() {
    try {
      let more = true;
      while (more) {
        const r = await fetch('/api/run/log?since=' + since);
        if (r.status === 416) { rows.length = 0; since = 0; continue; }  // log rewritten
        const body = await r.json();
        if (!r.ok) throw new Error(body.error);
        rows.push(...body.rows);
        more = body.next > since && body.next < body.size;
        since = body.next;
      }
      status.textContent = 'updated ' + new Date().toLocaleTimeString();
      redraw();
    } catch (e) { status.textContent = 'error: ' + e.message; }
    later(poll, 1000);
  }
  await poll();
}

// ---- bundle and study ----
function strip(success, steps, seeds) {
  return el('div', { class: 'strip' }, ...success.map((s, i) => el('span', {
    class: s === true ? 'ok' : s === false ? 'fail' : 'unknown', 'data-success': String(s),
    title: 'episode ' + i + (seeds ? ' seed ' + seeds[i] : '') + ': ' + (s ? 'success' : 'failure') + (steps ? ', ' + steps[i] + ' steps' : '') })));
}
function stripImages(main, strips) {
  main.append(el('h3', { text: 'Episode strips (d3p sim eval --video)' }));
  if (!strips.length) {
    main.append(el('div', { class: 'muted', id: 'no-strips', text: 'none: `d3p sim eval BUNDLE --video BUNDLE/video` writes them' }));
    return;
  }
  main.append(el('div', { id: 'strips' }, ...strips.map(st => el('div', { class: 'strip-img' },
    el('div', { class: 'muted', text: st.path + ': episode ' + st.episode + ', seed ' + st.seed + ', ' + (st.success ? 'success' : 'failure') }),
    el('img', { src: '/api/strip/' + st.path.split('/').map(encodeURIComponent).join('/'), alt: st.path,
      style: 'border: 3px solid ' + (st.success ? '#43a047' : '#e53935') + '; image-rendering: pixelated' })))));
}
function keyValueTable(obj) {
  return el('table', { id: 'summary' }, el('tbody', {}, ...Object.entries(obj).map(([k, v]) =>
    el('tr', {}, el('th', { text: k }), el('td', {}, typeof v === 'object' && v !== null ?
      el('pre', { text: JSON.stringify(v, null, 1) }) : String(v))))));
}
async function bundlePage(main) {
  const b = state.info;
  main.append(el('h2', { text: 'Bundle' }));
  if (b.error) main.append(el('div', { class: 'error', text: b.error }));
  if (b.bundle) main.append(keyValueTable(b.bundle));
  main.append(el('h3', { text: 'Evaluations saved next to the bundle' }));
  if (!b.evals.length)
    main.append(el('div', { class: 'muted', id: 'no-evals', text: 'none: `d3p sim eval BUNDLE --task T --json > BUNDLE/eval_T.json` saves one' }));
  else {
    main.append(el('table', { id: 'evals' }, el('thead', {}, el('tr', {}, ...['file', 'task', 'init', 'episodes', 'successes', 'success rate', '95% CI', 'episodes (green: success)'].map(h => el('th', { text: h })))),
      el('tbody', {}, ...b.evals.map(e => el('tr', {},
        el('td', { text: e.file }), el('td', { text: e.task || '-' }), el('td', { text: e.init || '-' }),
        el('td', { class: 'num', text: String(e.episodes) }), el('td', { class: 'num', text: String(e.successes) }),
        el('td', { class: 'num', text: fmt(e.success_rate, 3) }), el('td', { text: e.ci95 ? e.ci95.map(v => fmt(v, 3)).join(' - ') : '-' }),
        el('td', {}, strip(e.runs.map(r => r.success), e.runs.map(r => r.steps), e.runs.map(r => r.seed))))))));
  }
  stripImages(main, b.strips);
  if (b.config_yaml !== null) main.append(el('h3', { text: 'config.yaml' }), el('pre', { id: 'config', text: b.config_yaml }));
}
async function studyPage(main) {
  const s = state.info;
  main.append(el('h2', { text: 'Study' }));
  if (s.error) main.append(el('div', { class: 'error', text: s.error }));
  const modes = [...new Set(s.cells.flatMap(c => (c.cell && c.cell.eval) ? Object.keys(c.cell.eval) : []))];
  const head = ['cell', 'system', 'task', 'demos', 'seed', 'status', 'train steps', 'final loss', 'val loss', 'query ms']
    .concat(...modes.map(m => [m + ' successes', m + ' rate (95% CI)', m + ' episodes']));
  main.append(el('table', { id: 'cells' }, el('thead', {}, el('tr', {}, ...head.map(h => el('th', { text: h })))),
    el('tbody', {}, ...s.cells.map(c => {
      const x = c.cell || {}, tr = x.train || {};
      return el('tr', { 'data-cell': c.id },
        el('td', { text: c.id }), el('td', { text: x.label || x.system || '-' }), el('td', { text: x.task || '-' }),
        el('td', { class: 'num', text: fmt(x.demos) }), el('td', { class: 'num', text: fmt(x.train_seed) }),
        el('td', { text: c.status + (c.error ? ': ' + c.error : ''), class: c.status === 'done' ? '' : 'error' }),
        el('td', { class: 'num', text: fmt(tr.steps) }), el('td', { class: 'num', text: fmt(tr.final_loss) }),
        el('td', { class: 'num', text: fmt(tr.val_loss) }), el('td', { class: 'num', text: fmt(x.mean_query_ms, 1) }),
        ...[].concat(...modes.map(m => {
          const e = (x.eval || {})[m];
          if (!e) return [el('td', { text: '-' }), el('td', { text: '-' }), el('td', { text: '-' })];
          return [el('td', { class: 'num', text: e.successes + ' / ' + e.episodes }),
            el('td', { text: fmt(e.success_rate, 3) + (e.ci95 ? ' (' + e.ci95.map(v => fmt(v, 2)).join('-') + ')' : '') }),
            el('td', {}, strip(e.success || [], e.steps, e.seeds))];
        })));
    }))));
  stripImages(main, s.strips);
  if (s.has_report_png) main.append(el('h3', { text: 'report.png' }), el('img', { src: '/api/study/report.png', alt: 'report.png' }));
  if (s.study_yaml !== null) main.append(el('h3', { text: 'study.yaml' }), el('pre', { id: 'config', text: s.study_yaml }));
}

// ---- routing ----
async function route() {
  const main = clearPage();
  const { parts, params } = hashParts();
  const kind = state.info.kind;
  try {
    if (kind === 'dataset') {
      if (parts[0] === 'episode' && parts.length === 2 && /^\d+$/.test(parts[1])) await episodePage(main, Number(parts[1]), params);
      else if (parts[0] === 'stats') await statsPage(main);
      else await episodesPage(main);
    } else if (kind === 'run') await runPage(main);
    else if (kind === 'bundle') await bundlePage(main);
    else await studyPage(main);
  } catch (e) {
    main.append(el('div', { class: 'error', id: 'error', text: e.message }));
  }
}
async function start() {
  try {
    state.info = await api('/api/info');
  } catch (e) {
    document.getElementById('main').textContent = 'cannot read /api/info: ' + e.message;
    return;
  }
  const { params } = hashParts();
  state.useUplot = state.info.has_uplot && params.get('plotlib') !== 'builtin';
  if (state.useUplot) {
    document.head.append(el('link', { rel: 'stylesheet', href: '/uplot.css' }));
    try { await loadScript('/uplot.js'); } catch (e) { state.useUplot = false; }
  }
  document.getElementById('item').textContent = state.info.kind + ' ' + state.info.path;
  const nav = document.getElementById('nav');
  if (state.info.kind === 'dataset')
    nav.append(el('a', { href: '#/', text: 'episodes' }), el('a', { href: '#/stats', text: 'stats' }));
  const footer = document.getElementById('footer');
  footer.append('served by d3p; plots: ' + (state.useUplot ? 'uPlot ' : 'built-in canvas'));
  if (state.useUplot) footer.append(el('a', { href: '/uplot.LICENSE.txt', text: '(MIT licence)' }));
  window.addEventListener('hashchange', route);
  await route();
}
start();
