"""Balance: the centre of mass kept over the support polygon, fore and aft.

A term of the controller layer (``[control.feedback.balance]``, off by default), run compiled
inside the run core at every step beside the posture and reflex terms: like the reflexes'
retraction, it moves every foot along the trunk's x axis in its leg's plane (exact inverse
kinematics), and the moves add up.

Measured at each step's start: the robot's centre of mass ``c`` and the feet in the soil (the
last step's contacts) at their world positions; the offset ``d`` (m) is the horizontal distance
from the feet's centroid to ``c`` along the trunk's heading (block 1's x axis projected on the
horizontal plane; + = the centre of mass ahead of the support). A step with no foot in the soil
leaves the state. ``d`` passes a first-order filter (weight ``dt / (T + dt)``) into ``d_f``, whose
integral ``I`` is clamped so that ``integral_gain I`` stays within ``max_shift``; the shift::

    shift = clip(gain d_f + integral_gain I, -max_shift, max_shift)

moves every foot forward by ``shift`` (a retraction of ``-shift``): stance feet push the trunk
back over them and swing feet land further forward, so the support comes under the centre of
mass on an incline, uphill and downhill.
"""

from __future__ import annotations

import math

import numpy as np

from legsim.compiled import step_kernel
from legsim.physics.feedback import TermSettings, filter_weight

__all__ = [
    "B_GAIN",
    "B_INTEGRAL",
    "B_MAX_SHIFT",
    "B_FILTER",
    "BALANCE_GAINS",
    "BL_OFFSET",
    "BL_FILTERED",
    "BL_INTEGRAL",
    "BL_SHIFT",
    "BALANCE_COLUMNS",
    "balance_settings",
    "support_offset",
    "balance_law",
    "balance_step",
]

#: columns of the term's gains (``TermSettings.gains``): the shift per m of filtered offset (-), per m s of
#: its integral (1/s), the largest shift (m), the filter weight dt / (T + dt)
B_GAIN, B_INTEGRAL, B_MAX_SHIFT, B_FILTER = range(4)
BALANCE_GAINS = 4
#: columns of the state (4,): the offset measured (m), filtered (m), its integral (m s), the shift (m)
BL_OFFSET, BL_FILTERED, BL_INTEGRAL, BL_SHIFT = range(4)
BALANCE_COLUMNS = 4


def balance_settings(cfg, dt: float) -> TermSettings:
    """The balance term of the config's ``control.feedback.balance`` for a run stepped at ``dt`` (s)."""
    p = cfg.control.feedback.balance
    gains = np.zeros(BALANCE_GAINS)
    gains[B_GAIN], gains[B_INTEGRAL], gains[B_MAX_SHIFT] = p.gain, p.integral_gain, p.max_shift
    gains[B_FILTER] = filter_weight(dt, p.filter)
    return TermSettings(bool(p.enabled), gains)


@step_kernel
def support_offset(com, site_xpos, feet, contact, heading_x, heading_y):
    """(offset m, feet in the soil): the centre of mass ``com`` (3,) ahead of the centroid of the
    feet in the soil (``contact`` (L,); their positions the rows ``feet`` (L,) of ``site_xpos``
    (nsite, 3)) along the horizontal heading (its x, y; any length)."""
    n, cx, cy = 0, 0.0, 0.0
    for i in range(contact.shape[0]):
        if contact[i]:
            n += 1
            cx += site_xpos[feet[i], 0]
            cy += site_xpos[feet[i], 1]
    norm = math.hypot(heading_x, heading_y)
    if n == 0 or norm == 0.0:
        return 0.0, 0
    return ((com[0] - cx / n) * heading_x + (com[1] - cy / n) * heading_y) / norm, n


@step_kernel
def balance_law(offset, state, gains, dt):
    """One step of the law from the measured ``offset`` (m): ``state`` (4,) by the ``BL_*``
    columns updated (filter, clamped integral, shift)."""
    state[BL_OFFSET] = offset
    state[BL_FILTERED] += gains[B_FILTER] * (offset - state[BL_FILTERED])
    integral = state[BL_INTEGRAL] + state[BL_FILTERED] * dt
    if gains[B_INTEGRAL] > 0.0:
        limit = gains[B_MAX_SHIFT] / gains[B_INTEGRAL]
        integral = min(max(integral, -limit), limit)
    state[BL_INTEGRAL] = integral
    shift = gains[B_GAIN] * state[BL_FILTERED] + gains[B_INTEGRAL] * integral
    state[BL_SHIFT] = min(max(shift, -gains[B_MAX_SHIFT]), gains[B_MAX_SHIFT])


@step_kernel
def balance_step(gains, com, site_xpos, feet, contact, xmat, dt, state, retraction):
    """One step: the offset measured (``com`` (3,), ``site_xpos`` (nsite, 3) with the feet's
    site ids ``feet`` (L,), ``contact`` (L,), the trunk's ``xmat`` (9,) row-major), the law
    stepped, and every leg's ``retraction`` (L,) m lowered by the shift."""
    offset, n = support_offset(com, site_xpos, feet, contact, xmat[0], xmat[3])
    if n:
        balance_law(offset, state, gains, dt)
    for i in range(feet.shape[0]):
        retraction[i] -= state[BL_SHIFT]
