//! The page of `hexsweep serve` in a real browser: headless Chromium over
//! WebDriver (chromedriver on loopback, driven by fantoccini). It paints
//! the map with a picker of every index and of the rows' own `dt`, a real
//! pointer drag on a strip brushes the rows (the count is that of
//! results.csv's rows in the range), the selection exports as a points CSV
//! that `sweep --points` runs, and a click on a cell draws its robot's
//! trace and the robot walking (play, pause, the frame slider); two rows
//! pinned share one time base. The page raises no error; the map has one
//! mark per cell; hovering a named cell shows its row's exact numbers.
//! A second test follows a running sweep's page as its chunks land, and
//! the binned page of a folder above `--bin-above` rows. Screenshots of
//! each view are written under `target/tmp/serve-screenshots/`. Without
//! chromium and chromedriver it skips with the reason (under CI=true it
//! fails: `.ci/run` installs them).

use crate::common;

use common::{hexsweep, sweep};
use fantoccini::actions::{InputSource, MouseActions, PointerAction, MOUSE_BUTTON_LEFT};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// A 6 × 4 grid of quick robots (one Kf_low collapses), each refined on
/// its own (the rows carry their step and error estimate).
const CONFIG: &str =
    "[sim]\ndt = \"auto\"\ndt_min = 2.5e-5\nwarmup_cycles = 0.5\neval_cycles = 0.5\n\
[sweep]\nmode = \"grid\"\n[sweep.axes]\n\
\"control.kf_low\" = { start = 0.0, stop = 0.9, steps = 6 }\n\
\"control.kp\" = { start = 1000.0, stop = 4000.0, steps = 4 }\n";

/// A child process killed when dropped.
pub(crate) struct Killed(pub(crate) Child);

