// The page of `hexsweep serve` over a folder of more than 50 000 rows: the
// server bins the rows per screen cell (/api/bins: count, stopped count,
// mean, min and max of the shown column per cell) and the map draws the
// cells; hovering a cell lists its rows (/api/bin), and a listed row can
// be clicked for its robot. app.js calls drawBins for such a folder.
"use strict";

// Cells along each axis of the binned map.
const BINS_X = 120, BINS_Y = 90;

function binQuery(extra) {
  const q = new URLSearchParams({ x: $("xaxis").value, y: $("yaxis").value, nx: BINS_X, ny: BINS_Y, ...extra });
  return q.toString();
}

async function drawBins() {
  $("parallel").textContent = "";
  const col = $("index").value, scale = $("scale").value, stat = $("stat").value;
  $("stat-box").hidden = false;
  const r = await fetch(`/api/bins?${binQuery({ c: col })}`);
  const b = await r.json();
  if (!r.ok) { $("count").textContent = `${b.parameter}: ${b.error}`; return; }
  const ex = b.x.edges, ey = b.y.edges;
  const cells = b.cells.map(([i, j, count, stopped, mean, min, max]) =>
    ({ i, j, x0: ex[i], x1: ex[i + 1], y0: ey[j], y1: ey[j + 1], count, stopped, mean, min, max }));
  const c = mapColumns(state.meta).find(x => x.name === col);
  const xk = b.x.column, yk = b.y.column;
  const colour = stat === "count"
    ? { field: "count", type: "quantitative", title: "rows in the cell", scale: { type: scale, scheme: "greys" } }
    : { field: stat, type: "quantitative", title: `${stat} of ${c.title}`, scale: { type: scale, scheme: "viridis" } };
  const tooltip = [
    { field: "count", title: "rows" }, { field: "stopped", title: "fallen or diverged" },
    { field: "mean", title: `mean ${col}`, format: ".6g" }, { field: "min", title: `min ${col}`, format: ".6g" },
    { field: "max", title: `max ${col}`, format: ".6g" },
    { field: "x0", title: `${xk} from`, format: ".6g" }, { field: "y0", title: `${yk} from`, format: ".6g" },
  ];
  const place = {
    x: { field: "x0", type: "quantitative", title: xk, scale: { zero: false } }, x2: { field: "x1" },
    y: { field: "y0", type: "quantitative", title: yk, scale: { zero: false } }, y2: { field: "y1" },
  };
  const spec = {
    width: 600, height: 450, data: { values: cells },
    layer: [
      // cells with no finite value of the shown column (fallen or diverged
      // rows only); beneath the others (drawn above, it hides them from the
      // pointer)
      { name: "bins_empty", transform: [{ filter: `datum['${stat}'] == null` }], mark: { type: "rect", color: "#777" },
        encoding: { ...place, tooltip } },
      { name: "bins", mark: "rect", encoding: { ...place, color: colour, tooltip } },
    ],
  };
  const v = await vegaEmbed("#map", spec, { ...EMBED, actions: { export: true, source: false, compiled: false, editor: false } });
  state.view = v.view;
  // the cell under the pointer, found by the server's cut of the axes (not
  // by the marks: the page's lists follow the pointer across empty cells too)
  const byCell = new Map(cells.map(x => [`${x.i},${x.j}`, x]));
  const cut = (a, v) => (v < a.lo || v > a.hi ? null : a.hi > a.lo ? Math.min(a.n - 1, Math.floor((v - a.lo) / (a.hi - a.lo) * a.n)) : 0);
  v.view.addEventListener("pointermove", ev => {
    const box = document.querySelector("#map canvas").getBoundingClientRect();
    const [ox, oy] = v.view.origin();
    const x = v.view.scale("x").invert(ev.clientX - box.left - ox), y = v.view.scale("y").invert(ev.clientY - box.top - oy);
    const i = cut(b.x, x), j = cut(b.y, y);
    const at = i == null || j == null ? null : byCell.get(`${i},${j}`);
    if (at && state.hovered !== `${i},${j}`) members(at);
  });
  $("count").textContent = `${b.rows} rows in ${b.cells.length} cells of ${BINS_X} × ${BINS_Y} (binned by the server; grey: no finite ${col}; hover a cell for its rows)`;
  $("export").disabled = true;
}

// The rows of a cell: its statistics, and the first 50 rows with the shown column.
async function members(cell) {
  const { i, j } = cell;
  state.hovered = `${i},${j}`;
  const r = await fetch(`/api/bin?${binQuery({ i, j, limit: 50 })}`).then(x => x.json());
  if (state.hovered !== `${i},${j}`) return;
  const col = $("index").value, keys = state.meta.keys;
  const box = $("bin-rows");
  box.textContent = "";
  const head = document.createElement("p");
  head.className = "note";
  const num = v => (v == null ? "none" : Number(v).toPrecision(6));
  head.textContent = `mean ${num(cell.mean)}, min ${num(cell.min)}, max ${num(cell.max)} of ${col} (${cell.stopped} fallen or diverged) over ${r.count} rows in ${$("xaxis").value} ${r.x[0].toPrecision(4)}…${r.x[1].toPrecision(4)}, ${$("yaxis").value} ${r.y[0].toPrecision(4)}…${r.y[1].toPrecision(4)}${r.count > r.rows.length ? ` (the first ${r.rows.length}; click one for its robot)` : " (click one for its robot)"}`;
  box.appendChild(head);
  const t = document.createElement("table");
  const cols = ["id", ...keys, col, "status", ...["accuracy", "dt"].filter(c => state.meta.columns.includes(c))];
  t.insertRow().append(...cols.map(c => Object.assign(document.createElement("th"), { textContent: c })));
  for (const row of r.rows) {
    const tr = t.insertRow();
    tr.dataset.id = row.id;
    tr.onclick = () => trace(row.id);
    for (const c of cols) tr.insertCell().textContent = row[c] == null ? "" : String(row[c]);
  }
  box.appendChild(t);
}
