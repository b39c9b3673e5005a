"""What the package hands the records of the lower layers when it is imported.

:class:`legsim.result.Result` is a record of the lowest layers: it draws its figures
(:meth:`~legsim.result.Result.plot`) with whatever is set here, and the package
(``legsim/__init__.py``, above every layer) sets :mod:`legsim.seeing.plots`'s, loaded on
first use. So the record reaches the seeing layer without importing it.
"""

from __future__ import annotations

__all__ = ["set_figures", "figures", "save_figures"]

_SET: dict = {}


def set_figures(make, save) -> None:
    """``make(result, names) -> {name: Figure}`` and ``save(figures, directory, fmt)``."""
    _SET["make"], _SET["save"] = make, save


def figures(result, names):
    """The figures of ``result`` (see :func:`legsim.seeing.plots.plot_all`)."""
    if "make" not in _SET:
        raise RuntimeError("no figure maker is set: import legsim (it sets legsim.seeing.plots's)")
    return _SET["make"](result, names)


def save_figures(figs, directory, fmt: str) -> None:
    """Write ``figs`` into ``directory`` as ``<name>.<fmt>``."""
    if "save" not in _SET:
        raise RuntimeError("no figure writer is set: import legsim (it sets legsim.seeing.plots's)")
    _SET["save"](figs, directory, fmt)
