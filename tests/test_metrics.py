"""Gait statistics from contacts: debounce, duty factor, stride frequency on synthetic signals."""

import numpy as np
import pytest

import legsim
from legsim.analysis.metrics import debounce, gait_statistics, runs, touchdowns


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
    assert s["phase_lag"] == pytest.approx([0.0, 0.5, 0.25, 0.75], abs=0.004)


def test_phase_lags_wrap_around_the_cycle():
    """A leg touching down just before leg 1 lags by almost a whole cycle, not a negative one."""
    t = np.arange(0, 8, 0.002)
    contact = np.stack([square_contacts(t, 2.0, 0.5, lag) for lag in (0.0, 0.97, 0.03)], axis=1)
    s = gait_statistics(t, contact, settle_time=1.0)
    assert s["phase_lag"] == pytest.approx([0.0, 0.97, 0.03], abs=0.004)


def test_standing_and_short_runs():
    t = np.arange(0, 3, 0.002)
    s = gait_statistics(t, np.ones((t.size, 4), bool), settle_time=1.0)
    assert s == {"duty_factor": [1.0] * 4, "stride_frequency_hz": 0.0, "phase_lag": [None] * 4}
    # settle time beyond the end: the last half of the run is used
    s = gait_statistics(t, np.stack([square_contacts(t, 2.0, 0.5)] * 2, axis=1), settle_time=5.0)
    assert s["duty_factor"] == pytest.approx([0.5, 0.5], abs=0.01)
    assert gait_statistics(t[:2], np.ones((2, 4), bool))["duty_factor"] == [None] * 4


# -- locomotion metrics on synthetic signals with known answers ---------------------------

from legsim.analysis.metrics import (  # noqa: E402
    energy_per_distance,
    hip_trajectory_error,
    locomotion_metrics,
    slip_distance,
    support_margin,
)


def synthetic(n=2001, T=4.0):
    t = np.linspace(0, T, n)
    v = 0.25  # m/s forward
    L, J = 4, 8
    com = np.stack([v * t, np.zeros_like(t), 0.3 + 0.01 * np.sin(2 * np.pi * 2 * t)], axis=1)
    tau = np.tile(2.0 * np.sin(2 * np.pi * t)[:, None], (1, J))
    vel = np.tile(3.0 * np.sin(2 * np.pi * t)[:, None], (1, J))  # power 6 sin^2 >= 0
    corners = np.array([[0.3, 0.2], [0.3, -0.2], [-0.3, 0.2], [-0.3, -0.2]])
    feet = np.zeros((n, L, 3))
    feet[:, :, :2] = corners[None] + com[:, None, :2]
    hip = feet.copy()
    hip[:, :, 2] = 0.35 + 0.02 * np.sin(2 * np.pi * t)[:, None]
    hip[:, 0, 1] += 0.01 * np.cos(2 * np.pi * t)  # hip 1 sways sideways (orthogonal to a line)
    return {
        "time": t,
        "com_pos": com,
        "joint_torque": tau,
        "joint_velocity": vel,
        "foot_pos": feet,
        "hip_pos": hip,
        "contact": np.ones((n, L), bool),
        "trunk_height": com[:, 2],
        "base_quat": np.tile([1.0, 0, 0, 0], (n, 1)),
    }


def test_energy_per_distance_and_cost_of_transport():
    s = synthetic()
    e, d, e_av = energy_per_distance(s["time"], s["joint_torque"], s["joint_velocity"], s["com_pos"])
    # 8 joints x integral over 4 s of 6 sin^2(2 pi t) = 8 * 6 * 2 = 96 J, over 1 m
    assert e == pytest.approx(96.0, rel=1e-5) and d == pytest.approx(1.0) and e_av == pytest.approx(96.0, rel=1e-5)
    m = locomotion_metrics(s, [f"j{k}" for k in range(8)], mass=10.0, gravity=9.81)
    assert m["cost_of_transport"] == pytest.approx(96.0 / (10 * 9.81 * 1.0), rel=1e-5)
    assert m["steady_speed_mps"] == pytest.approx(0.25)
    assert m["joint_peak_torque_Nm"]["j0"] == pytest.approx(2.0, rel=1e-5)
    assert m["joint_rms_torque_Nm"]["j3"] == pytest.approx(2.0 / np.sqrt(2), rel=1e-3)
    assert m["joint_peak_power_W"]["j0"] == pytest.approx(6.0, rel=1e-5)
    assert m["joint_rms_power_W"]["j0"] == pytest.approx(6.0 * np.sqrt(3 / 8), rel=1e-3)  # rms of sin^2
    assert m["body_height_rms_m"] == pytest.approx(0.01 / np.sqrt(2), rel=1e-3)
    assert m["roll_rms_rad"] == 0 and m["pitch_rms_rad"] == 0
    standing = dict(s, com_pos=np.zeros_like(s["com_pos"]))
    assert locomotion_metrics(standing, range(8), 10.0)["energy_per_distance_Jpm"] == np.inf


