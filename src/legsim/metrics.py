"""Locomotion metrics computed from a run's signals (pure functions of arrays).

Gait statistics from foot contacts:

* contacts are debounced first: a lift-off shorter than ``min_duration`` inside
  a stance (a foot chattering at touchdown) is filled, then a touch shorter than
  ``min_duration`` (a toe scuffing in swing) is dropped;
* a *touchdown* is a debounced rising edge; per leg, over the whole cycles
  between its first and last touchdown after ``settle_time``::

      duty factor      = time in contact / time between first and last touchdown
      stride frequency = (touchdowns - 1) / time between first and last touchdown   (Hz)

  A leg with fewer than two touchdowns there (standing, dragging) gets its
  contact fraction over the window as duty factor and no stride frequency.
"""

from __future__ import annotations

import numpy as np

__all__ = ["runs", "debounce", "touchdowns", "gait_statistics"]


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


def gait_statistics(
    time: np.ndarray, contact: np.ndarray, settle_time: float = 0.0, min_duration: float = 0.03
) -> dict:
    """Duty factor per leg and mean stride frequency from foot contacts.

    Args:
        time: (n,) sample times, s, evenly spaced.
        contact: (n, L) bool, foot in the soil.
        settle_time: ignore everything before this time, s (the gait's ramp or
            transition); if less than one second of run is left after it, the
            last half of the run is used.
        min_duration: debounce length, s.

    Returns:
        ``duty_factor``: list of L floats (None for a leg never seen);
        ``stride_frequency_hz``: mean over the legs with at least two touchdowns,
        0.0 if none has.
    """
    time = np.asarray(time, dtype=float)
    contact = np.asarray(contact, dtype=bool)
    n_legs = contact.shape[1] if contact.ndim == 2 else 0
    if time.size < 3:
        return {"duty_factor": [None] * n_legs, "stride_frequency_hz": 0.0}
    dt = float(time[1] - time[0])
    start = settle_time if time[-1] - settle_time >= 1.0 else 0.5 * (time[0] + time[-1])
    i0 = int(np.searchsorted(time, start))
    min_samples = max(1, int(round(min_duration / dt)))
    duty, freqs = [], []
    for leg in range(n_legs):
        c = debounce(contact[i0:, leg], min_samples)
        td = touchdowns(c)
        if td.size >= 2:
            span = (td[-1] - td[0]) * dt
            duty.append(float(c[td[0] : td[-1]].sum() * dt / span))
            freqs.append((td.size - 1) / span)
        else:
            duty.append(float(c.mean()) if c.size else None)
    return {"duty_factor": duty, "stride_frequency_hz": float(np.mean(freqs)) if freqs else 0.0}
