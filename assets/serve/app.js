// The page of `hexsweep serve`: the landscape of one column over the
// sweep's axes (a heat map for a grid of two axes or more, the others
// sliced; a line for one axis; a scatter of any two columns otherwise),
// brushable strips of every index and swept key linked to it (a count of
// the rows selected, exported as a points CSV), the exact row on hover, and
// the robot of a clicked cell from /api/trace. A folder whose sweep is in
// progress is polled (/api/status) and drawn again as chunks land; one of
// more than 50 000 rows is drawn from the server's bins (bins.js).
"use strict";

const state = { rows: [], meta: null, manifest: null, view: null, brush: {}, brushCols: [] };
const $ = id => document.getElementById(id);

function rowsOf(r) {
  const out = [];
  for (let i = 0; i < r.rows; i++) {
    const o = {};
    for (const c of r.columns) o[c] = r.data[c][i];
    out.push(o);
  }
  return out;
}

// A column as a Vega-Lite field: dots escaped (a swept key such as
// control.kf_low is one column, not a nested field).
const field = name => name.replace(/\./g, "\\.");

// What the map can show: the eight indices, and the row's own step and
// largest error estimate (per row, as dt.png).
function mapColumns(meta) {
  const cols = meta.indices.map(x => ({ name: x.name, title: `${x.symbol} (${x.unit})`, index: true }));
  if (meta.columns.includes("dt")) cols.push({ name: "dt", title: "dt (s): the row's step" });
  if (meta.columns.includes("err_est")) cols.push({ name: "err_est", title: "err_est: the row's largest estimate" });
  return cols;
}

// A number as results.csv holds it: the shortest text that reads back as
// the same f64 (JavaScript's own), the empty field where there is none.
const exact = v => (v == null ? "" : String(v));
const EMBED = { renderer: "canvas", expressionFunctions: { exact } };

// The hover of a cell: its keys, the eight indices with units, and its
// evidence, each number exact (formatType "exact").
function tooltipFields(meta, col) {
  const num = () => ({ type: "quantitative", formatType: "exact" });
  const t = meta.keys.map(k => ({ field: field(k), title: k, ...num() }));
  for (const x of meta.indices) t.push({ field: x.name, title: `${x.name}: ${x.symbol} (${x.unit})`, ...num() });
  for (const c of ["id", "status", "dt", "accuracy", "err_est", "err_index", `${col}_verdict`, `${col}_err`]) {
    if (meta.columns.includes(c)) t.push(meta.numeric.includes(c) ? { field: c, ...num() } : { field: c });
  }
  return t;
}

// The rows whose shown column is not within rtol: the index's own verdict,
// the row's accuracy for dt and err_est.
function unreliable(meta, col) {
  const v = `${col}_verdict`;
  if (meta.columns.includes(v)) return `datum['${v}'] != null && datum['${v}'] != 'within_rtol' && datum.status == 'ok'`;
  if (meta.columns.includes("accuracy")) return "datum.accuracy != 'within_rtol' && datum.status == 'ok'";
  return "false";
}

const isGrid = () => !!(state.manifest.sweep && state.manifest.sweep.mode === "grid");

// The rows of the current slice: the grid's other axes at their chosen values.
function sliced() {
  const fixed = [...document.querySelectorAll("#slices select")];
  return state.rows.filter(r => fixed.every(s => String(r[s.dataset.key]) === s.value));
}

// The brushed rows: inside every strip's interval.
function selected(rows) {
  const ranges = Object.entries(state.brush).filter(([, v]) => v);
  return rows.filter(r => ranges.every(([c, [lo, hi]]) => r[c] != null && r[c] >= lo && r[c] <= hi));
}

function brushTest() {
  const ps = state.brushCols.map((_, k) => ({ param: `brush${k}`, empty: true }));
  return { and: ps };
}

