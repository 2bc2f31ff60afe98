//! The page of `hexsweep serve` in headless Chromium over a folder whose
//! sweep is running (paused after its first durable chunk,
//! `HEXSWEEP_PAUSE`): it shows the durable rows, says the sweep is
//! running, and gains the rest as the sweep lands its chunks and
//! finishes. Then the same folder above `--bin-above` rows: the server's
//! bins, one mark per non-empty cell, and hovering a cell lists its rows,
//! one of which, clicked, draws its robot. Screenshots of both views are
//! written beside the other test's.

use crate::serve_browser::{
    browser, hover_at, js, marks, no_errors, session, shoot, start_driver, start_server, until,
};

use serde_json::json;
use std::path::Path;

#[test]
fn the_page_follows_a_running_sweep_and_bins_a_large_folder() {
    let Some((chrome, driver)) = browser() else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let (mut run, out, flag) = crate::serve_live::paused_sweep(tmp.path());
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
        let summary = js(&c, "return document.getElementById('summary').textContent").await;
        let summary = summary.as_str().unwrap();
        assert!(summary.contains("the sweep is running, 3 of 12 rows durable"), "{summary}");
        assert_eq!(marks(&c, "^cells").await.len(), 3, "the durable rows' cells");
        shoot(&c, "running").await;
        // the sweep goes on: the page gains its rows without a reload
        std::fs::remove_file(&flag).unwrap();
        assert!(run.wait().unwrap().success());
        until(&c, "return window.hexsweep.markItems(/^cells/).length == 12 && !/running/.test(document.getElementById('summary').textContent)").await;
        shoot(&c, "finished").await;
        no_errors(&c).await;
        check_bins(&c, &out).await;
        c.close().await.unwrap();
    });
}

/// The folder served with `--bin-above 5`: the map is the server's bins of
/// the two keys (one cell per robot here); hovering a cell lists its row,
/// and a click on it draws its robot.
async fn check_bins(c: &fantoccini::Client, out: &Path) {
    let (_server, url) = start_server(out, &["--bin-above", "5"]);
    c.goto(&url).await.unwrap();
    until(c, "return document.body.dataset.ready").await;
    let cells = marks(c, "^bins").await;
    assert_eq!(cells.len(), 12, "one mark per non-empty cell");
    let count = js(c, "return document.getElementById('count').textContent").await;
    assert!(
        count.as_str().unwrap().starts_with("12 rows in 12 cells"),
        "{count}"
    );
    // kf_low 0.9 (the last cell along x), kp 2000 (the second row of cells
    // along y): row 2 * 4 + 1
    let last_i = cells
        .iter()
        .map(|m| m["i"].as_u64().unwrap())
        .max()
        .unwrap();
    let mut js_ = cells
        .iter()
        .map(|m| m["j"].as_u64().unwrap())
        .collect::<Vec<_>>();
    js_.sort_unstable();
    js_.dedup();
    let cell = cells
        .iter()
        .find(|m| m["i"] == last_i && m["j"] == js_[1])
        .expect("the cell of row 9");
    let at = (cell["x"].as_f64().unwrap(), cell["y"].as_f64().unwrap());
    hover_at(c, at).await;
    let listed = until(c, "const r = [...document.querySelectorAll('#bin-rows tr[data-id]')]; return r.length && r.map(x => x.dataset.id)").await;
    assert_eq!(listed, json!(["9"]));
    shoot(c, "binned").await;
    c.find(fantoccini::Locator::Css("#bin-rows tr[data-id='9']"))
        .await
        .unwrap()
        .click()
        .await
        .unwrap();
    let title = until(c, "const t = document.getElementById('detail-title').textContent; return /^row 9 \\(/.test(t) && t").await;
    assert!(
        title.as_str().unwrap().contains("control.kp = 2000"),
        "{title}"
    );
    no_errors(c).await;
}
