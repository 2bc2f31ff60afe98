import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

#: Global settings of the test configs: coarse and short (as tests/sweep_cli.rs).
FAST = "[sim]\ndt = 1e-4\nwarmup_cycles = 0.5\neval_cycles = 0.5\n"


def _find_bin():
    b = os.environ.get("HEXSWEEP_BIN")
    if b:
        return b if os.path.exists(b) else None
    for p in (ROOT / "target" / "release" / "hexsweep", ROOT / "target" / "debug" / "hexsweep"):
        if p.exists():
            return str(p)
    return shutil.which("hexsweep")


@pytest.fixture(scope="session")
def hexsweep_bin():
    b = _find_bin()
    if b is None:
        pytest.skip("no hexsweep binary (set HEXSWEEP_BIN, or cargo build --bin hexsweep)")
    return b


@pytest.fixture
def cli(hexsweep_bin):
    """Runs the binary; returns the CompletedProcess."""

    def run(*args, check=False):
        env = dict(os.environ)
        p = subprocess.run(
            [hexsweep_bin, *map(str, args)], capture_output=True, text=True, env=env, stdin=subprocess.DEVNULL
        )
        if check and p.returncode != 0:
            raise AssertionError(f"hexsweep {' '.join(map(str, args))}: {p.returncode}\n{p.stderr}")
        return p

    return run


def cli_error(p):
    """The one-line message of a failed CLI run (without `error: `)."""
    assert p.returncode == 2, p.stderr
    line = p.stderr.strip().splitlines()[-1]
    assert line.startswith("error: "), p.stderr
    return line[len("error: ") :]
