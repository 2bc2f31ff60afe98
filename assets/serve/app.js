// The page of `hexsweep serve`: the landscape of one column over the
// sweep's axes (a heat map for a grid of two axes or more, the others
// sliced; a line for one axis; a scatter of any two columns otherwise),
// brushable strips of every index and swept key linked to it (a count of
// the rows selected, exported as a points CSV), the exact row on hover, and
// the robot of a clicked cell from /api/trace.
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

function tooltipFields(meta, col) {
  const t = meta.keys.map(k => ({ field: field(k), type: "quantitative", title: k }));
  for (const x of meta.indices) t.push({ field: x.name, type: "quantitative", title: `${x.symbol} (${x.unit})`, format: ".6g" });
  for (const c of ["status", "dt", "accuracy", "err_est", "err_index", `${col}_verdict`, `${col}_err`]) {
    if (meta.columns.includes(c)) t.push({ field: c });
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
        { mark: "rect", params: [pick], encoding: { ...base, color: colour, opacity, tooltip } },
        // fallen and diverged rows have no indices: a layer of their own
        { transform: [stopped], mark: { type: "rect", color: "#777" }, encoding: { ...base, opacity, tooltip } },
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

// One strip per brushable column (the swept keys, then the indices), each
// with an interval brush on x; the map shows the rows inside every brush.
function strips(meta) {
  return {
    vconcat: state.brushCols.map((c, k) => ({
      width: 380, height: 26, data: { values: state.rows },
      transform: [{ filter: `isValid(datum['${c}'])` }],
      params: [{ name: `brush${k}`, select: { type: "interval", encodings: ["x"] } }],
      mark: { type: "tick", thickness: 1, opacity: 0.3, color: "#356" },
      encoding: { x: { field: field(c), type: "quantitative", title: c, scale: { zero: false }, axis: { titlePadding: 2, labelFontSize: 9 } } },
    })),
    spacing: 4,
  };
}

function spec(meta, col, scale) {
  return { hconcat: [landscape(meta, col, scale), strips(meta)], spacing: 30 };
}

function showCount() {
  const rows = sliced(), sel = selected(rows);
  const any = Object.values(state.brush).some(v => v);
  $("count").textContent = any ? `${sel.length} of ${rows.length} rows selected` : `${rows.length} rows (brush a strip to select)`;
  $("export").disabled = !any || sel.length === 0;
}

async function draw() {
  const col = $("index").value, scale = $("scale").value;
  state.brush = {};
  const r = await vegaEmbed("#map", spec(state.meta, col, scale), {
    renderer: "canvas", actions: { export: true, source: false, compiled: false, editor: false },
  });
  state.view = r.view;
  r.view.addSignalListener("pick", (_, v) => { if (v && v.id) trace(v.id[0]); });
  state.brushCols.forEach((c, k) => r.view.addSignalListener(`brush${k}`, (_, v) => {
    const range = v && Object.values(v)[0];
    state.brush[c] = range && range.length === 2 ? [Math.min(...range), Math.max(...range)] : null;
    showCount();
  }));
  showCount();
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

async function trace(id) {
  const title = $("detail-title");
  title.textContent = `row ${id}: simulating…`;
  const r = await fetch(`/api/trace?id=${id}&every=50`);
  if (!r.ok) { title.textContent = `row ${id}: ${(await r.json()).error}`; return; }
  const rec = parseCsv(await r.text());
  const row = state.rows[id];
  title.textContent = `row ${id} (${row.status}${row.dt ? `, dt ${row.dt} s` : ""}${row.accuracy ? `, ${row.accuracy}` : ""}): ${state.meta.keys.map(k => `${k} = ${row[k]}`).join(", ")}`;
  const panel = (prefix, label) => ({
    width: 420, height: 110, data: { values: rec },
    transform: [{ fold: [0, 1, 2, 3, 4, 5].map(i => `${prefix}_${i}`), as: ["key", "v"] },
      { calculate: "'leg ' + slice(datum.key, -1)", as: "leg" }],
    mark: { type: "line", strokeWidth: 1 },
    encoding: { x: { field: "t", type: "quantitative", title: "t (s)" }, y: { field: "v", type: "quantitative", title: label }, color: { field: "leg", type: "nominal" } },
  });
  await vegaEmbed("#trace", { vconcat: [panel("yH", "hip height (m)"), panel("taum1", "τm1 (N·m)"), panel("Fy", "foot force Fy (N)"), panel("contact", "contact")] }, { renderer: "canvas", actions: false });
  state.current = { id, rec };
  $("pin").disabled = false;
  await walk(rec, row);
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
  await vegaEmbed("#pins", { vconcat: [panel("yH", `hip height, leg ${leg} (m)`), panel("taum1", `τm1, leg ${leg} (N·m)`), panel("Fy", `Fy, leg ${leg} (N)`), panel("contact", "contact")] }, { renderer: "canvas", actions: false });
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
      { mark: { type: "text", align: "left", dx: 4, dy: 10 }, encoding: { x: { value: 0 }, y: { value: 0 }, text: { field: "t", format: ".3f" } } },
    ],
  };
  const r = await vegaEmbed("#robot", spec, { renderer: "canvas", actions: false });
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
  const grid = isGrid();
  const axes = grid ? meta.keys : [...meta.keys, ...meta.indices.map(x => x.name), ...["dt", "err_est"].filter(c => meta.columns.includes(c))];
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
window.hexsweep = { state, pointsCsv, stripRect, selected, sliced };

async function main() {
  const [m, r] = await Promise.all([fetch("/api/manifest").then(x => x.json()), fetch("/api/rows").then(x => x.json())]);
  state.manifest = m;
  state.meta = { keys: r.keys, indices: r.indices, columns: r.columns };
  state.rows = rowsOf(r);
  state.brushCols = [...r.keys, ...r.indices.map(x => x.name)];
  $("summary").textContent = `${r.rows} rows over ${r.keys.join(" × ") || "points"}, ${m.backend}`;
  const sel = $("index");
  for (const c of mapColumns(state.meta)) sel.add(new Option(c.title, c.name));
  sel.onchange = draw;
  $("scale").onchange = draw;
  $("export").onclick = exportPoints;
  $("play").onclick = togglePlay;
  state.pins = [];
  $("pin").onclick = pin;
  $("unpin").onclick = () => { state.pins = []; drawPins(); };
  $("pin-leg").onchange = drawPins;
  controls(state.meta);
  await draw();
  document.body.dataset.ready = "1";
}

main();
