"""The contact-timed phases (legsim.physics.timing), the soil adaptation (legsim.physics.adaptation)
and the balance (legsim.physics.balance): each law on worked numbers, each term replayed from a
run's saved files by an independent re-implementation of its documented rules, and the runs
they refuse.

With the term off (the default) every run is unchanged bit for bit: the core's saved results
(tests/test_engine.py, tests/data/core_reference) are those of runs without it."""

import math

import numpy as np
import pytest

import legsim
from legsim.errors import ConfigError
from legsim.gaits.registry import make_gait
from legsim.physics.adaptation import (
    AD_SINKAGE,
    AD_SLIP,
    AD_SPEED,
    ADAPT_COLUMNS,
    ADAPT_GAINS,
    FILTER,
    MIN_SPEED,
    SINK_GAIN,
    SINK_REF,
    SLIP_GAIN,
    SLIP_REF,
    adaptation_step,
    adapted_speed,
)
from legsim.physics.balance import (
    B_FILTER,
    B_GAIN,
    B_INTEGRAL,
    B_MAX_SHIFT,
    BALANCE_COLUMNS,
    BALANCE_GAINS,
    BL_FILTERED,
    BL_INTEGRAL,
    BL_SHIFT,
    balance_law,
    support_offset,
)
from legsim.physics.timing import (
    HELD,
    MAX_HOLD,
    MAX_SHIFT,
    NO_EVENT,
    SYNC_RATE,
    TIMING_COLUMNS,
    TIMING_GAINS,
    TM_EVENT,
    TM_PHASE,
    TM_SHIFT,
    TM_STANCE,
    TOUCHDOWN,
    TOUCHDOWN_WINDOW,
    UNLOAD_FORCE,
    UNLOAD_WINDOW,
    UNLOADED,
    timing_leg,
)
from legsim.robots.kinematics import leg_joint_names

TIMING = "control.feedback.timing.enabled=true"
F, DT, DUTY = 2.0, 0.001, 0.6
DT_RUN = 0.0005  # s: the walk examples' step, every one recorded in the replays


def gains(window=0.1, hold=0.01, touchdown=0.5, sync=4.0, shift=0.25):
    g = np.zeros(TIMING_GAINS)
    g[UNLOAD_FORCE], g[UNLOAD_WINDOW], g[MAX_HOLD] = 10.0, window, hold
    g[TOUCHDOWN_WINDOW], g[SYNC_RATE], g[MAX_SHIFT] = touchdown, sync, shift
    return g


def leg(phi, e=0.0, stance=True):
    """A leg's state at the gait's phase ``phi`` with shift ``e`` (touchdown phase 0)."""
    s = np.zeros(TIMING_COLUMNS)
    s[TM_SHIFT], s[TM_STANCE], s[TM_PHASE] = e, float(stance), (phi + e) % 1.0
    return s


def test_an_unloaded_foot_late_in_its_stance_lifts_off_and_early_in_it_does_not():
    s = leg(0.55)  # in the last 0.1 cycle of a 0.6 stance
    assert timing_leg(s, 0.55, 0.0, DUTY, False, False, F, DT, gains()) == 1.0
    assert s[TM_SHIFT] == pytest.approx(0.05, abs=1e-8)  # to the swing's start
    assert s[TM_PHASE] == pytest.approx(DUTY, abs=1e-8) and s[TM_STANCE] == 0.0 and s[TM_EVENT] == UNLOADED
    s = leg(0.3)
    timing_leg(s, 0.3, 0.0, DUTY, False, False, F, DT, gains())
    assert s[TM_SHIFT] == 0.0 and s[TM_STANCE] == 1.0 and s[TM_EVENT] == NO_EVENT  # (no sync in stance)


def test_a_loaded_foot_at_its_stance_end_is_held_for_at_most_the_hold():
    g = gains(hold=0.0105)
    s, phi, speeds = leg(0.5995), 0.5995, []
    for _ in range(15):
        speeds.append(timing_leg(s, phi, 0.0, DUTY, True, True, F, DT, g))
        phi += F * DT
    assert speeds[:10] == [0.0] * 10 and speeds[10] == 1.0  # ten steps held (10 ms), then it goes on
    assert s[TM_SHIFT] == pytest.approx(-10 * F * DT * (1 - 4.0 * DT) ** 4)  # (then four steps of swing)
    assert s[TM_STANCE] == 0.0 and s[TM_EVENT] == NO_EVENT  # the swing began when the hold ran out


