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


class SoilDataError(LegsimError, ValueError):
    """Soil test data (``legsim soilfit``) are unreadable, inconsistent or do not fit the law.

    The message names the file, the column and the row (1-based data rows).
    """


class ModelError(LegsimError, ValueError):
    """The robot described by a configuration cannot be built."""


class OutputError(LegsimError, OSError):
    """Results cannot be written (a bad, busy or full output location) or read (a damaged file)."""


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


class OutOfReach(LegsimError, ValueError):
    """A foot target lies outside a leg's workspace (inverse kinematics has no solution).

    Attributes:
        leg: the leg (1-based number or name), or None if unknown.
        time: the time in s at which the target was asked for, or None.
        target: (x, z) foot target relative to the hip, m.
    """

    def __init__(self, leg, time, target, min_reach: float, max_reach: float, reason: str | None = None):
        self.leg, self.time, self.target = leg, time, target
        x, z = target
        dist = (x * x + z * z) ** 0.5
        who = "a leg" if leg is None else f"leg {leg}"
        when = "" if time is None else f" at t = {time:.4f} s"
        side = reason or (
            f"farther than upper + lower = {max_reach:.4g} m"
            if dist > max_reach
            else (f"nearer than |upper - lower| = {min_reach:.4g} m")
        )
        super().__init__(
            f"{who}{when}: foot target (x, z) = ({x:.4f}, {z:.4f}) m from the hip is out of reach "
            f"(distance {dist:.4f} m, {side}); lower gait.cpg.body_height or gait.cpg.step_length, "
            "or lengthen the leg segments"
        )
