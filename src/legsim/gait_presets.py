"""Per-pattern CPG presets: the ``[gait.cpg]`` fields each gait pattern takes unless they are given.

A pattern's preset applies where the configuration does not set a field itself: in a file's
``[gait.cpg]`` section, when ``--set``/``--param`` changes ``gait.cpg.pattern`` (fields set
beside it still win), and for ``duty_factor`` whenever it is left out, so the resolved
configuration written with a run always holds the commanded values. Today the presets hold
each pattern's duty factor; the search for presets with which every pattern walks (issue 14)
adds its other fields here.
"""

from __future__ import annotations

__all__ = ["PATTERN_PRESETS"]

#: pattern -> the gait.cpg fields it sets by default
PATTERN_PRESETS: dict[str, dict] = {
    "walk": {"duty_factor": 0.75},
    "trot": {"duty_factor": 0.7},
    "pace": {"duty_factor": 0.6},
    "bound": {"duty_factor": 0.5},
    "gallop": {"duty_factor": 0.45},
    "tripod": {"duty_factor": 0.6},
    "wave": {"duty_factor": 0.8},
    "ripple": {"duty_factor": 0.65},
}
