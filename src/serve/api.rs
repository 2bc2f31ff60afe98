//! The HTTP API of `hexsweep serve` (all GET, all read-only):
//!
//! - `/api/manifest`: manifest.json (for a sweep in progress, what its
//!   progress record says: `running`, `sweep`, `swept_keys`, `config`,
//!   `backend`, `total_instances`, `instances`);
//! - `/api/status`: `{"rows": n, "total": N, "running": bool, "finished":
//!   bool}`, what a page polls to refresh as chunks land;
//! - `/api/rows`: results.csv by column, `{"columns": [...], "rows": n,
//!   "keys": [swept keys], "indices": [{name, symbol, unit}], "binned":
//!   bool, "data": {column: [values]}}`, numbers as numbers (null where
//!   not finite or empty), text as text; above `Options::bin_above` rows `binned`
//!   is true and `data` is left out (the page asks for bins);
//! - `/api/bins?x=X&y=Y&c=C&nx=K&ny=K`: the rows binned in a grid of
//!   screen cells over columns X and Y, with the count, stopped count and
//!   mean/min/max of column C per non-empty cell (`bins`);
//! - `/api/bin?x=X&y=Y&nx=K&ny=K&i=I&j=J&limit=L`: the rows of one of
//!   those cells (how many, and the first L in full);
//! - `/` and `/assets/NAME`: the page and its files (`ASSETS`);
//! - `/api/row?id=N`: row N, `{"id": N, "values": {column: value}}`;
//! - `/api/trace?id=N&every=K`: the trace of row N's robot at the row's own
//!   step, every K-th step (100 by default), as `simulate --trace` writes
//!   it for that point (text/csv), from the run's config with the row's
//!   keys and step (a merge's, from the folder as `animate` reads it).
//!
//! A refusal is a 4xx with `{"error": why, "parameter": name}`.

use super::bins::{self, Cut, MAX_BINS};
use super::folder::{Folder, Tail};
use super::guard::Hosts;
use axum::body::Bytes;
use axum::extract::{Path, Query, Request, State as With};
use axum::http::{header, StatusCode};
use axum::middleware::{self, Next};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::{Json, Router};
use serde_json::json;
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, RwLock};

/// The most traces computed at once (each holds a simulation).
const MAX_TRACES: usize = 4;
/// The most records one trace sends (a larger request asks for a larger
/// `every`).
const MAX_TRACE_RECORDS: u64 = 200_000;

/// The page's files, compiled in (the vendored chart library: see
/// assets/serve/vendor/README.md): name, content type, bytes.
pub(crate) const ASSETS: &[(&str, &str, &[u8])] = &[
    ("app.js", JS, include_bytes!("../../assets/serve/app.js")),
    ("bins.js", JS, include_bytes!("../../assets/serve/bins.js")),
    (
        "vega.min.js",
        JS,
        include_bytes!("../../assets/serve/vendor/vega.min.js"),
    ),
    (
        "vega-lite.min.js",
        JS,
        include_bytes!("../../assets/serve/vendor/vega-lite.min.js"),
    ),
    (
        "vega-embed.min.js",
        JS,
        include_bytes!("../../assets/serve/vendor/vega-embed.min.js"),
    ),
    (
        "vega.LICENSE",
        TEXT,
        include_bytes!("../../assets/serve/vendor/vega.LICENSE"),
    ),
    (
        "vega-lite.LICENSE",
        TEXT,
        include_bytes!("../../assets/serve/vendor/vega-lite.LICENSE"),
    ),
    (
        "vega-embed.LICENSE",
        TEXT,
        include_bytes!("../../assets/serve/vendor/vega-embed.LICENSE"),
    ),
];
const JS: &str = "text/javascript; charset=utf-8";
const TEXT: &str = "text/plain; charset=utf-8";

/// What every handler reads.
pub(super) struct State {
    /// The folder as last read, with its `/api/rows` (made once per read).
    now: RwLock<Arc<(Folder, Bytes)>>,
    /// How far a folder in progress has been read.
    tail: Mutex<Option<Tail>>,
    pub hosts: Hosts,
    /// Above this many rows, bins instead of rows.
    bin_above: usize,
    /// Traces being computed.
    pub tracing: AtomicUsize,
}

impl State {
    pub(super) fn new(folder: Folder, tail: Option<Tail>, hosts: Hosts, bin_above: usize) -> State {
        let rows = Bytes::from(rows_json(&folder, bin_above).to_string());
        State {
            now: RwLock::new(Arc::new((folder, rows))),
            tail: Mutex::new(tail),
            hosts,
            bin_above,
            tracing: AtomicUsize::new(0),
        }
    }

    /// The folder as last read.
    fn folder(&self) -> Arc<(Folder, Bytes)> {
        self.now.read().unwrap_or_else(|e| e.into_inner()).clone()
    }

