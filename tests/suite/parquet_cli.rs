//! `sweep --output-format parquet` through the real binary: results.parquet
//! holds results.csv's rows cell for cell, its checksum is the manifest's,
//! every kill window of its publishing resumes to the same file, and plot,
//! merge, animate and serve read it as they read results.csv.

use crate::common;

use std::path::Path;

use common::{chunked_sweep, hexsweep, manifest_of as manifest, stderr_of as stderr};

const FAST: &str = "[sim]\ndt = 1e-4\nwarmup_cycles = 0.5\neval_cycles = 0.5\n\
[sweep]\nmode = \"grid\"\n[sweep.axes]\n\"control.kf_low\" = { start = 0.0, stop = 0.9, steps = 10 }\n";

const PARQUET: [&str; 2] = ["--output-format", "parquet"];

fn write(dir: &Path, name: &str, text: &str) -> String {
    common::path_str(&common::write_file(dir, name, text))
}

fn sha256(path: &Path) -> String {
    use sha2::Digest;
    let d = sha2::Sha256::digest(std::fs::read(path).unwrap());
    d.iter().map(|b| format!("{b:02x}")).collect()
}

/// The rows of a results file of either format, as text.
fn rows(path: &Path) -> Vec<Vec<String>> {
    let mut r = hexsweep::RowReader::open(path).unwrap();
    let mut v = vec![r.headers().iter().map(str::to_string).collect()];
    let mut rec = csv::StringRecord::new();
    while r.read_record(&mut rec).unwrap() {
        v.push(rec.iter().map(str::to_string).collect());
    }
    v
}

#[test]
fn a_parquet_sweep_holds_the_csv_sweeps_rows_and_its_checksum() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write(dir.path(), "fast.toml", FAST);
    let (csv_dir, pq_dir) = (dir.path().join("csv"), dir.path().join("pq"));
    chunked_sweep(&cfg, &csv_dir, "cpu").run();
    chunked_sweep(&cfg, &pq_dir, "cpu").args(PARQUET).run();
    let pq = pq_dir.join("results.parquet");
    assert!(pq.is_file() && !pq_dir.join("results.csv").exists());
    assert!(!pq_dir.join("results.csv.partial").exists() && !pq_dir.join("progress.json").exists());
    let m = manifest(&pq_dir);
    assert_eq!(m["files"][0], "results.parquet");
    assert_eq!(m["results_sha256"], sha256(&pq));
    let want = rows(&csv_dir.join("results.csv"));
    assert_eq!(want.len(), 11);
    assert_eq!(rows(&pq), want, "every cell as results.csv holds it");
    // the same plots, drawn from the Parquet rows
    for f in ["E_av.png", "tau_p.svg"] {
        assert!(pq_dir.join(f).is_file(), "{f}");
    }
    // a columnar file: the text is not there to read
    assert!(std::fs::read(&pq).unwrap().starts_with(b"PAR1"));
}

#[test]
fn every_kill_window_of_a_parquet_run_resumes_to_the_same_file() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write(dir.path(), "fast.toml", FAST);
    let full = dir.path().join("full");
    chunked_sweep(&cfg, &full, "cpu").args(PARQUET).run();
    let want = std::fs::read(full.join("results.parquet")).unwrap();
    for point in [
        "before-rename",
        "parquet-written",
        "parquet-recorded",
        "before-manifest",
        "chunk-written:3",
    ] {
        let out = dir.path().join(point.replace(':', "-"));
        let o = chunked_sweep(&cfg, &out, "cpu")
            .args(PARQUET)
            .env("HEXSWEEP_FAULT", point)
            .output();
        assert!(
            stderr(&o).contains("HEXSWEEP_FAULT"),
            "{point}: {}",
            stderr(&o)
        );
        assert!(
            !out.join("manifest.json").exists(),
            "{point}: nothing looks complete"
        );
        // --resume without the flag continues in the interrupted run's format
        chunked_sweep(&cfg, &out, "cpu").arg("--resume").run();
        assert_eq!(
            std::fs::read(out.join("results.parquet")).unwrap(),
            want,
            "{point}"
        );
        let m = manifest(&out);
        assert_eq!(
            m["results_sha256"],
            sha256(&out.join("results.parquet")),
            "{point}"
        );
        let (run_now, all) = (
            m["instance_steps_run"].as_u64().unwrap(),
            m["instance_steps"].as_u64().unwrap(),
        );
        if point.starts_with("chunk") {
            assert!(run_now > 0 && run_now < all, "{point}: {run_now} of {all}");
        } else {
            assert_eq!(run_now, 0, "{point}: nothing recomputed");
        }
        for gone in ["progress.json", "results.csv.partial", "results.csv"] {
            assert!(!out.join(gone).exists(), "{point}: {gone} left");
        }
        assert!(out.join("eps_xH.png").exists(), "{point}: plots drawn");
    }
}