def test_a_touchdown_late_in_the_swing_starts_the_stance_and_early_in_it_or_dragging_does_not():
    g = gains()
    s = leg(0.7, stance=False)
    timing_leg(s, 0.7, 0.0, DUTY, False, False, F, DT, g)  # free in this swing
    timing_leg(s, 0.7, 0.0, DUTY, True, True, F, DT, g)  # touches down a quarter into it: too early
    assert s[TM_STANCE] == 0.0
    s = leg(0.9, e=0.01, stance=False)
    timing_leg(s, 0.9, 0.0, DUTY, False, False, F, DT, g)
    e = s[TM_SHIFT]
    timing_leg(s, 0.9, 0.0, DUTY, True, True, F, DT, g)  # three quarters into it
    assert s[TM_SHIFT] == pytest.approx(e + 1.0 - (0.9 + e), abs=1e-8)
    assert s[TM_STANCE] == 1.0 and s[TM_EVENT] == TOUCHDOWN and s[TM_PHASE] < 1e-8
    s = leg(0.9, stance=False)  # a foot that never left the ground in this swing
    timing_leg(s, 0.9, 0.0, DUTY, True, True, F, DT, g)
    assert s[TM_STANCE] == 0.0


def test_in_swing_the_shift_returns_at_its_rate_and_no_jump_passes_the_bound():
    s = leg(0.7, e=0.1, stance=False)
    speed = timing_leg(s, 0.7, 0.0, DUTY, False, False, F, DT, gains())
    assert s[TM_SHIFT] == pytest.approx(0.1 * (1 - 4.0 * DT))
    assert speed == pytest.approx(1 - 4.0 * 0.1 / F)
    s = leg(0.33, e=0.22)  # late in the stance (u = 0.55): lift-off would take the shift to 0.27
    timing_leg(s, 0.33, 0.0, DUTY, False, False, F, DT, gains())
    assert s[TM_SHIFT] == 0.22 and s[TM_STANCE] == 1.0


def replay(cfg, t, contact, normal):
    """The term re-implemented in Python from the documented rules: the shifts, phases and events
    at each step from the feet's contact and normal force at its start (the last step's)."""
    p = cfg.control.feedback.timing
    f, beta = cfg.gait.trot.frequency, cfg.gait.trot.duty_factor
    start = math.ceil(cfg.gait.trot.ramp_time * f - 1e-9) / f
    touchdown = np.array([0.0, 0.5, 0.5, 0.0])  # the trot's pairs: legs 1, 4 and 2, 3
    n, n_legs = contact.shape
    out = {k: np.zeros((n, n_legs)) for k in ("shift", "phase", "event")}
    for i in range(n_legs):
        e, stance, free, held, event = 0.0, False, False, 0.0, 0
        for k in range(n):
            if t[k] < start:
                continue
            phi = ((t[k] - start) * f) % 1.0
            c = contact[k - 1, i] if k else False
            loaded = c and normal[k - 1, i] >= p.unload_force
            u, new = (phi + e - touchdown[i]) % 1.0, 0
            if u < beta:
                if u >= beta - p.unload_window and not loaded and e + beta - u <= p.max_shift:
                    e, new = e + beta - u + 1e-9, UNLOADED
                elif (
                    u + f * DT_RUN >= beta and loaded and held + DT_RUN <= p.max_hold and e - f * DT_RUN >= -p.max_shift
                ):
                    e, held, new = e - f * DT_RUN, held + DT_RUN, HELD
            else:
                free = free or not c
                if free and c and (u - beta) / (1 - beta) >= p.touchdown_window and e + 1 - u <= p.max_shift:
                    e, new = e + 1 - u + 1e-9, TOUCHDOWN
                else:
                    e -= p.sync_rate * DT_RUN * e
            u = (phi + e - touchdown[i]) % 1.0
            if (u < beta) != stance:
                stance, free, held, event = u < beta, False, 0.0, new
            elif new:
                event = new
            out["shift"][k, i], out["phase"][k, i], out["event"][k, i] = e, u, event
    return out, start


