"""``hexsweep.estimate``: how long a call will take, before it runs (the
CLI's ``sweep --dry-run``)."""

from __future__ import annotations

import json
from typing import Any, Dict, Optional, Sequence, Union

from . import _engine, _native
from ._calls import STEP_CHECK_SAMPLES
from ._config import ConfigLike
from ._config import as_config as _as_config
from ._config import with_dt as _with_dt
from ._points import flag as _flag
from ._points import labelled_rows
from ._points import points_of as _points_of

def estimate_on(engine: Any, points: Any, config: ConfigLike, *, pd: Any, dt: Union[float, str, None],
                step_check: bool, passthrough: Optional[Sequence[Any]]) -> Dict[str, Any]:
    """:func:`hexsweep.estimate` on an engine."""
    step_check = _flag("step_check", step_check)
    cfg = _with_dt(_as_config(config), dt)
    if points is None:  # the config's [sweep] (the library refuses a config without one)
        keys, columns, n = [], [], 0
    else:
        pts = _points_of(points, pd, (), passthrough)
        keys, columns, n = pts.keys, pts.columns, pts.n
    with labelled_rows(None if points is None else pts.index):
        raw = _native.estimate(engine, cfg._native, keys, columns, n, STEP_CHECK_SAMPLES if step_check else 0)
    out = json.loads(raw)
    out["setup_s"] = _engine.setup_of(engine)
    out["engine_choice"] = engine.chosen
    return out

