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
    """Serves a finished sweep folder with the page of ``hexsweep serve``
    and returns the running :class:`Server` (its ``url``; shown inline in
    Jupyter). ``source`` is the folder, or a DataFrame that
    :func:`hexsweep.sweep` wrote with ``out`` (its ``attrs["out"]``). The
    folder is verified first (a folder in use by a running sweep, or whose
    results.csv is not the one its manifest names, raises
    ``IntegrityError``) and never written. ``port`` 0 picks a free one;
    ``host`` (default 127.0.0.1) other than loopback warns: anyone who
    reaches it can read the sweep and make it simulate."""
    if hasattr(source, "attrs") and not isinstance(source, (str, os.PathLike)):
        out = source.attrs.get("out")
        if out is None:
            raise ConfigError(
                "serve(df): this DataFrame has no folder (df.attrs['out'] is not set: it was run "
                "in memory); write it with hexsweep.sweep(config, out=DIR) and serve DIR")
        source = out
    folder = os.fspath(source)
    server = Server(_native.serve(folder, port, host), folder)
    if host is not None and host not in _LOOPBACK:
        warnings.warn(f"serving on {host}, not loopback: anyone who can reach this machine can "
                      "read the sweep and make it simulate", stacklevel=2)
    return server
