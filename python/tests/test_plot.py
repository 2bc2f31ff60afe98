"""hexsweep.plot draws a frame with the CLI's conventions (issue item 10):
labels with units, the fallen and diverged rows as bands at their x (never
dropped), red rings on the rows whose plotted index is not within rtol,
the counts and the verdict in the title; and INDEX_UNITS is the library's
table, in INDEX_NAMES order."""

import io

import numpy as np
import pytest

import hexsweep
from hexsweep import ConfigError

matplotlib = pytest.importorskip("matplotlib")
matplotlib.use("Agg")
pd = pytest.importorskip("pandas")
import matplotlib.pyplot as plt  # noqa: E402

TINY = {"sim.warmup_cycles": 0.25, "sim.eval_cycles": 0.25, "control.foot_threshold": 0.01}


@pytest.fixture(autouse=True)
def _close():
    yield
    plt.close("all")


def by_gid(ax, gid):
    return [a for a in ax.get_children() if a.get_gid() == gid]


def finite_points(ax):
    lines = [a for a in ax.get_lines() if a.get_gid() == "hexsweep.values"]
    return sum(int(np.isfinite(np.asarray(a.get_ydata(), dtype=float)).sum()) for a in lines)


def ring_offsets(ax):
    rings = by_gid(ax, "hexsweep.not_within_rtol")
    assert len(rings) <= 1
    return np.zeros((0, 2)) if not rings else np.asarray(rings[0].get_offsets())


def band_spans(ax, gid):
    out = []
    for c in by_gid(ax, gid):
        for p in c.get_paths():
            xs = p.vertices[:, 0]
            out.append((xs.min(), xs.max()))
    return out


def cli_not_within(df, index):
    """The CLI's rule (Evidence::index_within), written out here: a row is
    marked on an index's plot when neither it nor that index is within rtol."""
    row = df["accuracy"].astype(str)
    own = df[f"{index}_verdict"].astype(str)
    return ((row != "within_rtol") & (own != "within_rtol")).to_numpy()


def known_frame():
    """Nine rows with known statuses and verdicts: row 2 fell, row 6
    diverged, row 4 needs a finer step on E_av (and so the row), row 7 is
    erratic on tau_p only (its row erratic, E_av within rtol)."""
    kf = np.round(np.linspace(0.1, 0.9, 9), 6)
    n = len(kf)
    status = ["ok"] * n
    status[2], status[6] = "fallen", "diverged"
    cols = {"control.kf_low": kf}
    for k, name in enumerate(hexsweep.INDEX_NAMES):
        v = 1.0 + k + kf
        v[[2, 6]] = np.nan
        cols[name] = v
    cols["status"] = status
    cols["stopped_at"] = [np.nan, np.nan, 0.4, np.nan, np.nan, np.nan, 0.7, np.nan, np.nan]
    cols["min_clearance"] = np.full(n, 0.1)
    cols["dt"] = [2.5e-5] * 4 + [1.25e-5] * 5
    acc = ["within_rtol"] * n
    acc[4], acc[7] = "needs_finer_step", "erratic"
    cols["accuracy"] = acc
    for name in hexsweep.INDEX_NAMES:
        cols[f"{name}_verdict"] = ["within_rtol"] * n
    cols["E_av_verdict"][4] = "needs_finer_step"
    cols["tau_p_verdict"][4] = "needs_finer_step"
    cols["tau_p_verdict"][7] = "erratic"
    df = pd.DataFrame(cols)
    df.index.name = "id"
    return df


def test_index_units_are_the_librarys_table_in_index_names_order():
    assert list(hexsweep.INDEX_UNITS) == list(hexsweep.INDEX_NAMES)
    native = [tuple(t) for t in hexsweep._native.INDEX_UNITS]
    assert [(n, *u) for n, u in hexsweep.INDEX_UNITS.items()] == native
    assert hexsweep.INDEX_UNITS["tau_p"] == ("τ_p", "N·m")
    assert hexsweep.INDEX_UNITS["E_av"].unit == "J/m" and hexsweep.INDEX_UNITS["E_av"].symbol == "E_av"
    assert all(u.symbol and u.unit for u in hexsweep.INDEX_UNITS.values())
    assert "plot" in hexsweep.__all__ and "INDEX_UNITS" in hexsweep.__all__