    /// Whether the folder is a sweep in progress (to be refreshed).
    pub(super) fn in_progress(&self) -> bool {
        self.folder().0.progress.is_some()
    }

    /// Reads what landed in a folder in progress since the last read: the
    /// new durable rows, or the whole folder once its sweep has finished.
    /// A read that fails (a chunk landing as it is read) keeps the last
    /// one and is tried again.
    pub(super) fn refresh(&self) {
        let now = self.folder();
        let next = if now.0.has_finished() {
            Folder::finished(&now.0.dir).ok()
        } else {
            let mut tail = self.tail.lock().unwrap_or_else(|e| e.into_inner());
            match tail.as_mut() {
                Some(t) => t.advance(&now.0).ok().flatten(),
                None => None,
            }
        };
        if let Some(f) = next {
            let rows = Bytes::from(rows_json(&f, self.bin_above).to_string());
            *self.now.write().unwrap_or_else(|e| e.into_inner()) = Arc::new((f, rows));
        }
    }
}

type Shared = Arc<State>;
type Params = BTreeMap<String, String>;
type Reply = Result<Response, Response>;

pub(super) fn router(state: Shared) -> Router {
    Router::new()
        .route("/", get(index))
        .route("/assets/{name}", get(asset))
        .route("/api/manifest", get(manifest))
        .route("/api/rows", get(rows))
        .route("/api/status", get(status))
        .route("/api/bins", get(bin_grid))
        .route("/api/bin", get(bin_rows))
        .route("/api/row", get(row))
        .route("/api/trace", get(trace))
        .fallback(not_found)
        .layer(middleware::from_fn_with_state(state.clone(), guard))
        .with_state(state)
}

/// A refusal: `status`, and what is wrong with `parameter`.
fn fail(status: StatusCode, parameter: &str, why: impl Into<String>) -> Response {
    let body = json!({"error": why.into(), "parameter": parameter});
    (status, Json(body)).into_response()
}

async fn guard(With(s): With<Shared>, req: Request, next: Next) -> Response {
    let refusal = {
        let h = |n| req.headers().get(n).and_then(|v| v.to_str().ok());
        s.hosts.refusal(h(header::HOST), h(header::ORIGIN))
    };
    match refusal {
        Some(why) => fail(StatusCode::FORBIDDEN, "Host", why),
        None => next.run(req).await,
    }
}

async fn not_found(req: Request) -> Response {
    let path = req.uri().path().to_string();
    fail(
        StatusCode::NOT_FOUND,
        "path",
        format!("{path}: no such page or API"),
    )
}

/// `HEXSWEEP_SERVE_ASSETS=DIR` (a debug build only, for work on the page):
/// the page's own files (index.html, app.js, bins.js) are read from DIR at
/// each request instead of the compiled-in ones.
fn page_file(name: &str, compiled: &'static [u8]) -> Bytes {
    #[cfg(debug_assertions)]
    if let Some(dir) = std::env::var_os("HEXSWEEP_SERVE_ASSETS") {
        if let Ok(b) = std::fs::read(std::path::Path::new(&dir).join(name)) {
            return Bytes::from(b);
        }
    }
    let _ = name;
    Bytes::from_static(compiled)
}

async fn index() -> Response {
    let page = page_file(
        "index.html",
        include_bytes!("../../assets/serve/index.html"),
    );
    ([(header::CONTENT_TYPE, "text/html; charset=utf-8")], page).into_response()
}

async fn asset(Path(name): Path<String>) -> Response {
    match ASSETS.iter().find(|(n, _, _)| *n == name) {
        Some((n, kind, bytes)) => {
            ([(header::CONTENT_TYPE, *kind)], page_file(n, bytes)).into_response()
        }
        None => fail(
            StatusCode::NOT_FOUND,
            "path",
            format!("/assets/{name}: no such file"),
        ),
    }
}

async fn manifest(With(s): With<Shared>) -> Response {
    Json(s.folder().0.manifest.clone()).into_response()
}

async fn rows(With(s): With<Shared>) -> Response {
    let rows = s.folder().1.clone();
    ([(header::CONTENT_TYPE, "application/json")], rows).into_response()
}

async fn status(With(s): With<Shared>) -> Response {
    let now = s.folder();
    let f = &now.0;
    let body = json!({
        "rows": f.table.len,
        "total": f.progress.map_or(f.table.len, |p| p.total),
        "running": f.progress.is_some_and(|p| p.running),
        "finished": f.progress.is_none(),
    });
    Json(body).into_response()
}

