"""Locomotion metrics computed from a run's signals (pure functions of arrays).

Every metric is computed over the *steady window*: from the gait's ``settle_time``
(its ramp and transitions) to the end of the run, or the last half of the run if
less than a second is left after it. Integrals use the trapezoidal rule over the
recorded samples. With ``tau_j`` the joint torques, ``w_j`` the joint rates,
``P_j = tau_j w_j`` the mechanical power of joint j and ``d`` the net horizontal
displacement of the centre of mass over the window:

* ``mechanical_energy_J``          ``E = integral sum_j |P_j| dt``  (J)
* ``energy_per_distance_Jpm``      ``E_av = E / d``  (J/m), the research group's index
* ``cost_of_transport``            ``E / (m g d)``  (-)
* ``climb_m``                      rise of the centre of mass over the window, m (terrain)
* ``cost_of_transport_level``      ``(E - m g climb) / (m g d)``: the work beyond lifting the
  robot (up a slope) or with what descending gave back (down one); equals
  ``cost_of_transport`` on level ground
* ``soil_regions``                 with ``[[ground.soil.regions]]``: per region (and the ground
  outside them) ``contact_samples``, ``max_sinkage_m``, ``mean_sinkage_m`` (foot penetration
  while in contact there) and ``slip_m`` (horizontal travel of the feet in contact there)
* ``hip_trajectory_error_m``       per hip, RMS distance from its intended path: the
  straight horizontal line at the hip's mean height, run at constant velocity
  (least-squares fit of x(t), y(t)); and ``hip_trajectory_error_mean_m``
* ``tracking_rms_rad``             RMS over joints and samples of ``q_ref - q``
* ``steady_speed_mps``               ``d / T`` over the window
* ``stride_length_m``              ``mean_speed / stride_frequency``
* ``slip_m``                       per foot, horizontal distance travelled while in contact
* ``body_height_rms_m``            RMS of the trunk height about its mean
* ``roll_rms_rad``, ``pitch_rms_rad``  RMS of block 1's roll and pitch about their means
* ``joint_peak_torque_Nm``, ``joint_rms_torque_Nm``, ``joint_peak_power_W``,
  ``joint_rms_power_W``            per joint (dicts keyed by joint name)
* ``stability_margin_min_m``, ``stability_margin_mean_m``  static stability margin:
  signed distance from the centre-of-mass projection to the edge of the support
  polygon (convex hull of the feet in contact), positive inside; with fewer than
  three feet the polygon is a segment or a point and the margin is minus the
  distance to it; with no foot in contact the sample is skipped. Evaluated at up
  to 1000 evenly spaced samples.

Gait statistics from foot contacts:

* contacts are debounced first: a lift-off shorter than ``min_duration`` inside
  a stance (a foot chattering at touchdown) is filled, then a touch shorter than
  ``min_duration`` (a toe scuffing in swing) is dropped;
* per leg, the stride period T is the highest peak of the autocorrelation of its
  contact series (robust to a foot that bounces or lifts briefly mid-stance, which
  would make counting touchdowns overestimate the frequency); then::

      stride frequency = 1 / T   (Hz; the summary gives the mean over the legs)
      duty factor      = time in contact / time, over the whole strides of the window

  A leg with no period (standing, dragging) gets its contact fraction over the
  window as duty factor and no stride frequency.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from legsim import kernel_cache

kernel_cache.refresh()  # before any kernel compiles (see legsim.kernel_cache)

__all__ = [
    "block_peak",
    "figures_to_fall",
    "runs",
    "debounce",
    "touchdowns",
    "stride_period",
    "gait_statistics",
    "steady_start",
    "mechanical_power",
    "energy_per_distance",
    "phase_lags",
    "hip_trajectory_error",
    "slip_distance",
    "support_margin",
    "support_margins",
    "locomotion_metrics",
    "metrics_of_result",
    "roll_pitch",
    "METRICS",
]


def runs(flags: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Run-length encoding of a 1-D bool array: (starts, lengths, values)."""
    flags = np.asarray(flags, dtype=bool)
    if flags.size == 0:
        return np.zeros(0, int), np.zeros(0, int), np.zeros(0, bool)
    edges = np.flatnonzero(flags[1:] != flags[:-1]) + 1
    starts = np.concatenate([[0], edges])
    lengths = np.diff(np.concatenate([starts, [flags.size]]))
    return starts, lengths, flags[starts]


