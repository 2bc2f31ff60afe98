"""sim.dt = "auto" in Python: each row its step and accuracy verdict, as
results.csv's columns, counted in the full record's dt_auto."""

import numpy as np

import hexsweep


def test_auto_dt_gives_each_row_its_step_and_verdict():
    pts = {"control.kf_low": np.linspace(0.06, 0.9, 6)}
    cfg = {
        "sim.dt": "auto",
        "sim.dt_min": 2.5e-5,
        "sim.warmup_cycles": 0.25,
        "sim.eval_cycles": 0.25,
        "control.foot_threshold": 0.01,
    }
    df = hexsweep.run(pts, cfg, backend="cpu", progress=False, full_record=True)
    attrs = df.attrs if hasattr(df, "attrs") else df["__attrs__"]
    for c in hexsweep.EVIDENCE_COLUMNS:
        assert c in df, c
    acc = [str(a) for a in np.asarray(df["accuracy"])]
    assert set(acc) <= set(hexsweep.ACCURACIES)
    # three steps at least (1e-4, 5e-5, 2.5e-5), none below dt_min
    assert set(np.asarray(df["dt"]).tolist()) <= {2.5e-5}
    assert attrs["dt"] is None
    assert attrs["step_check_converged"] is None and attrs["manifest"]["step_check"] is None
    t = attrs["manifest"]["dt_auto"]
    assert t["rows"] == 6
    assert t["within_rtol"] == acc.count("within_rtol")
    assert t["levels"][0]["dt"] == 1e-4 and t["levels"][0]["ran"] == 6
    # an estimate where the row is ok and within rtol
    est = np.asarray(df["err_est"], dtype=float)
    ok = [i for i, a in enumerate(acc) if a == "within_rtol" and str(np.asarray(df["status"])[i]) == "ok"]
    assert all(np.isfinite(est[i]) and est[i] <= 0.01 for i in ok)


def test_each_index_has_its_own_verdict_and_estimate():
    # the collapse edge: some indices flagged while others are within rtol
    pts = {"control.kf_low": np.linspace(0.1, 0.3, 6)}
    cfg = {
        "sim.dt": "auto",
        "sim.dt_min": 1.25e-5,
        "sim.warmup_cycles": 0.5,
        "sim.eval_cycles": 0.5,
        "control.foot_threshold": 0.01,
    }
    df = hexsweep.run(pts, cfg, backend="cpu", progress=False)
    order = {a: i for i, a in enumerate(hexsweep.ACCURACIES)}
    acc = [str(a) for a in np.asarray(df["accuracy"])]
    status = [str(s) for s in np.asarray(df["status"])]
    pairs = within = 0
    for i, a in enumerate(acc):
        verdicts = [str(df[f"{n}_verdict"].iloc[i]) for n in hexsweep.INDEX_NAMES]
        assert set(verdicts) <= set(hexsweep.ACCURACIES)
        errs = [float(df[f"{n}_err"].iloc[i]) for n in hexsweep.INDEX_NAMES]
        if status[i] == "ok":
            # the row's verdict is the worst of its indices'
            assert order[a] >= max(order[v] for v in verdicts), (a, verdicts)
            if a != "needs_finer_step" or np.isfinite(errs).any():
                assert a == hexsweep.ACCURACIES[max(order[v] for v in verdicts)], (a, verdicts)
            # an index within rtol has an estimate within rtol
            for v, e in zip(verdicts, errs):
                if v == "within_rtol":
                    assert 0 <= e <= 0.01, e
            pairs += 8
            within += verdicts.count("within_rtol")
        # a row needing a finer step names the step that would likely do
        need = float(df["dt_needed"].iloc[i])
        if "needs_finer_step" in verdicts and np.isfinite(need):
            assert need < float(df["dt"].iloc[i])
    assert df.attrs["pairs"] == pairs and df.attrs["pairs_within_rtol"] == within
    assert str(df["tau_p_verdict"].dtype) == "category"


def test_a_folder_of_the_old_words_reads_with_the_new(tmp_path):
    """A results.csv written before per-index verdicts (no per-index
    columns; `unconverged`, `non_convergent`) reads with its words mapped,
    as the library's Accuracy::parse maps them."""
    import csv
    import importlib

    from hexsweep._frame import INDEX_EVIDENCE

    _finished = importlib.import_module("hexsweep._finished")

    cfg = tmp_path / "auto.toml"
    cfg.write_text(
        '[control]\nfoot_threshold = 0.01\nkf_high = 0.9\n[sim]\ndt = "auto"\ndt_min = 2.5e-5\n'
        "warmup_cycles = 0.25\neval_cycles = 0.25\n"
        '[sweep.axes]\n"control.kf_low" = { start = 0.1, stop = 0.3, steps = 3 }\n'
    )
    out = tmp_path / "o"
    hexsweep.sweep(cfg, out, backend="cpu", progress=False)
    with open(out / "results.csv", newline="") as f:
        rows = list(csv.reader(f))
    keep = [j for j, c in enumerate(rows[0]) if c not in INDEX_EVIDENCE]
    old = {"needs_finer_step": "unconverged", "erratic": "non_convergent"}
    acc = rows[0].index("accuracy")
    words = ["unconverged", "non_convergent", "within_rtol"]
    with open(out / "results.csv", "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow([rows[0][j] for j in keep])
        for i, r in enumerate(rows[1:]):
            r[acc] = words[i]
            w.writerow([old.get(r[j], r[j]) for j in keep])
    raw = _finished.finished(str(out), ["control.kf_low"], 3)
    assert raw["accuracy"] == ["needs_finer_step", "erratic", "within_rtol"]
    a = raw["__attrs__"]
    assert (a["needs_finer_step"], a["erratic"], a["within_rtol"]) == (1, 1, 1)
