//! The HTTP API of `hexsweep serve` (all GET, all read-only):
//!
//! - `/api/manifest`: manifest.json;
//! - `/api/rows`: results.csv by column, `{"columns": [...], "rows": n,
//!   "keys": [swept keys], "indices": [{name, symbol, unit}], "data":
//!   {column: [values]}}`, numbers as numbers (null where not finite or
//!   empty), text as text;
//! - `/` and `/assets/NAME`: the page and its files (`ASSETS`);
//! - `/api/row?id=N`: row N, `{"id": N, "values": {column: value}}`;
//! - `/api/trace?id=N&every=K`: the trace of row N's robot at the row's own
//!   step, every K-th step (100 by default), as `simulate --trace` writes
//!   it for that point (text/csv).
//!
//! A refusal is a 4xx with `{"error": why, "parameter": name}`.

use super::folder::{json_value, Folder};
use super::guard::Hosts;
use axum::body::Bytes;
use axum::extract::{Path, Query, Request, State as With};
use axum::http::{header, StatusCode};
use axum::middleware::{self, Next};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::{Json, Router};
use serde_json::json;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

/// The most traces computed at once (each holds a simulation).
const MAX_TRACES: usize = 4;
/// The most records one trace sends (a larger request asks for a larger
/// `every`).
const MAX_TRACE_RECORDS: u64 = 200_000;

/// The page's files, compiled in (the vendored chart library: see
/// assets/serve/vendor/README.md): name, content type, bytes.
pub(crate) const ASSETS: &[(&str, &str, &[u8])] = &[
    ("app.js", JS, include_bytes!("../../assets/serve/app.js")),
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
    pub folder: Folder,
    pub hosts: Hosts,
    /// `/api/rows`, made once.
    pub rows: Bytes,
    /// Traces being computed.
    pub tracing: AtomicUsize,
}

impl State {
    pub(super) fn new(folder: Folder, hosts: Hosts) -> State {
        let rows = Bytes::from(rows_json(&folder).to_string());
        State {
            folder,
            hosts,
            rows,
            tracing: AtomicUsize::new(0),
        }
    }
}

type Shared = Arc<State>;
type Reply = Result<Response, Response>;

pub(super) fn router(state: Shared) -> Router {
    Router::new()
        .route("/", get(index))
        .route("/assets/{name}", get(asset))
        .route("/api/manifest", get(manifest))
        .route("/api/rows", get(rows))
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

async fn index() -> Response {
    (
        [(header::CONTENT_TYPE, "text/html; charset=utf-8")],
        include_str!("../../assets/serve/index.html"),
    )
        .into_response()
}

async fn asset(Path(name): Path<String>) -> Response {
    match ASSETS.iter().find(|(n, _, _)| *n == name) {
        Some((_, kind, bytes)) => ([(header::CONTENT_TYPE, *kind)], *bytes).into_response(),
        None => fail(
            StatusCode::NOT_FOUND,
            "path",
            format!("/assets/{name}: no such file"),
        ),
    }
}

async fn manifest(With(s): With<Shared>) -> Response {
    Json(s.folder.manifest.clone()).into_response()
}

async fn rows(With(s): With<Shared>) -> Response {
    ([(header::CONTENT_TYPE, "application/json")], s.rows.clone()).into_response()
}

fn rows_json(f: &Folder) -> serde_json::Value {
    let mut data = serde_json::Map::new();
    for (c, name) in f.columns.iter().enumerate() {
        let num = f.numeric[c];
        let col = f.rows.iter().map(|r| json_value(&r[c], num)).collect();
        data.insert(name.clone(), serde_json::Value::Array(col));
    }
    let indices: Vec<_> = crate::model::indices::INDEX_NAMES
        .iter()
        .zip(crate::model::indices::INDEX_UNITS)
        .map(|(name, (symbol, unit))| json!({"name": name, "symbol": symbol, "unit": unit}))
        .collect();
    let keys = f.manifest.get("swept_keys").cloned().unwrap_or(json!([]));
    json!({"columns": f.columns, "rows": f.rows.len(), "keys": keys, "indices": indices, "data": data})
}

/// The query's parameters, each named in `allowed` and given once.
fn params(
    q: Vec<(String, String)>,
    allowed: &[&str],
) -> Result<std::collections::BTreeMap<String, String>, Response> {
    let mut out = std::collections::BTreeMap::new();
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
    p: &std::collections::BTreeMap<String, String>,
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
fn row_id(s: &State, p: &std::collections::BTreeMap<String, String>) -> Result<usize, Response> {
    let n = s.folder.rows.len() as u64;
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
    let id = row_id(&s, &p)?;
    let f = &s.folder;
    let values: serde_json::Map<_, _> = f
        .columns
        .iter()
        .enumerate()
        .map(|(c, name)| (name.clone(), json_value(&f.rows[id][c], f.numeric[c])))
        .collect();
    Ok(Json(json!({"id": id, "values": values})).into_response())
}

async fn trace(With(s): With<Shared>, Query(q): Query<Vec<(String, String)>>) -> Reply {
    let p = params(q, &["id", "every"])?;
    let id = row_id(&s, &p)?;
    let every = number(&p, "every", (1, 1_000_000), Some(100))?;
    if s.tracing.fetch_add(1, Ordering::SeqCst) >= MAX_TRACES {
        s.tracing.fetch_sub(1, Ordering::SeqCst);
        let why = format!("{MAX_TRACES} traces are being computed: ask again when one is done");
        return Err(fail(StatusCode::SERVICE_UNAVAILABLE, "id", why));
    }
    let dir = s.folder.dir.clone();
    let done = tokio::task::spawn_blocking(move || trace_csv(&dir, id, every)).await;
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
fn trace_csv(dir: &std::path::Path, id: usize, every: u64) -> Result<Vec<u8>, TraceRefusal> {
    let (cfg, _) = crate::report::animate::request::row_config(dir, id, &[])
        .map_err(|e| TraceRefusal("id", e.to_string()))?;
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
