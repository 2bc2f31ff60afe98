"""Making an engine from a notebook: the adapter probe silent, a long
set-up shown while it runs, its time and ``auto``'s choice kept for the
call's attrs.

Mesa's Vulkan loader prints ``error: XDG_RUNTIME_DIR is invalid or not
set`` on every probe when that variable names no folder (a Jupyter kernel
started by a service often has none): before the first probe, the package
points it at a private folder of its own (mode 0700) when it is unset or
names no folder; a valid one is left alone."""

from __future__ import annotations

import os
import tempfile
import threading
from typing import Any, Dict, Optional, Tuple

from . import _native
from ._points import count as _count
from ._progress import after as _after
from ._progress import Line, interactive

#: Engines made and not yet reported: id(engine) -> seconds of set-up, paid
#: by the first call that uses the engine (its attrs["setup_s"]).
_UNREPORTED: Dict[int, float] = {}

#: The module-level functions' engines, one per (backend, precision,
#: threads), made once per process and kept warm.
_ENGINES: Dict[Any, Any] = {}
_LOCK = threading.Lock()


def key_of(backend: str, precision: str, threads: Optional[int]) -> Tuple[str, str, int]:
    """(backend, precision, threads) as the engine takes them (threads
    checked: a count, 1 or more; None: all cores, 0)."""
    t = _count("threads", threads, of="threads", none="all cores")
    return (str(backend), str(precision), 0 if t is None else t)


def default(backend: str, precision: str, threads: Optional[int]) -> Any:
    """The engine of (backend, precision, threads), made once per process
    (one adapter probe) and kept warm; safe from several threads (a Dask
    worker's), which share it."""
    key = key_of(backend, precision, threads)
    with _LOCK:
        e = _ENGINES.get(key)
        if e is None:
            e = _ENGINES[key] = make(*key)
    return e


def quiet_probe() -> None:
    """Gives Mesa a runtime folder before a probe, so it prints nothing."""
    d = os.environ.get("XDG_RUNTIME_DIR")
    if d and os.path.isdir(d):
        return
    os.environ["XDG_RUNTIME_DIR"] = tempfile.mkdtemp(prefix="hexsweep-runtime-")


def make(backend: str, precision: str, threads: int) -> Any:
    """The native engine of (backend, precision, threads). A set-up that
    takes longer than :data:`hexsweep.PROGRESS_AFTER_S` in a terminal or
    notebook says so while it runs (one line, then what was chosen and in
    how long); a short one, or a run without a terminal, prints nothing."""
    quiet_probe()
    shown = threading.Event()
    status = Line()

    def announce() -> None:
        shown.set()
        status.show(f"hexsweep: setting up the {backend} engine (adapter, device, kernels)...")

    timer: Optional[threading.Timer] = None
    # the GPU's set-up may be long (an f64 kernel's compilation); the CPU's is not
    if interactive() and backend not in ("cpu", "reference"):
        timer = threading.Timer(_after(), announce)
        timer.daemon = True
        timer.start()
    try:
        engine = _native.NativeEngine(backend, precision, threads)
    finally:
        if timer is not None:
            timer.cancel()
    if shown.is_set():
        status.show(f"hexsweep: {engine.chosen}; ready in {engine.setup_s:.1f} s", final=True)
    _UNREPORTED[id(engine)] = engine.setup_s
    return engine


def setup_of(engine: Any) -> float:
    """The set-up seconds this call pays: the engine's own the first time
    it is used, 0 after."""
    return _UNREPORTED.pop(id(engine), 0.0)


def charge(attrs: Dict[str, Any], engine: Any) -> None:
    """A call's attrs gain ``setup_s`` (the engine's set-up, paid by the
    first call that uses it; 0 after), counted in ``wall_s`` (the whole
    call), and ``engine_choice`` (what ``auto`` chose, and why)."""
    setup = setup_of(engine)
    attrs["setup_s"] = setup
    if isinstance(attrs.get("wall_s"), (int, float)):
        attrs["wall_s"] = attrs["wall_s"] + setup
    attrs["engine_choice"] = engine.chosen


def software(adapter: Dict[str, Any]) -> bool:
    """Whether an adapter is a software rasteriser on the CPU (llvmpipe,
    lavapipe, WARP, SwiftShader): wgpu's device type ``Cpu``."""
    return str(adapter.get("device_type", "")).lower() == "cpu"
