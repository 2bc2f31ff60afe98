"""hexsweep.Config: a configuration, immutable, validated as the CLI does."""

from __future__ import annotations

import os
from typing import Any, Dict, Mapping, Optional, Union

import numpy as np

from . import _native
from ._fromdict import DICT_FILE, is_document, toml_text

#: The sections of the config keys (``control.kp`` is in ``control``).
SECTIONS = ("robot", "body", "ground", "gait", "control", "sim")

#: A config as the functions take it: a TOML file, a dict of dotted-key
#: overrides of the defaults, a dict of TOML tables (:meth:`Config.from_dict`),
#: a :class:`Config`, or None (the defaults).
Scalar = Union[float, int, str]
ConfigLike = Union[str, "os.PathLike[str]", Mapping[str, Any], "Config", None]

def _dotted(name: str) -> str:
    """``control_kp`` -> ``control.kp`` (a dotted key is kept)."""
    if "." in name:
        return name
    section, sep, rest = name.partition("_")
    if sep and section in SECTIONS:
        return f"{section}.{rest}"
    return name


def _assignment(key: str, value: Any) -> str:
    """A ``KEY=VALUE`` override as the CLI's ``--set`` takes it."""
    if isinstance(value, str):
        return f"{key}={value}"
    if isinstance(value, (bool, np.bool_)):
        raise _native.ConfigError(f"{key} = {value!r}: expected a number (a bool is not one), or a string")
    if isinstance(value, (int, np.integer)):
        return f"{key}={int(value)}"
    if isinstance(value, (float, np.floating)):
        return f"{key}={float(value)!r}"
    raise _native.ConfigError(f"{key} = {value!r}: expected a number or a string, got {type(value).__name__}")


class Config:
    """A hexsweep configuration (the keys of docs/MODEL.md section 12).

    ``Config()`` holds the defaults (the paper's robot); ``Config(path)`` or
    ``Config.load(path)`` reads and validates a TOML file exactly as the CLI
    does. Configs are immutable: :meth:`with_` returns a changed copy.

    >>> cfg = hexsweep.Config.load("configs/paper.toml").with_(control_kp=1500)
    >>> cfg = cfg.with_({"sim.dt": 1e-4, "gait.profile": "sinusoid"})
    >>> cfg["control.kp"], cfg.to_dict()["sim.dt"]
    """

    __slots__ = ("_native",)

    def __init__(self, path: Union[str, "os.PathLike[str]", None] = None) -> None:
        self._native = (
            _native.NativeConfig() if path is None else _native.NativeConfig.load(os.fspath(path))
        )

    @classmethod
    def load(cls, path: Union[str, "os.PathLike[str]"]) -> "Config":
        """Reads and validates a TOML config; raises :class:`ConfigError`."""
        return cls(path)

    @classmethod
    def from_toml(cls, text: str, file: str = "<string>") -> "Config":
        """Parses and validates TOML text; ``file`` names it in errors."""
        c = cls.__new__(cls)
        c._native = _native.NativeConfig.from_toml(text, file)
        return c

    @classmethod
    def from_dict(cls, tables: Mapping[str, Any]) -> "Config":
        """A config from a dict of TOML tables, read exactly as the TOML
        file it stands for (the same validation and messages, naming
        ``<dict>`` instead of a path), a ``[sweep]`` table included:

        >>> hexsweep.Config.from_dict({"sim": {"dt": 1e-4}, "control": {"kp": 1500},
        ...     "sweep": {"axes": {"control.kf_low": {"start": 0.2, "stop": 0.9, "steps": 8}}}})

        A top-level dotted key is its section's (``{"control.kp": 1500,
        "sweep.axes": {...}}`` is the same); a value is a number, a bool,
        a string, a list or a dict (None is refused: TOML has no null)."""
        return cls.from_toml(toml_text(tables), DICT_FILE)

    def with_(self, overrides: Optional[Mapping[str, Scalar]] = None, /, **kw: Scalar) -> "Config":
        """A copy with overrides: a dict of dotted keys and/or keywords with
        the first dot written as ``_`` (``control_kp=1500`` is
        ``control.kp``). Applied and validated as the CLI's ``--set`` (the
        same error messages); ``sim_dt="auto"`` refines each instance on its own evidence."""
        items = list((overrides or {}).items()) + [(_dotted(k), v) for k, v in kw.items()]
        sets = [_assignment(k, v) for k, v in items]
        c = Config.__new__(Config)
        c._native = self._native.with_sets(sets)
        return c

    def validate(self) -> "Config":
        """Validates the config (raises :class:`ConfigError`); returns it."""
        self._native.validate()
        return self

    def to_dict(self) -> Dict[str, Union[float, str]]:
        """Every key and its value (``sim.dt`` is ``"auto"`` for per-instance refinement)."""
        return dict(self._native.to_dict())

    def __getitem__(self, key: str) -> Union[float, str]:
        return self._native.get(_dotted(key))

    @property
    def file(self) -> Optional[str]:
        """The file the config was read from (None for the defaults)."""
        return self._native.file

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Config) and self._native == other._native

    def overrides(self) -> Dict[str, Union[float, str]]:
        """The keys whose values differ from the defaults (the paper's
        robot), in the key table's order: what this config changes."""
        base = _defaults()
        return {k: v for k, v in self.to_dict().items() if base.get(k) != v}

    def __repr__(self) -> str:
        """``hexsweep.Config('paper.toml', {'control.kp': 1500.0, ...})``:
        the file (if any) and the overrides of the defaults."""
        changed = self.overrides()
        parts = ([repr(self.file)] if self.file else []) + ([repr(changed)] if changed else [])
        return f"hexsweep.Config({', '.join(parts)})"


def _defaults() -> Dict[str, Union[float, str]]:
    """Every key's default (read once)."""
    global _DEFAULTS
    if _DEFAULTS is None:
        _DEFAULTS = dict(_native.NativeConfig().to_dict())
    return _DEFAULTS


_DEFAULTS: Optional[Dict[str, Union[float, str]]] = None


def as_config(config: ConfigLike) -> Config:
    if config is None:
        return Config()
    if isinstance(config, Config):
        return config
    if isinstance(config, (str, os.PathLike)):
        return Config.load(config)
    if isinstance(config, Mapping):
        # a dict of tables (a section, a [sweep]) is a TOML document; a flat
        # one of KEY -> value, overrides of the defaults
        if is_document(config):
            return Config.from_dict(config)
        return Config().with_(dict(config))
    raise TypeError(
        f"config: expected a path, a dict of overrides or a hexsweep.Config, got {type(config).__name__}"
    )


def with_dt(cfg: Config, dt: Union[float, str, None]) -> Config:
    return cfg if dt is None else cfg.with_({"sim.dt": dt})