function landscape(meta, col, scale) {
  const c = mapColumns(meta).find(x => x.name === col);
  const colour = { field: col, type: "quantitative", title: c.title, scale: { type: scale, scheme: "viridis" } };
  const stopped = { filter: "datum.status != 'ok'" };
  const tooltip = tooltipFields(meta, col);
  const pick = { name: "pick", select: { type: "point", on: "click", fields: ["id"] } };
  const opacity = { condition: { test: brushTest(), value: 1 }, value: 0.12 };
  const data = { values: sliced() };
  const xk = $("xaxis").value, yk = $("yaxis").value;
  if (isGrid() && meta.keys.length >= 2) {
    const fmt = { labelOverlap: "greedy", format: ".3~g" };
    const base = {
      x: { field: field(xk), type: "ordinal", axis: fmt, title: xk },
      y: { field: field(yk), type: "ordinal", sort: "descending", axis: fmt, title: yk },
    };
    return {
      data, width: 520, height: 520,
      layer: [
        { name: "cells", mark: "rect", params: [pick], encoding: { ...base, color: colour, opacity, tooltip } },
        // fallen and diverged rows have no indices: a layer of their own
        { name: "cells_stopped", transform: [stopped], mark: { type: "rect", color: "#777" }, encoding: { ...base, opacity, tooltip } },
        { transform: [{ filter: unreliable(meta, col) }], mark: { type: "text", text: "×", color: "#d00" },
          encoding: { ...base, tooltip } },
      ],
    };
  }
  if (isGrid() && meta.keys.length === 1) {
    const x = { field: field(meta.keys[0]), type: "quantitative", title: meta.keys[0] };
    const y = { field: col, type: "quantitative", scale: { type: scale }, title: c.title };
    return {
      data, width: 560, height: 380,
      layer: [
        { mark: { type: "line", point: true }, params: [pick], encoding: { x, y, opacity, tooltip } },
        { transform: [{ filter: unreliable(meta, col) }], mark: { type: "point", shape: "cross", color: "#d00", size: 80 },
          encoding: { x, y, tooltip } },
      ],
    };
  }
  // points or random: a scatter of any two columns coloured by the shown one
  const x = { field: field(xk), type: "quantitative", title: xk, scale: { zero: false } };
  const y = { field: field(yk), type: "quantitative", title: yk, scale: { zero: false } };
  return {
    data, width: 520, height: 460,
    layer: [
      { mark: { type: "circle", size: 18 }, params: [pick], encoding: { x, y, color: colour, opacity, tooltip } },
      { transform: [stopped], mark: { type: "circle", size: 18, color: "#777" }, encoding: { x, y, opacity, tooltip } },
      { transform: [{ filter: unreliable(meta, col) }], mark: { type: "point", shape: "cross", color: "#d00", size: 40 },
        encoding: { x, y, tooltip } },
    ],
  };
}

// Bins of each strip's histogram.
const STRIP_BINS = 80;

// Column `c`'s histogram: STRIP_BINS equal bins over its finite range, each
// {c: its start, hi: its end, n: its rows} (drawn as a rect from c to hi).
function histogram(c) {
  let lo = Infinity, hi = -Infinity;
  for (const r of state.rows) if (r[c] != null) { lo = Math.min(lo, r[c]); hi = Math.max(hi, r[c]); }
  if (!(lo <= hi)) return [];
  const w = (hi - lo) / STRIP_BINS || 1, n = new Array(STRIP_BINS).fill(0);
  for (const r of state.rows) if (r[c] != null) n[Math.min(STRIP_BINS - 1, Math.floor((r[c] - lo) / w))]++;
  return n.map((k, i) => ({ [c]: lo + i * w, hi: lo + (i + 1) * w, n: k })).filter(b => b.n > 0);
}

