// The page of `hexsweep serve`: the landscape of one index over the sweep's
// axes (a heat map for two axes, a line for one, a scatter otherwise), the
// exact row on hover, and the robot of a clicked cell from /api/trace.
"use strict";

const state = { rows: [], meta: null, manifest: null, view: null };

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

function tooltipFields(meta, idx) {
  const t = meta.keys.map(k => ({ field: field(k), type: "quantitative", title: k }));
  for (const x of meta.indices) t.push({ field: x.name, type: "quantitative", title: `${x.symbol} (${x.unit})`, format: ".6g" });
  for (const c of ["status", "dt", "accuracy", "err_est", "err_index", `${idx}_verdict`, `${idx}_err`]) {
    if (meta.columns.includes(c)) t.push({ field: c });
  }
  return t;
}

function unreliable(meta, idx) {
  const v = `${idx}_verdict`;
  if (meta.columns.includes(v)) return `datum['${v}'] != null && datum['${v}'] != 'within_rtol' && datum.status == 'ok'`;
  if (meta.columns.includes("accuracy")) return "datum.accuracy != 'within_rtol' && datum.status == 'ok'";
  return "false";
}

function spec(meta, idx, scale) {
  const unit = meta.indices.find(x => x.name === idx);
  const colour = {
    field: idx, type: "quantitative", title: `${unit.symbol} (${unit.unit})`,
    scale: { type: scale, scheme: "viridis" },
  };
  // fallen and diverged rows have no indices: a layer of their own (a
  // null colour would drop them from the map)
  const stopped = { filter: "datum.status != 'ok'" };
  const tooltip = tooltipFields(meta, idx);
  const pick = { name: "pick", select: { type: "point", on: "click", fields: ["id"] } };
  const keys = meta.keys;
  let base;
  if (keys.length >= 2) {
    const fmt = { labelOverlap: "greedy", format: ".3~g" };
    base = {
      x: { field: field(keys[0]), type: "ordinal", axis: fmt, title: keys[0] },
      y: { field: field(keys[1]), type: "ordinal", sort: "descending", axis: fmt, title: keys[1] },
    };
    return {
      data: { values: state.rows }, width: 560, height: 560,
      layer: [
        { mark: "rect", params: [pick], encoding: { ...base, color: colour, tooltip } },
        { transform: [stopped], mark: { type: "rect", color: "#777" }, encoding: { ...base, tooltip } },
        { transform: [{ filter: unreliable(meta, idx) }], mark: { type: "text", text: "×", color: "#d00" },
          encoding: { ...base, tooltip } },
      ],
    };
  }
  const x = keys.length === 1 ? field(keys[0]) : "id";
  return {
    data: { values: state.rows }, width: 620, height: 380,
    layer: [
      { mark: { type: "line", point: true }, params: [pick],
        encoding: { x: { field: x, type: "quantitative" }, y: { field: idx, type: "quantitative", scale: { type: scale }, title: `${unit.symbol} (${unit.unit})` }, tooltip } },
      { transform: [{ filter: unreliable(meta, idx) }], mark: { type: "point", shape: "cross", color: "#d00", size: 80 },
        encoding: { x: { field: x, type: "quantitative" }, y: { field: idx, type: "quantitative" }, tooltip } },
    ],
  };
}

async function draw() {
  const idx = document.getElementById("index").value;
  const scale = document.getElementById("scale").value;
  const r = await vegaEmbed("#map", spec(state.meta, idx, scale), { renderer: "canvas", actions: false });
  state.view = r.view;
  r.view.addSignalListener("pick", (_, v) => { if (v && v.id) trace(v.id[0]); });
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
  const title = document.getElementById("detail-title");
  title.textContent = `row ${id}: simulating…`;
  const r = await fetch(`/api/trace?id=${id}&every=50`);
  if (!r.ok) { title.textContent = `row ${id}: ${(await r.json()).error}`; return; }
  const rec = parseCsv(await r.text());
  const row = state.rows[id];
  title.textContent = `row ${id} (${row.status}${row.dt ? `, dt ${row.dt} s` : ""}${row.accuracy ? `, ${row.accuracy}` : ""}): ${state.meta.keys.map(k => `${k} = ${row[k]}`).join(", ")}`;
  const panel = (prefix, label) => ({
    width: 420, height: 110, data: { values: rec },
    transform: [{ fold: [0, 1, 2, 3, 4, 5].map(i => `${prefix}_${i}`), as: ["leg", "v"] }],
    mark: { type: "line", strokeWidth: 1 },
    encoding: { x: { field: "t", type: "quantitative", title: "t (s)" }, y: { field: "v", type: "quantitative", title: label }, color: { field: "leg", type: "nominal" } },
  });
  await vegaEmbed("#trace", { vconcat: [panel("yH", "hip height (m)"), panel("taum1", "τm1 (N·m)"), panel("Fy", "foot force Fy (N)"), panel("contact", "contact")] }, { renderer: "canvas", actions: false });
}

async function main() {
  const [m, r] = await Promise.all([fetch("/api/manifest").then(x => x.json()), fetch("/api/rows").then(x => x.json())]);
  state.manifest = m;
  state.meta = { keys: r.keys, indices: r.indices, columns: r.columns };
  state.rows = rowsOf(r);
  document.getElementById("summary").textContent = `${r.rows} rows over ${r.keys.join(" × ") || "points"}, ${m.backend}`;
  const sel = document.getElementById("index");
  for (const x of r.indices) sel.add(new Option(`${x.symbol} (${x.unit})`, x.name));
  sel.onchange = draw;
  document.getElementById("scale").onchange = draw;
  await draw();
}

main();