def test_the_term_replayed_from_the_saved_files(tmp_path):
    """From result.npz alone, sampled at every step of the flat walk with the timing term alone:
    each leg's shift, phase and event are the documented rules' of the feet's contacts and normal
    forces, every rule acted, and the references are the gait's own at each leg's shifted time."""
    cfg = legsim.load_config(
        "examples/walk_flat.toml",
        [
            "simulation.progress=false",
            "simulation.duration=3.0",
            f"simulation.record_interval={DT_RUN}",
            "control.feedback.posture.enabled=false",
            "control.feedback.reflex.enabled=false",
            "control.feedback.heading.enabled=false",
            TIMING,
        ],
    )
    legsim.simulate(cfg).save(tmp_path)
    r = legsim.Result.load(tmp_path)
    assert r.status == "ok"
    s, cfg = r.signals, r.config()
    t = np.arange(len(s["time"])) * DT_RUN  # (the steps' k dt)
    np.testing.assert_allclose(s["time"], t, atol=1e-9)
    mine, start = replay(cfg, t, s["contact"], s["foot_force_step"][..., 2])
    np.testing.assert_array_equal(s["timing_event"], mine["event"].astype(int))
    np.testing.assert_allclose(s["timing_shift"], mine["shift"], atol=1e-9)
    np.testing.assert_allclose(s["timing_phase"], mine["phase"], atol=1e-9)
    assert {UNLOADED, HELD, TOUCHDOWN} <= set(np.unique(s["timing_event"]))
    assert np.abs(s["timing_shift"]).max() <= cfg.control.feedback.timing.max_shift
    gait = make_gait(cfg, leg_joint_names(4, 2))
    f = cfg.gait.trot.frequency
    for i in range(4):  # the gait's references at the leg's own time (its steady cycle)
        q, _ = gait.reference(t + s["timing_shift"][:, i] / f)
        np.testing.assert_allclose(s["joint_ref"][:, 2 * i : 2 * i + 2], q[:, 2 * i : 2 * i + 2], atol=1e-5)
    before = t < start
    np.testing.assert_array_equal(s["timing_shift"][before], 0.0)


def test_a_timed_run_draws_its_shifts_and_an_untimed_one_records_none():
    r = legsim.simulate(legsim.load_config(None, ["simulation.progress=false", "simulation.duration=1.6", TIMING]))
    axes = r.plot()["feedback"].axes
    assert [ax.get_ylabel() for ax in axes] == ["phase shift\n[cycles]"]
    assert axes[0].get_lines()[1].get_ydata() == pytest.approx(r.signals["timing_shift"][:, 1])
    plain = legsim.simulate(legsim.load_config(None, ["simulation.progress=false", "simulation.duration=0.1"]))
    assert not any(k.startswith("timing_") for k in plain.signals)


def test_the_timing_is_refused_where_it_cannot_act():
    from pathlib import Path

    example = Path(__file__).resolve().parents[1] / "examples"
    with pytest.raises(ConfigError, match="control.feedback.timing.enabled = true needs a periodic gait"):
        legsim.simulate(
            legsim.load_config(
                example / "cpg_walk_trot.toml", ["simulation.progress=false", "simulation.duration=0.01", TIMING]
            )
        )
    with pytest.raises(ConfigError, match="control.feedback.timing.enabled = true needs legsim's own legs"):
        legsim.simulate(
            legsim.load_config(
                example / "mjcf_quadruped.toml", ["simulation.progress=false", "simulation.duration=0.01", TIMING]
            )
        )


# -- the soil adaptation (legsim.physics.adaptation): the timed clock slowed ------------------


def adapt_gains(sink_ref=0.005, sink_gain=20.0, slip_ref=0.05, slip_gain=2.0, low=0.5, w=0.5):
    g = np.zeros(ADAPT_GAINS)
    g[SINK_REF], g[SINK_GAIN], g[SLIP_REF], g[SLIP_GAIN], g[MIN_SPEED], g[FILTER] = (
        sink_ref,
        sink_gain,
        slip_ref,
        slip_gain,
        low,
        w,
    )
    return g


def test_the_speed_falls_with_sinkage_and_slip_above_their_references_down_to_its_floor():
    g = adapt_gains()
    assert adapted_speed(0.004, 0.04, g) == 1.0
    assert adapted_speed(0.015, 0.04, g) == pytest.approx(1 - 20 * 0.01)
    assert adapted_speed(0.015, 0.15, g) == pytest.approx(1 - 20 * 0.01 - 2 * 0.1)
    assert adapted_speed(0.1, 0.0, g) == 0.5


def test_the_measurements_are_the_feet_in_the_soil_filtered_and_held_with_none():
    g, state = adapt_gains(w=0.5), np.zeros(ADAPT_COLUMNS)
    pos = np.array([0, 0, -0.02, 0, 0, -0.01, 0, 0, 0.05])  # the third foot above the soil
    vel = np.array([0.3, 0.4, 0, 0, 0, 0, 9, 9, 9])
    adaptation_step(g, np.array([True, True, False]), pos, vel, state)
    assert state[AD_SINKAGE] == pytest.approx(0.5 * 0.015) and state[AD_SLIP] == pytest.approx(0.5 * 0.25)
    assert state[AD_SPEED] == pytest.approx(adapted_speed(0.0075, 0.125, g))
    before = state.copy()
    adaptation_step(g, np.zeros(3, dtype=bool), pos, vel, state)
    np.testing.assert_array_equal(state, before)