// One strip per brushable column (the swept keys, then the indices): its
// histogram, with an interval brush on x in the column's own units; the
// map shows the rows inside every brush.
function strips(meta) {
  return {
    vconcat: state.brushCols.map((c, k) => ({
      width: 380, height: 26, data: { values: histogram(c) },
      params: [{ name: `brush${k}`, select: { type: "interval", encodings: ["x"] } }],
      mark: { type: "rect", color: "#356", opacity: 0.6 },
      encoding: {
        x: { field: field(c), type: "quantitative", title: c, scale: { zero: false }, axis: { titlePadding: 2, labelFontSize: 9 } },
        x2: { field: "hi" },
        y: { field: "n", type: "quantitative", axis: null, scale: { type: "sqrt" } }, y2: { datum: 0 },
      },
    })),
    spacing: 4,
  };
}

// The most rows drawn as parallel-coordinate lines (every k-th row beyond;
// the brushes and the count are over every row).
const MAX_LINES = 1000;

// Parallel coordinates over the brushable columns, with the Pareto front
// below them, a view of its own drawn after the map: a line per row through each column's range scaled to
// [0, 1], dark where the row is inside every brush (its `ranges` signal,
// set from the strips' brushes).
function parallel() {
  const cols = state.brushCols, n = state.rows.length;
  const every = Math.max(1, Math.ceil(n / MAX_LINES));
  const range = {};
  for (const c of cols) {
    let lo = Infinity, hi = -Infinity;
    for (const r of state.rows) if (r[c] != null) { lo = Math.min(lo, r[c]); hi = Math.max(hi, r[c]); }
    range[c] = [lo, Math.max(hi - lo, 1e-300)];
  }
  // a point per row and column, carrying the row's brushable fields
  const values = [];
  state.rows.forEach((r, i) => {
    if (i % every) return;
    const own = { id: r.id };
    for (const c of cols) own[c] = r[c];
    for (const c of cols) if (r[c] != null) values.push({ ...own, key: c, norm: (r[c] - range[c][0]) / range[c][1] });
  });
  const inside = cols.map(c => `(!ranges['${c}'] || (isValid(datum['${c}']) && datum['${c}'] >= ranges['${c}'][0] && datum['${c}'] <= ranges['${c}'][1]))`).join(" && ");
  const lines = every > 1 ? `every ${every}th of ${n} rows drawn` : `all ${n} rows`;
  return {
    params: [{ name: "ranges", value: {} }],
    vconcat: [parallelLines(values, inside, lines), pareto(inside)],
  };
}

function parallelLines(values, inside, lines) {
  const cols = state.brushCols;
  return {
    width: 860, height: 200, data: { values },
    title: { text: `parallel coordinates (${lines}; dark: inside every brush)`, fontSize: 11, fontWeight: "normal", anchor: "start" },
    mark: { type: "line", strokeWidth: 0.7 },
    encoding: {
      x: { field: "key", type: "nominal", sort: cols, title: null, axis: { labelAngle: -25, labelFontSize: 10 } },
      y: { field: "norm", type: "quantitative", axis: { title: "each column's range, 0 to 1", titleFontSize: 10 } },
      detail: { field: "id", type: "nominal" },
      color: { condition: { test: inside, value: "#245" }, value: "#ccd" },
      opacity: { condition: { test: inside, value: 0.5 }, value: 0.15 },
    },
  };
}

