"""Gait adaptation on soft soil: the gait's clock slowed by the feet's measured sinkage and slip.

A term of the controller layer (``[control.feedback.adaptation]``, off by default), run
compiled inside the run core at every step, before the contact-timed phases
(:mod:`legsim.physics.timing`), whose clock it sets: it needs them on. Measured at each step's
start over the feet in the soil (the last step's contacts): the mean sinkage ``s`` (m, each
foot's depth along its soil frame's normal) and the mean slip speed ``v`` (m/s, the
tangential velocity the last step's law was applied with). Both pass a first-order filter
(weight ``dt / (T + dt)``; a step with no foot in the soil leaves them). The gait's speed
factor is::

    speed = clip(1 - sinkage_gain max(0, s - sinkage_ref) - slip_gain max(0, v - slip_ref), min_speed, 1)

and the timed clock advances at ``f speed`` (Hz): on soil the feet sink into or slip on, the
gait slows and each stance lasts ``1 / speed`` times longer, the same stroke done more slowly.
"""

from __future__ import annotations

import math

import numpy as np

from legsim.compiled import step_kernel
from legsim.errors import ConfigError
from legsim.physics.feedback import TermSettings, filter_weight

__all__ = [
    "SINK_REF",
    "SINK_GAIN",
    "SLIP_REF",
    "SLIP_GAIN",
    "MIN_SPEED",
    "FILTER",
    "ADAPT_GAINS",
    "AD_SINKAGE",
    "AD_SLIP",
    "AD_SPEED",
    "AD_CLOCK",
    "ADAPT_COLUMNS",
    "adaptation_settings",
    "adapted_speed",
    "adaptation_step",
]

#: columns of the term's gains (``TermSettings.gains``): the sinkage below which the gait keeps its speed
#: (m), the speed lost per m above it (1/m), the same for the slip speed (m/s, s/m), the lowest
#: speed factor, and the measurements' filter weight dt / (T + dt)
SINK_REF, SINK_GAIN, SLIP_REF, SLIP_GAIN, MIN_SPEED, FILTER = range(6)
ADAPT_GAINS = 6
#: columns of the state (4,): the filtered sinkage (m) and slip speed (m/s), the speed factor,
#: and the timed clock's lead on the gait's clock (cycles, in [0, 1); advanced by
#: :func:`legsim.physics.timing.timing_step` by ``f (speed - 1) dt`` a step: exactly 0 at speed 1)
AD_SINKAGE, AD_SLIP, AD_SPEED, AD_CLOCK = range(4)
ADAPT_COLUMNS = 4


def adaptation_settings(cfg, dt: float) -> TermSettings:
    """The adaptation term of the config's ``control.feedback.adaptation`` for a run stepped at dt (s).

    Raises:
        ConfigError: the term is on without the contact-timed phases, whose clock it slows."""
    p = cfg.control.feedback.adaptation
    if p.enabled and not cfg.control.feedback.timing.enabled:
        raise ConfigError(
            "control.feedback.adaptation.enabled = true slows the contact-timed phases' clock: set "
            "control.feedback.timing.enabled = true too (its rules may stay idle, e.g. max_hold = 0), "
            "or set the adaptation false"
        )
    gains = np.zeros(ADAPT_GAINS)
    gains[SINK_REF], gains[SINK_GAIN] = p.sinkage_ref, p.sinkage_gain
    gains[SLIP_REF], gains[SLIP_GAIN] = p.slip_ref, p.slip_gain
    gains[MIN_SPEED], gains[FILTER] = p.min_speed, filter_weight(dt, p.filter)
    return TermSettings(bool(p.enabled), gains)


@step_kernel
def adapted_speed(sinkage, slip, gains):
    """The law: the gait's speed factor (-) from the filtered sinkage (m) and slip speed (m/s)."""
    speed = (
        1.0
        - gains[SINK_GAIN] * max(0.0, sinkage - gains[SINK_REF])
        - gains[SLIP_GAIN] * max(0.0, slip - gains[SLIP_REF])
    )
    return min(max(speed, gains[MIN_SPEED]), 1.0)


@step_kernel
def adaptation_step(gains, contact, pos, velocity, state):
    """One step: the feet's mean sinkage and slip speed measured, filtered into ``state`` (4,) by
    the ``AD_*`` columns, and the speed factor of :func:`adapted_speed` written there.

    Args:
        contact: (L,) the feet in the soil (the last step's).
        pos: (3 L,) the feet at the step's start in their soil frames (normal last), m.
        velocity: (3 L,) the velocity the last step's law was applied with, m/s.
    """
    n, sinkage, slip = 0, 0.0, 0.0
    for i in range(contact.shape[0]):
        if contact[i]:
            n += 1
            sinkage += max(0.0, -pos[3 * i + 2])
            slip += math.hypot(velocity[3 * i], velocity[3 * i + 1])
    if n:
        w = gains[FILTER]
        state[AD_SINKAGE] += w * (sinkage / n - state[AD_SINKAGE])
        state[AD_SLIP] += w * (slip / n - state[AD_SLIP])
    state[AD_SPEED] = adapted_speed(state[AD_SINKAGE], state[AD_SLIP], gains)