def test_labels_carry_the_symbol_and_the_unit():
    df = known_frame()
    ax = hexsweep.plot(df, x="control.kf_low", index="tau_p")
    assert ax.get_ylabel().startswith("τ_p (N·m)"), ax.get_ylabel()
    assert ax.get_xlabel() == "Kf_low (control.kf_low)"  # the key table's symbol; no unit
    df2 = df.rename(columns={"control.kf_low": "control.kp"})
    df2["control.kp"] = np.linspace(1000, 3000, len(df2))
    ax = hexsweep.plot(df2, x="control.kp", index="E_av")
    unit = hexsweep.keys().loc["control.kp", "unit"]
    assert ax.get_xlabel() == f"Kp (control.kp, {unit})" and unit
    assert ax.get_ylabel() == "E_av (J/m)"


def test_ok_rows_are_the_finite_points_and_stopped_rows_bands_at_their_x():
    df = known_frame()
    ax = hexsweep.plot(df, "control.kf_low", "E_av")
    assert finite_points(ax) == int((df["status"] == "ok").sum()) == 7
    for status, gid in (("fallen", "hexsweep.fallen"), ("diverged", "hexsweep.diverged")):
        xs = df.loc[df["status"] == status, "control.kf_low"].to_numpy()
        spans = band_spans(ax, gid)
        assert len(spans) == len(xs) == 1, (status, spans)
        for x in xs:
            assert any(lo < x < hi for lo, hi in spans), (status, x, spans)
        # the band covers no ok row
        ok_x = df.loc[df["status"] == "ok", "control.kf_low"]
        assert not any(lo < x < hi for lo, hi in spans for x in ok_x)
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "fallen (1)" in legend and "diverged (1)" in legend and "not within rtol (1)" in legend


def test_rings_are_the_rows_whose_own_index_is_not_within_rtol():
    df = known_frame()
    for index, rows in (("E_av", [4]), ("tau_p", [4, 7]), ("eps_xH", [])):
        ax = hexsweep.plot(df, "control.kf_low", index)
        want = cli_not_within(df, index)
        assert list(np.flatnonzero(want)) == rows
        off = ring_offsets(ax)
        assert len(off) == len(rows), (index, off)
        assert sorted(off[:, 0]) == sorted(df["control.kf_low"].to_numpy()[rows])
        np.testing.assert_allclose(sorted(off[:, 1]), sorted(df[index].to_numpy()[rows]))
        plt.close("all")


def test_the_title_counts_the_rows_and_says_the_verdict():
    df = known_frame()
    df.attrs["config"] = {"sim.rtol": 0.01}
    title = hexsweep.plot(df, "control.kf_low", "tau_p").get_title()
    flat = " ".join(title.split())
    assert flat.startswith("τ_p vs control.kf_low"), flat
    for words in ("dark grey: fallen (1)", "light grey: diverged (1)", "not within rtol (2) of 9",
                  "dt auto 2.5e-5 … 1.25e-5 s", "τ_p: 7 of 9 rows within 1 %, 1 needs a finer step, 1 erratic",
                  "dt auto: 2 of 9 rows not within 1 % on every index"):
        assert words in flat, (words, flat)
    flat = " ".join(hexsweep.plot(df, "control.kf_low", "E_av").get_title().split())
    assert "not within rtol (1) of 9" in flat and "E_av: 8 of 9 rows within 1 %, 1 needs a finer step" in flat
    assert "erratic" not in flat.split("; dt auto:")[0], flat


def test_a_frame_read_back_from_results_csv_draws_the_same():
    df = known_frame()
    back = pd.read_csv(io.StringIO(df.to_csv()))
    assert not isinstance(back["status"].dtype, pd.CategoricalDtype)  # words, not categories
    a, b = hexsweep.plot(df, "control.kf_low", "tau_p"), hexsweep.plot(back, "control.kf_low", "tau_p")
    assert finite_points(b) == finite_points(a) == 7
    np.testing.assert_array_equal(ring_offsets(b), ring_offsets(a))
    assert band_spans(b, "hexsweep.fallen") == band_spans(a, "hexsweep.fallen")
    assert "rows within rtol" in " ".join(b.get_title().split())  # no attrs: rtol unknown