// The Pareto front of two indices (both the lower the better) over the
// rows that walked: every front row, and at most MAX_LINES others, dark
// where inside every brush (the parallel view's `ranges`).
function pareto(inside) {
  const a = $("pareto-x").value, b = $("pareto-y").value;
  const ok = state.rows.filter(r => r.status === "ok" && r[a] != null && r[b] != null);
  const sorted = [...ok].sort((p, q) => p[a] - q[a] || p[b] - q[b]);
  const front = new Set();
  let best = Infinity;
  for (const r of sorted) if (r[b] < best) { best = r[b]; front.add(r.id); }
  state.front = [...front].sort((p, q) => p - q);
  const every = Math.max(1, Math.ceil(ok.length / MAX_LINES));
  const own = r => { const o = { id: r.id, front: front.has(r.id) }; for (const c of state.brushCols) o[c] = r[c]; return o; };
  const values = ok.filter((r, i) => i % every === 0 || front.has(r.id)).map(own);
  const unit = n => state.meta.indices.find(x => x.name === n);
  const axis = n => ({ field: n, type: "quantitative", title: `${unit(n).symbol} (${unit(n).unit})`, scale: { zero: false } });
  return {
    width: 420, height: 260, data: { values },
    title: { text: `Pareto front of ${a} and ${b} (${front.size} rows; lower is better)`, fontSize: 11, fontWeight: "normal", anchor: "start" },
    layer: [
      { mark: { type: "circle", size: 10 }, encoding: { x: axis(a), y: axis(b),
        color: { condition: { test: inside, value: "#245" }, value: "#ccd" }, opacity: { condition: { test: inside, value: 0.7 }, value: 0.25 } } },
      { name: "front", transform: [{ filter: "datum.front" }], mark: { type: "line", point: true, color: "#d40", strokeWidth: 1.5 },
        encoding: { x: axis(a), y: axis(b), order: { field: a }, tooltip: [{ field: "id" }, { field: a, formatType: "exact" }, { field: b, formatType: "exact" }] } },
    ],
  };
}

function spec(meta, col, scale) {
  return { hconcat: [landscape(meta, col, scale), strips(meta)], spacing: 30 };
}

// The parallel coordinates and the Pareto front, following the brushes.
async function drawSide() {
  const p = await vegaEmbed("#parallel", parallel(), { ...EMBED, actions: { export: true, source: false, compiled: false, editor: false } });
  state.pview = p.view;
  state.pending = null;
  followBrushes();
}

// The parallel view follows the brushes, at most once a frame.
function followBrushes() {
  if (state.pending) return;
  state.pending = requestAnimationFrame(() => {
    state.pending = null;
    const ranges = {};
    for (const [c, v] of Object.entries(state.brush)) if (v) ranges[c] = v;
    if (state.pview) state.pview.signal("ranges", ranges).runAsync();
  });
}

// A brush dragged and cleared on a strip by synthetic pointer events once
// the map is painted, so that the user's first brush finds Vega's event and
// selection code warm (the first drag of a session was 120-170 ms against
// 60-100 ms for the next ones).
async function warmBrushes() {
  const r = stripRect(state.brushCols.length - 1);
  if (!r) return;
  const canvas = document.querySelector("#map canvas");
  const at = (type, f, target) => target.dispatchEvent(new PointerEvent(type, {
    bubbles: true, clientX: r.x + r.w * f, clientY: r.y + r.h / 2, pointerId: 1, isPrimary: true, buttons: type === "pointerup" ? 0 : 1,
  }));
  const frame = () => new Promise(res => requestAnimationFrame(res));
  at("pointermove", 0.1, canvas); // Vega picks the item under the pointer on a move
  await frame();
  at("pointerdown", 0.1, canvas);
  for (const f of [0.15, 0.2, 0.25]) { at("pointermove", f, window); await frame(); }
  at("pointerup", 0.25, window);
  await frame();
  canvas.dispatchEvent(new MouseEvent("dblclick", { bubbles: true, clientX: r.x + r.w * 0.2, clientY: r.y + r.h / 2 }));
  await frame();
  state.brush = {};
  showCount();
}

function showCount() {
  const rows = sliced(), sel = selected(rows);
  const any = Object.values(state.brush).some(v => v);
  $("count").textContent = any ? `${sel.length} of ${rows.length} rows selected` : `${rows.length} rows (brush a strip to select)`;
  $("export").disabled = !any || sel.length === 0;
}

