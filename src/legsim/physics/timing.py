"""Contact-timed phases: each leg's place in its gait's cycle moved by what its foot's contact says.

A term of the controller layer (``[control.feedback.timing]``, off by default), run compiled
inside the run core at every step, before the posture and reflex terms (which then move the
timed references). The gait must be periodic (the built-in trot, a repeated joint table): its
steady cycle is sampled once into a pattern ``P`` of ``M + 1`` rows over one period, phase 0 at
``start`` (the first whole cycle after the gait has settled). The gait's clock is
``phi = frac(f (t - start))`` (f its frequency, Hz); leg i runs at its own phase
``phi + e_i``, its shift ``e_i`` in cycles, and its joints' references are the gait's with
the pattern's difference added::

    q_i = q_gait(t) - P(phi) + P(phi + e_i),    dq_i = dq_gait(t) - dP(phi) + w_i dP(phi + e_i)

(``w_i`` the leg's phase speed over the gait's this step: 0 while held). For the gait alone
``q_i = q_gait(t + e_i / f)``; whatever else the references hold (a Gymnasium residual) stays.

A leg's stance is the gait's (the trot's duty factor from its phase offset; for a joint table
its stroke back, from the pattern's largest hip angle to its smallest): from its ``touchdown``
phase, ``duty`` cycles long. With ``u`` the leg's progress since
its touchdown phase (cycles), and the foot *loaded* when it is in the soil with a normal force
of at least ``unload_force`` (the last step's, in its soil frame):

* **lift-off at unloading** -- in the last ``unload_window`` cycles of its stance, a foot that
  unloads ends the stance: its phase jumps to the swing's start (event ``UNLOADED``);
* **stance held while loaded** -- at the stance's end, a foot still loaded holds its phase (the
  stance goes on, the foot still) for at most ``max_hold`` s (``HELD``);
* **touchdown ends the swing** -- from the fraction ``touchdown_window`` of its swing on, a foot
  that has been free in this swing and touches down ends the swing: its phase jumps to the
  stance's start (``TOUCHDOWN``);
* otherwise, in swing, the shift returns towards 0 at ``sync_rate`` (``e <- e (1 - sync_rate
  dt)``), so the legs keep the gait's pattern on average.

A hold or a jump that would take the shift past ``max_shift`` cycles either way is not taken.
Before ``start`` the phases are the gait's. With the soil adaptation on
(:mod:`legsim.physics.adaptation`), the legs' phases run on a clock ``theta`` of their own in
place of ``phi``, advanced at ``f speed`` (its speed factor): ``q_i = q_gait(t) - P(phi) +
P(theta + e_i)``. A late touchdown (a swing that ends in the air) is
the reflexes' to reach for (:mod:`legsim.physics.reflex`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from legsim.compiled import copy_to, step_kernel
from legsim.errors import ConfigError
from legsim.physics.adaptation import AD_CLOCK, AD_SPEED

__all__ = [
    "UNLOAD_FORCE",
    "UNLOAD_WINDOW",
    "MAX_HOLD",
    "TOUCHDOWN_WINDOW",
    "SYNC_RATE",
    "MAX_SHIFT",
    "TIMING_GAINS",
    "TM_SHIFT",
    "TM_PHASE",
    "TM_STANCE",
    "TM_FREE",
    "TM_HOLD",
    "TM_EVENT",
    "TIMING_COLUMNS",
    "NO_EVENT",
    "UNLOADED",
    "HELD",
    "TOUCHDOWN",
    "PATTERN_ROWS",
    "TimingSettings",
    "timing_settings",
    "no_timing",
    "pattern_at",
    "timing_leg",
    "timing_step",
]

#: columns of :attr:`TimingSettings.gains`: the unloading force (N), the stance's last part in
#: which an unloading ends it (cycles), the longest hold (s), the part of the swing after which a
#: touchdown ends it (0-1), the shift's return rate in swing (1/s), the largest shift (cycles)
UNLOAD_FORCE, UNLOAD_WINDOW, MAX_HOLD, TOUCHDOWN_WINDOW, SYNC_RATE, MAX_SHIFT = range(6)
TIMING_GAINS = 6
#: columns of the per-leg state (L, 6): the shift e (cycles), the progress since the touchdown
#: phase u (cycles), the phase is stance (1), the foot has been free in this swing (1), the
#: stance's hold so far (s), the phase's event
TM_SHIFT, TM_PHASE, TM_STANCE, TM_FREE, TM_HOLD, TM_EVENT = range(6)
TIMING_COLUMNS = 6
#: events (:data:`TM_EVENT`, the ``timing_event`` signal): none; the swing began at an
#: unloading; the stance is (or was) held while loaded; the stance began at an early touchdown
NO_EVENT, UNLOADED, HELD, TOUCHDOWN = 0, 1, 2, 3
#: samples of the pattern over one cycle (linear interpolation between them: an error of
#: max|q"| / (8 M^2) rad, q" per cycle^2; 1.2e-6 rad on the walk examples' knee)
PATTERN_ROWS = 4096


class TimingSettings(NamedTuple):
    """The timing term of a run: ``on``; ``gains`` (:data:`TIMING_GAINS`,) by its columns;
    ``pattern``, ``pattern_rate`` (M + 1, J) the gait's steady cycle (rad, rad/s) at phases
    ``0, 1/M, .., 1``; ``first`` (L,) int64 each leg's first joint column, ``dof`` joints per
    leg; ``touchdown`` (L,) each leg's touchdown phase and ``duty`` (L,) its stance (cycles);
    ``frequency`` (Hz) and ``start`` (s, the pattern's phase 0)."""

    on: bool
    gains: np.ndarray
    pattern: np.ndarray
    pattern_rate: np.ndarray
    first: np.ndarray
    dof: int
    touchdown: np.ndarray
    duty: np.ndarray
    frequency: float
    start: float


def no_timing(n_joints: int, n_legs: int) -> TimingSettings:
    """The settings of a run without the timing term (the compiled loop's arguments keep one type)."""
    z = np.zeros(n_legs)
    return TimingSettings(
        False, np.zeros(TIMING_GAINS), np.zeros((2, n_joints)), np.zeros((2, n_joints)),
        np.zeros(n_legs, dtype=np.int64), 0, z, z.copy(), 1.0, 0.0,
    )  # fmt: skip


def timing_settings(cfg, gait, n_joints: int, n_legs: int) -> TimingSettings:
    """The timing term of the config's ``control.feedback.timing`` for ``gait``.

    Raises:
        ConfigError: the term is on and the gait has no period (a CPG, a table not repeated)."""
    p = cfg.control.feedback.timing
    if not p.enabled:
        return no_timing(n_joints, n_legs)
    period = getattr(gait, "period", None)
    if period is None or getattr(gait, "online", False):
        raise ConfigError(
            'control.feedback.timing.enabled = true needs a periodic gait (gait.type = "trot", or a '
            "joint table with repeat = true); this gait has no period: set it false (a CPG's own "
            "contact feedback is gait.cpg.feedback)"
        )
    f = 1.0 / period
    start = math.ceil(gait.settle_time * f - 1e-9) / f
    t = start + np.arange(PATTERN_ROWS + 1) / (PATTERN_ROWS * f)
    q, dq = gait.reference(t)
    dof = n_joints // n_legs
    first = np.arange(n_legs, dtype=np.int64) * dof
    if hasattr(gait, "stance_phases"):  # the gait's own (the trot's duty factor and phase offsets)
        touchdown, duty = gait.stance_phases()
        touchdown = np.mod(touchdown - f * start, 1.0)
    else:  # a table's: its stroke back, from its largest hip angle to its smallest (to 1 / M)
        hip = q[:PATTERN_ROWS, first + dof - 2]  # (M, L) the legs' hips over the cycle
        touchdown = np.argmax(hip, axis=0) / PATTERN_ROWS
        duty = np.mod(np.argmin(hip, axis=0) / PATTERN_ROWS - touchdown, 1.0)
    gains = np.zeros(TIMING_GAINS)
    gains[UNLOAD_FORCE], gains[UNLOAD_WINDOW], gains[MAX_HOLD] = p.unload_force, p.unload_window, p.max_hold
    gains[TOUCHDOWN_WINDOW], gains[SYNC_RATE], gains[MAX_SHIFT] = p.touchdown_window, p.sync_rate, p.max_shift
    return TimingSettings(
        True,
        gains,
        np.ascontiguousarray(q, dtype=float),
        np.ascontiguousarray(dq, dtype=float),
        first,
        int(dof),
        touchdown,
        duty,
        float(f),
        float(start),
    )


@step_kernel
def pattern_at(table, phase, j):
    """Column j of the pattern ``table`` (M + 1, J) at ``phase`` in [0, 1), linearly interpolated."""
    x = phase * (table.shape[0] - 1)
    i = min(int(x), table.shape[0] - 2)
    w = x - i
    return table[i, j] + w * (table[i + 1, j] - table[i, j])


@step_kernel
def timing_leg(s, phi, touchdown, duty, contact, loaded, f, dt, gains):
    """One step of one leg's timing (see the module docstring): ``s`` (6,) its state by the
    ``TM_*`` columns (read and written), ``phi`` the gait's phase (cycles), ``touchdown`` and
    ``duty`` the leg's (cycles), ``contact`` the foot in the soil and ``loaded`` with at least
    the unloading force, ``f`` Hz, ``dt`` s. Returns the leg's phase speed over the gait's."""
    e = s[TM_SHIFT]
    bound = gains[MAX_SHIFT]
    u = (phi + e - touchdown) % 1.0
    speed = 1.0
    event = NO_EVENT
    if u < duty:  # stance
        if u >= duty - gains[UNLOAD_WINDOW] and not loaded and e + (duty - u) <= bound:
            e += duty - u + 1e-9  # lift-off now (just past the stance's end)
            event = UNLOADED
        elif u + f * dt >= duty and loaded and s[TM_HOLD] + dt <= gains[MAX_HOLD] and e - f * dt >= -bound:
            e -= f * dt  # held: its phase stays where it is
            s[TM_HOLD] += dt
            speed = 0.0
            event = HELD
    else:  # swing
        if not contact:
            s[TM_FREE] = 1.0
        progress = (u - duty) / (1.0 - duty)
        if s[TM_FREE] != 0.0 and contact and progress >= gains[TOUCHDOWN_WINDOW] and e + (1.0 - u) <= bound:
            e += 1.0 - u + 1e-9  # the stance starts now (just past its start)
            event = TOUCHDOWN
        else:
            de = -gains[SYNC_RATE] * dt * e
            e += de
            speed = 1.0 + de / (f * dt)
    s[TM_SHIFT] = e
    u = (phi + e - touchdown) % 1.0
    stance = u < duty
    if stance != (s[TM_STANCE] != 0.0):  # a new phase: its event is the one that began it
        s[TM_STANCE] = 1.0 if stance else 0.0
        s[TM_FREE], s[TM_HOLD] = 0.0, 0.0
        s[TM_EVENT] = event
    elif event != NO_EVENT:
        s[TM_EVENT] = event
    s[TM_PHASE] = u
    return speed


@step_kernel
def timing_step(
    t,
    gains,
    pattern,
    pattern_rate,
    first,
    dof,
    touchdown,
    duty,
    f,
    start,
    contact,
    force,
    dt,
    adapt,
    clock,
    qr,
    dqr,
    q,
    dq,
    state,
):
    """One step of every leg's timing at time ``t`` (s, the step's start): ``q``, ``dq`` (J,)
    the references ``qr``, ``dqr`` (rad, rad/s) with each leg's phase shift; ``contact`` (L,)
    and ``force`` (3 L,) the last step's (N, each foot's soil frame, normal last); ``state``
    (L, 6) by the ``TM_*`` columns. The settings are :class:`TimingSettings`' fields. With
    ``adapt``, ``clock`` (4,) is the soil adaptation's state
    (:mod:`legsim.physics.adaptation`): the legs run on its clock, ``phi`` plus its lag
    (``AD_CLOCK``, advanced here), at its speed factor (``AD_SPEED``); else on the gait's."""
    copy_to(q, qr)
    copy_to(dq, dqr)
    if t < start:
        return
    phi = ((t - start) * f) % 1.0
    theta, speed = phi, 1.0
    if adapt:  # (its lag behind the gait's clock: at speed 1 the phases are the timing's alone)
        theta, speed = (phi + clock[AD_CLOCK]) % 1.0, clock[AD_SPEED]
        clock[AD_CLOCK] = (clock[AD_CLOCK] + f * (speed - 1.0) * dt) % 1.0
    for i in range(first.shape[0]):
        s = state[i]
        loaded = contact[i] and force[3 * i + 2] >= gains[UNLOAD_FORCE]
        rate = speed * timing_leg(s, theta, touchdown[i], duty[i], contact[i], loaded, f * speed, dt, gains)
        own = (theta + s[TM_SHIFT]) % 1.0
        for j in range(first[i], first[i] + dof):
            q[j] += pattern_at(pattern, own, j) - pattern_at(pattern, phi, j)
            dq[j] += rate * pattern_at(pattern_rate, own, j) - pattern_at(pattern_rate, phi, j)
