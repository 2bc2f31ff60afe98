//! `hexsweep serve` over a folder whose sweep is in progress (paused at a
//! named point after its first durable chunk, `HEXSWEEP_PAUSE`) or was
//! interrupted (aborted after its second, `HEXSWEEP_FAULT`): it serves the
//! rows the progress record proves, writes nothing, traces their robots
//! from the record's plan as it will once the sweep has finished, and
//! follows the sweep as it lands its chunks and finishes. And the bins the
//! page asks for over a folder too large to send whole, with the
//! requests they refuse.

use crate::common;
use crate::serve_cli::{results, same, Server};

use common::{names_in, sweep};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Twelve quick robots over two axes, three per chunk.
const GRID12: &str = "[sim]\ndt = 1e-4\nwarmup_cycles = 0.5\neval_cycles = 0.5\n\
[sweep]\nmode = \"grid\"\n[sweep.axes]\n\
\"control.kf_low\" = { start = 0.0, stop = 0.9, steps = 3 }\n\
\"control.kp\" = { start = 1000.0, stop = 4000.0, steps = 4 }\n";

/// Waits (at most 60 s) for `f` to hold.
fn until(what: &str, mut f: impl FnMut() -> bool) {
    let t = Instant::now();
    while !f() {
        assert!(t.elapsed() < Duration::from_secs(60), "never: {what}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The served rows are results.csv's first `n` rows, field by field.
fn assert_rows(s: &Server, dir: &Path, n: usize) {
    let all = s.get("/api/rows").json();
    assert_eq!(all["rows"], n);
    let (head, rows) = results(dir);
    for (c, name) in head.iter().enumerate() {
        for (i, row) in rows.iter().take(n).enumerate() {
            let v = &all["data"][name][i];
            assert!(same(v, &row[c]), "{name}[{i}]: {v} against {:?}", row[c]);
        }
    }
}

/// GRID12 swept into `tmp/out` three robots a chunk, paused once its first
/// chunk is durable (`HEXSWEEP_PAUSE`): the sweep, its folder, and the
/// file whose removal lets it go on.
pub(crate) fn paused_sweep(tmp: &Path) -> (std::process::Child, PathBuf, PathBuf) {
    let cfg = common::write_file(tmp, "g.toml", GRID12);
    let out = tmp.join("out");
    let flag = tmp.join("paused");
    let run = sweep(&cfg, &out)
        .backend("cpu")
        .chunk(3)
        .no_step_check()
        .arg("-q")
        .env(
            "HEXSWEEP_PAUSE",
            format!("chunk-durable:{}", flag.display()),
        )
        .spawn_quiet();
    until("the first chunk", || flag.exists());
    (run, out, flag)
}

#[test]
fn serve_follows_a_running_sweep_through_its_durable_chunks() {
    let tmp = tempfile::tempdir().unwrap();
    let (mut run, out, flag) = paused_sweep(tmp.path());
    let before = names_in(&out);
    let s = Server::start(&out);
    let st = s.get("/api/status").json();
    assert_eq!(
        st,
        serde_json::json!({"rows": 3, "total": 12, "running": true, "finished": false})
    );
    let m = s.get("/api/manifest").json();
    assert_eq!(m["running"], true);
    assert_eq!(m["total_instances"], 12);
    assert_eq!(
        m["swept_keys"],
        serde_json::json!(["control.kf_low", "control.kp"])
    );
    assert_eq!(m["sweep"]["mode"], "grid");
    assert!(m["config"]["robot.l1"].is_number(), "{m}");
    let rows = s.get("/api/rows").json();
    assert_eq!(rows["rows"], 3);
    assert_eq!(rows["keys"], m["swept_keys"]);
    // the durable rows are the partial file's first rows, as written
    let partial = std::fs::read_to_string(out.join("results.csv.partial")).unwrap();
    let first: Vec<&str> = partial.lines().nth(1).unwrap().split(',').collect();
    let head = rows["columns"].as_array().unwrap();
    for (c, name) in head.iter().enumerate() {
        let v = &rows["data"][name.as_str().unwrap()][0];
        assert!(same(v, first[c]), "{name}: {v} against {:?}", first[c]);
    }
    // a durable row's robot, traced while the sweep runs (from the plan's config)
    let live = s.get("/api/trace?id=2&every=50");
    assert_eq!(live.status, 200);
    assert_eq!(
        names_in(&out),
        before,
        "serve wrote into the running sweep's folder"
    );
    // the sweep goes on and finishes: the server follows it
    std::fs::remove_file(&flag).unwrap();
    assert!(run.wait().unwrap().success());
    until("the finished folder", || {
        s.get("/api/status").json()["finished"] == true
    });
    assert_eq!(s.get("/api/manifest").json(), common::manifest_of(&out));
    assert_rows(&s, &out, 12);
    let done = s.get("/api/trace?id=2&every=50");
    assert!(
        done.body.len() > 1000 && done.body == live.body,
        "the trace changed when the sweep finished"
    );
}

#[test]
fn serve_shows_an_interrupted_sweeps_rows_and_follows_its_resume() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = common::write_file(tmp.path(), "g.toml", GRID12);
    let out = tmp.path().join("out");
    let o = sweep(&cfg, &out)
        .backend("cpu")
        .chunk(3)
        .no_step_check()
        .arg("-q")
        .env("HEXSWEEP_FAULT", "chunk-durable:2")
        .output();
    assert!(!o.status.success(), "the fault did not abort the sweep");
    let s = Server::start(&out);
    let st = s.get("/api/status").json();
    assert_eq!(
        st,
        serde_json::json!({"rows": 6, "total": 12, "running": false, "finished": false})
    );
    assert_eq!(s.get("/api/manifest").json()["running"], false);
    common::assert_ok(
        &sweep(&cfg, &out)
            .backend("cpu")
            .chunk(3)
            .no_step_check()
            .args(["-q", "--resume"])
            .output(),
    );
    until("the resumed folder", || {
        s.get("/api/status").json()["finished"] == true
    });
    assert_rows(&s, &out, 12);
}

#[test]
fn bins_count_every_row_once_and_list_a_cells_rows() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = common::write_file(tmp.path(), "g.toml", GRID12);
    let out = tmp.path().join("out");
    common::assert_ok(
        &sweep(&cfg, &out)
            .backend("cpu")
            .no_step_check()
            .arg("-q")
            .output(),
    );
    let s = Server::spawned(
        common::hexsweep("serve")
            .arg(&out)
            .args(["--bin-above", "5"]),
    );
    let rows = s.get("/api/rows").json();
    assert_eq!(
        (rows["binned"].clone(), rows["rows"].clone()),
        (true.into(), 12.into())
    );
    assert!(
        rows.get("data").is_none(),
        "a binned folder's rows were sent"
    );
    let (head, file) = results(&out);
    let col = |name: &str| head.iter().position(|h| h == name).unwrap();
    let q = "x=control.kf_low&y=control.kp&nx=3&ny=4";
    let b = s.get(&format!("/api/bins?{q}&c=E_av")).json();
    let cells = b["cells"].as_array().unwrap();
    assert_eq!(cells.len(), 12, "one row per cell of the 3 x 4 grid");
    assert_eq!(b["x"]["edges"].as_array().unwrap().len(), 4);
    for cell in cells {
        let (i, j) = (cell[0].as_u64().unwrap(), cell[1].as_u64().unwrap());
        assert_eq!(cell[2], 1, "{cell}");
        // grid order: the first axis varies slowest
        let row = &file[(i * 4 + j) as usize];
        let e = &row[col("E_av")];
        assert!(
            same(&cell[4], e) && same(&cell[5], e) && same(&cell[6], e),
            "{cell} against {e}"
        );
        assert_eq!(cell[3], u64::from(row[col("status")] != "ok"), "{cell}");
        let m = s.get(&format!("/api/bin?{q}&i={i}&j={j}")).json();
        assert_eq!(m["count"], 1);
        assert_eq!(m["rows"][0]["id"], (i * 4 + j));
    }
    // all rows in one cell: all listed, up to the limit
    let one = s
        .get("/api/bin?x=control.kf_low&y=control.kp&nx=1&ny=1&i=0&j=0&limit=5")
        .json();
    assert_eq!(
        (one["count"].clone(), one["rows"].as_array().unwrap().len()),
        (12.into(), 5)
    );
    for (path, status, parameter) in [
        ("/api/bins?x=status&y=control.kp&c=E_av", 400, "x"),
        ("/api/bins?x=nope&y=control.kp&c=E_av", 400, "x"),
        ("/api/bins?x=control.kp&y=control.kp", 400, "c"),
        ("/api/bins?x=control.kp&y=control.kp&c=E_av&nx=0", 400, "nx"),
        (
            "/api/bins?x=control.kp&y=control.kp&c=E_av&ny=513",
            400,
            "ny",
        ),
        (
            "/api/bins?x=control.kp&y=control.kp&c=E_av&zoom=2",
            400,
            "zoom",
        ),
        (&format!("/api/bin?{q}&i=3&j=0"), 400, "i"),
        (&format!("/api/bin?{q}&i=0"), 400, "j"),
        (&format!("/api/bin?{q}&i=0&j=0&limit=1001"), 400, "limit"),
    ] {
        assert_eq!(
            s.get(path).refusal(),
            (status, parameter.to_string()),
            "{path}"
        );
    }
    assert_eq!(s.get("/api/status").status, 200);
}

#[test]
fn serve_serves_a_merged_folder_and_traces_its_rows_as_a_single_sweeps() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = common::write_file(tmp.path(), "g.toml", GRID12);
    let merged = tmp.path().join("sh");
    for k in ["0/2", "1/2"] {
        common::assert_ok(
            &sweep(&cfg, &merged)
                .backend("cpu")
                .no_step_check()
                .args(["-q", "--shard", k])
                .output(),
        );
    }
    common::assert_ok(&common::hexsweep("merge").arg(&merged).output());
    let single = tmp.path().join("one");
    common::assert_ok(
        &sweep(&cfg, &single)
            .backend("cpu")
            .no_step_check()
            .arg("-q")
            .output(),
    );
    let (m, s) = (Server::start(&merged), Server::start(&single));
    assert_eq!(m.get("/api/manifest").json()["command"], "merge");
    assert_rows(&m, &merged, 12);
    // the merge's robots are read as `animate` reads them, the sweep's
    // from its config: the same trace
    let (a, b) = (
        m.get("/api/trace?id=7&every=40"),
        s.get("/api/trace?id=7&every=40"),
    );
    assert_eq!((a.status, b.status), (200, 200));
    assert!(
        a.body.len() > 1000 && a.body == b.body,
        "the merged folder's trace differs"
    );
}
