"""A run's summary: its scalar figures from its signals (the fields of :data:`legsim.result.SUMMARY`,
:data:`~legsim.result.FALL_SUMMARY`, :data:`~legsim.result.CPG_SUMMARY` and the metrics of
:mod:`legsim.analysis.metrics`), the fall's time, and the commanded pattern beside the measured one.

Pure functions of the signals (and of the run's own figures, passed in); the run core calls
:func:`summarize` at the end of every run.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from legsim.analysis.metrics import figures_to_fall, gait_statistics, locomotion_metrics, steady_start
from legsim.result import Summary

__all__ = ["summarize", "fall_time", "pattern_errors", "schedule_parts", "PART_SETTLE_TIME"]


def fall_time(time, trunk_height, base_quat, min_height: float, max_tilt: float) -> float | None:
    """When the robot fell, s: the first crossing of a fall criterion, interpolated between samples.

    The criteria are the loop's (``fall.min_height``, ``fall.max_tilt``): the mean
    block-centre height below ``min_height`` (m), or block 1's z axis tilted more than
    ``max_tilt`` (rad) from the vertical. The loop checks them every 10 ms; this is the
    crossing itself, linear between the two samples around it (so it does not jump by
    a check interval when the step changes). None if neither criterion is crossed.

    Args:
        time: (n,) s. trunk_height: (n,) m. base_quat: (n, 4) w, x, y, z.
    """
    t = np.asarray(time, dtype=float)
    h = np.asarray(trunk_height, dtype=float)
    q = np.asarray(base_quat, dtype=float)
    tilt = np.arccos(np.clip(1.0 - 2.0 * (q[:, 1] ** 2 + q[:, 2] ** 2), -1.0, 1.0))
    margin = np.minimum(h - min_height, max_tilt - tilt)  # < 0: fallen
    down = np.nonzero(margin < 0)[0]
    if down.size == 0:
        return None
    i = int(down[0])
    if i == 0:
        return float(t[0])
    crossings = []
    for before, after in ((h[i - 1] - min_height, h[i] - min_height), (max_tilt - tilt[i - 1], max_tilt - tilt[i])):
        if after < 0 <= before:
            crossings.append(t[i - 1] + (t[i] - t[i - 1]) * before / (before - after))
    return float(min(crossings)) if crossings else float(t[i])


def pattern_errors(summary: dict, lags: np.ndarray, duty: float) -> dict:
    """The commanded pattern beside the measured one: ``commanded_duty_factor``, ``commanded_phase_lag``,
    ``duty_factor_error`` (largest |measured - commanded|) and ``phase_lag_error`` (largest distance on
    the cycle), inf where a leg has no measured value."""
    measured_duty, measured_lag = summary.get("duty_factor") or [], summary.get("phase_lag") or []
    duty_err = max((abs(d - duty) if d is not None else math.inf for d in measured_duty), default=math.inf)
    lag_err = max(
        (
            min(abs(m - c) % 1.0, 1.0 - abs(m - c) % 1.0) if m is not None else math.inf
            for m, c in zip(measured_lag, lags)
        ),
        default=math.inf,
    )
    return {
        "commanded_duty_factor": duty,
        "commanded_phase_lag": [float(x) for x in lags],
        "duty_factor_error": float(duty_err),
        "phase_lag_error": float(lag_err),
    }


#: s: a part of the schedule is measured from this long after its switch (the ramp for the first)
PART_SETTLE_TIME = 2.0


def schedule_parts(signals: dict, parts: list, ramp_time: float) -> list[dict]:
    """Each part of a CPG's schedule, measured: per part its ``pattern``, ``start_s``/``end_s``
    (the window measured: from the ramp's end, or :data:`PART_SETTLE_TIME` after the switch, to the
    next switch or the run's end), the commanded and measured duty factor, phase lags and their
    errors (as :func:`pattern_errors`), ``stride_frequency_hz`` and ``mean_speed_mps`` (centre of
    mass, forward)."""
    time, contact, com = signals["time"], signals["contact"], signals["com_pos"]
    end_of_run = float(time[-1]) if time.size else 0.0
    out = []
    for k, part in enumerate(parts):
        t0 = part.start + (ramp_time if k == 0 else PART_SETTLE_TIME)
        t1 = parts[k + 1].start if k + 1 < len(parts) else end_of_run
        t1 = min(t1, end_of_run)
        i0, i1 = np.searchsorted(time, t0 - 1e-9), np.searchsorted(time, t1 + 1e-9)
        row = {"pattern": part.pattern, "start_s": float(t0), "end_s": float(t1)}
        if i1 - i0 < 3:
            row.update(
                {
                    "duty_factor": None,
                    "phase_lag": None,
                    "stride_frequency_hz": 0.0,
                    "mean_speed_mps": None,
                    **pattern_errors({}, part.phase_lag, part.duty_factor),
                }
            )
        else:
            stats = gait_statistics(time[i0:i1], contact[i0:i1])
            span = float(time[i1 - 1] - time[i0])
            row.update(stats)
            row["mean_speed_mps"] = float(com[i1 - 1, 0] - com[i0, 0]) / span if span > 0 else None
            row.update(pattern_errors(stats, part.phase_lag, part.duty_factor))
        out.append(row)
    return out


def summarize(
    signals: dict[str, np.ndarray],
    settle_time: float = 0.0,
    joint_names=None,
    gravity: float = 9.81,
    **run_info,
) -> Summary:
    """Scalar figures of a run.

    Args:
        signals: the run's time series.
        settle_time: when the gait became steady, s (gait statistics and
            locomotion metrics start there).
        joint_names: columns of the joint signals (for per-joint metrics).
        gravity: m/s^2, for the cost of transport.
        run_info: figures known to the simulation loop (status, fell, fell_at_s,
            wall_time_s, total_mass_kg, versions, ...), copied in.

    Returns:
        A dict with ``duration_s`` (simulated), ``distance_m`` (forward, x,
        displacement of the centre of mass), ``mean_forward_speed_mps``,
        ``lateral_drift_m``, ``min_body_height_m`` (lowest mean block-centre
        height), ``max_penetration_m`` (over every physics step: ``foot_penetration_peak``),
        ``peak_joint_torque_Nm``,
        ``duty_factor`` (list per leg) and ``stride_frequency_hz`` (see
        :func:`legsim.analysis.metrics.gait_statistics`), the locomotion metrics of
        :func:`legsim.analysis.metrics.locomotion_metrics`, ``settle_time_s``,
        ``real_time_factor`` and the run_info entries.
    """
    t = signals["time"]
    com = signals["com_pos"]
    duration = float(t[-1] - t[0]) if t.size > 1 else 0.0
    distance = float(com[-1, 0] - com[0, 0]) if t.size else 0.0
    out: dict[str, Any] = {
        "duration_s": duration,
        "distance_m": distance,
        "mean_forward_speed_mps": distance / duration if duration > 0 else 0.0,
        "lateral_drift_m": float(com[-1, 1] - com[0, 1]) if t.size else 0.0,
        "min_body_height_m": float(signals["trunk_height"].min()) if t.size else math.nan,
        "max_penetration_m": max(
            float(signals["foot_penetration"].max()),
            float(signals["foot_penetration_peak"].max()) if "foot_penetration_peak" in signals else 0.0,
        )
        if t.size
        else 0.0,
        "peak_joint_torque_Nm": float(np.abs(signals.get("joint_torque_peak", signals["joint_torque"])).max())
        if t.size
        else 0.0,
    }
    # the gait statistics and locomotion metrics are of the walk: for a fallen run they
    # stop at the fall (what follows is the robot collapsing or lying, not its gait)
    fell_at = run_info.get("fell_at_s")
    walk = signals
    if fell_at is not None and t.size:
        keep = max(2, int(np.searchsorted(t, fell_at, side="right")))
        walk = {k: v[:keep] for k, v in signals.items()}
    tw = walk["time"]
    out.update(gait_statistics(tw, walk["contact"], settle_time))
    out["settle_time_s"] = settle_time
    out["metrics_window_s"] = [float(tw[steady_start(tw, settle_time)]), float(tw[-1])] if tw.size else None
    out["metrics_until_fall"] = fell_at is not None
    if joint_names is not None and "total_mass_kg" in run_info:
        out.update(
            locomotion_metrics(
                walk, joint_names, run_info["total_mass_kg"], gravity, settle_time, out["stride_frequency_hz"]
            )
        )
    out.update(run_info)
    out.setdefault("fall_direction", None)  # (the simulation gives it, from the tipping motion)
    if run_info.get("fell_at_s") is not None:
        out.update(figures_to_fall(signals, run_info["fell_at_s"]))
    summary = Summary(out)
    wall = run_info.get("wall_time_s")
    if wall:
        summary["real_time_factor"] = duration / wall
    return summary