async function draw() {
  if (state.meta.binned) return drawBins();
  const col = $("index").value, scale = $("scale").value;
  state.brush = {};
  const r = await vegaEmbed("#map", spec(state.meta, col, scale), {
    ...EMBED, actions: { export: true, source: false, compiled: false, editor: false },
  });
  state.view = r.view;
  document.body.dataset.painted = performance.now();
  r.view.addSignalListener("pick", (_, v) => { if (v && v.id) trace(v.id[0]); });
  state.brushCols.forEach((c, k) => r.view.addSignalListener(`brush${k}`, (_, v) => {
    const range = v && Object.values(v)[0];
    state.brush[c] = range && range.length === 2 ? [Math.min(...range), Math.max(...range)] : null;
    showCount();
    followBrushes();
  }));
  showCount();
  await drawSide();
  await warmBrushes();
}

// The brushed rows as a points CSV that `hexsweep sweep --points` takes:
// one column per swept key.
function pointsCsv() {
  const keys = state.meta.keys, sel = selected(sliced());
  return [keys.join(","), ...sel.map(r => keys.map(k => r[k]).join(","))].join("\n") + "\n";
}

function exportPoints() {
  const text = pointsCsv();
  const a = document.createElement("a");
  a.href = URL.createObjectURL(new Blob([text], { type: "text/csv" }));
  a.download = "points.csv";
  a.click();
  URL.revokeObjectURL(a.href);
}

function parseCsv(text) {
  const lines = text.trim().split("\n");
  const head = lines[0].split(",");
  return lines.slice(1).map(l => {
    const v = l.split(","), o = {};
    head.forEach((h, i) => { o[h] = Number(v[i]); });
    return o;
  });
}

// Row `id`: held by the page, or (binned) asked of the server.
async function rowOf(id) {
  if (state.rows[id]) return state.rows[id];
  return (await fetch(`/api/row?id=${id}`).then(x => x.json())).values;
}

async function trace(id) {
  const title = $("detail-title");
  title.textContent = `row ${id}: simulating…`;
  const r = await fetch(`/api/trace?id=${id}&every=50`);
  if (!r.ok) { title.textContent = `row ${id}: ${(await r.json()).error}`; return; }
  const rec = parseCsv(await r.text());
  const row = await rowOf(id);
  title.textContent = `row ${id} (${row.status}${row.dt ? `, dt ${row.dt} s` : ""}${row.accuracy ? `, ${row.accuracy}` : ""}): ${state.meta.keys.map(k => `${k} = ${row[k]}`).join(", ")}`;
  const panel = (prefix, label) => ({
    width: 420, height: 110, data: { values: rec },
    transform: [{ fold: [0, 1, 2, 3, 4, 5].map(i => `${prefix}_${i}`), as: ["key", "v"] },
      { calculate: "'leg ' + slice(datum.key, -1)", as: "leg" }],
    mark: { type: "line", strokeWidth: 1 },
    encoding: { x: { field: "t", type: "quantitative", title: "t (s)" }, y: { field: "v", type: "quantitative", title: label }, color: { field: "leg", type: "nominal" } },
  });
  const y0 = row["control.foot_threshold"] ?? state.manifest.config["control.foot_threshold"];
  bodyAndGains(rec, y0);
  const body = (f, label, format) => ({
    width: 420, height: 70, data: { values: rec },
    mark: { type: "line", strokeWidth: 1, color: "#333" },
    encoding: { x: { field: "t", type: "quantitative", title: "t (s)" }, y: { field: f, type: "quantitative", title: label, scale: { zero: false }, axis: format ? { format } : {} } },
  });
  await vegaEmbed("#trace", { vconcat: [body("body_y", "body height (m)"), body("body_pitch", "body pitch (rad)", ".2~e"),
    panel("taum1", "τm1 (N·m)"), panel("taum2", "τm2 (N·m)"), panel("Fy", "foot force Fy (N)"),
    panel("kf", `gain: 1 = Kf_high (y_F > ${y0} m)`)] }, { ...EMBED, actions: false });
  state.current = { id, rec };
  $("pin").disabled = false;
  await walk(rec, row);
}

