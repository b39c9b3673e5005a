"""Gait statistics from contacts: debounce, duty factor, stride frequency on synthetic signals."""

import numpy as np
import pytest

from legsim.metrics import debounce, gait_statistics, runs, touchdowns


def square_contacts(t, f, duty, lag=0.0):
    return np.mod(f * t - lag, 1.0) < duty


def test_runs_and_touchdowns():
    flags = np.array([0, 1, 1, 0, 0, 1, 0], bool)
    starts, lengths, values = runs(flags)
    assert starts.tolist() == [0, 1, 3, 5, 6] and lengths.tolist() == [1, 2, 2, 1, 1]
    assert values.tolist() == [False, True, False, True, False]
    assert touchdowns(flags).tolist() == [1, 5]


def test_debounce_fills_chatter_and_drops_scuffs():
    c = np.zeros(100, bool)
    c[10:50] = True
    c[12:14] = False  # chatter at touchdown
    c[70:72] = True  # a toe scuff in swing
    out = debounce(c, 5)
    expected = np.zeros(100, bool)
    expected[10:50] = True
    assert (out == expected).all()
    assert (debounce(c, 1) == c).all()


@pytest.mark.parametrize("duty,f", [(0.6, 2.0), (0.75, 1.3), (0.4, 3.0)])
def test_duty_factor_and_stride_frequency_of_a_square_wave(duty, f):
    t = np.arange(0, 10, 0.002)
    contact = np.stack([square_contacts(t, f, duty, lag) for lag in (0.0, 0.5, 0.25, 0.75)], axis=1)
    contact[np.arange(t.size) % 97 == 0, 0] = False  # single-sample chatter on leg 1
    s = gait_statistics(t, contact, settle_time=1.0)
    assert s["stride_frequency_hz"] == pytest.approx(f, rel=1e-3)
    assert s["duty_factor"] == pytest.approx([duty] * 4, abs=0.004)


def test_standing_and_short_runs():
    t = np.arange(0, 3, 0.002)
    s = gait_statistics(t, np.ones((t.size, 4), bool), settle_time=1.0)
    assert s == {"duty_factor": [1.0] * 4, "stride_frequency_hz": 0.0}
    # settle time beyond the end: the last half of the run is used
    s = gait_statistics(t, np.stack([square_contacts(t, 2.0, 0.5)] * 2, axis=1), settle_time=5.0)
    assert s["duty_factor"] == pytest.approx([0.5, 0.5], abs=0.01)
    assert gait_statistics(t[:2], np.ones((2, 4), bool))["duty_factor"] == [None] * 4