def test_results_before_per_index_verdicts_mark_the_named_indices():
    df = known_frame().drop(columns=[f"{n}_verdict" for n in hexsweep.INDEX_NAMES])
    df["nonconv"] = ["", "", "", "", "", "", "", "tau_p", ""]
    df["accuracy"] = df["accuracy"].replace({"needs_finer_step": "unconverged", "erratic": "non_convergent"})
    ax = hexsweep.plot(df, "control.kf_low", "tau_p")
    assert len(ring_offsets(ax)) == 2
    ax = hexsweep.plot(df, "control.kf_low", "E_av")
    assert len(ring_offsets(ax)) == 2  # a flagged row's indices are not known to be within


def test_a_fixed_step_frame_has_no_rings_and_names_the_step():
    df = known_frame().drop(columns=["dt", "accuracy"] + [f"{n}_verdict" for n in hexsweep.INDEX_NAMES])
    df.attrs.update(dt=1e-4, step_check_converged=True)
    ax = hexsweep.plot(df, "control.kf_low", "E_av")
    assert not by_gid(ax, "hexsweep.not_within_rtol")
    flat = " ".join(ax.get_title().split())
    assert "dt = 0.0001 s; step check: converged" in flat and "not within rtol" not in flat, flat
    assert finite_points(ax) == 7 and len(band_spans(ax, "hexsweep.fallen")) == 1
    back = pd.read_csv(io.StringIO(df.to_csv()))
    assert "dt fixed" in hexsweep.plot(back, "control.kf_low", "E_av").get_title()


def test_hue_draws_one_curve_per_value():
    df = pd.concat([known_frame().assign(**{"control.kp": kp}) for kp in (1000.0, 2000.0)], ignore_index=True)
    ax = hexsweep.plot(df, "control.kf_low", "E_av", hue="control.kp")
    lines = [a for a in ax.get_lines() if a.get_gid() == "hexsweep.values"]
    assert [ln.get_label() for ln in lines] == ["1000", "2000"]
    assert len({ln.get_color() for ln in lines}) == 2
    assert finite_points(ax) == 14 and len(ring_offsets(ax)) == 2
    assert "control.kp" in ax.get_legend().get_title().get_text()


def test_a_second_key_gives_a_heat_map_with_cells_and_crosses():
    g = hexsweep.grid({"control.kf_low": [0.2, 0.5, 0.8], "control.kf_high": [0.3, 0.9]})
    df = pd.DataFrame(g)
    df["E_av"] = np.arange(6.0) + 1
    df["status"] = ["ok", "fallen", "ok", "ok", "diverged", "ok"]
    df.loc[df["status"] != "ok", "E_av"] = np.nan
    df["accuracy"] = ["within_rtol", "within_rtol", "erratic", "within_rtol", "within_rtol", "erratic"]
    df["E_av_verdict"] = ["within_rtol", "within_rtol", "erratic", "within_rtol", "within_rtol", "within_rtol"]
    ax = hexsweep.plot(df, "control.kf_low", "E_av", y="control.kf_high")
    mesh = by_gid(ax, "hexsweep.values")[0]
    assert int(np.isfinite(np.ma.filled(mesh.get_array(), np.nan)).sum()) == 4
    cross = by_gid(ax, "hexsweep.not_within_rtol")[0]
    assert len(cross.get_segments()) == 2 * int(cli_not_within(df, "E_av").sum()) == 2
    (fallen,) = by_gid(ax, "hexsweep.fallen")
    (p,) = fallen.get_paths()
    fx, fy = df.loc[1, "control.kf_low"], df.loc[1, "control.kf_high"]
    assert p.vertices[:, 0].min() < fx < p.vertices[:, 0].max()
    assert p.vertices[:, 1].min() < fy < p.vertices[:, 1].max()
    assert ax.get_ylabel() == "Kf_high (control.kf_high)"
    bar = [a for a in ax.figure.axes if a is not ax][0]
    assert bar.get_ylabel().startswith("E_av (J/m)")
    flat = " ".join(ax.get_title().split())
    assert "E_av over control.kf_low × control.kf_high" in flat and "fallen (1)" in flat and "of 6" in flat
    with pytest.raises(ConfigError, match="share a cell"):
        hexsweep.plot(pd.concat([df, df]), "control.kf_low", "E_av", y="control.kf_high")