// Each record's body height (the mean hip height), body pitch (the slope
// of the line through the six hips, as an angle) and, per leg, which gain
// G_c2 uses (1: Kf_high, the foot above y_F0; 0: Kf_low).
function bodyAndGains(rec, y0) {
  for (const r of rec) {
    let mx = 0, my = 0;
    for (let i = 0; i < 6; i++) { mx += r[`xH_${i}`] / 6; my += r[`yH_${i}`] / 6; }
    let sxy = 0, sxx = 0;
    for (let i = 0; i < 6; i++) { const dx = r[`xH_${i}`] - mx; sxy += dx * (r[`yH_${i}`] - my); sxx += dx * dx; }
    r.body_y = my;
    r.body_pitch = Math.atan(sxx > 0 ? sxy / sxx : 0);
    for (let i = 0; i < 6; i++) r[`kf_${i}`] = r[`yF_${i}`] > y0 ? 1 : 0;
  }
}

// Pinned rows (at most three): one leg's series of each on one time base.
async function pin() {
  const c = state.current;
  if (!c || state.pins.some(p => p.id === c.id)) return;
  state.pins.push(c);
  if (state.pins.length > 3) state.pins.shift();
  await drawPins();
}

async function drawPins() {
  const leg = $("pin-leg").value;
  $("pins-note").textContent = state.pins.length ? `pinned: ${state.pins.map(p => `row ${p.id}`).join(", ")}` : "";
  if (!state.pins.length) { $("pins").textContent = ""; return; }
  const values = state.pins.flatMap(p => p.rec.map(r => ({ row: `row ${p.id}`, t: r.t, yH: r[`yH_${leg}`], taum1: r[`taum1_${leg}`], Fy: r[`Fy_${leg}`], contact: r[`contact_${leg}`] })));
  const panel = (f, label) => ({
    width: 420, height: 90, data: { values },
    mark: { type: "line", strokeWidth: 1 },
    encoding: { x: { field: "t", type: "quantitative", title: "t (s)" }, y: { field: f, type: "quantitative", title: label }, color: { field: "row", type: "nominal", title: null } },
  });
  await vegaEmbed("#pins", { vconcat: [panel("yH", `hip height, leg ${leg} (m)`), panel("taum1", `τm1, leg ${leg} (N·m)`), panel("Fy", `Fy, leg ${leg} (N)`), panel("contact", "contact")] }, { ...EMBED, actions: false });
}

// The stick robot of a trace (the geometry of `animate` and docs/TRACE.md:
// the knee at (x_H + l1·sin θ1, y_H − l1·cos θ1)), relative to the mean
// hip x of each frame: one point per hip, knee and foot, and the body
// through each side's hips.
function robotFrames(rec, l1) {
  const pts = [];
  rec.forEach((r, f) => {
    let cx = 0;
    for (let i = 0; i < 6; i++) cx += r[`xH_${i}`] / 6;
    for (let i = 0; i < 6; i++) {
      const side = i < 3 ? "left (legs 0-2)" : "right (legs 3-5)";
      const hx = r[`xH_${i}`] - cx, hy = r[`yH_${i}`], th = r[`th1_${i}`];
      const joints = [[hx, hy], [hx + l1 * Math.sin(th), hy - l1 * Math.cos(th)], [r[`xF_${i}`] - cx, r[`yF_${i}`]]];
      joints.forEach(([x, y], o) => pts.push({ f, t: r.t, part: `leg ${i}`, side, o, x, y }));
      pts.push({ f, t: r.t, part: `body ${side}`, side, o: i % 3, x: hx, y: hy });
    }
  });
  return pts;
}

