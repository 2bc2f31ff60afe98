"""hexsweep.serve: the page and API of ``hexsweep serve`` from Python, over
a folder, the DataFrame of a sweep written to one, or a DataFrame run in
memory (its rows, its robots traced as ``simulate`` traces them);
refusals; stop."""

import json
import urllib.error
import urllib.request

import pytest

import hexsweep
from conftest import FAST

GRID = ('[sweep]\nmode = "grid"\n[sweep.axes]\n'
        '"control.kf_low" = { start = 0.2, stop = 0.9, steps = 3 }\n'
        '"control.kp" = { start = 1000.0, stop = 3000.0, steps = 2 }\n')


def _get(url):
    with urllib.request.urlopen(url, timeout=60) as r:
        return r.status, r.read()


@pytest.fixture
def swept(tmp_path):
    cfg = tmp_path / "grid.toml"
    cfg.write_text(FAST + GRID)
    df = hexsweep.sweep(cfg, tmp_path / "out", backend="cpu", progress=False, step_check=False)
    return df, tmp_path / "out"


def test_serve_a_sweeps_dataframe_gives_the_folders_rows_and_stops(swept):
    df, out = swept
    with hexsweep.serve(df) as s:
        assert s.url.startswith("http://127.0.0.1:") and s.url.endswith("/")
        assert s.running and s.folder == str(out)
        status, body = _get(s.url + "api/rows")
        rows = json.loads(body)
        assert status == 200 and rows["rows"] == len(df) == 6
        assert rows["data"]["E_av"] == pytest.approx(list(df["E_av"]), rel=0, abs=0)
        status, page = _get(s.url)
        assert status == 200 and b"hexsweep serve" in page
        html = s._repr_html_()
        assert f'src="{s.url}"' in html and html.startswith("<iframe")
        assert "serving" in repr(s)
    assert not s.running and "stopped" in repr(s)
    with pytest.raises(urllib.error.URLError):
        _get(s.url + "api/manifest")
    s.stop()  # a second stop does nothing


def test_serve_a_folder_path(swept):
    _, out = swept
    s = hexsweep.serve(out)
    try:
        _, body = _get(s.url + "api/manifest")
        assert json.loads(body) == json.loads((out / "manifest.json").read_text())
    finally:
        s.stop()


def test_serve_refuses_what_it_cannot_serve(swept, tmp_path):
    df, out = swept
    fast = {"sim.dt": 1e-4, "sim.warmup_cycles": 0.5, "sim.eval_cycles": 0.5}
    in_memory = hexsweep.run({"control.kp": [2000.0]}, fast, backend="cpu", progress=False)
    in_memory.attrs.pop("config")
    with pytest.raises(hexsweep.ConfigError, match="neither a folder"):
        hexsweep.serve(in_memory)
    with pytest.raises(hexsweep.ConfigError, match="host"):
        hexsweep.serve(out, host="localhost:80")
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises((hexsweep.ConfigError, hexsweep.IntegrityError, OSError), match="manifest"):
        hexsweep.serve(empty)
    (out / "results.csv").write_text((out / "results.csv").read_text().replace("ok", "ok ", 1))
    with pytest.raises(hexsweep.IntegrityError):
        hexsweep.serve(out)


def test_serve_off_loopback_warns(swept):
    _, out = swept
    with pytest.warns(UserWarning, match="not loopback"):
        s = hexsweep.serve(out, host="0.0.0.0")
    s.stop()


def test_serve_a_dataframe_run_in_memory_with_its_rows_and_robots():
    fast = {"sim.dt": 1e-4, "sim.warmup_cycles": 0.5, "sim.eval_cycles": 0.5}
    pts = {"control.kf_low": [0.2, 0.2, 0.9, 0.9], "control.kp": [1000.0, 3000.0, 1000.0, 3000.0]}
    df = hexsweep.run(pts, fast, backend="cpu", progress=False)
    assert "out" not in df.attrs
    with hexsweep.serve(df) as s:
        assert s.folder.startswith("<DataFrame of 4 rows")
        rows = json.loads(_get(s.url + "api/rows")[1])
        assert rows["rows"] == 4 and rows["keys"] == ["control.kf_low", "control.kp"]
        assert rows["data"]["E_av"] == pytest.approx(list(df["E_av"]), rel=0, abs=0)
        assert rows["data"]["status"] == [str(x) for x in df["status"]]
        m = json.loads(_get(s.url + "api/manifest")[1])
        assert m["in_memory"] and m["sweep"]["mode"] == "grid"
        # the robot of row 3, as simulate traces it
        _, served = _get(s.url + "api/trace?id=3&every=25")
        sim = hexsweep.simulate({**fast, "control.kf_low": 0.9, "control.kp": 3000.0}, trace_every=25)
        trace = sim["trace"]
        header, *lines = served.decode().strip().split("\n")
        assert header.split(",") == list(trace.columns)
        assert len(lines) == len(trace)
        for k in (0, len(lines) // 2, len(lines) - 1):
            got = [float(v) for v in lines[k].split(",")]
            assert got == pytest.approx(list(trace.iloc[k]), rel=0, abs=0)
