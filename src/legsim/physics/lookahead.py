"""Terrain lookahead: each swing foot lifted over the terrain ahead of it.

A term of the controller layer (``[control.feedback.lookahead]``, off by default), run
compiled inside the run core at every step beside the posture and reflex terms: like them, it
moves each foot along its hip's z axis, and the extensions add up. Where the reflexes feel a
riser when the foot meets it, the lookahead sees it before: it reads the terrain's height map
(what a depth camera or a map of the ground gives; legsim's terrain itself, exact) ahead of
each swing foot.

The phase a foot is in is the gait's, as for the reflexes (:mod:`legsim.physics.reflex`): its
hip's reference moving back is stance, forward is swing. Per leg:

* at lift-off (the swing's first step) the terrain's height under the foot, ``h_0``, is kept;
* in swing, the terrain is read at ``samples`` points evenly spaced from under the foot to
  ``distance`` m ahead of it along the trunk's heading (block 1's x axis on the horizontal
  plane); its highest point ``h_max`` gives the rise ``rise = h_max - h_0`` and the lift's
  target (:func:`lookahead_target`)::

      target = min(rise + min(rise, clearance), max_lift)   for rise > 0, else 0

  (the rise, and as much again up to ``clearance`` above it); the lift moves towards it at
  ``rate`` m/s;
* in swing, a riser right ahead -- the terrain more than ``clearance`` above the height under the
  foot within ``edge_margin`` m ahead of it, first at ``d`` m (:func:`riser_ahead`) -- moves
  the foot forward: the first time in a swing, the shift's target becomes ``d + edge_margin``
  (the foot lands ``edge_margin`` beyond the riser's edge, not against its face), held for the
  swing; the shift moves towards it at ``rate``;
* in stance, the target is 0: the lift returns at ``rate`` until the foot is in the soil (a
  foot lifted for a riser it did not reach comes down to the tread it is over) and at
  ``relax_rate`` after (the posture term takes the leg's new height over); the shift returns
  to 0 at ``relax_rate``.

The leg's extension is ``-lift`` (m, + = longer), its retraction ``-shift`` (m, + = the foot
further back). On flat ground every target is 0 and the term adds nothing.
"""

from __future__ import annotations

import math

import numpy as np

from legsim.compiled import step_kernel
from legsim.physics.feedback import TermSettings
from legsim.robots.terrain import surface

__all__ = [
    "LA_DISTANCE",
    "LA_SAMPLES",
    "LA_CLEARANCE",
    "LA_MAX_LIFT",
    "LA_RATE",
    "LA_RELAX",
    "LA_EDGE",
    "LOOKAHEAD_GAINS",
    "LK_PHASE",
    "LK_BASE",
    "LK_RISE",
    "LK_LIFT",
    "LK_TOUCHED",
    "LK_SHIFT",
    "LK_SHIFT_TARGET",
    "LOOKAHEAD_COLUMNS",
    "NO_PHASE",
    "IN_STANCE",
    "IN_SWING",
    "lookahead_settings",
    "lookahead_target",
    "highest_ahead",
    "riser_ahead",
    "lookahead_leg",
    "lookahead_step",
]

#: columns of the term's gains (``TermSettings.gains``): how far ahead the terrain is read (m), at how
#: many points (>= 2), the clearance over a rise (m), the largest lift (m), the lift's rate
#: (m/s), its rate back in stance once the foot is in the soil (m/s), the edge margin (m; 0: no
#: shift)
LA_DISTANCE, LA_SAMPLES, LA_CLEARANCE, LA_MAX_LIFT, LA_RATE, LA_RELAX, LA_EDGE = range(7)
LOOKAHEAD_GAINS = 7
#: columns of the per-leg state (L, 7): the phase (NO_PHASE before the first step, IN_STANCE,
#: IN_SWING), the terrain's height under the foot at lift-off (m), the rise ahead (m, 0 in
#: stance), the lift (m), the foot has been in the soil in this stance (1), the forward shift
#: (m), its target (m; NaN: none in this swing yet)
LK_PHASE, LK_BASE, LK_RISE, LK_LIFT, LK_TOUCHED, LK_SHIFT, LK_SHIFT_TARGET = range(7)
LOOKAHEAD_COLUMNS = 7
NO_PHASE, IN_STANCE, IN_SWING = 0.0, 1.0, 2.0


def lookahead_settings(cfg) -> TermSettings:
    """The lookahead term of the config's ``control.feedback.lookahead``."""
    p = cfg.control.feedback.lookahead
    gains = np.zeros(LOOKAHEAD_GAINS)
    gains[LA_DISTANCE], gains[LA_SAMPLES], gains[LA_CLEARANCE] = p.distance, p.samples, p.clearance
    gains[LA_MAX_LIFT], gains[LA_RATE], gains[LA_RELAX] = p.max_lift, p.rate, p.relax_rate
    gains[LA_EDGE] = p.edge_margin
    return TermSettings(bool(p.enabled), gains)


@step_kernel
def lookahead_target(rise, clearance, max_lift):
    """The lift's target (m) for a ``rise`` (m) of the terrain ahead over the lift-off height:
    the rise and as much again up to ``clearance`` (m), at most ``max_lift`` (m); 0 for a rise <= 0."""
    if rise <= 0.0:
        return 0.0
    return min(rise + min(rise, clearance), max_lift)


