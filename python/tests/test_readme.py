"""The README's "From Python" section works as written: its install command
gives everything its example needs (CI installs the package with that very
command in a fresh venv, before any test dependency), and its example lines
produce a DataFrame."""

import importlib.metadata
import os
import re

import pytest

from conftest import ROOT


def _section():
    text = (ROOT / "README.md").read_text()
    start = text.index("## From Python")
    return text[start:text.index("\n## ", start + 1)]


def test_install_command_is_plain_pip_and_brings_pandas():
    install = re.search(r"^pip install .*$", _section(), re.M).group(0)
    assert install.split()[:2] == ["pip", "install"] and install.endswith("./python"), install
    declared = re.search(r"^dependencies = \[(.*)\]$", (ROOT / "python" / "pyproject.toml").read_text(), re.M)
    assert "pandas" in declared.group(1) and "numpy" in declared.group(1), declared.group(0)
    try:
        requires = importlib.metadata.requires("hexsweep") or []
    except importlib.metadata.PackageNotFoundError:
        if os.environ.get("CI") == "true":
            raise  # CI installs the package with the README's command
        pytest.skip("hexsweep is imported from the source tree, not installed")
    names = {re.split(r"[ <>=;\[]", r, 1)[0].lower() for r in requires if "extra ==" not in r}
    assert {"numpy", "pandas"} <= names, requires


def test_readme_example_gives_a_dataframe(capsys):
    import pandas as pd

    code = re.search(r"```python\n(.*?)```", _section(), re.S).group(1)
    ns = {}
    exec(compile(code, "README.md", "exec"), ns)
    df = ns["df"]
    assert isinstance(df, pd.DataFrame) and len(df) == 64
    assert {"control.kf_low", "E_av", "eps_xH", "status"} <= set(df.columns)
    assert (df["status"] == "ok").all() and df["E_av"].notna().all()
    out = capsys.readouterr().out
    assert "E_av" in out and "cpu" in out, out
