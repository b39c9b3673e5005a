"""Contact reflexes: each foot's planned path moved by what its contact says.

A term of the controller layer (``[control.feedback.reflex]``, off by default), run compiled
inside the run core at every step, beside the posture term
(:mod:`legsim.physics.feedback`): like it, it moves each foot along its hip's z axis, and
the two extensions add up.

The phase a foot is in is the gait's: its hip's reference moving back (retraction, a rate
``<= 0``) is stance, forward (protraction) is swing (the gait diagram's commanded stance);
the planned foot's height ``z`` below the hip and its rate ``dz`` are the forward kinematics
of the references in the leg's plane (:func:`planned_height`). Per leg,
with the foot's soil contact (``contact``: in the soil at the step's start, what the last
step left):

* **late touchdown** -- in stance, until the foot has touched the ground since the stance
  began, the foot reaches lower: the reach ``r`` grows by ``reach_rate dt`` up to
  ``max_reach`` (a foot over a hole or a step down finds the ground);
* **early touchdown** -- in swing, a foot that was free touches down while its planned path
  descends (``dz < 0``): the swing ends there, the foot stays at the height it touched at
  (``r = z - z_touch``, negative: it no longer pushes down along its path), and the stance
  goes on from that height (``r`` held);
* **stumble** -- in swing, a foot that was free touches something while its planned path
  still rises (``dz >= 0``: a riser in its way, a dragging foot), or touches a face steeper
  than ``face_angle_deg`` (the up component of its contact's surface normal below
  ``cos(face_angle_deg)``: a riser's face met on the way down is no touchdown): the foot lifts
  by ``stumble_lift`` and draws back by ``stumble_back`` (out of the face it met); while it
  stays blocked its lift grows at ``stumble_rate`` up to ``max_lift``; both are held for
  ``stumble_time`` s after the last blocked step, then return at ``relax_rate``; it keeps going
  forward with the gait, so it reaches over.

In swing, before any touchdown, ``r`` returns towards 0 at ``relax_rate``. The leg's
extension is ``r - lift`` (m, + = longer), its retraction ``back`` (m, + = the foot further
back). The phases are the references' as they come to the term: the gait's, or the contact-timed
ones of :mod:`legsim.physics.timing` (run before it); the CPG's own contact feedback
(``gait.cpg.feedback``) shifts its phases.
"""

from __future__ import annotations

import math

import numpy as np

from legsim.compiled import step_kernel
from legsim.physics.feedback import TermSettings
from legsim.physics.soil import normal_up

__all__ = [
    "REACH_RATE",
    "MAX_REACH",
    "RELAX_RATE",
    "STUMBLE_LIFT",
    "STUMBLE_TIME",
    "REFLEX_GAINS",
    "STUMBLE_RATE",
    "MAX_LIFT",
    "FACE_COS",
    "RF_STANCE",
    "RF_FREE",
    "RF_TOUCHED",
    "RF_REACH",
    "RF_LIFT",
    "RF_TIMER",
    "RF_TOUCH_Z",
    "RF_EVENT",
    "RF_BACK",
    "STUMBLE_BACK",
    "REFLEX_COLUMNS",
    "NO_EVENT",
    "LATE",
    "EARLY",
    "STUMBLE",
    "reflex_settings",
    "planned_height",
    "reflex_leg",
    "reflex_step",
    "reflex_extension",
]

#: columns of the term's gains (``TermSettings.gains``): reach rate (m/s), largest reach (m), relax rate
#: (m/s), stumble lift (m), how long the lift is held (s), stumble retraction (m), how fast a
#: blocked foot's lift grows (m/s), the largest lift (m), the cosine of the face angle (a
#: contact whose normal's up component is below it is a face, not a tread)
REACH_RATE, MAX_REACH, RELAX_RATE, STUMBLE_LIFT, STUMBLE_TIME, STUMBLE_BACK, STUMBLE_RATE, MAX_LIFT, FACE_COS = range(9)
REFLEX_GAINS = 9
#: columns of the per-leg state (L, 9): the planned phase (1 stance), the foot was free in this
#: swing (1), it has touched down in this swing or stance (1), the reach r (m), the lift (m),
#: the lift's time left (s), the planned height it touched at (m), the phase's last event, the
#: retraction (m)
RF_STANCE, RF_FREE, RF_TOUCHED, RF_REACH, RF_LIFT, RF_TIMER, RF_TOUCH_Z, RF_EVENT, RF_BACK = range(9)
REFLEX_COLUMNS = 9
#: events (:data:`RF_EVENT`, the ``reflex_event`` signal): none in this phase, a late
#: touchdown reached for, an early touchdown, a stumble
NO_EVENT, LATE, EARLY, STUMBLE = 0, 1, 2, 3


def reflex_settings(cfg) -> TermSettings:
    """The reflex term of the config's ``control.feedback.reflex``."""
    p = cfg.control.feedback.reflex
    gains = np.zeros(REFLEX_GAINS)
    gains[REACH_RATE], gains[MAX_REACH], gains[RELAX_RATE] = p.reach_rate, p.max_reach, p.relax_rate
    gains[STUMBLE_LIFT], gains[STUMBLE_TIME], gains[STUMBLE_BACK] = p.stumble_lift, p.stumble_time, p.stumble_back
    gains[STUMBLE_RATE], gains[MAX_LIFT] = p.stumble_rate, max(p.max_lift, p.stumble_lift)
    # (90 deg: never; a riser's normal has an up component of about 1e-16, either sign)
    gains[FACE_COS] = math.cos(math.radians(p.face_angle_deg)) if p.face_angle_deg < 90.0 else -2.0
    return TermSettings(bool(p.enabled), gains)


