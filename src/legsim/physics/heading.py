"""Heading: the trunk turned back to its heading by the two sides' strides.

A term of the controller layer (``[control.feedback.heading]``, off by default), run compiled
inside the run core at every step after the other terms: like the balance, it moves feet along
the trunk's x axis in their legs' planes (exact inverse kinematics), and the moves add up.

Measured at each step's start (what an IMU's yaw gives): the trunk's heading ``psi`` (block 1's
x axis on the horizontal plane, rad, + = turned to the left, unwrapped), its target ``psi_0``
(the heading at the first step, or ``target_deg``), the error ``e = psi_0 - psi`` and the
heading's rate ``r`` (a first-order filtered difference over the step, rad/s). The law::

    steer = clip(gain e - rate_gain r, -max_steer, max_steer)

scales each leg's stride about its centre: the planned foot's x along its hip's x axis (from the
references, ``upper sin(hip) + lower sin(hip + knee)``) is ``x``, its centre ``c`` (a first-order
filtered mean of ``x``, time constant ``centre_filter``, from ``x`` at the first step), and the
foot is moved to ``c + (1 - side steer) (x - c)``, ``side`` +1 for a leg on the left, -1 on the
right: a positive steer shortens the left strides and lengthens the right ones, so the right
side pushes the trunk further per stance and it turns left, back to its heading.
"""

from __future__ import annotations

import math

import numpy as np

from legsim.compiled import step_kernel
from legsim.physics.feedback import TermSettings, filter_weight

__all__ = [
    "H_GAIN",
    "H_RATE_GAIN",
    "H_MAX_STEER",
    "H_FILTER",
    "H_CENTRE_FILTER",
    "H_TARGET",
    "HEADING_GAINS",
    "HD_TARGET",
    "HD_PSI",
    "HD_RATE",
    "HD_ERROR",
    "HD_STEER",
    "HD_STARTED",
    "HEADING_COLUMNS",
    "HL_CENTRE",
    "HL_STRIDE",
    "HL_SHIFT",
    "HEADING_LEG_COLUMNS",
    "heading_settings",
    "leg_sides",
    "wrap_angle",
    "trunk_heading",
    "heading_law",
    "heading_step",
]

#: columns of the term's gains (``TermSettings.gains``): steer per rad of error (1/rad), per rad/s
#: of the heading's rate (s/rad), the largest steer (-), the rate's filter weight dt / (T + dt),
#: the centres' filter weight, the target heading (rad; NaN: the heading at the first step)
H_GAIN, H_RATE_GAIN, H_MAX_STEER, H_FILTER, H_CENTRE_FILTER, H_TARGET = range(6)
HEADING_GAINS = 6
#: columns of the trunk's state (6,): the target (rad), the heading (rad, unwrapped), its rate
#: (rad/s, filtered), the error (rad), the steer (-), 1 once the first step was measured
HD_TARGET, HD_PSI, HD_RATE, HD_ERROR, HD_STEER, HD_STARTED = range(6)
HEADING_COLUMNS = 6
#: columns of the per-leg state (L, 3): the stride's centre (m, along the hip's x axis), the
#: planned foot's offset from it (m), the foot's move back that acted (m)
HL_CENTRE, HL_STRIDE, HL_SHIFT = range(3)
HEADING_LEG_COLUMNS = 3


def heading_settings(cfg, dt: float) -> TermSettings:
    """The heading term of the config's ``control.feedback.heading`` for a run stepped at ``dt`` (s)."""
    p = cfg.control.feedback.heading
    gains = np.zeros(HEADING_GAINS)
    gains[H_GAIN], gains[H_RATE_GAIN], gains[H_MAX_STEER] = p.gain, p.rate_gain, p.max_steer
    gains[H_FILTER], gains[H_CENTRE_FILTER] = filter_weight(dt, p.rate_filter), filter_weight(dt, p.centre_filter)
    gains[H_TARGET] = math.nan if p.target_deg is None else math.radians(p.target_deg)
    return TermSettings(bool(p.enabled), gains)


def leg_sides(n_legs: int) -> np.ndarray:
    """(L,) +1 for a leg on the left (legs 1, 3, ...), -1 on the right (legsim's numbering)."""
    return np.array([1.0 if i % 2 == 0 else -1.0 for i in range(n_legs)])


@step_kernel
def wrap_angle(a):
    """``a`` (rad) brought into [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@step_kernel
def trunk_heading(xmat):
    """The heading (rad, + = to the left of the world's x axis) of a body whose rotation matrix
    is ``xmat`` (9,) row-major: its x axis on the horizontal plane."""
    return math.atan2(xmat[3], xmat[0])


@step_kernel
def heading_law(error, rate, gains):
    """The steer (-, + = turn left) for a heading ``error`` (rad, target - heading) and the
    heading's ``rate`` (rad/s); ``gains`` by the ``H_*`` columns."""
    s = gains[H_GAIN] * error - gains[H_RATE_GAIN] * rate
    bound = gains[H_MAX_STEER]
    return min(max(s, -bound), bound)


@step_kernel
def heading_step(gains, xmat, legs, geometry, qr, sides, dt, state, leg_state, retraction):
    """One step: the heading measured from the trunk's ``xmat`` (9,), the law stepped, and each
    leg's ``retraction`` (L,) m raised by ``side steer (x - c)``.

    Args:
        gains: the ``H_*`` columns. legs, geometry: :class:`legsim.physics.feedback.LegPlanes`'s.
        qr: (J,) the references (rad) before the feedback's offsets. sides: (L,) :func:`leg_sides`.
        state: (HEADING_COLUMNS,) by the ``HD_*`` columns; leg_state: (L, HEADING_LEG_COLUMNS)
            by the ``HL_*`` columns (both read and written).
    """
    measured = trunk_heading(xmat)
    first = state[HD_STARTED] == 0.0
    if first:
        state[HD_PSI] = measured
        state[HD_TARGET] = measured if math.isnan(gains[H_TARGET]) else gains[H_TARGET]
        state[HD_STARTED] = 1.0
    psi = state[HD_PSI] + wrap_angle(measured - state[HD_PSI])  # unwrapped: no jump at +-pi
    state[HD_RATE] += gains[H_FILTER] * ((psi - state[HD_PSI]) / dt - state[HD_RATE])
    state[HD_PSI] = psi
    state[HD_ERROR] = wrap_angle(state[HD_TARGET] - psi)
    steer = heading_law(state[HD_ERROR], state[HD_RATE], gains)
    state[HD_STEER] = steer
    w = gains[H_CENTRE_FILTER]
    for i in range(legs.shape[0]):
        h, k = legs[i, 0], legs[i, 1]
        x = geometry[0] * math.sin(qr[h]) + geometry[1] * math.sin(qr[h] + qr[k])
        if first:
            leg_state[i, HL_CENTRE] = x
        else:
            leg_state[i, HL_CENTRE] += w * (x - leg_state[i, HL_CENTRE])
        stride = x - leg_state[i, HL_CENTRE]
        leg_state[i, HL_STRIDE] = stride
        leg_state[i, HL_SHIFT] = sides[i] * steer * stride
        retraction[i] += leg_state[i, HL_SHIFT]