def debounce(flags: np.ndarray, min_samples: int) -> np.ndarray:
    """Fill interior False runs, then drop True runs, shorter than ``min_samples``.

    Args:
        flags: (n,) bool, one foot's contact per sample.
        min_samples: shortest kept run, samples.
    """
    out = np.asarray(flags, dtype=bool).copy()
    if min_samples <= 1 or out.size == 0:
        return out
    for value in (False, True):
        starts, lengths, values = runs(out)
        for k, (s, n, v) in enumerate(zip(starts, lengths, values)):
            interior = 0 < k < len(starts) - 1
            if v == value and n < min_samples and (value or interior):
                out[s : s + n] = not value
    return out


def touchdowns(flags: np.ndarray) -> np.ndarray:
    """Sample indices where a (debounced) contact series rises from False to True."""
    f = np.asarray(flags, dtype=bool)
    return np.flatnonzero(~f[:-1] & f[1:]) + 1


#: a peak of the contact autocorrelation at least this share of the highest is taken as the period
FUNDAMENTAL_SHARE = 0.8


def stride_period(flags: np.ndarray, dt: float, f_min: float = 0.2, f_max: float = 10.0) -> float | None:
    """Period (s) of a periodic contact series: the first peak of its autocorrelation at least
    :data:`FUNDAMENTAL_SHARE` of the highest one.

    The peaks are searched between the first zero crossing of the autocorrelation and
    ``1 / f_min`` (at most half the series), the one taken refined by a parabola through it
    and its neighbours. None when the series does not change or has no clear period.
    """
    x = np.asarray(flags, dtype=float)
    n = x.size
    x = x - x.mean()
    if n < 4 or not np.any(x):
        return None
    spec = np.fft.rfft(x, 2 * n)
    ac = np.fft.irfft(spec * np.conj(spec))[:n]
    ac /= ac[0]
    hi = min(n // 2, int(1.0 / (f_min * dt)))
    below = np.flatnonzero(ac[:hi] < 0)
    if below.size == 0:
        return None
    lo = max(int(below[0]), int(1.0 / (f_max * dt)), 1)
    if lo >= hi - 1:
        return None
    k = lo + int(np.argmax(ac[lo:hi]))
    if ac[k] <= 0:
        return None
    # the first peak nearly as high: a gait whose strides alternate slightly (a long stance, then a
    # shorter one) peaks as high or higher at twice its period, which is not its stride
    seg = ac[lo - 1 : hi + 1] if lo >= 1 else ac[: hi + 1]
    base = lo - 1 if lo >= 1 else 0
    peaks = base + 1 + np.flatnonzero((seg[1:-1] >= seg[:-2]) & (seg[1:-1] > seg[2:]))
    peaks = peaks[(peaks >= lo) & (peaks < hi) & (ac[peaks] >= FUNDAMENTAL_SHARE * ac[k])]
    if peaks.size:
        k = int(peaks[0])
    a, b, c = ac[k - 1], ac[k], ac[min(k + 1, n - 1)]
    denom = a - 2 * b + c
    shift = 0.5 * (a - c) / denom if denom < 0 else 0.0
    return float((k + shift) * dt)


def gait_statistics(
    time: np.ndarray, contact: np.ndarray, settle_time: float = 0.0, min_duration: float = 0.03
) -> dict:
    """Duty factor per leg and mean stride frequency from foot contacts.

    Per leg, over the steady window: the contact series is debounced
    (:func:`debounce`), its stride period is the peak of its autocorrelation
    (:func:`stride_period`, robust to feet that bounce or lift briefly mid-stance),
    and the duty factor is the fraction of time in contact over the whole strides
    of the window.

    Args:
        time: (n,) sample times, s, evenly spaced.
        contact: (n, L) bool, foot in the soil.
        settle_time: ignore everything before this time, s (the gait's ramp or
            transition); if less than one second of run is left after it, the
            last half of the run is used.
        min_duration: debounce length, s.

    Returns:
        ``duty_factor``: list of L floats (None for a leg never seen);
        ``stride_frequency_hz``: mean over the legs with a stride period, 0.0 if none has;
        ``phase_lag``: list of L floats in [0, 1), cycles: how long after leg 1's touchdown
        each leg touches down, as a fraction of the mean stride period (the circular mean
        over its touchdowns, each against leg 1's latest before it); leg 1's is 0, None
        without a stride period or touchdowns.
    """
    time = np.asarray(time, dtype=float)
    contact = np.asarray(contact, dtype=bool)
    n_legs = contact.shape[1] if contact.ndim == 2 else 0
    if time.size < 3:
        return {"duty_factor": [None] * n_legs, "stride_frequency_hz": 0.0, "phase_lag": [None] * n_legs}
    dt = float(time[1] - time[0])
    i0 = steady_start(time, settle_time)
    min_samples = max(1, int(round(min_duration / dt)))
    duty, freqs, series = [], [], []
    for leg in range(n_legs):
        c = debounce(contact[i0:, leg], min_samples)
        series.append(c)
        period = stride_period(c, dt)
        if period is None:
            duty.append(float(c.mean()) if c.size else None)
            continue
        whole = int(round(int(c.size * dt / period) * period / dt))
        duty.append(float(c[:whole].mean()) if whole > 0 else float(c.mean()))
        freqs.append(1.0 / period)
    frequency = float(np.mean(freqs)) if freqs else 0.0
    return {
        "duty_factor": duty,
        "stride_frequency_hz": frequency,
        "phase_lag": phase_lags(series, dt, 1.0 / frequency if frequency > 0 else None),
    }


def phase_lags(series: list[np.ndarray], dt: float, period: float | None) -> list[float | None]:
    """Per leg, the phase of its touchdowns after leg 1's, cycles in [0, 1) (see :func:`gait_statistics`).

    Args:
        series: per leg, its (debounced) contact flags, evenly sampled every ``dt`` s.
        period: the stride period, s (None: no lags).
    """
    if period is None or not series:
        return [None] * len(series)
    downs = [np.flatnonzero(c[1:] & ~c[:-1]) + 1 for c in series]
    ref = downs[0]
    out: list[float | None] = []
    for leg, d in enumerate(downs):
        if leg == 0:
            out.append(0.0 if ref.size else None)
            continue
        k = np.searchsorted(ref, d, side="right") - 1
        d, k = d[k >= 0], k[k >= 0]
        if d.size == 0:
            out.append(None)
            continue
        angle = 2 * np.pi * np.mod((d - ref[k]) * dt / period, 1.0)
        mean = math.atan2(np.sin(angle).mean(), np.cos(angle).mean()) / (2 * np.pi)
        out.append(float(mean % 1.0))
    return out


def steady_start(time: np.ndarray, settle_time: float) -> int:
    """Index of the first sample of the steady window (see the module docstring)."""
    time = np.asarray(time, dtype=float)
    if time.size == 0:
        return 0
    start = settle_time if time[-1] - settle_time >= 1.0 else 0.5 * (time[0] + time[-1])
    return int(np.searchsorted(time, start - 1e-9))


def mechanical_power(torque: np.ndarray, velocity: np.ndarray) -> np.ndarray:
    """(n, J) joint mechanical power ``tau * dtheta/dt``, W."""
    return np.asarray(torque) * np.asarray(velocity)


def _integral(time: np.ndarray, y: np.ndarray) -> float:
    return float(np.trapezoid(y, time)) if time.size > 1 else 0.0


def energy_per_distance(time, torque, velocity, com, power=None) -> tuple[float, float, float]:
    """(E in J, d in m, E/d in J/m): absolute mechanical energy of all joints per net distance.

    With ``power`` (n, J), each sample's mean power over its record interval (the
    ``joint_power`` signal), ``E = sum |P| dt_record``: the work the acted torques did
    over the steps, exactly. Without it, the trapezoidal integral of ``|tau w|``.
    ``E/d`` is inf when the robot did not move (d < 1 mm).
    """
    time = np.asarray(time, dtype=float)
    if power is not None and time.size > 1:
        e = float(np.abs(np.asarray(power)).sum() * (time[1] - time[0]))
    else:
        e = _integral(time, np.abs(mechanical_power(torque, velocity)).sum(axis=1))
    com = np.asarray(com)
    d = float(np.hypot(*(com[-1, :2] - com[0, :2]))) if len(com) else 0.0
    return e, d, (e / d if d > 1e-3 else math.inf)


def hip_trajectory_error(time: np.ndarray, hip_pos: np.ndarray) -> np.ndarray:
    """(L,) RMS distance of each hip from a straight horizontal constant-velocity path, m.

    Args:
        time: (n,) s. hip_pos: (n, L, 3) hip positions, world frame, m.
    """
    t = np.asarray(time, dtype=float)
    p = np.asarray(hip_pos, dtype=float)
    if t.size < 2:
        return np.zeros(p.shape[1])
    A = np.stack([np.ones_like(t), t - t.mean()], axis=1)
    out = []
    for leg in range(p.shape[1]):
        dev = np.empty((t.size, 3))
        for ax in (0, 1):
            coef, *_ = np.linalg.lstsq(A, p[:, leg, ax], rcond=None)
            dev[:, ax] = p[:, leg, ax] - A @ coef
        dev[:, 2] = p[:, leg, 2] - p[:, leg, 2].mean()
        out.append(math.sqrt(float((dev**2).sum(axis=1).mean())))
    return np.array(out)


def slip_distance(foot_pos: np.ndarray, contact: np.ndarray) -> np.ndarray:
    """(L,) horizontal path length of each foot between consecutive samples both in contact, m."""
    p = np.asarray(foot_pos, dtype=float)
    c = np.asarray(contact, dtype=bool)
    if p.shape[0] < 2:
        return np.zeros(p.shape[1])
    step = np.linalg.norm(np.diff(p[:, :, :2], axis=0), axis=2)
    both = c[1:] & c[:-1]
    return (step * both).sum(axis=0)


def region_metrics(foot_pos, penetration, contact, region, names) -> dict:
    """Sinkage and slip per soil region: ``{name: {contact_samples, max_sinkage_m, mean_sinkage_m,
    slip_m}}`` for each region a foot stood in (``region`` (n, L) the row of each foot's soil)."""
    p = np.asarray(foot_pos, dtype=float)
    c = np.asarray(contact, dtype=bool)
    region = np.asarray(region)
    step = np.linalg.norm(np.diff(p[:, :, :2], axis=0), axis=2) if p.shape[0] > 1 else np.zeros((0, p.shape[1]))
    out = {}
    for k, name in enumerate(names):
        here = c & (region == k)
        if not here.any():
            continue
        depth = np.asarray(penetration)[here]
        both = here[1:] & here[:-1]
        out[name] = {
            "contact_samples": int(here.sum()),
            "max_sinkage_m": float(depth.max()),
            "mean_sinkage_m": float(depth.mean()),
            "slip_m": float((step * both).sum()),
        }
    return out


def _hull(points: np.ndarray) -> np.ndarray:
    """Convex hull of 2-D points, counter-clockwise (Andrew's monotone chain)."""
    pts = sorted(map(tuple, points.tolist()))
    if len(pts) <= 2:
        return np.array(pts)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[Any] = []
    upper: list[Any] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 1e-15:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 1e-15:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def _segment_distance(p, a, b) -> float:
    """Distance from 2-D point p to segment ab (tuples; scalar math, this runs per sample)."""
    abx, aby = b[0] - a[0], b[1] - a[1]
    apx, apy = p[0] - a[0], p[1] - a[1]
    L2 = abx * abx + aby * aby
    u = 0.0 if L2 == 0 else min(1.0, max(0.0, (apx * abx + apy * aby) / L2))
    return math.hypot(apx - u * abx, apy - u * aby)


def support_margin(point, feet) -> float:
    """Signed distance (m) from a 2-D point to the convex hull of 2-D feet: + inside, - outside."""
    hull = [tuple(map(float, h)) for h in _hull(np.asarray(feet, dtype=float))]
    p = (float(point[0]), float(point[1]))
    if len(hull) == 1:
        return -math.hypot(p[0] - hull[0][0], p[1] - hull[0][1])
    edges = [(hull[i], hull[(i + 1) % len(hull)]) for i in range(len(hull) if len(hull) > 2 else 1)]
    dist = min(_segment_distance(p, a, b) for a, b in edges)
    if len(hull) < 3:
        return -dist
    inside = all((b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) >= 0 for a, b in edges)
    return dist if inside else -dist


@njit(cache=True)
def _cross(ox, oy, ax, ay, bx, by):
    return (ax - ox) * (by - oy) - (ay - oy) * (bx - ox)


@njit(cache=True)
def _chain(srt, m, backwards, out):
    """One chain of Andrew's monotone hull over the sorted points ``srt[:m]`` into ``out``; its length."""
    n = 0
    for a in range(m):
        i = m - 1 - a if backwards else a
        while (
            n >= 2 and _cross(out[n - 2, 0], out[n - 2, 1], out[n - 1, 0], out[n - 1, 1], srt[i, 0], srt[i, 1]) <= 1e-15
        ):
            n -= 1
        out[n] = srt[i]
        n += 1
    return n


@njit(cache=True)
def support_margins(points, feet, contact):
    """:func:`support_margin` of every sample, compiled (the form a run's summary uses; tested equal).

    Args:
        points: (k, 2) the point of each sample (the centre of mass), m.
        feet: (k, L, 2) the feet, m. contact: (k, L) bool: which feet make the support.

    Returns:
        (k,) signed distances, m (NaN where no foot is in contact).
    """
    k, n = feet.shape[0], feet.shape[1]
    out = np.full(k, np.nan)
    srt = np.empty((n, 2))
    lower = np.empty((n, 2))
    upper = np.empty((n, 2))
    hull = np.empty((2 * n, 2))
    for s in range(k):
        m = 0
        for i in range(n):
            if contact[s, i]:
                srt[m, 0], srt[m, 1] = feet[s, i, 0], feet[s, i, 1]
                m += 1
        if m == 0:
            continue
        for a in range(1, m):  # sorted by (x, y), as the pure form sorts its tuples
            b = a
            while b > 0 and (srt[b - 1, 0] > srt[b, 0] or (srt[b - 1, 0] == srt[b, 0] and srt[b - 1, 1] > srt[b, 1])):
                tx, ty = srt[b - 1, 0], srt[b - 1, 1]
                srt[b - 1, 0], srt[b - 1, 1] = srt[b, 0], srt[b, 1]
                srt[b, 0], srt[b, 1] = tx, ty
                b -= 1
        if m <= 2:
            h = m
            hull[:m] = srt[:m]
        else:
            nl = _chain(srt, m, False, lower)
            nu = _chain(srt, m, True, upper)
            h = 0
            for a in range(nl - 1):
                hull[h] = lower[a]
                h += 1
            for a in range(nu - 1):
                hull[h] = upper[a]
                h += 1
        px, py = points[s, 0], points[s, 1]
        if h == 1:
            out[s] = -math.hypot(px - hull[0, 0], py - hull[0, 1])
            continue
        edges = h if h > 2 else 1
        dist = math.inf
        inside = True
        for e in range(edges):
            ax, ay = hull[e, 0], hull[e, 1]
            bx, by = hull[(e + 1) % h, 0], hull[(e + 1) % h, 1]
            abx, aby = bx - ax, by - ay
            apx, apy = px - ax, py - ay
            L2 = abx * abx + aby * aby
            u = 0.0 if L2 == 0 else min(1.0, max(0.0, (apx * abx + apy * aby) / L2))
            dist = min(dist, math.hypot(apx - u * abx, apy - u * aby))
            if abx * apy - aby * apx < 0:
                inside = False
        out[s] = -dist if h < 3 or not inside else dist
    return out


def _rms(x: np.ndarray, axis=0) -> np.ndarray:
    return np.sqrt(np.mean(np.square(x), axis=axis))


def roll_pitch(quat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Roll (about x) and pitch (about y, + = nose down) in rad of quaternions (..., 4) w, x, y, z."""
    w, x, y, z = np.moveaxis(np.asarray(quat, dtype=float), -1, 0)
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1, 1))
    return roll, pitch


def block_peak(time: np.ndarray, series: np.ndarray, window: float) -> np.ndarray:
    """(J,) the largest |mean| of ``series`` (n, J) over consecutive blocks ``window`` long from t = 0.

    The samples are taken as evenly spaced (``time`` (n,), s); a block is
    ``round(window / spacing)`` samples (at least one), the last incomplete block left out
    unless it is the only one.
    """
    series = np.asarray(series, dtype=float)
    if series.shape[0] == 0:
        return np.zeros(series.shape[1:])
    spacing = float(time[1] - time[0]) if len(time) > 1 else window
    size = max(1, int(round(window / spacing)))
    blocks = series.shape[0] // size
    if blocks == 0:
        return np.abs(series.mean(axis=0))
    means = series[: blocks * size].reshape(blocks, size, *series.shape[1:]).mean(axis=1)
    return np.abs(means).max(axis=0)


def figures_to_fall(signals: dict[str, np.ndarray], fell_at: float) -> dict:
    """The headline figures of the walk up to the fall at ``fell_at`` (s, :func:`legsim.analysis.summary.fall_time`).

    What follows a fall (the robot collapsing and crawling on its knees over MuJoCo's
    soft contacts) is not the gait's performance, and does not converge in the step as
    the walk does; these figures stop at the fall:

    * ``distance_to_fall_m``: forward displacement of the centre of mass, interpolated at
      the fall; ``mean_speed_to_fall_mps`` that over the time to the fall;
    * ``energy_per_distance_to_fall_Jpm``: ``sum |P| dt`` of the acted joint power over
      ``[t_0, fell_at]`` (the sample in which the fall happens counted in proportion)
      per horizontal distance;
    * ``min_body_height_to_fall_m``, ``peak_joint_torque_to_fall_Nm``: over the samples
      up to the fall (the height also at the fall, interpolated).
    """
    t = np.asarray(signals["time"], dtype=float)
    if t.size < 2:
        return {}
    dt_rec = float(t[1] - t[0])
    com = signals["com_pos"]
    span = fell_at - t[0]
    x_f = np.array([np.interp(fell_at, t, com[:, a]) for a in range(2)])
    distance = float(x_f[0] - com[0, 0])
    power = signals.get("joint_power")
    if power is None:
        power = mechanical_power(signals["joint_torque"], signals["joint_velocity"])
    share = np.clip((fell_at - t) / dt_rec, 0.0, 1.0)  # how much of each sample's interval precedes the fall
    energy = float((np.abs(power).sum(axis=1) * share).sum() * dt_rec)
    planar = float(np.hypot(*(x_f - com[0, :2])))
    before = t <= fell_at
    height = np.append(signals["trunk_height"][before], np.interp(fell_at, t, signals["trunk_height"]))
    peak = signals.get("joint_torque_peak", signals["joint_torque"])
    return {
        "distance_to_fall_m": distance,
        "mean_speed_to_fall_mps": distance / span if span > 0 else 0.0,
        "energy_per_distance_to_fall_Jpm": energy / planar if planar > 1e-3 else math.inf,
        "min_body_height_to_fall_m": float(height.min()),
        "peak_joint_torque_to_fall_Nm": float(np.abs(peak[t < fell_at]).max()) if (t < fell_at).any() else 0.0,
    }


#: name -> (unit, meaning) of the scalar metrics (sweeps and optimisation refer to these)
METRICS: dict[str, tuple[str, str]] = {
    "mechanical_energy_J": ("J", "integral of sum |tau w| over the steady window"),
    "energy_per_distance_Jpm": ("J/m", "E_av: mechanical energy per net distance"),
    "cost_of_transport": ("-", "E / (m g d)"),
    "climb_m": ("m", "rise of the centre of mass over the steady window"),
    "cost_of_transport_level": ("-", "(E - m g climb) / (m g d): corrected for the slope"),
    "hip_trajectory_error_mean_m": ("m", "mean over hips of the RMS deviation from a straight path"),
    "tracking_rms_rad": ("rad", "RMS joint tracking error q_ref - q"),
    "steady_speed_mps": ("m/s", "net horizontal speed over the steady window (mean_forward_speed_mps: the whole run)"),
    "stride_length_m": ("m", "mean speed / stride frequency"),
    "slip_total_m": ("m", "sum over feet of the slip distance"),
    "body_height_rms_m": ("m", "RMS of the trunk height about its mean"),
    "roll_rms_rad": ("rad", "RMS roll of block 1 about its mean"),
    "pitch_rms_rad": ("rad", "RMS pitch of block 1 about its mean"),
    "stability_margin_min_m": ("m", "lowest static stability margin"),
    "stability_margin_mean_m": ("m", "mean static stability margin"),
}


def locomotion_metrics(
    signals: dict[str, np.ndarray],
    joint_names,
    mass: float,
    gravity: float = 9.81,
    settle_time: float = 0.0,
    stride_frequency: float = 0.0,
    region_names: list[str] | None = None,
) -> dict:
    """All the metrics of the module docstring, as a JSON-ready dict.

    Args:
        signals: a run's signals (``time``, ``joint_torque``, ``joint_velocity``,
            ``com_pos``, ``hip_pos``, ``foot_pos``, ``contact``, ``trunk_height``,
            ``base_quat``).
        joint_names: columns of the joint signals.
        mass: robot mass, kg. gravity: m/s^2.
        settle_time: start of the steady window, s.
        stride_frequency: Hz (from :func:`gait_statistics`), for the stride length.
        region_names: the soil regions' names, row 0 the ground's (for ``soil_regions``).
    """
    t = np.asarray(signals["time"], dtype=float)
    i0 = steady_start(t, settle_time)
    w = slice(i0, None)
    t = t[w]
    out: dict = {}
    if t.size < 2:
        return out
    tau, vel = signals["joint_torque"][w], signals["joint_velocity"][w]
    com = signals["com_pos"][w]
    acted_power = signals["joint_power"][w] if "joint_power" in signals else None
    e, d, e_av = energy_per_distance(t, tau, vel, com, acted_power)
    span = float(t[-1] - t[0])
    out["mechanical_energy_J"] = e
    out["energy_per_distance_Jpm"] = e_av
    out["cost_of_transport"] = e / (mass * gravity * d) if d > 1e-3 and gravity > 0 else math.inf
    climb = float(com[-1, 2] - com[0, 2])
    out["climb_m"] = climb
    out["cost_of_transport_level"] = (
        (e - mass * gravity * climb) / (mass * gravity * d) if d > 1e-3 and gravity > 0 else math.inf
    )
    if "soil_region" in signals and region_names:
        out["soil_regions"] = region_metrics(
            signals["foot_pos"][w],
            signals["foot_penetration"][w],
            signals["contact"][w],
            signals["soil_region"][w],
            region_names,
        )
    speed = d / span if span > 0 else 0.0
    if "joint_ref" in signals:
        out["tracking_rms_rad"] = float(_rms((signals["joint_ref"][w] - signals["joint_angle"][w]).ravel()))
    out["steady_speed_mps"] = speed
    out["stride_length_m"] = speed / stride_frequency if stride_frequency > 0 else None
    if "hip_pos" in signals:
        hip_err = hip_trajectory_error(t, signals["hip_pos"][w])
        out["hip_trajectory_error_m"] = hip_err.tolist()
        out["hip_trajectory_error_mean_m"] = float(hip_err.mean())
    slip = slip_distance(signals["foot_pos"][w], signals["contact"][w])
    out["slip_m"] = slip.tolist()
    out["slip_total_m"] = float(slip.sum())
    h = signals["trunk_height"][w]
    out["body_height_rms_m"] = float(_rms(h - h.mean()))
    roll, pitch = roll_pitch(signals["base_quat"][w])
    out["roll_rms_rad"] = float(_rms(roll - roll.mean()))
    out["pitch_rms_rad"] = float(_rms(pitch - pitch.mean()))
    power = acted_power if acted_power is not None else mechanical_power(tau, vel)
    names = list(joint_names)
    peak = signals["joint_torque_peak"][w] if "joint_torque_peak" in signals else np.abs(tau)
    out["joint_peak_torque_Nm"] = dict(zip(names, peak.max(axis=0).tolist()))
    out["joint_rms_torque_Nm"] = dict(zip(names, _rms(tau).tolist()))
    out["joint_peak_power_W"] = dict(zip(names, np.abs(power).max(axis=0).tolist()))
    out["joint_rms_power_W"] = dict(zip(names, _rms(power).tolist()))
    feet, contact = signals["foot_pos"][w], signals["contact"][w]
    idx = np.unique(np.linspace(0, t.size - 1, min(1000, t.size)).astype(int))
    some = contact[idx].any(axis=1)
    idx = idx[some]
    margins = support_margins(
        np.ascontiguousarray(com[idx, :2]), np.ascontiguousarray(feet[idx, :, :2]), np.ascontiguousarray(contact[idx])
    ).tolist()
    out["stability_margin_min_m"] = float(min(margins)) if margins else None
    out["stability_margin_mean_m"] = float(np.mean(margins)) if margins else None
    return out


def metrics_of_result(result) -> dict:
    """Gait statistics and locomotion metrics of a :class:`legsim.result.Result`, recomputed from its signals.

    Uses the mass, settle time and gravity recorded with the run (summary and config).
    """
    s = result.summary
    settle = s.get("settle_time_s", 0.0) or 0.0
    gravity = result.config().simulation.gravity
    out = {"status": s.get("status")}
    out.update(gait_statistics(result.signals["time"], result.signals["contact"], settle))
    names = result.config().ground.soil.region_names()
    out.update(
        locomotion_metrics(
            result.signals, result.joint_names, s["total_mass_kg"], gravity, settle, out["stride_frequency_hz"], names
        )
    )
    return out