def test_hip_trajectory_error_of_a_sinusoidal_sway():
    s = synthetic()
    err = hip_trajectory_error(s["time"], s["hip_pos"])
    # every hip bobs 2 cm (RMS 0.02/sqrt 2); hip 1 also sways 1 cm sideways
    assert err[1:] == pytest.approx([0.02 / np.sqrt(2)] * 3, rel=2e-3)
    assert err[0] == pytest.approx(np.sqrt(0.02**2 / 2 + 0.01**2 / 2), rel=2e-3)


def test_slip_counts_only_motion_in_contact():
    n = 11
    feet = np.zeros((n, 2, 3))
    feet[:, 0, 0] = np.linspace(0, 0.1, n)  # foot 1 slides 10 cm
    feet[:, 1, 1] = np.linspace(0, 0.1, n)
    contact = np.ones((n, 2), bool)
    contact[5:, 1] = False  # foot 2 lifts half way: only 4 steps of 1 cm in contact
    assert slip_distance(feet, contact) == pytest.approx([0.1, 0.04])


def test_support_margin_signed_distance():
    square = np.array([[1, 1], [1, -1], [-1, 1], [-1, -1]], float)
    assert support_margin([0, 0], square) == pytest.approx(1.0)
    assert support_margin([0.5, 0.2], square) == pytest.approx(0.5)
    assert support_margin([2, 0], square) == pytest.approx(-1.0)
    diagonal = square[[0, 3]]  # trot: two feet, the segment from (1, 1) to (-1, -1)
    assert support_margin([1, -1], diagonal) == pytest.approx(-np.sqrt(2))
    assert support_margin([0, 0], diagonal) == pytest.approx(0.0)
    assert support_margin([3, 4], square[:1]) == pytest.approx(-np.hypot(2, 3))
    s = synthetic()
    m = locomotion_metrics(s, range(8), 10.0)
    assert m["stability_margin_min_m"] == pytest.approx(0.2) and m["stability_margin_mean_m"] == pytest.approx(0.2)


def test_stride_frequency_survives_mid_stance_bounces():
    """A foot that lifts for 40 ms in every stance: touchdown counting would double the frequency."""
    t = np.arange(0, 8, 0.002)
    f = 1.6
    c = square_contacts(t, f, 0.6)
    phase = np.mod(f * t, 1.0)
    c[(phase > 0.15) & (phase < 0.15 + 0.04 * f)] = False  # the bounce
    s = gait_statistics(t, np.stack([c, c], axis=1), settle_time=1.0)
    assert s["stride_frequency_hz"] == pytest.approx(f, rel=2e-3)
    assert s["duty_factor"] == pytest.approx([0.6 - 0.04 * f] * 2, abs=0.01)


def test_the_fall_time_is_the_interpolated_crossing_and_the_walk_stops_there():
    from legsim.analysis.metrics import figures_to_fall
    from legsim.analysis.summary import fall_time

    t = np.arange(0.0, 1.0, 0.01)
    height = 0.3 - 0.5 * t  # crosses 0.12 at t = 0.36
    upright = np.tile([1.0, 0.0, 0.0, 0.0], (t.size, 1))
    assert fall_time(t, height, upright, 0.12, 1.0) == pytest.approx(0.36, abs=1e-12)
    assert fall_time(t, np.full(t.size, 0.3), upright, 0.12, 1.0) is None
    # tilting about y at 2 rad/s crosses 1 rad at t = 0.5, before the height would (0.36 -> later here)
    angle = 2.0 * t
    tilted = np.stack([np.cos(angle / 2), 0 * t, np.sin(angle / 2), 0 * t], axis=1)
    assert fall_time(t, np.full(t.size, 0.3), tilted, 0.12, 1.0) == pytest.approx(0.5, abs=1e-3)
    signals = {
        "time": t,
        "trunk_height": height,
        "com_pos": np.stack([0.2 * t, 0 * t, height], axis=1),
        "joint_power": np.ones((t.size, 2)),
        "joint_torque": np.zeros((t.size, 2)),
        "joint_velocity": np.zeros((t.size, 2)),
        "joint_torque_peak": np.where(t[:, None] < 0.5, 3.0, 9.0) * np.ones(2),
    }
    f = figures_to_fall(signals, 0.36)
    assert f["distance_to_fall_m"] == pytest.approx(0.072)
    assert f["mean_speed_to_fall_mps"] == pytest.approx(0.2)
    assert f["energy_per_distance_to_fall_Jpm"] == pytest.approx(2 * 0.36 / 0.072)  # 2 W for 0.36 s
    assert f["min_body_height_to_fall_m"] == pytest.approx(0.12)
    assert f["peak_joint_torque_to_fall_Nm"] == 3.0