@step_kernel
def highest_ahead(kind, prm, grid, x, y, here, heading_x, heading_y, distance, samples):
    """The terrain's highest point (m) of ``samples`` (>= 2) points from (x, y), where it is
    ``here`` m high, to ``distance`` m ahead along the horizontal heading (its x, y; any nonzero
    length; zero: only (x, y))."""
    norm = math.hypot(heading_x, heading_y)
    ux, uy = (heading_x / norm, heading_y / norm) if norm > 0.0 else (0.0, 0.0)
    best = here
    for j in range(1, samples):
        s = distance * j / (samples - 1)
        best = max(best, surface(kind, prm, grid, x + s * ux, y + s * uy)[0])
    return best


@step_kernel
def riser_ahead(kind, prm, grid, x, y, here, heading_x, heading_y, margin, samples, rise):
    """The distance (m) from (x, y) along the horizontal heading to the first of ``samples``
    (>= 2) points within ``margin`` m where the terrain is more than ``rise`` m above ``here``,
    its height at (x, y); NaN if none (or ``margin`` <= 0)."""
    norm = math.hypot(heading_x, heading_y)
    if margin <= 0.0 or norm == 0.0:
        return math.nan
    ux, uy = heading_x / norm, heading_y / norm
    for j in range(1, samples):
        s = margin * j / (samples - 1)
        if surface(kind, prm, grid, x + s * ux, y + s * uy)[0] - here > rise:
            return s
    return math.nan


@step_kernel
def lookahead_leg(s, stance, contact, here, ahead, riser, gains, dt):
    """One step of one leg's lookahead (see the module docstring): ``s`` (7,) its state by the
    ``LK_*`` columns (read and written); ``stance`` the planned phase; ``contact`` the foot in
    the soil; ``here`` the terrain's height under the foot (m), ``ahead`` its highest point
    ahead (m) and ``riser`` the distance to a riser right ahead (m; NaN: none); ``dt`` s."""
    phase = IN_STANCE if stance else IN_SWING
    if s[LK_PHASE] != phase:  # a new phase
        s[LK_PHASE] = phase
        s[LK_TOUCHED] = 0.0
        s[LK_SHIFT_TARGET] = math.nan
        if not stance:
            s[LK_BASE] = here
    if stance:
        s[LK_RISE] = 0.0
        if contact:
            s[LK_TOUCHED] = 1.0
        target, rate = 0.0, gains[LA_RELAX] if s[LK_TOUCHED] != 0.0 else gains[LA_RATE]
    else:
        s[LK_RISE] = ahead - s[LK_BASE]
        target, rate = lookahead_target(s[LK_RISE], gains[LA_CLEARANCE], gains[LA_MAX_LIFT]), gains[LA_RATE]
    step = rate * dt
    s[LK_LIFT] = min(max(target, s[LK_LIFT] - step), s[LK_LIFT] + step)
    if not stance and math.isnan(s[LK_SHIFT_TARGET]) and not math.isnan(riser):
        s[LK_SHIFT_TARGET] = riser + gains[LA_EDGE]
    if math.isnan(s[LK_SHIFT_TARGET]):
        target, step = 0.0, gains[LA_RELAX] * dt
    else:
        target, step = s[LK_SHIFT_TARGET], gains[LA_RATE] * dt
    s[LK_SHIFT] = min(max(target, s[LK_SHIFT] - step), s[LK_SHIFT] + step)


@step_kernel
def lookahead_step(
    gains, kind, prm, grid, site_xpos, feet, qr_rate, legs, contact, xmat, dt, state, extension, retraction
):
    """One step of every leg's lookahead: ``state`` (L, 7) by the ``LK_*`` columns, each leg's
    ``extension`` (L,) m lowered by its lift and its ``retraction`` (L,) m by its shift.

    Args:
        gains: :class:`legsim.physics.feedback.TermSettings`'s; kind, prm, grid: the terrain
            (:class:`legsim.robots.terrain.Terrain`'s).
        site_xpos: (nsite, 3) world site positions, with the feet's site ids ``feet`` (L,).
        qr_rate: (J,) the references' rates (rad/s); legs: (L, 2) each leg's hip and knee columns.
        contact: (L,) the feet in the soil at the step's start; xmat: (9,) the trunk's rotation,
            row-major (its x axis the heading).
    """
    distance, samples = gains[LA_DISTANCE], int(gains[LA_SAMPLES])
    for i in range(feet.shape[0]):
        x, y = site_xpos[feet[i], 0], site_xpos[feet[i], 1]
        stance = qr_rate[legs[i, 0]] <= 0.0
        here = ahead = riser = math.nan  # (a stance reads no terrain)
        if not stance:
            here = surface(kind, prm, grid, x, y)[0]
            ahead = highest_ahead(kind, prm, grid, x, y, here, xmat[0], xmat[3], distance, samples)
            riser = riser_ahead(
                kind, prm, grid, x, y, here, xmat[0], xmat[3], gains[LA_EDGE], samples, gains[LA_CLEARANCE]
            )
        lookahead_leg(state[i], stance, contact[i], here, ahead, riser, gains, dt)
        extension[i] -= state[i, LK_LIFT]
        retraction[i] -= state[i, LK_SHIFT]