impl Drop for Killed {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// The browser and its driver, or None (skipped, or a failure under CI).
pub(crate) fn browser() -> Option<(PathBuf, PathBuf)> {
    let find = |names: &[&str]| {
        names.iter().find_map(|n| {
            std::env::var_os("PATH").and_then(|p| {
                std::env::split_paths(&p)
                    .map(|d| d.join(n))
                    .find(|f| f.is_file())
            })
        })
    };
    let chrome = find(&["chromium", "chromium-browser", "google-chrome"]);
    let driver = find(&["chromedriver"]);
    match (chrome, driver) {
        (Some(c), Some(d)) => Some((c, d)),
        _ if std::env::var("CI").as_deref() == Ok("true") => {
            panic!("CI=true: chromium and chromedriver are needed for the browser tests")
        }
        _ => {
            eprintln!("skipped: no chromium and chromedriver on PATH (apt-get install chromium chromium-driver)");
            None
        }
    }
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// chromedriver on a free loopback port, once it answers.
pub(crate) fn start_driver(driver: &Path) -> (Killed, String) {
    let port = free_port();
    let child = Command::new(driver)
        .arg(format!("--port={port}"))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t = Instant::now();
    while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(
            t.elapsed() < Duration::from_secs(20),
            "chromedriver did not start"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    (Killed(child), format!("http://127.0.0.1:{port}"))
}

/// `hexsweep serve DIR ARGS…` and the page's URL.
pub(crate) fn start_server(dir: &Path, args: &[&str]) -> (Killed, String) {
    use std::io::BufRead;
    let mut child = hexsweep("serve").arg(dir).args(args).spawn();
    let mut line = String::new();
    std::io::BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let url = line
        .split_whitespace()
        .find(|w| w.starts_with("http://"))
        .unwrap_or_else(|| panic!("no URL in {line:?}"))
        .to_string();
    (Killed(child), url)
}

pub(crate) async fn js(c: &fantoccini::Client, script: &str) -> Value {
    c.execute(script, vec![]).await.unwrap()
}

/// Waits for `script` to return a truthy value, at most 30 s.
pub(crate) async fn until(c: &fantoccini::Client, script: &str) -> Value {
    let t = Instant::now();
    loop {
        let v = js(c, script).await;
        if !(v.is_null() || v == json!(false) || v == json!("") || v == json!(0)) {
            return v;
        }
        if t.elapsed() > Duration::from_secs(30) {
            let errors = js(c, "return window.__errors").await;
            panic!("never true: {script} (the page's errors: {errors})");
        }
        tokio::time::sleep(Duration::from_millis(25)).await;
    }
}

/// A press at `from`, a move to `to` and a release, in window pixels.
pub(crate) async fn drag(c: &fantoccini::Client, from: (f64, f64), to: (f64, f64)) {
    let at = |(x, y): (f64, f64)| PointerAction::MoveTo {
        duration: Some(Duration::from_millis(50)),
        x: x.round(),
        y: y.round(),
    };
    let mouse = MouseActions::new("mouse".into())
        .then(at(from))
        .then(PointerAction::Down {
            button: MOUSE_BUTTON_LEFT,
        })
        .then(at(to))
        .then(PointerAction::Up {
            button: MOUSE_BUTTON_LEFT,
        });
    c.perform_actions(mouse).await.unwrap();
}

/// results.csv's rows as maps of column to text.
pub(crate) fn rows_of(dir: &Path) -> Vec<std::collections::HashMap<String, String>> {
    let mut r = csv::Reader::from_path(dir.join("results.csv")).unwrap();
    let head: Vec<String> = r.headers().unwrap().iter().map(str::to_string).collect();
    r.records()
        .map(|rec| {
            head.iter()
                .cloned()
                .zip(rec.unwrap().iter().map(str::to_string))
                .collect()
        })
        .collect()
}

#[test]
fn the_page_paints_brushes_exports_and_draws_a_robot_in_a_real_browser() {
    let Some((chrome, driver)) = browser() else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let cfg = common::write_file(tmp.path(), "grid.toml", CONFIG);
    let out = tmp.path().join("out");
    common::assert_ok(
        &sweep(&cfg, &out)
            .backend("cpu")
            .no_step_check()
            .arg("-q")
            .output(),
    );
    let rows = rows_of(&out);
    let (_server, url) = start_server(&out, &[]);
    let (_driver, wd) = start_driver(&driver);
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    rt.block_on(async {
        let c = session(&chrome, &wd).await;
        c.goto(&url).await.unwrap();
        until(&c, "return document.body.dataset.ready").await;
        check_page(&c, &rows).await;
        check_hover(&c, &rows).await;
        check_pareto(&c, &rows).await;
        shoot(&c, "landscape").await;
        let csv = check_brush(&c, &rows).await;
        shoot(&c, "brushed").await;
        check_robot(&c).await;
        shoot(&c, "robot").await;
        check_pins(&c).await;
        shoot(&c, "pins").await;
        no_errors(&c).await;
        c.close().await.unwrap();
        // the export re-sweeps: `sweep --points` takes it
        // with the sweep's config less its [sweep] table
        let points = common::write_file(tmp.path(), "points.csv", &csv);
        let base = CONFIG.split("[sweep]").next().unwrap();
        let base = common::write_file(tmp.path(), "base.toml", base);
        let again = tmp.path().join("again");
        common::assert_ok(
            &sweep(&base, &again)
                .backend("cpu")
                .arg("-q")
                .arg("--points")
                .arg(&points)
                .output(),
        );
        assert_eq!(rows_of(&again).len(), csv.lines().count() - 1);
    });
}

/// A headless Chromium session through the driver at `wd`.
pub(crate) async fn session(chrome: &Path, wd: &str) -> fantoccini::Client {
    let mut caps = serde_json::Map::new();
    caps.insert("browserName".into(), json!("chrome"));
    caps.insert(
        "goog:chromeOptions".into(),
        json!({"binary": chrome, "args": ["--headless", "--no-sandbox", "--disable-gpu", "--window-size=1400,1100"]}),
    );
    fantoccini::ClientBuilder::new(hyper_util::client::legacy::connect::HttpConnector::new())
        .capabilities(caps)
        .connect(wd)
        .await
        .expect("a chromium session")
}

/// Writes a screenshot of the page as `target/tmp/serve-screenshots/NAME.png`.
pub(crate) async fn shoot(c: &fantoccini::Client, name: &str) {
    let png = c.screenshot().await.unwrap();
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("serve-screenshots");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{name}.png"));
    std::fs::write(&path, png).unwrap();
    eprintln!("screenshot: {}", path.display());
}

/// The page raised no error and logged none (`window.__errors`).
pub(crate) async fn no_errors(c: &fantoccini::Client) {
    assert_eq!(
        js(c, "return window.__errors").await,
        json!([]),
        "errors on the page"
    );
}

/// The map's mark items named like `re`: their data and where they lie.
pub(crate) async fn marks(c: &fantoccini::Client, re: &str) -> Vec<Value> {
    let script = format!(
        "window.scrollTo(0, 0); return window.hexsweep.markItems(/{re}/).map(m => ({{id: m.datum.id, i: m.datum.i, j: m.datum.j, x: m.x + m.w / 2, y: m.y + m.h / 2}}))"
    );
    js(c, &script).await.as_array().unwrap().clone()
}

/// The tooltip's rows, title to text, once it shows `want` rows or more.
pub(crate) async fn tooltip(c: &fantoccini::Client) -> std::collections::HashMap<String, String> {
    let t = until(c, "const rows = [...document.querySelectorAll('#vg-tooltip-element.visible tr')]; return rows.length > 3 && rows.map(r => [r.cells[0].textContent, r.cells[1].textContent])").await;
    t.as_array()
        .unwrap()
        .iter()
        .map(|kv| {
            let key = kv[0].as_str().unwrap();
            // an index's title is `name: symbol (unit)`
            let key = key.split(':').next().unwrap().to_string();
            (key, kv[1].as_str().unwrap().to_string())
        })
        .collect()
}

/// A pointer move to `at`.
pub(crate) async fn hover_at(c: &fantoccini::Client, (x, y): (f64, f64)) {
    let mouse = MouseActions::new("mouse".into()).then(PointerAction::MoveTo {
        duration: Some(Duration::from_millis(30)),
        x: x.round(),
        y: y.round(),
    });
    c.perform_actions(mouse).await.unwrap();
}

/// The Pareto front of E_av and eps_xH drawn is the rows of results.csv
/// that walked and that no other such row beats on both.
async fn check_pareto(c: &fantoccini::Client, rows: &[std::collections::HashMap<String, String>]) {
    let ok: Vec<(usize, f64, f64)> = rows
        .iter()
        .enumerate()
        .filter(|(_, r)| r["status"] == "ok")
        .map(|(i, r)| (i, r["E_av"].parse().unwrap(), r["eps_xH"].parse().unwrap()))
        .collect();
    let want: Vec<usize> = ok
        .iter()
        .filter(|(_, a, b)| {
            !ok.iter()
                .any(|(_, x, y)| x <= a && y <= b && (x < a || y < b))
        })
        .map(|(i, _, _)| *i)
        .collect();
    assert!(!want.is_empty() && want.len() < ok.len(), "{want:?}");
    let shown = until(c, "return window.hexsweep.state.front && document.querySelectorAll('#parallel canvas').length && window.hexsweep.state.front").await;
    assert_eq!(shown, json!(want), "the Pareto front");
}

/// One mark per cell of the 6 x 4 grid, and hovering the cell of row 13
/// shows every field of its row as results.csv holds it (numbers equal as
/// f64s, text equal).
async fn check_hover(c: &fantoccini::Client, rows: &[std::collections::HashMap<String, String>]) {
    let cells = marks(c, "^cells").await;
    assert_eq!(cells.len(), rows.len(), "one mark per cell");
    let id = 13;
    let cell = cells
        .iter()
        .find(|m| m["id"] == id)
        .expect("the cell of row 13");
    let at = (cell["x"].as_f64().unwrap(), cell["y"].as_f64().unwrap());
    hover_at(c, at).await;
    let shown = tooltip(c).await;
    assert_eq!(shown["id"], id.to_string(), "{shown:?}");
    let row = &rows[id];
    let mut compared = 0;
    for (k, v) in &shown {
        let want = &row[k];
        let equal = match (v.parse::<f64>(), want.parse::<f64>()) {
            (Ok(a), Ok(b)) => a == b,
            _ => v == want,
        };
        assert!(equal, "{k}: the tooltip says {v:?}, results.csv {want:?}");
        compared += 1;
    }
    // the keys, eight indices, id, status, dt, accuracy, err_est, err_index
    // and the shown index's verdict and error
    assert!(compared >= 18, "{compared} fields: {shown:?}");
}

/// The map's picker and the count before any brush.
async fn check_page(c: &fantoccini::Client, rows: &[std::collections::HashMap<String, String>]) {
    let shown = js(
        c,
        "return [...document.querySelectorAll('#index option')].map(o => o.value)",
    )
    .await;
    let want: Vec<&str> = vec![
        "E_av", "T_L", "F_L", "tau_p", "eps_xH", "eps_yH", "eps_xF", "eps_yF", "dt", "err_est",
    ];
    assert_eq!(shown, json!(want));
    let count = js(c, "return document.getElementById('count').textContent").await;
    assert_eq!(
        count,
        json!(format!("{} rows (brush a strip to select)", rows.len()))
    );
    assert!(
        js(c, "return document.querySelectorAll('#map canvas').length")
            .await
            .as_u64()
            >= Some(1)
    );
}

/// A real drag across the first half of the Kf_low strip: the count and the
/// export are results.csv's rows in the brushed range. Returns the export.
async fn check_brush(
    c: &fantoccini::Client,
    rows: &[std::collections::HashMap<String, String>],
) -> String {
    let r = js(
        c,
        "window.scrollTo(0, 0); return window.hexsweep.stripRect(0)",
    )
    .await;
    let (x, y, w, h) = (
        r["x"].as_f64().unwrap(),
        r["y"].as_f64().unwrap(),
        r["w"].as_f64().unwrap(),
        r["h"].as_f64().unwrap(),
    );
    drag(c, (x + 0.02 * w, y + h / 2.0), (x + 0.5 * w, y + h / 2.0)).await;
    let range = until(
        c,
        "const b = window.hexsweep.state.brush['control.kf_low']; return b && b.length == 2 && b",
    )
    .await;
    let (lo, hi) = (range[0].as_f64().unwrap(), range[1].as_f64().unwrap());
    assert!(lo < hi && hi < 0.9, "brushed {lo} … {hi}");
    let inside: Vec<_> = rows
        .iter()
        .filter(|r| {
            let v: f64 = r["control.kf_low"].parse().unwrap();
            v >= lo && v <= hi
        })
        .collect();
    assert!(
        !inside.is_empty() && inside.len() < rows.len(),
        "{} of {}",
        inside.len(),
        rows.len()
    );
    let count = js(c, "return document.getElementById('count').textContent").await;
    assert_eq!(
        count,
        json!(format!("{} of {} rows selected", inside.len(), rows.len()))
    );
    assert_eq!(
        js(c, "return document.getElementById('export').disabled").await,
        json!(false)
    );
    let csv = js(c, "return window.hexsweep.pointsCsv()")
        .await
        .as_str()
        .unwrap()
        .to_string();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("control.kf_low,control.kp"));
    let got: Vec<(f64, f64)> = lines
        .map(|l| {
            let (a, b) = l.split_once(',').unwrap();
            (a.parse().unwrap(), b.parse().unwrap())
        })
        .collect();
    let want: Vec<(f64, f64)> = inside
        .iter()
        .map(|r| {
            (
                r["control.kf_low"].parse().unwrap(),
                r["control.kp"].parse().unwrap(),
            )
        })
        .collect();
    assert_eq!(got, want, "the export is the brushed rows, in order");
    csv
}

/// A click on the map's top-left cell: its robot's trace is drawn.
/// A click on the map, `dx`, `dy` pixels into its plot area.
async fn click_map(c: &fantoccini::Client, dx: f64, dy: f64) {
    let r = js(
        c,
        "window.scrollTo(0, 0); const c = document.querySelector('#map canvas').getBoundingClientRect(); const [ox, oy] = window.hexsweep.state.view.origin(); return {x: c.left + ox, y: c.top + oy};",
    )
    .await;
    let p = (r["x"].as_f64().unwrap() + dx, r["y"].as_f64().unwrap() + dy);
    drag(c, p, p).await;
}

/// Pins the robot shown, then that of the next cell: both on one time base.
async fn check_pins(c: &fantoccini::Client) {
    let pin = c.find(fantoccini::Locator::Id("pin")).await.unwrap();
    pin.click().await.unwrap();
    let first = until(
        c,
        "const p = window.hexsweep.state.pins; return p.length == 1 && String(p[0].id)",
    )
    .await;
    click_map(c, 10.0 + 520.0 / 6.0, 10.0).await;
    let script = format!(
        "const c = window.hexsweep.state.current; return c && String(c.id) != '{}' && String(c.id)",
        first.as_str().unwrap()
    );
    until(c, &script).await;
    pin.click().await.unwrap();
    let ids = until(c, "const p = window.hexsweep.state.pins; return p.length == 2 && document.querySelectorAll('#pins canvas').length && p.map(x => x.id)").await;
    let ids = ids.as_array().unwrap();
    assert_ne!(ids[0], ids[1], "two rows pinned");
    let note = js(c, "return document.getElementById('pins-note').textContent").await;
    assert_eq!(
        note,
        json!(format!("pinned: row {}, row {}", ids[0], ids[1]))
    );
}

async fn check_robot(c: &fantoccini::Client) {
    click_map(c, 10.0, 10.0).await;
    let title = until(c, "const t = document.getElementById('detail-title').textContent; return /^row \\d+ \\(/.test(t) && t").await;
    assert!(
        title.as_str().unwrap().contains("control.kf_low = "),
        "{title}"
    );
    until(
        c,
        "return document.querySelectorAll('#trace canvas').length",
    )
    .await;
    // the robot walks: play moves the frame on, pause holds it, the slider
    // scrubs
    until(
        c,
        "return document.querySelectorAll('#robot canvas').length",
    )
    .await;
    let frame = "return window.hexsweep.state.robot.view.signal('frame')";
    assert_eq!(js(c, frame).await, json!(0));
    let play = c.find(fantoccini::Locator::Id("play")).await.unwrap();
    play.click().await.unwrap();
    until(
        c,
        "return window.hexsweep.state.robot.view.signal('frame') > 0",
    )
    .await;
    play.click().await.unwrap();
    let held = js(c, frame).await;
    tokio::time::sleep(Duration::from_millis(200)).await;
    assert_eq!(js(c, frame).await, held, "paused, the frame moved on");
    js(
        c,
        "const s = document.querySelector('#robot input[type=range]'); s.value = 3; s.dispatchEvent(new Event('input')); return null",
    )
    .await;
    until(
        c,
        "return window.hexsweep.state.robot.view.signal('frame') == 3",
    )
    .await;
}
