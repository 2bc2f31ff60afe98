"""df.hexsweep.reliable(): the one filter that keeps the values to trust
(status ok and within rtol, per row or per index); df.hexsweep.erratic():
the erratic indices as booleans (issue 32, item 6)."""

import numpy as np
import pytest

import hexsweep
from hexsweep import ConfigError

# the collapse edge: fallen robots (Kf_low 0.06), flagged rows and good ones
EDGE = {"control.kf_low": np.array([0.06, 0.09, 0.124, 0.14, 0.2, 0.3, 0.5]), "control.kf_high": 0.9,
        "control.foot_threshold": 0.01}
AUTO = {"sim.dt": "auto", "sim.dt_min": 1.25e-5, "sim.warmup_cycles": 0.5, "sim.eval_cycles": 0.5}


@pytest.fixture(scope="module")
def edge():
    pytest.importorskip("pandas")
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", hexsweep.HexsweepWarning)
        return hexsweep.run(EDGE, AUTO, backend="cpu", progress=False)


def test_reliable_is_status_ok_and_within_rtol(edge):
    df = edge
    r = df.hexsweep.reliable()
    assert r.dtype == bool and r.index.equals(df.index) and r.name == "reliable"
    want = (df["status"] == "ok") & (df["accuracy"] == "within_rtol")
    assert (r == want).all()
    # the shortest filter on accuracy keeps the fallen robot; reliable() does not
    fallen = df["status"] == "fallen"
    assert fallen.any(), df["status"].tolist()
    assert (df.loc[fallen, "accuracy"] == "within_rtol").all()
    assert not r[fallen].any()
    assert df[r][list(hexsweep.INDEX_NAMES)].notna().all().all()
    # the region has both kinds of ok rows
    ok = df["status"] == "ok"
    assert r[ok].any() and not r[ok].all(), df[["accuracy"]].T


def test_reliable_for_one_index_holds_the_rows_reliable_on_all(edge):
    df = edge
    whole = df.hexsweep.reliable()
    for k in hexsweep.INDEX_NAMES:
        one = df.hexsweep.reliable(k)
        assert (one == ((df["status"] == "ok") & (df[f"{k}_verdict"] == "within_rtol"))).all()
        assert (one | ~whole).all(), k  # reliable on all eight: on each
    # some index is trusted on a row that is not trusted whole
    assert any((df.hexsweep.reliable(k) & ~whole).any() for k in hexsweep.INDEX_NAMES)
    with pytest.raises(ConfigError, match="index='Kd': expected one of E_av"):
        df.hexsweep.reliable("Kd")


def test_erratic_is_a_boolean_frame_matching_nonconv(edge):
    df = edge
    e = df.hexsweep.erratic()
    assert list(e.columns) == list(hexsweep.INDEX_NAMES) and e.index.equals(df.index)
    assert all(e[k].dtype == bool for k in e.columns)
    for i in range(len(df)):
        named = set(str(df["nonconv"].iloc[i] or "").split()) if isinstance(df["nonconv"].iloc[i], str) else set()
        assert {k for k in hexsweep.INDEX_NAMES if e[k].iloc[i]} == named, i
    # a frame without per-index columns reads nonconv's names
    old = df.drop(columns=[c for c in df.columns if c.endswith("_verdict")])
    assert old.hexsweep.erratic().equals(e)


def test_a_fixed_step_has_no_per_row_evidence_to_filter_on(edge):
    pd = pytest.importorskip("pandas")
    df = hexsweep.run({"control.kf_low": [0.3]}, {"sim.dt": 1e-4, "sim.eval_cycles": 0.25},
                      backend="cpu", progress=False, step_check=False)
    assert isinstance(df, pd.DataFrame)
    with pytest.raises(ConfigError, match=r'no per-row evidence \(a fixed sim.dt\)'):
        df.hexsweep.reliable()
    with pytest.raises(ConfigError, match="no per-row evidence"):
        df.hexsweep.erratic()
    # before per-index verdicts: the row's verdict only
    with pytest.raises(ConfigError, match="use reliable\\(\\) for the whole row"):
        edge.drop(columns=["tau_p_verdict"]).hexsweep.reliable("tau_p")