fn rows_json(f: &Folder, bin_above: usize) -> serde_json::Value {
    let t = &f.table;
    let binned = t.len > bin_above;
    let mut data = serde_json::Map::new();
    for (name, col) in t.names.iter().zip(&t.cols).filter(|_| !binned) {
        let v = (0..t.len).map(|i| col.json(i)).collect();
        data.insert(name.clone(), serde_json::Value::Array(v));
    }
    let indices: Vec<_> = crate::model::indices::INDEX_NAMES
        .iter()
        .zip(crate::model::indices::INDEX_UNITS)
        .map(|(name, (symbol, unit))| json!({"name": name, "symbol": symbol, "unit": unit}))
        .collect();
    let keys = f.manifest.get("swept_keys").cloned().unwrap_or(json!([]));
    let numeric: Vec<&String> = t
        .names
        .iter()
        .zip(&t.cols)
        .filter(|(_, c)| c.numbers().is_some())
        .map(|(n, _)| n)
        .collect();
    let mut out = json!({"columns": t.names, "numeric": numeric, "rows": t.len, "keys": keys,
        "indices": indices, "binned": binned});
    if !binned {
        out["data"] = serde_json::Value::Object(data);
    }
    out
}

/// The query's parameters, each named in `allowed` and given once.
fn params(q: Vec<(String, String)>, allowed: &[&str]) -> Result<Params, Response> {
    let mut out = BTreeMap::new();
    for (k, v) in q {
        if !allowed.contains(&k.as_str()) {
            let why = format!("unknown parameter (this API takes {})", allowed.join(", "));
            return Err(fail(StatusCode::BAD_REQUEST, &k, why));
        }
        if out.insert(k.clone(), v).is_some() {
            return Err(fail(StatusCode::BAD_REQUEST, &k, "given more than once"));
        }
    }
    Ok(out)
}

/// Parameter `name` as a whole number in [lo, hi], or `default`.
fn number(
    p: &Params,
    name: &str,
    (lo, hi): (u64, u64),
    default: Option<u64>,
) -> Result<u64, Response> {
    let Some(text) = p.get(name) else {
        return default.ok_or_else(|| fail(StatusCode::BAD_REQUEST, name, "missing"));
    };
    match text.parse::<u64>() {
        Ok(v) if (lo..=hi).contains(&v) => Ok(v),
        Ok(_) | Err(_) => Err(fail(
            StatusCode::BAD_REQUEST,
            name,
            format!("{text:?}: expected a whole number from {lo} to {hi}"),
        )),
    }
}

/// The `id` of a row of the folder.
fn row_id(f: &Folder, p: &Params) -> Result<usize, Response> {
    let n = f.table.len as u64;
    let id = number(p, "id", (0, u64::MAX), None)?;
    match id < n {
        true => Ok(id as usize),
        false => Err(fail(
            StatusCode::NOT_FOUND,
            "id",
            format!(
                "no row {id}: the sweep has {n} rows (0 to {})",
                n.saturating_sub(1)
            ),
        )),
    }
}

async fn row(With(s): With<Shared>, Query(q): Query<Vec<(String, String)>>) -> Reply {
    let p = params(q, &["id"])?;
    let now = s.folder();
    let id = row_id(&now.0, &p)?;
    Ok(Json(json!({"id": id, "values": now.0.table.row_json(id)})).into_response())
}

/// Parameter `name`: a numeric column of the folder.
fn column<'a>(f: &'a Folder, p: &Params, name: &str) -> Result<&'a [f64], Response> {
    let Some(col) = p.get(name) else {
        return Err(fail(StatusCode::BAD_REQUEST, name, "missing"));
    };
    match f.table.col(col) {
        Some(c) => c.numbers().ok_or_else(|| {
            fail(
                StatusCode::BAD_REQUEST,
                name,
                format!("{col:?} is a text column, not numbers"),
            )
        }),
        None => Err(fail(
            StatusCode::BAD_REQUEST,
            name,
            format!(
                "{col:?}: no such column (results.csv has {})",
                f.table.names.join(", ")
            ),
        )),
    }
}

/// The cut of parameter `axis` (a column) into parameter `n` cells.
fn cut_of<'a>(
    f: &'a Folder,
    p: &Params,
    axis: &str,
    n: &str,
) -> Result<(Cut, &'a [f64]), Response> {
    let v = column(f, p, axis)?;
    let k = number(p, n, (1, MAX_BINS), Some(100))? as usize;
    let why = format!("{:?} has no finite value to bin", p[axis]);
    let c = Cut::of(v, k).ok_or_else(|| fail(StatusCode::UNPROCESSABLE_ENTITY, axis, why))?;
    Ok((c, v))
}

