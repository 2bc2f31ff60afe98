//! `hexsweep serve` through the real binary: its HTTP API on a small sweep
//! compared with the folder's files and with `simulate`, the requests it
//! refuses (a foreign Host or Origin, unknown paths and parameters, bad
//! ids), a folder it will not serve, and Ctrl-C.

use crate::common;

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::Path;
use std::process::{Child, ChildStdout};
use std::time::{Duration, Instant};

use common::{hexsweep, names_in, sweep};

/// The robot of the sweep, without the sweep.
const BASE: &str = "[sim]\ndt = 1e-4\nwarmup_cycles = 0.5\neval_cycles = 0.5\n";
/// The same robot refined row by row.
const BASE_AUTO: &str =
    "[sim]\ndt = \"auto\"\ndt_min = 2.5e-5\nwarmup_cycles = 0.5\neval_cycles = 0.5\n";
/// Six instances over two axes (one collapses).
const GRID: &str = "[sweep]\nmode = \"grid\"\n[sweep.axes]\n\
\"control.kf_low\" = { start = 0.0, stop = 0.9, steps = 3 }\n\
\"control.kp\" = { start = 1000.0, stop = 3000.0, steps = 2 }\n";

/// A running `serve` (killed when dropped) and the address it printed.
pub(crate) struct Server {
    child: Child,
    _stdout: BufReader<ChildStdout>,
    addr: String,
}

/// A response: status, Content-Type, body.
pub(crate) struct Reply {
    pub(crate) status: u16,
    kind: String,
    pub(crate) body: Vec<u8>,
}

impl Reply {
    pub(crate) fn json(&self) -> serde_json::Value {
        serde_json::from_slice(&self.body).unwrap_or_else(|e| {
            panic!("{e}: {}", String::from_utf8_lossy(&self.body));
        })
    }
    /// A refusal's status and the parameter it names.
    pub(crate) fn refusal(&self) -> (u16, String) {
        let j = self.json();
        assert!(j["error"].is_string(), "{j}");
        (self.status, j["parameter"].as_str().unwrap().to_string())
    }
}

impl Server {
    pub(crate) fn start(dir: &Path) -> Server {
        Server::spawned(hexsweep("serve").arg(dir).args(["--port", "0"]))
    }

    /// The server `cmd` starts, at the URL of the first line of its
    /// standard output that has one.
    pub(crate) fn spawned(cmd: common::TestCommand) -> Server {
        let mut child = cmd.spawn();
        let mut out = BufReader::new(child.stdout.take().unwrap());
        let mut seen = String::new();
        let addr = loop {
            let mut line = String::new();
            if out.read_line(&mut line).unwrap() == 0 {
                panic!("no URL in {seen:?}");
            }
            if let Some(rest) = line.split("http://").nth(1) {
                break rest.split('/').next().unwrap().to_string();
            }
            seen.push_str(&line);
        };
        Server {
            child,
            _stdout: out,
            addr,
        }
    }

    /// Ctrl-C: the server ends within a second, with status 0.
    fn interrupt(mut self) {
        let pid = self.child.id().to_string();
        assert!(std::process::Command::new("kill")
            .args(["-INT", &pid])
            .status()
            .unwrap()
            .success());
        let t = Instant::now();
        while self.child.try_wait().unwrap().is_none() {
            assert!(
                t.elapsed() < Duration::from_secs(1),
                "still serving after 1 s"
            );
            std::thread::sleep(Duration::from_millis(10));
        }
        assert!(self.child.try_wait().unwrap().unwrap().success());
    }