#[test]
fn a_resume_in_another_format_is_refused_naming_the_flag() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write(dir.path(), "fast.toml", FAST);
    let out = dir.path().join("o");
    let o = chunked_sweep(&cfg, &out, "cpu")
        .args(PARQUET)
        .env("HEXSWEEP_FAULT", "chunk-written:3")
        .output();
    assert!(!o.status.success());
    let o = chunked_sweep(&cfg, &out, "cpu")
        .args(["--resume", "--output-format", "csv"])
        .fails(3);
    let e = stderr(&o);
    assert!(
        e.contains("--output-format parquet") && e.contains("not csv"),
        "{e}"
    );
    chunked_sweep(&cfg, &out, "cpu")
        .args(["--resume", "--output-format", "parquet"])
        .run();
    assert!(out.join("results.parquet").is_file());
}

#[test]
fn plot_refuses_a_changed_parquet_file_and_force_replaces_it_with_a_csv() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write(dir.path(), "fast.toml", FAST);
    let out = dir.path().join("o");
    chunked_sweep(&cfg, &out, "cpu").args(PARQUET).run();
    std::fs::remove_file(out.join("E_av.png")).unwrap();
    hexsweep("plot").arg(&out).run();
    assert!(
        out.join("E_av.png").is_file(),
        "plot redraws from results.parquet"
    );
    let pq = out.join("results.parquet");
    let mut bytes = std::fs::read(&pq).unwrap();
    let at = bytes.len() / 2;
    bytes[at] ^= 1;
    std::fs::write(&pq, &bytes).unwrap();
    let o = hexsweep("plot").arg(&out).fails(3);
    assert!(
        stderr(&o).contains("results.parquet") && stderr(&o).contains("checksum"),
        "{}",
        stderr(&o)
    );
    // a run in CSV over it: the Parquet file was this tool's, and goes
    chunked_sweep(&cfg, &out, "cpu").arg("--force").run();
    assert!(out.join("results.csv").is_file() && !pq.exists());
    assert_eq!(manifest(&out)["files"][0], "results.csv");
}

#[test]
fn merge_reads_shards_of_either_format_into_either() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write(dir.path(), "fast.toml", FAST);
    let whole = dir.path().join("whole");
    chunked_sweep(&cfg, &whole, "cpu").run();
    let want = rows(&whole.join("results.csv"));
    let base = dir.path().join("sharded");
    // shard 0 in Parquet, shard 1 in CSV
    chunked_sweep(&cfg, &base, "cpu")
        .args(["--shard", "0/2"])
        .args(PARQUET)
        .run();
    chunked_sweep(&cfg, &base, "cpu")
        .args(["--shard", "1/2"])
        .run();
    // the first shard's format by default
    hexsweep("merge").arg(&base).run();
    let m = manifest(&base);
    assert_eq!(m["files"][0], "results.parquet");
    assert_eq!(m["results_sha256"], sha256(&base.join("results.parquet")));
    assert!(!base.join("results.csv").exists() && !base.join(".hexsweep-merge").exists());
    assert_eq!(rows(&base.join("results.parquet")), want);
    // merged again as CSV: byte for byte the unsharded run's rows
    hexsweep("merge")
        .arg(&base)
        .args(["--output-format", "csv"])
        .run();
    assert!(
        !base.join("results.parquet").exists(),
        "the earlier merge's file went"
    );
    assert_eq!(rows(&base.join("results.csv")), want);
    assert_eq!(
        std::fs::read(base.join("results.csv")).unwrap(),
        std::fs::read(whole.join("results.csv")).unwrap()
    );
    // a kill after the merged Parquet file is written: merge runs again
    let o = hexsweep("merge")
        .arg(&base)
        .args(PARQUET)
        .env("HEXSWEEP_FAULT", "merge-parquet")
        .output();
    assert!(stderr(&o).contains("HEXSWEEP_FAULT"), "{}", stderr(&o));
    hexsweep("merge").arg(&base).args(PARQUET).run();
    assert_eq!(rows(&base.join("results.parquet")), want);
    assert!(!base.join("results.csv").exists());
}

#[test]
fn animate_and_serve_read_a_parquet_folder_as_a_csv_one() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = write(dir.path(), "fast.toml", FAST);
    let (csv_dir, pq_dir) = (dir.path().join("csv"), dir.path().join("pq"));
    chunked_sweep(&cfg, &csv_dir, "cpu").run();
    chunked_sweep(&cfg, &pq_dir, "cpu").args(PARQUET).run();
    // the row's own still, from its row of either file
    let still = |d: &Path, name: &str| {
        let png = d.parent().unwrap().join(name);
        hexsweep("animate")
            .arg(d)
            .args(["--id", "3", "--frames", "0.1"])
            .out(&png)
            .run();
        std::fs::read(png).unwrap()
    };
    assert_eq!(still(&csv_dir, "a.png"), still(&pq_dir, "b.png"));
    let rows_of = |d: &Path| crate::serve_cli::Server::start(d).get("/api/rows").json();
    assert_eq!(rows_of(&csv_dir), rows_of(&pq_dir));
}