def test_the_adaptation_replayed_from_the_saved_files(tmp_path):
    """Dry sand, every step recorded, with the timing and the adaptation on: the filtered sinkage
    and slip are those of the saved feet (their depth, the velocity their law took, the feet in
    the soil at each step's start), the speed is the law's, the legs' clock advances at f times
    it, and the references are the gait's own at each leg's phase on that clock."""
    dt = 0.00025
    cfg = legsim.load_config(
        "examples/walk_sand.toml",
        [
            "simulation.progress=false",
            "simulation.duration=2.0",
            f"simulation.record_interval={dt}",
            "control.feedback.posture.enabled=false",
            "control.feedback.reflex.enabled=false",
            "control.feedback.heading.enabled=false",
            TIMING,
            "control.feedback.adaptation.enabled=true",
        ],
    )
    legsim.simulate(cfg).save(tmp_path)
    r = legsim.Result.load(tmp_path)
    assert r.status == "ok"
    s, cfg = r.signals, r.config()
    p = cfg.control.feedback.adaptation
    contact, n = s["contact"], len(s["time"])
    depth = np.maximum(0.0, -s["foot_pos"][..., 2])
    slip = np.hypot(s["foot_step_vel"][..., 0], s["foot_step_vel"][..., 1])
    w = dt / (p.filter + dt)
    sink_f = slip_f = 0.0
    mine = np.zeros((n, 3))
    for k in range(n):
        c = contact[k - 1] if k else np.zeros(4, dtype=bool)
        if c.any():
            sink_f += w * (depth[k, c].mean() - sink_f)
            slip_f += w * (slip[k - 1, c].mean() - slip_f)
        speed = min(
            max(
                1 - p.sinkage_gain * max(0, sink_f - p.sinkage_ref) - p.slip_gain * max(0, slip_f - p.slip_ref),
                p.min_speed,
            ),
            1,
        )
        mine[k] = sink_f, slip_f, speed
    np.testing.assert_allclose(s["adapt_sinkage"], mine[:, 0], atol=1e-9)
    np.testing.assert_allclose(s["adapt_slip"], mine[:, 1], atol=1e-9)
    np.testing.assert_allclose(s["adapt_speed"], mine[:, 2], atol=1e-7)
    assert s["adapt_speed"].min() < 0.9  # (it acted)
    f = cfg.gait.trot.frequency
    start = math.ceil(cfg.gait.trot.ramp_time * f - 1e-9) / f
    on = np.arange(n) * dt >= start
    touchdown = np.array([0.0, 0.5, 0.5, 0.0])
    clock = np.mod(s["timing_phase"] + touchdown - s["timing_shift"], 1.0)[on]  # (every leg the same)
    np.testing.assert_allclose(np.ptp(np.mod(clock - clock[:, :1] + 0.5, 1.0), axis=1), 0.0, atol=1e-9)
    advance = np.mod(np.diff(clock[:, 0]), 1.0)
    np.testing.assert_allclose(advance, f * s["adapt_speed"][on][:-1] * dt, atol=1e-9)
    gait = make_gait(cfg, leg_joint_names(4, 2))
    for i in range(4):
        q, _ = gait.reference(start + (s["timing_phase"][on, i] + touchdown[i]) / f)
        np.testing.assert_allclose(s["joint_ref"][on, 2 * i : 2 * i + 2], q[:, 2 * i : 2 * i + 2], atol=1e-5)


def test_at_speed_one_the_adapted_run_is_the_timed_run_bit_for_bit():
    base = ["simulation.progress=false", "simulation.duration=2.0", TIMING]
    timed = legsim.simulate(legsim.load_config("examples/walk_flat.toml", base))
    adapted = legsim.simulate(
        legsim.load_config(
            "examples/walk_flat.toml",
            [*base, "control.feedback.adaptation.enabled=true", "control.feedback.adaptation.sinkage_gain=0"],
        )
    )
    np.testing.assert_array_equal(adapted.signals["adapt_speed"], 1.0)
    np.testing.assert_array_equal(adapted.state, timed.state)


def test_the_adaptation_needs_the_timing():
    with pytest.raises(ConfigError, match="set control.feedback.timing.enabled = true too"):
        legsim.simulate(
            legsim.load_config(
                None,
                ["simulation.progress=false", "simulation.duration=0.01", "control.feedback.adaptation.enabled=true"],
            )
        )


