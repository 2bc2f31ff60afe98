"""``df.hexsweep``: what a result frame's evidence says, in one word.

How status and accuracy combine: a row's ``accuracy`` (and each
``<index>_verdict``) judges whether its last three steps agree; a row
``fallen`` or ``diverged`` at all three is ``within_rtol`` too (its status
is the result, and its indices are NaN). A value to trust is therefore a
row whose ``status`` is ``ok`` *and* whose verdict is ``within_rtol``:
:meth:`HexsweepAccessor.reliable` is that filter, for the row or for one
index."""

from __future__ import annotations

from typing import Any, Dict, List, Optional

from ._frame import INDEX_NAMES
from ._native import ConfigError


class HexsweepAccessor:
    """``df.hexsweep`` on a DataFrame of :func:`hexsweep.run` or
    :func:`hexsweep.sweep` (or one read back from results.csv)."""

    def __init__(self, df: Any) -> None:
        self._df = df

    def _verdicts(self, index: Optional[str]) -> Any:
        df = self._df
        if index is not None and index not in INDEX_NAMES:
            raise ConfigError(f"index={index!r}: expected one of {', '.join(INDEX_NAMES)}")
        column = "accuracy" if index is None else f"{index}_verdict"
        if column not in df.columns:
            if index is not None and "accuracy" in df.columns:
                raise ConfigError(
                    f'reliable("{index}"): the frame has no column {column} (results of a version '
                    "before per-index verdicts): use reliable() for the whole row"
                )
            raise ConfigError(
                "reliable(): these rows carry no per-row evidence (a fixed sim.dt): run with "
                'sim.dt = "auto", or filter on status == "ok" and read df.attrs["step_check_converged"]'
            )
        return df[column]

    def reliable(self, index: Optional[str] = None) -> Any:
        """A boolean Series: the rows whose values can be trusted, status
        ``ok`` and within rtol on every index (``index=None``) or on the one
        named (``"tau_p"``). ``df[df.hexsweep.reliable()]`` keeps them;
        a fallen robot is never reliable, although its verdict is
        ``within_rtol`` (its status is certain, its indices are NaN)."""
        verdicts = self._verdicts(index)
        ok = self._df["status"].astype(str) == "ok"
        return (ok & (verdicts.astype(str) == "within_rtol")).rename("reliable")

    def erratic(self) -> Any:
        """A boolean DataFrame, one column per index: True where that index
        is erratic (its differences do not shrink: ``<index>_verdict ==
        "erratic"``; for results before per-index verdicts, the names in
        ``nonconv``). The same rows and index as the frame."""
        import pandas as pd

        df = self._df
        if all(f"{k}_verdict" in df.columns for k in INDEX_NAMES):
            cols = {k: df[f"{k}_verdict"].astype(str) == "erratic" for k in INDEX_NAMES}
        elif "nonconv" in df.columns:
            names = df["nonconv"].fillna("").astype(str).str.split()
            cols = {k: names.map(lambda ns, k=k: k in ns).astype(bool) for k in INDEX_NAMES}
        else:
            raise ConfigError('erratic(): these rows carry no per-row evidence (a fixed sim.dt): run with sim.dt = "auto"')
        return pd.DataFrame(cols, index=df.index)

    def plot(self, x: str, index: str, *, ax: Any = None, hue: Optional[str] = None, y: Optional[str] = None,
             logx: Optional[bool] = None, logy: Optional[bool] = None) -> Any:
        """:func:`hexsweep.plot` of this frame: ``index`` against ``x`` with
        the CLI's conventions (units, the fallen and diverged bands, red
        rings on the rows not within rtol, the verdict in the title);
        returns the Axes."""
        from ._plot import plot

        return plot(self._df, x, index, ax=ax, hue=hue, y=y, logx=logx, logy=logy)


    def short_names(self) -> Dict[str, str]:
        """The short name of each dotted column, a key without its section
        (``kp`` for ``control.kp``), where no other column shares it."""
        tails: Dict[str, List[str]] = {}
        for c in self._df.columns:
            if isinstance(c, str) and "." in c:
                tails.setdefault(c.split(".", 1)[1], []).append(c)
        return {t: cs[0] for t, cs in tails.items() if len(cs) == 1}

    def __getattr__(self, name: str) -> Any:
        """``df.hexsweep.kp``: the column ``control.kp`` (a dotted column
        by its key's name without the section, when only one column has
        it; ``df.hexsweep.kx`` of a frame with body.kx and ground.kx is
        an AttributeError naming both)."""
        if name.startswith("_"):
            raise AttributeError(name)
        short = self.short_names()
        if name in short:
            return self._df[short[name]]
        both = [c for c in self._df.columns if isinstance(c, str) and c.split(".", 1)[-1] == name and "." in c]
        if both:
            raise AttributeError(f"df.hexsweep.{name}: ambiguous, the frame has {', '.join(both)}: use df[...]")
        raise AttributeError(
            f"df.hexsweep.{name}: no dotted column ends in .{name} (short names: {', '.join(sorted(short)) or 'none'})"
        )

    def __dir__(self) -> List[str]:
        return sorted(set(object.__dir__(self)) | set(self.short_names()))

def register(pd: Any) -> None:
    """Registers ``df.hexsweep`` (once; pandas warns when a name is
    registered twice)."""
    if not hasattr(pd.DataFrame, "hexsweep"):
        pd.api.extensions.register_dataframe_accessor("hexsweep")(HexsweepAccessor)