@step_kernel
def planned_height(upper, lower, hip, knee, hip_rate, knee_rate):
    """(z, dz): the planned foot's height (m, below the hip < 0) and vertical velocity (m/s)
    along the hip's z axis, from the references (rad, rad/s; legsim angles)."""
    a, b = hip, hip + knee
    z = -upper * math.cos(a) - lower * math.cos(b)
    dz = upper * math.sin(a) * hip_rate + lower * math.sin(b) * (hip_rate + knee_rate)
    return z, dz


@step_kernel
def reflex_leg(s, stance, contact, face, z, dz, gains, dt):
    """One step of one leg's reflexes (see the module docstring): ``s`` (9,) its state by the
    ``RF_*`` columns (read and written); ``stance`` the planned phase; ``contact`` the foot in
    the soil; ``face`` its contact's surface steeper than the face angle; ``z``, ``dz`` its
    planned height (m) and vertical velocity (m/s); ``dt`` s."""
    bound = gains[MAX_REACH]
    if stance != (s[RF_STANCE] != 0.0):  # a new phase
        s[RF_EVENT] = NO_EVENT
        if not stance:  # a new swing: the foot has to leave the ground and come down again
            s[RF_FREE], s[RF_TOUCHED] = 0.0, 0.0
        s[RF_STANCE] = 1.0 if stance else 0.0
    if stance:
        if s[RF_TOUCHED] == 0.0 and contact:
            s[RF_TOUCHED] = 1.0
        if s[RF_TOUCHED] == 0.0:  # late: reach for the ground
            s[RF_REACH] = min(s[RF_REACH] + gains[REACH_RATE] * dt, bound)
            s[RF_EVENT] = LATE
        else:  # on the ground: back towards the planned path (the posture term keeps the trunk's height)
            s[RF_REACH] = _towards_zero(s[RF_REACH], gains[RELAX_RATE] * dt)
    else:
        if not contact:
            s[RF_FREE] = 1.0
        elif s[RF_FREE] != 0.0:  # a touchdown in swing
            if dz < 0.0 and not face:
                if s[RF_TOUCHED] == 0.0:  # early: the planned height the foot touched at
                    s[RF_TOUCHED] = 1.0
                    s[RF_TOUCH_Z] = z - s[RF_REACH] + s[RF_LIFT]
                    s[RF_EVENT] = EARLY
            else:  # blocked on its way forward or up, or by a face: lift, higher while blocked
                s[RF_LIFT] = min(max(s[RF_LIFT] + gains[STUMBLE_RATE] * dt, gains[STUMBLE_LIFT]), gains[MAX_LIFT])
                s[RF_BACK] = gains[STUMBLE_BACK]
                s[RF_TIMER] = gains[STUMBLE_TIME]
                s[RF_EVENT] = STUMBLE
        if s[RF_TOUCHED] != 0.0:  # the foot stays where it touched
            s[RF_REACH] = min(max(z + s[RF_LIFT] - s[RF_TOUCH_Z], -bound), bound)
        else:
            s[RF_REACH] = _towards_zero(s[RF_REACH], gains[RELAX_RATE] * dt)
    if s[RF_TIMER] > 0.0:
        s[RF_TIMER] = max(s[RF_TIMER] - dt, 0.0)
    else:
        s[RF_LIFT] = _towards_zero(s[RF_LIFT], gains[RELAX_RATE] * dt)
        s[RF_BACK] = _towards_zero(s[RF_BACK], gains[RELAX_RATE] * dt)


@step_kernel
def reflex_extension(s):
    """The leg's extension from its reflex state (9,), m (+ = longer): reach minus lift."""
    return s[RF_REACH] - s[RF_LIFT]


@step_kernel
def reflex_step(gains, legs, geometry, qr, dqr, contact, frames, dt, state):
    """One step of the reflexes of every leg: ``state`` (L, 9) by the ``RF_*`` columns.

    Args:
        gains: :class:`legsim.physics.feedback.TermSettings`'s; legs, geometry: the legs'
            :class:`legsim.physics.feedback.LegPlanes`.
        qr, dqr: (J,) the gait's references (rad) and their rates (rad/s).
        contact: (L,) the feet in the soil at the step's start.
        frames: (L, 7) the feet's soil frames at the step's start (origin, quaternion w, x, y,
            z; :class:`legsim.physics.contact.SoilBuffers`'s): the frame's z axis is the
            surface's normal.
    """
    for i in range(legs.shape[0]):
        h, k = legs[i, 0], legs[i, 1]
        z, dz = planned_height(geometry[0], geometry[1], qr[h], qr[k], dqr[h], dqr[k])
        face = normal_up(frames, i) < gains[FACE_COS]
        reflex_leg(state[i], dqr[h] <= 0.0, contact[i], face, z, dz, gains, dt)


@step_kernel
def _towards_zero(x, step):
    """x moved towards 0 by ``step`` (> 0), not past it."""
    if x > 0.0:
        return max(x - step, 0.0)
    return min(x + step, 0.0)
