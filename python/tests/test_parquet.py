"""results.parquet (sweep(..., output_format="parquet"), the CLI's
--output-format parquet): the same columns and values as results.csv, its
checksum in the manifest, read back by load and iter_chunks with pyarrow or
without it, resumed, merged."""

import builtins
import hashlib
import json

import pytest

import hexsweep
from conftest import FAST
from test_load import AUTO, AXES, RUN

pd = pytest.importorskip("pandas")
pytestmark = pytest.mark.filterwarnings("ignore::hexsweep.NotConvergedWarning")


def _toml(tmp_path, text):
    p = tmp_path / "c.toml"
    p.write_text(text)
    return p


def _both(tmp_path, text):
    """The same sweep into a CSV folder and a Parquet folder."""
    cfg = _toml(tmp_path, text)
    a = hexsweep.sweep(cfg, tmp_path / "csv", **RUN)
    b = hexsweep.sweep(cfg, tmp_path / "pq", output_format="parquet", **RUN)
    return a, b, tmp_path / "csv", tmp_path / "pq"


def _without_pyarrow(monkeypatch):
    real = builtins.__import__

    def refuse(name, *a, **kw):
        if name == "pyarrow" or name.startswith("pyarrow."):
            raise ImportError(f"no module named {name!r} (hidden by the test)")
        return real(name, *a, **kw)

    monkeypatch.setattr(builtins, "__import__", refuse)


@pytest.mark.parametrize("text", [FAST + AXES, AUTO], ids=["fixed", "refined"])
def test_a_parquet_folder_holds_the_csv_folders_rows_and_loads_the_same(tmp_path, text):
    a, b, csv_dir, pq_dir = _both(tmp_path, text)
    assert (pq_dir / "results.parquet").is_file() and not (pq_dir / "results.csv").exists()
    assert not (pq_dir / "results.csv.partial").exists() and not (pq_dir / "progress.json").exists()
    m = json.loads((pq_dir / "manifest.json").read_text())
    assert m["files"][0] == "results.parquet" and "results.csv" not in m["files"]
    assert m["results_sha256"] == hashlib.sha256((pq_dir / "results.parquet").read_bytes()).hexdigest()
    # the frame the sweep returned, and the folders read back, cell for cell
    pd.testing.assert_frame_equal(a, b, check_exact=True)
    from_csv, from_pq = hexsweep.load(csv_dir), hexsweep.load(pq_dir)
    pd.testing.assert_frame_equal(from_csv, from_pq, check_exact=True)
    pd.testing.assert_frame_equal(b, from_pq, check_exact=True)
    chunks = pd.concat(list(hexsweep.iter_chunks(pq_dir, rows=2)))
    pd.testing.assert_frame_equal(chunks, from_pq, check_exact=True)


def test_without_pyarrow_the_librarys_reader_gives_the_same_frames(tmp_path, monkeypatch):
    _, _, csv_dir, pq_dir = _both(tmp_path, AUTO)
    want = hexsweep.load(csv_dir)
    _without_pyarrow(monkeypatch)
    with pytest.raises(ImportError):
        import pyarrow.parquet  # noqa: F401
    pd.testing.assert_frame_equal(hexsweep.load(pq_dir), want, check_exact=True)
    chunks = pd.concat(list(hexsweep.iter_chunks(pq_dir, rows=2)))
    pd.testing.assert_frame_equal(chunks, want, check_exact=True)


def test_pandas_reads_the_parquet_file_with_the_csvs_columns_and_values(tmp_path):
    pytest.importorskip("pyarrow")
    _, _, csv_dir, pq_dir = _both(tmp_path, FAST + AXES)
    raw_csv = pd.read_csv(csv_dir / "results.csv")
    raw_pq = pd.read_parquet(pq_dir / "results.parquet")
    assert list(raw_pq.columns) == list(raw_csv.columns)
    assert raw_pq["id"].tolist() == list(range(10))
    for c in ("control.kf_low", "E_av", "tau_p", "min_clearance"):
        assert raw_pq[c].tolist() == raw_csv[c].tolist() or (
            raw_pq[c].isna().equals(raw_csv[c].isna()) and raw_pq[c].dropna().tolist() == raw_csv[c].dropna().tolist()
        ), c
    assert raw_pq["status"].tolist() == raw_csv["status"].tolist()
    assert raw_pq["gait.profile"].tolist() == raw_csv["gait.profile"].tolist()


def test_a_changed_byte_of_results_parquet_is_refused_naming_it(tmp_path):
    cfg = _toml(tmp_path, FAST + AXES)
    out = tmp_path / "o"
    hexsweep.sweep(cfg, out, output_format="parquet", step_check=False, **RUN)
    path = out / "results.parquet"
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0x01
    path.write_bytes(bytes(data))
    for read in (hexsweep.load, lambda d: next(hexsweep.iter_chunks(d))):
        with pytest.raises(hexsweep.IntegrityError, match=r"results\.parquet.*checksum"):
            read(out)


def test_resume_of_a_finished_parquet_folder_returns_its_rows(tmp_path):
    cfg = _toml(tmp_path, FAST + AXES)
    out = tmp_path / "o"
    first = hexsweep.sweep(cfg, out, output_format="parquet", **RUN)
    # the interrupted (here: finished) run's format is kept without asking
    again = hexsweep.sweep(cfg, out, resume=True, **RUN)
    assert again.attrs["already_complete"] is True
    pd.testing.assert_frame_equal(first, again, check_exact=True)


def test_a_merge_of_parquet_shards_is_the_whole_sweep(cli, tmp_path):
    cfg, base = _toml(tmp_path, FAST + AXES), tmp_path / "sharded"
    for k in (0, 1):
        cli("sweep", cfg, "-o", base, "--shard", f"{k}/2", "--backend", "cpu", "-q",
            "--output-format", "parquet", check=True)
    cli("merge", base, check=True)
    assert (base / "results.parquet").is_file() and not (base / "results.csv").exists()
    whole = hexsweep.sweep(cfg, tmp_path / "whole", **RUN)
    pd.testing.assert_frame_equal(hexsweep.load(base), whole, check_exact=True)


def test_a_bad_output_format_is_a_config_error(tmp_path):
    cfg = _toml(tmp_path, FAST + AXES)
    with pytest.raises(hexsweep.ConfigError, match=r"output_format=\"xlsx\": expected csv or parquet"):
        hexsweep.sweep(cfg, tmp_path / "o", output_format="xlsx", **RUN)
    with pytest.raises(hexsweep.ConfigError, match=r"output_format=3"):
        hexsweep.sweep(cfg, tmp_path / "o", output_format=3, **RUN)
    with pytest.raises(hexsweep.ConfigError, match=r"output_format: needs out=DIR"):
        hexsweep.sweep(cfg, output_format="parquet", **RUN)
    assert not (tmp_path / "o").exists()
