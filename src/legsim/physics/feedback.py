"""Posture feedback: the trunk kept level and at its height by offsets to the gait's references.

A term of the controller layer (``[control.feedback.posture]``, off by default), run compiled
inside the run core at every step, between the gait's references and the PD controller.

Measurements (what an IMU and a height estimate give): each hip's height above the mean
height of the hips, ``z_i`` (world z, m: the trunk's tilt seen at the hips, pitch and roll
together), its rate ``dz_i`` (m/s, a first-order filtered difference over the step) and
integral ``Z_i`` (m s); the trunk's height above the terrain under it, ``h`` (the mean of the
block centres', the ``trunk_height`` signal), its error ``e = h_ref - h``, rate ``dh`` and
integral ``E``. The law (:func:`posture_extension`) gives each leg an extension, m (+ = the
leg longer, its hip higher)::

    s_i = clip(-G_t z_i - D_t dz_i - I_t Z_i + G_h e - D_h dh + I_h E, -s_max, s_max)

and each leg reaches it by moving its foot ``s_i`` down its hip's z axis from the gait's target
(:func:`extend_leg`: the exact inverse kinematics of the two-segment leg in its plane; a
three-joint leg keeps its abduction). The offsets are added to the joint references; the
references' rates are the gait's. The integrals are clamped so that each integral term alone
stays within ``s_max`` (no wind-up).

Every feedback term moves a leg the same way, by an extension along its hip's z axis: the
terms' extensions add up (:func:`extend_legs`, with the legs of :class:`LegPlanes`), and the
sum is reached once. :func:`check_feedback` is where a run that cannot take them is refused.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from legsim.compiled import step_kernel
from legsim.errors import ConfigError

__all__ = [
    "TermSettings",
    "G_TILT",
    "D_TILT",
    "I_TILT",
    "G_HEIGHT",
    "D_HEIGHT",
    "I_HEIGHT",
    "MAX_EXTENSION",
    "FILTER",
    "GAINS",
    "FB_Z",
    "FB_RATE",
    "FB_INTEGRAL",
    "FB_EXTENSION",
    "FB_LEAN",
    "LEG_COLUMNS",
    "TR_H",
    "TR_RATE",
    "TR_INTEGRAL",
    "TR_REF",
    "TR_STARTED",
    "TR_ERROR",
    "TRUNK_COLUMNS",
    "PostureSettings",
    "posture_settings",
    "posture_extension",
    "extend_leg",
    "move_foot",
    "extend_legs",
    "lean_pitch",
    "lean_legs",
    "LEAN",
    "LEAN_FILTER",
    "TR_PITCH",
    "posture_step",
    "filter_weight",
    "LegPlanes",
    "leg_planes",
    "check_feedback",
    "TERMS",
]

#: columns of :attr:`PostureSettings.gains`: tilt gain (-), tilt-rate gain (s), tilt-integral gain
#: (1/s), height gain (-), height-rate gain (s), height-integral gain (1/s), the extension's
#: bound (m), the rates' filter weight dt / (T + dt), the lean gain (-)
G_TILT, D_TILT, I_TILT, G_HEIGHT, D_HEIGHT, I_HEIGHT, MAX_EXTENSION, FILTER, LEAN, LEAN_FILTER = range(10)
GAINS = 10
#: columns of the per-leg state (L, 5): hip height above the hips' mean z_i (m), its rate (m/s),
#: its integral (m s), the extension that acted (m), the lean's retraction that acted (m)
FB_Z, FB_RATE, FB_INTEGRAL, FB_EXTENSION, FB_LEAN = range(5)
LEG_COLUMNS = 5
#: the trunk's state (6,): height h (m), its rate (m/s), the error's integral (m s), the
#: reference height (m), 1 once the first step was measured, the error h_ref - h (m)
TR_H, TR_RATE, TR_INTEGRAL, TR_REF, TR_STARTED, TR_ERROR, TR_PITCH = range(7)
TRUNK_COLUMNS = 7


class TermSettings(NamedTuple):
    """A feedback term of a run whose settings are its switch and its gains: ``on``; ``gains``
    (the term's ``*_GAINS``,) by the term module's columns (the reflex's, the soil adaptation's,
    the balance's, the terrain lookahead's, the heading's)."""

    on: bool
    gains: np.ndarray


class PostureSettings(NamedTuple):
    """The posture term of a run: ``on``; ``gains`` (:data:`GAINS`,) by the ``G_*`` / ``D_*`` /
    ``I_*`` columns; ``height`` the reference trunk height, m (NaN: the height at the first step)."""

    on: bool
    gains: np.ndarray
    height: float


class LegPlanes(NamedTuple):
    """The legs the feedback terms move: ``legs`` (L, 2) int64 the columns of each leg's hip and
    knee in the joint order; ``geometry`` (3,): upper and lower segment lengths (m) and the
    knee's sign (-1 forward, +1 backward)."""

    legs: np.ndarray
    geometry: np.ndarray


def filter_weight(dt: float, time_constant: float) -> float:
    """The weight ``dt / (T + dt)`` of a first-order filter of time constant T (s) stepped at dt (s)."""
    return dt / (time_constant + dt)


#: the feedback terms of ``control.feedback`` (each with an ``enabled`` field)
TERMS = ("posture", "reflex", "timing", "adaptation", "balance", "lookahead", "heading")


def check_feedback(cfg, direct: bool = False) -> None:
    """Refuse a feedback term the run cannot take; ``direct``: the run's references are torques.

    Raises:
        ConfigError: a term is on for an imported robot (its legs' geometry is not legsim's) or
            for a run driven by torques (there are no joint references to offset).
    """
    for term in TERMS:
        if not getattr(cfg.control.feedback, term).enabled:
            continue
        field = f"control.feedback.{term}.enabled = true"
        if cfg.robot.source != "builtin":
            raise ConfigError(
                f'{field} needs legsim\'s own legs (robot.source = "builtin"), not robot.source = '
                f'"{cfg.robot.source}": set it false for this robot'
            )
        if direct:
            raise ConfigError(
                f"{field} offsets joint references, and this run's actions are torques (action = "
                f'"torque"): set it false, or use a position action'
            )


def leg_planes(cfg, n_legs: int) -> LegPlanes:
    """The hip and knee columns and the segments of legsim's own legs (``cfg.robot.legs``)."""
    legs_cfg = cfg.robot.legs
    dof = legs_cfg.dof
    legs = np.array([[leg * dof + dof - 2, leg * dof + dof - 1] for leg in range(n_legs)], dtype=np.int64)
    geometry = np.array([legs_cfg.upper_length, legs_cfg.lower_length, -1.0 if legs_cfg.knee == "forward" else 1.0])
    return LegPlanes(legs, geometry)


def posture_settings(cfg, dt: float) -> PostureSettings:
    """The posture term of the config's ``control.feedback.posture`` for a run stepped at ``dt`` (s)."""
    p = cfg.control.feedback.posture
    gains = np.zeros(GAINS)
    gains[G_TILT], gains[D_TILT], gains[I_TILT] = p.tilt_gain, p.tilt_rate_gain, p.tilt_integral_gain
    gains[G_HEIGHT], gains[D_HEIGHT], gains[I_HEIGHT] = p.height_gain, p.height_rate_gain, p.height_integral_gain
    gains[MAX_EXTENSION], gains[FILTER] = p.max_extension, filter_weight(dt, p.rate_filter)
    gains[LEAN] = p.lean_gain
    gains[LEAN_FILTER] = filter_weight(dt, p.lean_filter)
    return PostureSettings(bool(p.enabled), gains, math.nan if p.height is None else float(p.height))


@step_kernel
def posture_extension(z, rate, integral, error, height_rate, height_integral, gains):
    """The law: one leg's extension (m, + = longer) from its hip's height above the hips' mean
    ``z`` (m), its rate (m/s) and integral (m s), and the trunk's height error ``h_ref - h`` (m),
    its height's rate (m/s) and the error's integral (m s); ``gains`` by the ``G_*`` columns."""
    s = (
        -gains[G_TILT] * z
        - gains[D_TILT] * rate
        - gains[I_TILT] * integral
        + gains[G_HEIGHT] * error
        - gains[D_HEIGHT] * height_rate
        + gains[I_HEIGHT] * height_integral
    )
    bound = gains[MAX_EXTENSION]
    return min(max(s, -bound), bound)


@step_kernel
def extend_leg(upper, lower, sign, hip, knee, extension):
    """(hip, knee) rad that put the foot ``extension`` m further down the hip's z axis than
    (hip, knee) do, in the leg's plane (legsim angles; ``sign`` -1: forward knee). A target out
    of reach is brought back inside it along the hip-foot line (0.1 % short of it)."""
    return move_foot(upper, lower, sign, hip, knee, 0.0, extension)


@step_kernel
def move_foot(upper, lower, sign, hip, knee, back, down):
    """(hip, knee) rad that put the foot ``back`` m further back and ``down`` m further down in
    the hip's frame than (hip, knee) do (:func:`extend_leg`'s kinematics and reach)."""
    x = upper * math.sin(hip) + lower * math.sin(hip + knee) - back
    z = -upper * math.cos(hip) - lower * math.cos(hip + knee) - down
    lo, hi = abs(upper - lower), upper + lower
    d2 = x * x + z * z
    if d2 > (0.999 * hi) ** 2 or d2 < (1.001 * lo) ** 2:
        d = math.sqrt(d2)
        scale = (0.999 * hi if d2 > (0.999 * hi) ** 2 else 1.001 * lo) / d
        x, z, d2 = x * scale, z * scale, d2 * scale * scale
    kn = sign * 2.0 * math.atan2(math.sqrt(max(hi * hi - d2, 0.0)), math.sqrt(max(d2 - lo * lo, 0.0)))
    hp = math.atan2(x, -z) - math.atan2(lower * math.sin(kn), upper + lower * math.cos(kn))
    return hp, kn


@step_kernel
def posture_step(gains, height_ref, hip_z, height, dt, leg_state, trunk):
    """One step of the posture term: the measurements into the state, each leg's extension
    (m) into its ``FB_EXTENSION`` column.

    Args:
        gains, height_ref: :class:`PostureSettings`'s.
        hip_z: (L,) the hips' world heights now, m; height: the trunk's above the terrain, m.
        leg_state: (L, LEG_COLUMNS) by the ``FB_*`` columns; trunk: (TRUNK_COLUMNS,) by the
            ``TR_*`` columns (both read and written).
    """
    n = hip_z.shape[0]
    mean = 0.0
    for i in range(n):
        mean += hip_z[i]
    mean /= n
    a = gains[FILTER]
    first = trunk[TR_STARTED] == 0.0
    if first:
        trunk[TR_REF] = height if math.isnan(height_ref) else height_ref
        trunk[TR_H] = height
        trunk[TR_STARTED] = 1.0
    error = trunk[TR_REF] - height
    trunk[TR_RATE] += a * ((height - trunk[TR_H]) / dt - trunk[TR_RATE])
    trunk[TR_H] = height
    trunk[TR_ERROR] = error
    bound = gains[MAX_EXTENSION]
    trunk[TR_INTEGRAL] = _wound(trunk[TR_INTEGRAL] + error * dt, gains[I_HEIGHT], bound)
    for i in range(n):
        z = hip_z[i] - mean
        if first:
            leg_state[i, FB_Z] = z
        leg_state[i, FB_RATE] += a * ((z - leg_state[i, FB_Z]) / dt - leg_state[i, FB_RATE])
        leg_state[i, FB_Z] = z
        leg_state[i, FB_INTEGRAL] = _wound(leg_state[i, FB_INTEGRAL] + z * dt, gains[I_TILT], bound)
        leg_state[i, FB_EXTENSION] = posture_extension(
            z, leg_state[i, FB_RATE], leg_state[i, FB_INTEGRAL], error, trunk[TR_RATE], trunk[TR_INTEGRAL], gains
        )


@step_kernel
def lean_pitch(weight, trunk, sin_pitch):
    """The sine of the trunk's nose-up pitch the lean acts on: ``sin_pitch`` as measured where the
    filter's ``weight`` (dt / (T + dt), the ``LEAN_FILTER`` gain) is 1, else its first-order
    filtered value, kept in ``trunk[TR_PITCH]`` (from the first step's, while ``trunk[TR_STARTED]``
    is 0)."""
    if weight >= 1.0:
        return sin_pitch
    if trunk[TR_STARTED] == 0.0:
        trunk[TR_PITCH] = sin_pitch
    trunk[TR_PITCH] += weight * (sin_pitch - trunk[TR_PITCH])
    return trunk[TR_PITCH]


@step_kernel
def lean_legs(gain, legs, geometry, qr, sin_pitch, retraction):
    """The legs kept along gravity: each planned foot moved back by ``gain * -z tan(pitch)`` m
    (added to ``retraction`` (L,)), with ``z`` its planned height below the hip (m, < 0) and
    ``sin_pitch`` the trunk's nose-up pitch's sine; ``gain`` 1: the hip-foot line vertical in
    the world, so the trunk's weight stays over the feet on an incline."""
    tan_pitch = sin_pitch / math.sqrt(max(1.0 - sin_pitch * sin_pitch, 1e-12))
    for i in range(legs.shape[0]):
        h, k = legs[i, 0], legs[i, 1]
        z = -geometry[0] * math.cos(qr[h]) - geometry[1] * math.cos(qr[h] + qr[k])
        retraction[i] += -gain * z * tan_pitch


@step_kernel
def extend_legs(legs, geometry, qr, extension, retraction, out):
    """``out`` (J,): the references ``qr`` (J,) rad with each leg's hip and knee moved so that its
    foot is ``extension[i]`` m further down its hip's z axis and ``retraction[i]`` m further back
    (:func:`move_foot`); ``legs``, ``geometry``: :class:`LegPlanes`'s."""
    for j in range(out.shape[0]):
        out[j] = qr[j]
    for i in range(legs.shape[0]):
        h, k = legs[i, 0], legs[i, 1]
        out[h], out[k] = move_foot(geometry[0], geometry[1], geometry[2], qr[h], qr[k], retraction[i], extension[i])


@step_kernel
def _wound(integral, gain, bound):
    """The integral clamped so that ``gain * integral`` stays within the extension's bound."""
    if gain <= 0.0:
        return integral
    limit = bound / gain
    return min(max(integral, -limit), limit)