def test_a_bad_column_is_a_config_error_naming_the_argument_and_the_closest():
    df = known_frame()
    with pytest.raises(ConfigError) as e:
        hexsweep.plot(df, x="kf_low", index="E_av")
    assert "x='kf_low'" in str(e.value) and "control.kf_low" in str(e.value), e.value
    with pytest.raises(ConfigError) as e:
        hexsweep.plot(df, x="control.kf_low", index="Eav")
    assert "index='Eav'" in str(e.value) and "E_av" in str(e.value), e.value
    with pytest.raises(ConfigError, match="hue='contrl.kf_low'.*control.kf_low"):
        hexsweep.plot(df, "control.kf_low", "E_av", hue="contrl.kf_low")
    with pytest.raises(ConfigError, match="x='status'.*not numeric"):
        hexsweep.plot(df, "status", "E_av")
    with pytest.raises(ConfigError, match="index='eps_xH'.*no such column"):
        hexsweep.plot(df.drop(columns=["eps_xH"]), "control.kf_low", "eps_xH")


def test_without_matplotlib_the_error_says_how_to_install_it(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "matplotlib.pyplot", None)
    with pytest.raises(ImportError, match="pip install matplotlib"):
        hexsweep.plot(known_frame(), "control.kf_low", "E_av")


def test_a_refined_run_draws_its_own_verdicts():
    # the collapse edge of test_reliable.py: a fallen robot, flagged rows, good ones
    pts = {"control.kf_low": np.array([0.06, 0.09, 0.124, 0.14, 0.2, 0.3, 0.5]), "control.kf_high": 0.9}
    cfg = dict(TINY, **{"sim.dt": "auto", "sim.dt_min": 1.25e-5, "sim.warmup_cycles": 0.5, "sim.eval_cycles": 0.5})
    with pytest.warns(hexsweep.NotConvergedWarning):
        df = hexsweep.run(pts, cfg, backend="cpu", progress=False)
    fallen = df["status"] == "fallen"
    assert fallen.any() and (df["accuracy"] != "within_rtol").any(), df[["status", "accuracy"]]
    rings = {}
    for index in hexsweep.INDEX_NAMES:
        ax = df.hexsweep.plot(x="control.kf_low", index=index)
        assert finite_points(ax) == int((df["status"] == "ok").sum())
        rings[index] = len(ring_offsets(ax))
        assert rings[index] == int(cli_not_within(df, index).sum())
        spans = band_spans(ax, "hexsweep.fallen")
        assert all(any(lo < x < hi for lo, hi in spans) for x in df.loc[fallen, "control.kf_low"])
        flat = " ".join(ax.get_title().split())
        n_within = int((np.where(df["accuracy"] == "within_rtol", "within_rtol",
                                 df[f"{index}_verdict"].astype(str)) == "within_rtol").sum())
        unit = hexsweep.INDEX_UNITS[index]
        assert f"{unit.symbol}: {n_within} of {len(df)} rows within 1 %" in flat, flat
        assert f"dark grey: fallen ({int(fallen.sum())})" in flat, flat
        assert ax.get_ylabel().startswith(f"{unit.symbol} ({unit.unit})")
        plt.close("all")
    # each index rings its own rows: some index is within rtol where its row is not
    flagged_rows = int((df["accuracy"] != "within_rtol").sum())
    assert 0 < max(rings.values()) and min(rings.values()) < flagged_rows, rings


def test_a_fixed_step_run_names_its_step_and_its_step_check():
    df = hexsweep.run({"control.kf_low": np.linspace(0.2, 0.9, 4)}, dict(TINY, **{"sim.dt": 1e-4}),
                      backend="cpu", progress=False, full_record=True)
    ax = df.hexsweep.plot(x="control.kf_low", index="E_av")
    flat = " ".join(ax.get_title().split())
    assert "dt = 0.0001 s; step check:" in flat, flat
    assert not by_gid(ax, "hexsweep.not_within_rtol") and finite_points(ax) == int((df["status"] == "ok").sum())
