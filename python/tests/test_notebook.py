"""The notebook issue's "done when": a small study as a Jupyter notebook,
executed with nbconvert's client in a real kernel, whose output cells hold
at most one progress display per call and no stray stderr lines (no
adapter-probe noise, no bar redrawn as separate outputs)."""

import importlib.util
import os

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
if importlib.util.find_spec("ipykernel") is None:  # not imported here: the kernel imports it
    pytest.skip("ipykernel is not installed", allow_module_level=True)

SETUP = """
import warnings
import numpy as np
import hexsweep
hexsweep.PROGRESS_AFTER_S = 0.0   # every call that reports progress shows it
AUTO = {"sim.dt": "auto", "sim.dt_max": 2e-4, "sim.dt_min": 2.5e-5, "sim.rtol": 1e-6,
        "sim.warmup_cycles": 0.25, "sim.eval_cycles": 0.5}
SMALL = {"sim.dt": 1e-4, "sim.warmup_cycles": 0, "sim.eval_cycles": 1}
"""

#: (source, the calls it makes, the warnings it may print)
CELLS = [
    ("df = hexsweep.run({'control.kf_low': np.linspace(0.2, 0.8, 16)}, AUTO, backend='reference')\n"
     "print(len(df), df.attrs['backend'])", 1, 1),
    ("e = hexsweep.estimate({'control.kf_low': np.linspace(0.2, 0.8, 48)}, AUTO, backend='cpu')\n"
     "print(e['instances'], e['instance_steps_least'] <= e['instance_steps_most'])", 0, 0),
    ("sim = hexsweep.Simulator(SMALL, backend='auto', step_check=False)\n"
     "vals = [sim.run({'control.kf_low': [0.3 + 0.01 * i] * 64})['E_av'].iloc[0] for i in range(3)]\n"
     "print(len(vals))", 4, 0),  # the set-up of auto, shown, is one
    ("warnings.simplefilter('once')\n"
     "for i in range(4):\n"
     "    hexsweep.run({'control.kf_low': np.linspace(0.1 + 0.01 * i, 0.9, 8)}, SMALL, backend='cpu', progress=False)\n"
     "print('loop done')", 0, 1),
    ("print([b['kind'] for b in hexsweep.backends()][:2])", 0, 0),
]


def _execute(tmp_path):
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell(SETUP)] + [nbformat.v4.new_code_cell(src) for src, _, _ in CELLS]
    env = dict(os.environ)
    env.pop("XDG_RUNTIME_DIR", None)  # as a kernel started by a service: the probe must stay silent
    old = dict(os.environ)
    os.environ.clear()
    os.environ.update(env)
    try:
        client = nbclient.NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}})
        client.execute()
    finally:
        os.environ.clear()
        os.environ.update(old)
    return nb


def _text(o):
    if o.get("output_type") == "stream":
        return o.get("text", "")
    return o.get("data", {}).get("text/plain", "")


def test_an_executed_notebook_holds_one_display_per_call_and_no_stray_stderr(tmp_path):
    nb = _execute(tmp_path)
    setup, cells = nb.cells[0], nb.cells[1:]
    assert not [o for o in setup.outputs if o.get("name") == "stderr"], setup.outputs
    for cell, (src, calls, warns) in zip(cells, CELLS):
        outs = cell.outputs
        progress = [o for o in outs if o.get("output_type") == "display_data" and _text(o).startswith("hexsweep:")]
        stderr = [o for o in outs if o.get("name") == "stderr"]
        assert len(progress) <= calls, (src, progress)
        joined = "".join(_text(o) for o in stderr)
        assert "XDG_RUNTIME_DIR" not in joined, joined
        lines = [ln for ln in joined.splitlines() if ln.strip()]
        warned = [ln for ln in lines if "Warning:" in ln]
        # a warning is its line and the source line Python shows with it
        assert len(warned) == warns and len(lines) == 2 * warns, (src, lines)
        for o in progress:
            t = _text(o)
            if t.startswith("hexsweep: backend: "):  # a set-up, what auto chose
                assert "; ready in " in t, t
            else:
                assert "100.0 %" in t, t
    # the first cell's call is long enough to show its progress, at 100 %
    first = [o for o in cells[0].outputs if o.get("output_type") == "display_data"]
    assert len(first) == 1, cells[0].outputs
    assert "16 reference" in "".join(_text(o) for o in cells[0].outputs)
