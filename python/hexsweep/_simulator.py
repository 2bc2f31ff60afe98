"""hexsweep.Simulator: an engine kept warm, and a base config, for loops."""

from __future__ import annotations

import os
from typing import Any, Dict, Optional, Sequence, Union

from . import _engine as _engines
from ._calls import DEFAULT_VERIFY
from ._calls import run_on as _run_on
from ._calls import simulate_on as _simulate_on
from ._calls import sweep_on as _sweep_on
from ._calls import traces_on as _traces_on
from ._config import ConfigLike
from ._config import as_config as _as_config
from ._estimate import estimate_on as _estimate_on
from ._points import count as _count
from ._points import flag as _flag

try:  # pandas is optional
    import pandas as _pd
except ImportError:  # pragma: no cover
    _pd = None

_Path = Union[str, "os.PathLike[str]"]
_engine_key = _engines.key_of


class Simulator:
    """A reusable simulator: the engine chosen once (one probe of the GPU
    adapters), its GPU device and buffers or its thread pool kept warm, and
    a base config; call :meth:`run`, :meth:`sweep`, :meth:`simulate` and
    :meth:`traces` as often as needed (an optimiser's loop, a notebook).

    Parameters
    ----------
    config : str, os.PathLike, dict or Config, optional
        The base config of every call (a call's own ``config`` replaces it).
    backend : {"auto", "cpu", "gpu", "reference"}
        As the CLI's ``--backend``.
    precision : {"f32", "f64"}
        The GPU engine's arithmetic.
    threads : int, optional
        CPU threads of the cpu backend, 1 or more (default None: all cores).
    step_check : bool
        The sampled step check of a fixed ``sim.dt`` (32 points rerun at
        dt/2 and dt/4: about 7 times the cost of a small call); with
        ``sim.dt = "auto"`` every row has its own verdict instead.
    verify : int
        The f32 spot checks of an f32 engine (default 8; 0: none).
    """

    def __init__(self, config: ConfigLike = None, *, backend: str = "auto", precision: str = "f32",
                 threads: Optional[int] = None, step_check: bool = True, verify: int = DEFAULT_VERIFY) -> None:
        self.config = _as_config(config)
        self.step_check = _flag("step_check", step_check)
        self.verify = _count("verify", verify, of="spot checks", minimum=0)
        self._engine = _engines.make(*_engine_key(backend, precision, threads))

    @property
    def backend(self) -> str:
        """The engine, in one line."""
        return self._engine.describe()

    @property
    def setup_s(self) -> float:
        """Seconds it took to make the engine (the adapter probe, the GPU
        device, the kernels' compilation), paid once, when the simulator
        was made; the first call's ``attrs["setup_s"]`` reports it (and
        counts it in its ``wall_s``), later calls' are 0."""
        return self._engine.setup_s

    @property
    def chosen(self) -> str:
        """What ``backend="auto"`` chose and why (the CLI's ``backend:``
        line), or the engine named outright."""
        return self._engine.chosen

    def __repr__(self) -> str:
        return f"Simulator({self.backend})"

    def run(self, points: Any, config: ConfigLike = None, *, dt: Union[float, str, None] = None,
            progress: Optional[bool] = None, step_check: Optional[bool] = None,
            verify: Optional[int] = None, full_record: bool = False,
            passthrough: Optional[Sequence[Any]] = None) -> Any:
        """Runs the given points on this simulator's warm engine: as
        :func:`hexsweep.run`, the same columns, attrs and warnings.

        Parameters
        ----------
        points : dict of key -> array, or DataFrame
            One row per robot; a DataFrame's other columns and its index
            pass through (``passthrough`` names label columns that look
            like keys).
        config : str, os.PathLike, dict or Config, optional
            Replaces the simulator's base config for this call.
        dt : float or "auto", optional
            Overrides ``sim.dt``.
        progress : bool, optional
            None: one display in a terminal or notebook after
            :data:`PROGRESS_AFTER_S`; True: at once; False: never.
        step_check, verify : optional
            Default to the simulator's.
        full_record : bool
            Puts the whole record in ``df.attrs["manifest"]``.

        Returns a DataFrame (a dict of arrays without pandas); the first
        call's ``attrs["setup_s"]`` is the simulator's set-up."""
        return _run_on(
            self._engine, points, self.config if config is None else config, dt=dt, progress=progress,
            step_check=self.step_check if step_check is None else step_check,
            verify=self.verify if verify is None else verify, full_record=full_record,
            passthrough=passthrough,
        )

    def sweep(self, config: ConfigLike = None, out: Optional[_Path] = None, *,
              points: Optional[_Path] = None, dt: Union[float, str, None] = None,
              progress: Optional[bool] = None, force: bool = False, resume: bool = False,
              step_check: Optional[bool] = None, chunk: Optional[int] = None,
              verify: Optional[int] = None, full_record: bool = False, frame: bool = True,
              output_format: Optional[str] = None) -> Any:
        """Runs a config's ``[sweep]`` table as :func:`sweep` does, on this
        simulator's warm engine: in memory, or with ``out`` into a folder
        as ``hexsweep sweep`` writes it (``resume``, ``force``, ``chunk``;
        ``frame=False`` returns the summary alone, for sweeps larger than
        memory; ``output_format="parquet"`` writes results.parquet).
        ``config`` (a TOML file, a dict of its tables or a
        :class:`Config`) defaults to the simulator's own, which then needs
        a ``[sweep]`` table; ``step_check`` and ``verify`` default to the
        simulator's. Returns the DataFrame of :func:`sweep`."""
        return _sweep_on(
            self._engine, self.config if config is None else config, out, points=points, dt=dt,
            progress=progress, force=force, resume=resume,
            step_check=self.step_check if step_check is None else step_check, chunk=chunk,
            verify=self.verify if verify is None else verify, full_record=full_record, frame=frame,
            output_format=output_format,
        )

    def estimate(self, points: Any = None, config: ConfigLike = None, *,
                 dt: Union[float, str, None] = None,
                 passthrough: Optional[Sequence[Any]] = None) -> Dict[str, Any]:
        """What :meth:`run` of ``points`` (or :meth:`sweep` of the config's
        ``[sweep]`` table, with ``points=None``) would take on this
        simulator's engine, before it runs, as :func:`hexsweep.estimate`:
        the instances, the least and most instance-steps, the engine's rate
        measured now on the first rows, and the seconds at that rate. The
        base config (``config`` replaces it) and the simulator's step check
        apply; ``setup_s`` is the simulator's own set-up the first time,
        0 after."""
        return _estimate_on(self._engine, points, self.config if config is None else config, pd=_pd, dt=dt,
                            step_check=self.step_check, passthrough=passthrough)

    def simulate(self, config: ConfigLike = None, *, trace_every: Optional[int] = None,
                 **overrides: Union[float, int, str]) -> Dict[str, Any]:
        """Simulates one robot on the f64 reference, as
        :func:`hexsweep.simulate`, from this simulator's config (``config``
        replaces it; keyword overrides such as ``control_kp=1500`` change
        keys, the first dot written ``_``). ``trace_every`` (steps) adds
        its time series. Returns a dict: the indices, ``status``,
        ``stopped_at``, ``min_clearance``, ``dt`` and, with
        ``sim.dt = "auto"``, the verdicts of the refinement."""
        return _simulate_on(self.config if config is None else config, trace_every, overrides)

    def traces(self, points: Any, config: ConfigLike = None, *, every: int = 1,
               columns: Optional[Sequence[str]] = None, dt: Union[float, str, None] = None,
               passthrough: Optional[Sequence[Any]] = None) -> Any:
        """The time series of many robots at once, as
        :func:`hexsweep.traces`, on this simulator's engine's cores and
        from its config (``config`` replaces it). ``every``: keep one step
        in ``every``; ``columns``: the trace columns or leg quantities to
        keep (default all, :data:`TRACE_COLUMNS`); ``dt``: overrides
        ``sim.dt``. Returns an ``xarray.Dataset`` (robot x time), or a dict
        of NumPy arrays without xarray, with each robot's verdict."""
        cfg = self.config if config is None else config
        return _traces_on(self._engine, points, cfg, every=every, columns=columns, dt=dt,
                          passthrough=passthrough)
