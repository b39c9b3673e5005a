"""Per-pattern CPG presets: the ``[gait.cpg]`` fields each gait pattern takes unless they are given.

A pattern's preset applies where the configuration does not set a field itself: in a file's
``[gait.cpg]`` section, when ``--set``/``--param`` changes ``gait.cpg.pattern`` (fields set
beside it still win), and for ``duty_factor`` whenever it is left out, so the resolved
configuration written with a run always holds the commanded values. A schedule entry takes its
pattern's preset for the fields it leaves out.

The quadruped presets were found by ``examples/gait_presets.sh PATTERN`` (``legsim optimize``
over these eight fields, 10 s on the paper's soil and with a Coulomb bound; the trial number is
beside each); with them each pattern walks at least 1 m in 10 s on both soils holding its duty
factor and phase lags within 0.08 (tests/test_cpg_sim.py).
"""

from __future__ import annotations

__all__ = ["PATTERN_PRESETS"]

# the hexapod and octopod patterns walk with the CPG's first defaults (the README's tables)
_MORE_LEGS = {
    "frequency": 2.0,
    "step_length": 0.06,
    "clearance": 0.07,
    "body_height": 0.31,
    "front_rise": 0.0,
    "coupling": 1.0,
    "foot_offset": -0.01,
}

#: pattern -> the gait.cpg fields it sets by default
PATTERN_PRESETS: dict[str, dict] = {
    # examples/gait_presets.sh walk, trial 23
    "walk": {
        "frequency": 3.465,
        "duty_factor": 0.792,
        "step_length": 0.052,
        "clearance": 0.05,
        "body_height": 0.276,
        "front_rise": 0.008,
        "coupling": 1.693,
        "foot_offset": 0.0,
    },
    # examples/gait_presets.sh trot, trial 16
    "trot": {
        "frequency": 2.978,
        "duty_factor": 0.744,
        "step_length": 0.047,
        "clearance": 0.047,
        "body_height": 0.278,
        "front_rise": 0.026,
        "coupling": 1.159,
        "foot_offset": -0.019,
    },
    # examples/gait_presets.sh pace, trial 15 (its wider ranges)
    "pace": {
        "frequency": 3.87,
        "duty_factor": 0.81,
        "step_length": 0.03,
        "clearance": 0.027,
        "body_height": 0.268,
        "front_rise": -0.018,
        "coupling": 0.536,
        "foot_offset": 0.008,
    },
    # examples/gait_presets.sh bound, trial 27
    "bound": {
        "frequency": 3.226,
        "duty_factor": 0.722,
        "step_length": 0.035,
        "clearance": 0.092,
        "body_height": 0.267,
        "front_rise": 0.025,
        "coupling": 2.495,
        "foot_offset": -0.009,
    },
    # examples/gait_presets.sh gallop, trial 29
    "gallop": {
        "frequency": 3.332,
        "duty_factor": 0.745,
        "step_length": 0.047,
        "clearance": 0.085,
        "body_height": 0.272,
        "front_rise": 0.018,
        "coupling": 2.518,
        "foot_offset": -0.022,
    },
    "tripod": {"duty_factor": 0.6, **_MORE_LEGS},
    "wave": {"duty_factor": 0.8, **_MORE_LEGS},
    "ripple": {"duty_factor": 0.65, **_MORE_LEGS},
}