    /// GET `path` with these Host and Origin headers.
    fn get_as(&self, path: &str, host: &str, origin: Option<&str>) -> Reply {
        let mut s = TcpStream::connect(&self.addr).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(120))).unwrap();
        let origin = origin
            .map(|o| format!("Origin: {o}\r\n"))
            .unwrap_or_default();
        let req =
            format!("GET {path} HTTP/1.1\r\nHost: {host}\r\n{origin}Connection: close\r\n\r\n");
        s.write_all(req.as_bytes()).unwrap();
        let mut raw = Vec::new();
        s.read_to_end(&mut raw).unwrap();
        parse_reply(&raw)
    }

    pub(crate) fn get(&self, path: &str) -> Reply {
        self.get_as(path, &self.addr, None)
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// An HTTP/1.1 response (Content-Length or chunked).
fn parse_reply(raw: &[u8]) -> Reply {
    let end = raw
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .expect("a header");
    let head = String::from_utf8_lossy(&raw[..end]).to_string();
    let mut body = raw[end + 4..].to_vec();
    let status = head.split(' ').nth(1).unwrap().parse().unwrap();
    let header = |name: &str| {
        head.lines()
            .find_map(|l| {
                l.split_once(':')
                    .filter(|(k, _)| k.eq_ignore_ascii_case(name))
            })
            .map(|(_, v)| v.trim().to_string())
    };
    if header("transfer-encoding").is_some_and(|v| v.eq_ignore_ascii_case("chunked")) {
        let (mut out, mut rest) = (Vec::new(), &body[..]);
        loop {
            let eol = rest.windows(2).position(|w| w == b"\r\n").unwrap();
            let n = usize::from_str_radix(std::str::from_utf8(&rest[..eol]).unwrap().trim(), 16)
                .unwrap();
            if n == 0 {
                break;
            }
            out.extend_from_slice(&rest[eol + 2..eol + 2 + n]);
            rest = &rest[eol + 4 + n..];
        }
        body = out;
    }
    Reply {
        status,
        kind: header("content-type").unwrap_or_default(),
        body,
    }
}

/// A finished sweep of GRID in `tmp` on `base`, and the config without
/// its sweep.
fn served_folder_of(tmp: &Path, base: &str) -> (std::path::PathBuf, String) {
    let cfg = common::write_file(tmp, "grid.toml", &format!("{base}{GRID}"));
    let base = common::path_str(&common::write_file(tmp, "base.toml", base));
    let out = tmp.join("out");
    common::assert_ok(
        &sweep(&cfg, &out)
            .backend("cpu")
            .no_step_check()
            .arg("-q")
            .output(),
    );
    (out, base)
}

fn served_folder(tmp: &Path) -> (std::path::PathBuf, String) {
    served_folder_of(tmp, BASE)
}

pub(crate) fn results(dir: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(dir.join("results.csv")).unwrap();
    let head = r.headers().unwrap().iter().map(str::to_string).collect();
    let rows = r
        .records()
        .map(|x| x.unwrap().iter().map(str::to_string).collect())
        .collect();
    (head, rows)
}

/// A JSON value against results.csv's field: the same number (null for
/// NaN or an empty field), or the same text.
pub(crate) fn same(v: &serde_json::Value, field: &str) -> bool {
    if field.is_empty() {
        return v.is_null() || v.as_str() == Some("");
    }
    match (v, field.parse::<f64>()) {
        (serde_json::Value::Null, Ok(x)) => !x.is_finite(),
        (serde_json::Value::Number(n), Ok(x)) => n.as_f64() == Some(x),
        (serde_json::Value::String(s), _) => s == field,
        _ => false,
    }
}

#[test]
fn serve_answers_with_the_folders_own_numbers() {
    let tmp = tempfile::tempdir().unwrap();
    let (dir, _) = served_folder(tmp.path());
    let before = names_in(&dir);
    let s = Server::start(&dir);
    let m = s.get("/api/manifest");
    assert_eq!((m.status, m.kind.as_str()), (200, "application/json"));
    assert_eq!(m.json(), common::manifest_of(&dir));
    let (head, rows) = results(&dir);
    let all = s.get("/api/rows").json();
    assert_eq!(all["columns"], serde_json::json!(head));
    assert_eq!(all["rows"], rows.len());
    let mut nulls = 0;
    for (c, name) in head.iter().enumerate() {
        for (i, row) in rows.iter().enumerate() {
            let v = &all["data"][name][i];
            assert!(same(v, &row[c]), "{name}[{i}]: {v} against {:?}", row[c]);
            nulls += usize::from(v.is_null());
        }
    }
    // the collapsed robot's indices are empty in the file, null here
    assert!(
        nulls >= 8,
        "{nulls} nulls: the sweep should hold a fallen row"
    );
    let one = s.get("/api/row?id=4").json();
    assert_eq!(one["id"], 4);
    for (c, name) in head.iter().enumerate() {
        assert!(same(&one["values"][name], &rows[4][c]), "{name}");
    }
    let page = s.get("/");
    assert_eq!(
        (page.status, page.kind.as_str()),
        (200, "text/html; charset=utf-8")
    );
    drop(s);
    assert_eq!(names_in(&dir), before, "serve wrote into the folder");
}

#[test]
fn serve_refuses_what_it_should_and_keeps_serving() {
    let tmp = tempfile::tempdir().unwrap();
    let (dir, _) = served_folder(tmp.path());
    let s = Server::start(&dir);
    let port = s.addr.rsplit(':').next().unwrap().to_string();
    // DNS rebinding, a cross-site page
    let rebound = s.get_as("/api/manifest", &format!("evil.example:{port}"), None);
    assert_eq!(rebound.refusal(), (403, "Host".to_string()));
    let cross = s.get_as("/api/rows", &s.addr, Some("http://evil.example"));
    assert_eq!(cross.refusal(), (403, "Host".to_string()));
    assert_eq!(
        s.get_as("/", &format!("localhost:{port}"), None).status,
        200
    );
    for (path, status, parameter) in [
        ("/api/row?id=6", 404, "id"),
        ("/api/row?id=-1", 400, "id"),
        ("/api/row?id=abc", 400, "id"),
        ("/api/row", 400, "id"),
        ("/api/row?id=1&id=2", 400, "id"),
        ("/api/row?idx=1", 400, "idx"),
        ("/api/trace?id=1&every=0", 400, "every"),
        ("/api/trace?id=1&every=x", 400, "every"),
        ("/results.csv", 404, "path"),
        ("/../results.csv", 404, "path"),
        ("/%2e%2e/results.csv", 404, "path"),
        ("/assets/..%2fresults.csv", 404, "path"),
    ] {
        let r = s.get(path);
        assert_eq!(r.refusal(), (status, parameter.to_string()), "{path}");
        assert!(
            !String::from_utf8_lossy(&r.body).contains("E_av,"),
            "{path} leaked the file"
        );
    }
    assert_eq!(s.get("/api/manifest").status, 200);
}

#[test]
fn a_served_trace_is_simulates_trace_of_that_row() {
    let tmp = tempfile::tempdir().unwrap();
    // a refined sweep: the row's robot at the row's own step
    let (dir, base) = served_folder_of(tmp.path(), BASE_AUTO);
    let (head, rows) = results(&dir);
    let s = Server::start(&dir);
    let id = 5;
    let t = s.get(&format!("/api/trace?id={id}&every=20"));
    assert_eq!((t.status, t.kind.as_str()), (200, "text/csv"));
    let col = |name: &str| rows[id][head.iter().position(|h| h == name).unwrap()].clone();
    let o = hexsweep("simulate")
        .arg(&base)
        .set("control.kf_low", &col("control.kf_low"))
        .set("control.kp", &col("control.kp"))
        .set("sim.dt", &col("dt"))
        .args(["--trace", "-", "--every", "20"])
        .output();
    common::assert_ok(&o);
    assert!(o.stdout.len() > 1000, "a trace of some length");
    assert!(
        t.body == o.stdout,
        "the served trace differs from simulate's"
    );
}

#[test]
fn serve_refuses_a_folder_it_cannot_prove_before_listening() {
    let tmp = tempfile::tempdir().unwrap();
    let (dir, _) = served_folder(tmp.path());
    let path = dir.join("results.csv");
    let mut text = std::fs::read_to_string(&path).unwrap();
    let again = text.lines().nth(1).unwrap().to_string();
    text.push_str(&again);
    std::fs::write(&path, text).unwrap();
    let o = hexsweep("serve").arg(&dir).args(["--port", "0"]).output();
    assert_eq!(common::code(&o), Some(3), "{}", common::stderr_of(&o));
    assert!(common::stderr_of(&o).contains("results.csv"));
    assert!(
        o.stdout.is_empty(),
        "it printed a URL: {}",
        String::from_utf8_lossy(&o.stdout)
    );
}

#[test]
fn ctrl_c_stops_serve_within_a_second() {
    let tmp = tempfile::tempdir().unwrap();
    let (dir, _) = served_folder(tmp.path());
    let s = Server::start(&dir);
    assert_eq!(s.get("/api/manifest").status, 200);
    s.interrupt();
}

#[test]
fn sweep_serve_serves_the_folder_it_finished() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = common::write_file(tmp.path(), "grid.toml", &format!("{BASE}{GRID}"));
    let out = tmp.path().join("out");
    let s = Server::spawned(
        sweep(&cfg, &out)
            .backend("cpu")
            .no_step_check()
            .args(["-q", "--serve"]),
    );
    // the sweep is complete and verified before the server answers
    let (head, rows) = results(&out);
    let served = s.get("/api/rows").json();
    assert_eq!(served["rows"], 6);
    assert_eq!(rows.len(), 6);
    assert_eq!(served["columns"].as_array().unwrap().len(), head.len());
    let m = s.get("/api/manifest").json();
    let file: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(m, file);
    s.interrupt();
}

#[test]
fn serve_assets_are_the_pinned_files() {
    use sha2::Digest;
    let tmp = tempfile::tempdir().unwrap();
    let (dir, _) = served_folder(tmp.path());
    let s = Server::start(&dir);
    let readme = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/serve/vendor/README.md"),
    )
    .unwrap();
    let mut checked = 0;
    for line in readme.lines().filter(|l| l.starts_with("| `")) {
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        let name = cells[1].trim_matches('`');
        let want = cells[3];
        let r = s.get(&format!("/assets/{name}"));
        assert_eq!(
            (r.status, r.kind.as_str()),
            (200, "text/javascript; charset=utf-8"),
            "{name}"
        );
        let got = format!("{:x}", sha2::Sha256::digest(&r.body));
        assert_eq!(got, want, "{name} is not the pinned file");
        let license = s.get(&format!("/assets/{}", name.replace(".min.js", ".LICENSE")));
        assert!(
            String::from_utf8_lossy(&license.body).contains("Redistribution"),
            "{name}"
        );
        checked += 1;
    }
    assert_eq!(checked, 3);
}