// The robot walking: a frame scrubber (a Vega-Lite range binding), play
// and pause at the simulated time's pace.
async function walk(rec, row) {
  const l1 = row["robot.l1"] ?? state.manifest.config["robot.l1"];
  const pts = robotFrames(rec, l1), n = rec.length;
  const xs = pts.map(p => p.x), ys = pts.map(p => p.y);
  const x = { field: "x", type: "quantitative", title: "x − mean hip x (m)", scale: { domain: [Math.min(...xs) - 0.1, Math.max(...xs) + 0.1] } };
  const y = { field: "y", type: "quantitative", title: "y (m)", scale: { domain: [Math.min(0, ...ys) - 0.05, Math.max(...ys) + 0.1] } };
  const spec = {
    width: 420, height: 200, data: { values: pts },
    params: [{ name: "frame", value: 0, bind: { input: "range", min: 0, max: n - 1, step: 1, name: "frame " } }],
    transform: [{ filter: "datum.f == frame" }],
    layer: [
      { mark: { type: "rule", color: "#999" }, encoding: { y: { datum: 0 } } },
      { mark: { type: "line", point: true }, encoding: { x, y, detail: { field: "part" }, order: { field: "o" }, color: { field: "side", type: "nominal", title: null } } },
      // the frame's time, once (one point of the frame carries it)
      { transform: [{ filter: "datum.o == 0 && datum.part == 'leg 0'" }], mark: { type: "text", align: "left", dx: 4, dy: 10 },
        encoding: { x: { value: 0 }, y: { value: 0 }, text: { field: "t", format: ".3f" } } },
    ],
  };
  const r = await vegaEmbed("#robot", spec, { ...EMBED, actions: false });
  stopPlaying();
  state.robot = { view: r.view, n, step: n > 1 ? rec[1].t - rec[0].t : 1 };
  $("play").disabled = false;
}

function stopPlaying() {
  if (state.timer) clearInterval(state.timer);
  state.timer = null;
  $("play").textContent = "play";
}

// Play advances the frame at the simulated pace (about 60 updates a second).
function togglePlay() {
  if (state.timer) { stopPlaying(); return; }
  const { view, n, step } = state.robot;
  const every = Math.max(1, Math.round(1 / 60 / step));
  state.timer = setInterval(() => {
    view.signal("frame", (view.signal("frame") + every) % n).runAsync();
  }, 1000 / 60);
  $("play").textContent = "pause";
}

// The axis pickers and the grid's slice controls.
function controls(meta) {
  const grid = isGrid() && !meta.binned;
  const axes = grid ? meta.keys : [...meta.keys, ...meta.indices.map(x => x.name), ...["dt", "err_est"].filter(c => meta.columns.includes(c))];
  $("xaxis").textContent = ""; $("yaxis").textContent = "";
  for (const [id, dflt] of [["xaxis", 0], ["yaxis", 1]]) {
    const s = $(id);
    axes.forEach(a => s.add(new Option(a, a)));
    s.selectedIndex = Math.min(dflt, axes.length - 1);
    s.onchange = () => { if (grid) slices(meta); draw(); };
  }
  const show = !grid || meta.keys.length >= 2;
  $("axes").hidden = !show;
  if (grid) slices(meta);
}

function slices(meta) {
  const box = $("slices");
  const keep = {};
  box.querySelectorAll("select").forEach(s => { keep[s.dataset.key] = s.value; });
  box.textContent = "";
  for (const k of meta.keys) {
    if (meta.keys.length < 2 || k === $("xaxis").value || k === $("yaxis").value) continue;
    const vals = [...new Set(state.rows.map(r => r[k]))].sort((a, b) => a - b);
    const label = document.createElement("label");
    label.textContent = `${k} = `;
    const s = document.createElement("select");
    s.dataset.key = k;
    vals.forEach(v => s.add(new Option(String(v), String(v))));
    if (keep[k] !== undefined) s.value = keep[k];
    s.onchange = draw;
    label.appendChild(s);
    box.appendChild(label);
  }
}