def test_the_metrics_of_a_fallen_run_stop_at_the_fall():
    import legsim

    r = legsim.simulate(legsim.load_config("examples/paper_quadruped_looptune.toml", ["simulation.progress=false"]))
    s = r.summary
    assert s["metrics_until_fall"] and s["metrics_window_s"][1] == pytest.approx(s["fell_at_s"], abs=0.003)
    assert s["duration_s"] > s["fell_at_s"] + 0.9  # the run went on, its metrics did not
    t0, t1 = s["metrics_window_s"]
    window = (r.time >= t0 - 1e-9) & (r.time <= t1 + 1e-9)
    energy = np.abs(r.joint_power[window]).sum() * (r.time[1] - r.time[0])  # recomputed from the file
    assert s["mechanical_energy_J"] == pytest.approx(energy, rel=1e-9)


def test_block_peak_is_the_largest_block_mean():
    from legsim.analysis.metrics import block_peak

    t = np.arange(8) * 0.0005
    series = np.array([[1.0], [3.0], [-10.0], [-2.0], [0.0], [0.0], [5.0], [5.0]])
    assert block_peak(t, series, 0.001).tolist() == [6.0]  # blocks of 2: means 2, -6, 0, 5
    assert block_peak(t, series, 0.002).tolist() == [2.5]  # blocks of 4: means -2, 2.5


def test_inverse_dynamics_and_the_run_share_one_peak_torque(make_config):
    from legsim.analysis.inverse import inverse_dynamics

    cfg = make_config("simulation.duration=1")
    table = inverse_dynamics(cfg, "simulated").table()
    run = legsim.simulate(cfg).summary["peak_joint_torque_Nm"]
    assert max(row["peak_torque_Nm"] for row in table.values()) == pytest.approx(run, abs=1e-4)
    assert all(row["peak_step_torque_Nm"] >= row["peak_torque_Nm"] - 1e-9 for row in table.values())


def test_stride_period_is_the_fundamental_when_strides_alternate():
    """Stances alternating 0.19 s and 0.17 s in a 0.25 s stride: the autocorrelation peaks higher at
    0.5 s (two strides, 0.91) than at 0.25 s (0.77); the period is still the stride's."""
    from legsim.analysis.metrics import stride_period

    dt = 0.001
    t = np.arange(0, 6.0, dt)
    k = (t // 0.25).astype(int)
    stance = np.where(k % 2 == 0, 0.19, 0.17)
    flags = (t - k * 0.25) < stance
    assert stride_period(flags, dt) == pytest.approx(0.25, abs=2 * dt)


def test_the_compiled_support_margins_are_the_pure_ones():
    """The summary's compiled form against support_margin, on random supports of 1 to 6 feet."""
    from legsim.analysis.metrics import support_margins

    rng = np.random.default_rng(4)
    k, n = 400, 6
    feet = rng.uniform(-1, 1, (k, n, 2))
    feet[::7, 1] = feet[::7, 0]  # repeated points
    feet[::11, :, 0] = 0.3  # collinear supports
    contact = rng.random((k, n)) < 0.6
    contact[::13] = False
    points = rng.uniform(-1.2, 1.2, (k, 2))
    fast = support_margins(points, feet, contact)
    for s in range(k):
        if not contact[s].any():
            assert np.isnan(fast[s])
        else:
            assert fast[s] == pytest.approx(support_margin(points[s], feet[s, contact[s]]), abs=1e-12), s
