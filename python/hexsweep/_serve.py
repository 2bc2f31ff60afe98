"""``hexsweep.serve``: the page of ``hexsweep serve`` over a finished sweep
folder, from Python or a notebook (the same server, in this process, on a
thread of its own)."""

from __future__ import annotations

import os
import warnings
from typing import Any, Optional, Union

from . import _native
from ._native import ConfigError

_LOOPBACK = ("127.0.0.1", "::1")


class Server:
    """A running server over one sweep folder: ``url`` is its page,
    ``stop()`` ends it (within a second; also on leaving a ``with`` block).
    In Jupyter the object shows the page inline (an IFrame)."""

    def __init__(self, native: Any, folder: str) -> None:
        self._native = native
        self.folder = folder

    @property
    def url(self) -> str:
        """The page's address, ``http://127.0.0.1:PORT/``."""
        return self._native.url

    @property
    def running(self) -> bool:
        """Whether it still serves."""
        return self._native.running

    def stop(self) -> None:
        """Stops the server and waits for it (a second call does nothing)."""
        self._native.stop()

    def __enter__(self) -> "Server":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.stop()

    def __repr__(self) -> str:
        state = "serving" if self.running else "stopped"
        return f"<hexsweep.Server {self.url} over {self.folder!r} ({state})>"

    def _repr_html_(self) -> str:
        return (f'<iframe src="{self.url}" width="100%" height="900" '
                f'style="border:1px solid #ddd" title="hexsweep serve {self.folder}"></iframe>')


def serve(source: Union[str, "os.PathLike[str]", Any], *, port: int = 0,
          host: Optional[str] = None) -> Server:
    """Serves a sweep with the page of ``hexsweep serve`` and returns the
    running :class:`Server` (its ``url``; shown inline in Jupyter).

    ``source`` is a sweep folder (finished, or one a sweep is writing: the
    page shows its durable rows and refreshes as chunks land), or a
    DataFrame of :func:`hexsweep.run` or :func:`hexsweep.sweep`: one
    written with ``out`` is served from its folder (``attrs["out"]``), one
    run in memory from its rows, its robots traced from ``attrs["config"]``
    with each row's swept keys and step. A folder is verified first (one
    whose results.csv is not the one its manifest names raises
    ``IntegrityError``) and never written. ``port`` 0 picks a free one;
    ``host`` (default 127.0.0.1) other than loopback warns: anyone who
    reaches it can read the sweep and make it simulate."""
    if hasattr(source, "attrs") and not isinstance(source, (str, os.PathLike)):
        out = source.attrs.get("out")
        if out is None:
            return _serve_frame(source, port, host)
        source = out
    folder = os.fspath(source)
    server = Server(_native.serve(folder, port, host), folder)
    _warn_off_loopback(host)
    return server


def _warn_off_loopback(host: Optional[str]) -> None:
    if host is not None and host not in _LOOPBACK:
        warnings.warn(f"serving on {host}, not loopback: anyone who can reach this machine can "
                      "read the sweep and make it simulate", stacklevel=3)


def _serve_frame(df: Any, port: int, host: Optional[str]) -> Server:
    """A DataFrame run in memory: its rows as results.csv's columns (``id``
    from the index), the swept keys those of its columns that are config
    keys."""
    from ._config import Config

    config = df.attrs.get("config")
    if not isinstance(config, dict):
        raise ConfigError(
            "serve(df): this DataFrame has neither a folder (attrs['out']) nor the config it ran "
            "(attrs['config']): serve the DataFrame that hexsweep.run or hexsweep.sweep returned")
    known = {k for k, *_ in _native.keys()}
    keys = [c for c in df.columns if c in known]
    if "status" not in df.columns:
        raise ConfigError("serve(df): the DataFrame has no 'status' column: it is not hexsweep's results")
    table = df.reset_index()
    first = table.columns[0]
    if "id" not in table.columns:
        table = table.rename(columns={first: "id"})
    table = table[["id"] + keys + [c for c in table.columns if c != "id" and c not in keys]]
    csv = table.to_csv(index=False)
    cfg = Config().with_(config)
    label = f"<DataFrame of {len(df)} rows>"
    native = _native.serve_frame(csv, cfg._native, keys, str(df.attrs.get("engine", "")), label,
                                 port, host)
    _warn_off_loopback(host)
    return Server(native, label)
