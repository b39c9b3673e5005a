"""The exceptions legsim raises.

Everything legsim raises on purpose derives from :class:`LegsimError`, and each
class also derives from the builtin it refines, so ``except ValueError`` keeps
working for callers who do not know legsim.
"""

from __future__ import annotations


class LegsimError(Exception):
    """Base class of every error raised on purpose by legsim."""


class ConfigError(LegsimError, ValueError):
    """A configuration file, field or override is invalid.

    The message names the full field path, the value given and what is allowed.
    """


class GaitTableError(LegsimError, ValueError):
    """A joint reference table is unreadable or inconsistent.

    The message names the file, the column and the row (1-based data rows).
    """


class ModelError(LegsimError, ValueError):
    """The robot described by a configuration cannot be built."""


class SimulationDiverged(LegsimError, RuntimeError):
    """The simulation became numerically unstable.

    Attributes:
        time: simulated time in s at which the instability was detected.
        reason: what was detected (non-finite state, MuJoCo warning).
    """

    def __init__(self, time: float, reason: str, hint: str):
        self.time = time
        self.reason = reason
        self.hint = hint
        super().__init__(f"simulation diverged at t = {time:.4f} s: {reason}. {hint}")
