"""examples/python/landscape.py runs headless (Agg) and writes its PNG."""

import os
import subprocess
import sys

from conftest import ROOT


def test_landscape_example_writes_its_png(tmp_path):
    out = tmp_path / "landscape.png"
    env = dict(os.environ, MPLBACKEND="Agg")
    env.pop("DISPLAY", None)
    p = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "python" / "landscape.py"), str(out), "--backend", "cpu"],
        capture_output=True, text=True, env=env, timeout=600, stdin=subprocess.DEVNULL,
    )
    assert p.returncode == 0, p.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "4096 robots" in p.stdout, p.stdout
