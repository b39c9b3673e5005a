"""legsim's optional parts: which extra each needs, and the error when it is missing.

The core (simulate, plot, video, report, sweeps, tune, inverse, soil tests) needs only the
required dependencies. Optimisation (Optuna), studies on a Dask cluster, the Gymnasium
environment, validation's independent rigid-body library and the reinforcement-learning example
are extras, installed with ``pip install 'legsim[NAME]'`` (``make setup`` installs all of them
for development but ``rl``, whose PyTorch is 0.75 GB to several GB).
"""

from __future__ import annotations

import importlib
from types import ModuleType

from legsim.errors import LegsimError

__all__ = ["EXTRAS", "MissingExtra", "missing", "require"]

#: extra -> what it is for (the packages each installs are pyproject.toml's, written once there)
EXTRAS = {
    "optimize": "legsim optimize (Optuna's samplers)",
    "cluster": "sweeps and studies on a Dask cluster (--scheduler)",
    "gym": "the Gymnasium environment (legsim.gym)",
    "validate": "legsim validate's independent rigid-body check (Pinocchio)",
    "rl": "examples/train_ppo.py's reinforcement learning (Stable-Baselines3, with PyTorch)",
}


class MissingExtra(LegsimError, ImportError):
    """An optional part of legsim is used without the extra that installs it."""


def require(module: str, extra: str, what: str) -> ModuleType:
    """Import ``module`` for ``what`` (e.g. "legsim optimize") and return it.

    Raises:
        MissingExtra: the module is not installed; the message names the extra to install.
    """
    try:
        return importlib.import_module(module)
    except ImportError as e:
        raise missing(module, extra, what) from e


def missing(module: str, extra: str, what: str) -> MissingExtra:
    """The error for ``what`` used without ``module``: it names the extra that installs it."""
    return MissingExtra(
        f"{what} needs the Python package {module!r}, which is not installed: "
        f"pip install 'legsim[{extra}]' (the {extra!r} extra: {EXTRAS[extra]})"
    )