async fn bin_grid(With(s): With<Shared>, Query(q): Query<Vec<(String, String)>>) -> Reply {
    let p = params(q, &["x", "y", "c", "nx", "ny"])?;
    let now = s.folder();
    let f = &now.0;
    let (cx, x) = cut_of(f, &p, "x", "nx")?;
    let (cy, y) = cut_of(f, &p, "y", "ny")?;
    let c = column(f, &p, "c")?;
    let cells = bins::bins(&f.table, [x, y, c], cx, cy);
    let edges = |cut: Cut| (0..=cut.n).map(|k| cut.edges(k).0).collect::<Vec<_>>();
    let cells: Vec<_> = cells
        .iter()
        .map(|b| json!([b.i, b.j, b.count, b.stopped, b.mean, b.min, b.max]))
        .collect();
    let body = json!({
        "rows": f.table.len,
        "x": {"column": p["x"], "lo": cx.lo, "hi": cx.hi, "n": cx.n, "edges": edges(cx)},
        "y": {"column": p["y"], "lo": cy.lo, "hi": cy.hi, "n": cy.n, "edges": edges(cy)},
        "c": p["c"],
        "fields": ["i", "j", "count", "stopped", "mean", "min", "max"],
        "cells": cells,
    });
    Ok(Json(body).into_response())
}

async fn bin_rows(With(s): With<Shared>, Query(q): Query<Vec<(String, String)>>) -> Reply {
    let p = params(q, &["x", "y", "nx", "ny", "i", "j", "limit"])?;
    let now = s.folder();
    let f = &now.0;
    let (cx, x) = cut_of(f, &p, "x", "nx")?;
    let (cy, y) = cut_of(f, &p, "y", "ny")?;
    let i = number(&p, "i", (0, cx.n as u64 - 1), None)? as usize;
    let j = number(&p, "j", (0, cy.n as u64 - 1), None)? as usize;
    let limit = number(&p, "limit", (0, 1000), Some(50))? as usize;
    let (count, ids) = bins::members(x, y, cx, cy, (i, j), limit);
    let rows: Vec<_> = ids.iter().map(|&r| f.table.row_json(r)).collect();
    let (x0, x1) = cx.edges(i);
    let (y0, y1) = cy.edges(j);
    let body = json!({"count": count, "x": [x0, x1], "y": [y0, y1], "rows": rows});
    Ok(Json(body).into_response())
}

async fn trace(With(s): With<Shared>, Query(q): Query<Vec<(String, String)>>) -> Reply {
    let p = params(q, &["id", "every"])?;
    let now = s.folder();
    let id = row_id(&now.0, &p)?;
    if now.0.progress.is_some() && matches!(now.0.source, super::folder::Source::Dir) {
        let why = "the sweep is still in progress and its record has no plan (an older version's): its robots can be traced once it has finished";
        return Err(fail(StatusCode::CONFLICT, "id", why));
    }
    let every = number(&p, "every", (1, 1_000_000), Some(100))?;
    if s.tracing.fetch_add(1, Ordering::SeqCst) >= MAX_TRACES {
        s.tracing.fetch_sub(1, Ordering::SeqCst);
        let why = format!("{MAX_TRACES} traces are being computed: ask again when one is done");
        return Err(fail(StatusCode::SERVICE_UNAVAILABLE, "id", why));
    }
    let held = now.clone();
    let done = tokio::task::spawn_blocking(move || trace_csv(&held.0, id, every)).await;
    s.tracing.fetch_sub(1, Ordering::SeqCst);
    match done {
        Ok(Ok(csv)) => Ok(([(header::CONTENT_TYPE, "text/csv")], csv).into_response()),
        Ok(Err(TraceRefusal(param, why))) => {
            Err(fail(StatusCode::UNPROCESSABLE_ENTITY, param, why))
        }
        Err(e) => Err(fail(StatusCode::INTERNAL_SERVER_ERROR, "id", e.to_string())),
    }
}

/// Why a trace was not made, and the parameter to change.
struct TraceRefusal(&'static str, String);

/// Row `id`'s trace, every `every`-th step, as `simulate --trace` writes it
/// for the row's config at the row's own step.
fn trace_csv(f: &Folder, id: usize, every: u64) -> Result<Vec<u8>, TraceRefusal> {
    let cfg = f.row_config(id).map_err(|e| TraceRefusal("id", e))?;
    let steps = crate::model::params::Windows::new(&cfg.params, &cfg.sim).total();
    let least = steps.div_ceil(MAX_TRACE_RECORDS);
    if every < least {
        let why = format!(
            "row {id} runs {steps} steps: every must be at least {least} (at most {MAX_TRACE_RECORDS} records)"
        );
        return Err(TraceRefusal("every", why));
    }
    let mut w = crate::report::trace::TraceWriter::new(Vec::new(), every)
        .map_err(|e| TraceRefusal("id", e.to_string()))?;
    let mut err = None;
    crate::backend::reference::simulate_observed(&cfg.params, &cfg.sim, |rec| {
        if err.is_none() {
            err = w.observe(rec).err();
        }
    });
    if let Some(e) = err {
        return Err(TraceRefusal("id", e.to_string()));
    }
    w.finish().map_err(|e| TraceRefusal("id", e.to_string()))
}