# -- the balance (legsim.physics.balance): the feet under the centre of mass -------------------


def test_the_offset_is_the_centre_of_mass_ahead_of_the_feet_in_the_soil_along_the_heading():
    feet = np.array([[0.0, 0.0, 0.0], [0.4, 0.2, 0.0], [9.0, 9.0, 0.0]])
    com = np.array([0.3, 0.1, 0.5])
    contact = np.array([True, True, False])
    d, n = support_offset(com, feet, np.arange(3), contact, 2.0, 0.0)
    assert (d, n) == (pytest.approx(0.1), 2)
    d, _ = support_offset(com, feet, np.arange(3), contact, 0.0, 1.0)  # heading +y
    assert d == pytest.approx(0.0)
    assert support_offset(com, feet, np.arange(3), np.zeros(3, dtype=bool), 1.0, 0.0) == (0.0, 0)


def test_the_shift_is_the_filtered_offset_and_its_clamped_integral_within_its_bound():
    g = np.zeros(BALANCE_GAINS)
    g[B_GAIN], g[B_INTEGRAL], g[B_MAX_SHIFT], g[B_FILTER] = 0.5, 2.0, 0.05, 0.5
    state = np.zeros(BALANCE_COLUMNS)
    balance_law(0.04, state, g, 0.01)
    assert state[BL_FILTERED] == pytest.approx(0.02) and state[BL_INTEGRAL] == pytest.approx(0.0002)
    assert state[BL_SHIFT] == pytest.approx(0.5 * 0.02 + 2.0 * 0.0002)
    for _ in range(2000):
        balance_law(1.0, state, g, 0.01)
    assert state[BL_INTEGRAL] == pytest.approx(0.05 / 2.0) and state[BL_SHIFT] == 0.05


def test_the_balance_replayed_from_the_saved_files(tmp_path):
    """On the 15 deg slope, every step recorded, the balance alone: the offsets are those of the
    saved centre of mass, feet, contacts and trunk orientation, the shifts the law's of them, and
    the references the gait's with every foot moved forward by the shift (numpy's kinematics)."""
    from legsim.robots.kinematics import LegGeometry, forward

    dt = 0.0005
    cfg = legsim.load_config(
        "examples/walk_slope.toml",
        [
            "simulation.progress=false",
            "simulation.duration=2.0",
            f"simulation.record_interval={dt}",
            "control.feedback.posture.enabled=false",
            "control.feedback.reflex.enabled=false",
            "control.feedback.lookahead.enabled=false",
            "control.feedback.heading.enabled=false",
            "control.feedback.balance.enabled=true",
        ],
    )
    legsim.simulate(cfg).save(tmp_path)
    r = legsim.Result.load(tmp_path)
    s, cfg = r.signals, r.config()
    p = cfg.control.feedback.balance
    w, x, y, z = s["base_quat"].T
    hx, hy = 1 - 2 * (y * y + z * z), 2 * (x * y + w * z)  # block 1's x axis, world x and y
    n = len(s["time"])
    mine = np.zeros((n, 2))
    d_f = integral = shift = d = 0.0
    weight, limit = dt / (p.filter + dt), p.max_shift / p.integral_gain
    for k in range(1, n):
        c = s["contact"][k - 1]
        if c.any():
            feet = s["foot_pos"][k, c, :2].mean(axis=0)
            d = ((s["com_pos"][k, :2] - feet) @ [hx[k], hy[k]]) / math.hypot(hx[k], hy[k])
            d_f += weight * (d - d_f)
            integral = min(max(integral + d_f * dt, -limit), limit)
            shift = min(max(p.gain * d_f + p.integral_gain * integral, -p.max_shift), p.max_shift)
        mine[k] = d, shift
    np.testing.assert_allclose(s["balance_offset"], mine[:, 0], atol=1e-9)
    np.testing.assert_allclose(s["balance_shift"], mine[:, 1], atol=1e-9)
    assert np.abs(s["balance_shift"]).max() > 0.01  # (it acted)
    q, _ = make_gait(cfg, leg_joint_names(4, 2)).reference(np.arange(n) * dt)
    geom = LegGeometry.from_config(cfg.robot.legs)
    x0, z0 = forward(geom, q[:, 0::2], q[:, 1::2])
    x1, z1 = forward(geom, s["joint_ref"][:, 0::2], s["joint_ref"][:, 1::2])
    np.testing.assert_allclose(x1, x0 + s["balance_shift"][:, None], atol=1e-12)
    np.testing.assert_allclose(z1, z0, atol=1e-12)