// Where strip k lies in the window (CSS pixels): what a test drags across.
function stripRect(k) {
  const canvas = document.querySelector("#map canvas").getBoundingClientRect();
  const [ox, oy] = state.view.origin();
  let found = null;
  (function walk(item, x, y) {
    for (const it of item.items || []) {
      const nx = x + (it.x || 0), ny = y + (it.y || 0);
      for (const sub of it.items || []) {
        if (!found && sub.name === `brush${k}_brush_bg`) found = { x: nx, y: ny, w: it.width, h: it.height };
      }
      if (it.items) walk(it, nx, ny);
    }
  })(state.view.scenegraph().root, 0, 0);
  return found && { x: canvas.left + ox + found.x, y: canvas.top + oy + found.y, w: found.w, h: found.h };
}
// The items of the map's marks named like `re` (for a test: one per cell),
// with where each lies in the window (CSS pixels).
function markItems(re) {
  const canvas = document.querySelector("#map canvas").getBoundingClientRect();
  const [ox, oy] = state.view.origin();
  const out = [];
  (function walk(item, x, y) {
    for (const it of item.items || []) {
      if (it.marktype && re.test(it.name || "")) {
        for (const m of it.items) out.push({ datum: m.datum, x: canvas.left + ox + x + m.x, y: canvas.top + oy + y + m.y, w: m.width, h: m.height });
      } else walk(it, x + (it.x || 0), y + (it.y || 0));
    }
  })(state.view.scenegraph().root, 0, 0);
  return out;
}
window.hexsweep = { state, pointsCsv, stripRect, selected, sliced, markItems };

// The folder as the server holds it now: its manifest and rows.
async function load() {
  const [m, r] = await Promise.all([fetch("/api/manifest").then(x => x.json()), fetch("/api/rows").then(x => x.json())]);
  state.manifest = m;
  state.meta = { keys: r.keys, indices: r.indices, columns: r.columns, numeric: r.numeric, binned: r.binned, rows: r.rows };
  state.rows = r.binned ? [] : rowsOf(r);
  state.brushCols = [...r.keys, ...r.indices.map(x => x.name)];
  const what = `${r.rows} rows over ${r.keys.join(" × ") || "points"}, ${m.backend}`;
  const progress = m.running === undefined ? "" : m.running
    ? `: the sweep is running, ${r.rows} of ${m.total_instances} rows durable (refreshed as chunks land)`
    : `: an interrupted sweep, ${r.rows} of ${m.total_instances} rows durable (resume it with sweep --resume)`;
  $("summary").textContent = what + progress + (r.binned ? "; binned by the server" : "");
}

// A sweep in progress: the page asks for the server's state every second
// and draws again when rows have landed or the sweep has finished.
async function poll() {
  const s = await fetch("/api/status").then(x => x.json());
  const finished = state.manifest.running === undefined;
  if (s.rows !== state.meta.rows || s.finished !== finished) {
    await load();
    if (isGrid()) slices(state.meta);
    await draw();
  }
  if (!s.finished) state.poll = setTimeout(poll, 1000);
}

async function main() {
  await load();
  const sel = $("index");
  for (const c of mapColumns(state.meta)) sel.add(new Option(c.title, c.name));
  sel.onchange = draw;
  $("scale").onchange = draw;
  $("stat").onchange = draw;
  for (const [id, dflt] of [["pareto-x", "E_av"], ["pareto-y", "eps_xH"]]) {
    const box = $(id);
    for (const x of state.meta.indices) box.add(new Option(x.name, x.name));
    box.value = dflt;
    box.onchange = () => { if (!state.meta.binned) drawSide(); };
  }
  $("export").onclick = exportPoints;
  $("play").onclick = togglePlay;
  state.pins = [];
  $("pin").onclick = pin;
  $("unpin").onclick = () => { state.pins = []; drawPins(); };
  $("pin-leg").onchange = drawPins;
  controls(state.meta);
  await draw();
  document.body.dataset.ready = "1";
  if (state.manifest.running !== undefined) state.poll = setTimeout(poll, 1000);
}

main();
