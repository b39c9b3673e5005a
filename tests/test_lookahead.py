"""The terrain lookahead (legsim.physics.lookahead): its law on worked numbers, the terrain it
reads, the term replayed from a run's saved files by an independent re-implementation of its
documented rules (with numpy's own heights of the flight of steps), flat ground unchanged bit
for bit, and the runs it refuses.

With the term off (the default) every run is unchanged bit for bit: the core's saved results
(tests/test_engine.py, tests/data/core_reference) are those of runs without it."""

import math

import numpy as np
import pytest
from test_contact import free_body_balance
from test_reflex import assert_reflex_from_files, faces_and_contacts

import legsim
from legsim.errors import ConfigError
from legsim.gaits.registry import make_gait
from legsim.physics.lookahead import (
    LA_CLEARANCE,
    LA_DISTANCE,
    LA_EDGE,
    LA_MAX_LIFT,
    LA_RATE,
    LA_RELAX,
    LA_SAMPLES,
    LK_LIFT,
    LK_RISE,
    LK_SHIFT,
    LOOKAHEAD_COLUMNS,
    LOOKAHEAD_GAINS,
    highest_ahead,
    lookahead_leg,
    lookahead_target,
    riser_ahead,
)
from legsim.robots.kinematics import LegGeometry, forward, leg_joint_names
from legsim.robots.terrain import STEPS

LOOKAHEAD = "control.feedback.lookahead.enabled=true"
DT = 0.001
#: one riser at x = 0.4 m, 6 cm high: [k, x_1, z_0, z_1]
ONE_RISER = np.array([1.0, 0.4, 0.0, 0.06])
GRID = np.zeros((1, 1))


def gains(distance=0.15, samples=8, clearance=0.02, max_lift=0.1, rate=2.0, relax=0.1, edge=0.03):
    g = np.zeros(LOOKAHEAD_GAINS)
    g[LA_DISTANCE], g[LA_SAMPLES], g[LA_CLEARANCE], g[LA_MAX_LIFT] = distance, samples, clearance, max_lift
    g[LA_RATE], g[LA_RELAX], g[LA_EDGE] = rate, relax, edge
    return g


def test_the_target_is_the_rise_and_as_much_again_up_to_the_clearance_within_the_bound():
    assert lookahead_target(0.0, 0.02, 0.1) == 0.0
    assert lookahead_target(-0.05, 0.02, 0.1) == 0.0
    assert lookahead_target(0.01, 0.02, 0.1) == pytest.approx(0.02)
    assert lookahead_target(0.06, 0.02, 0.1) == pytest.approx(0.08)
    assert lookahead_target(0.09, 0.02, 0.1) == pytest.approx(0.1)


def test_the_terrain_ahead_is_read_along_the_heading_up_to_the_distance():
    """A riser 5 cm ahead is seen within 0.15 m, not within 0.04 m, nor looking back; the
    riser's distance is the first sample past it."""
    args = (STEPS, ONE_RISER, GRID)
    assert highest_ahead(*args, 0.35, 0.0, 0.0, 1.0, 0.0, 0.15, 8) == 0.06
    assert highest_ahead(*args, 0.35, 0.0, 0.0, 1.0, 0.0, 0.04, 8) == 0.0
    assert highest_ahead(*args, 0.35, 0.0, 0.0, -3.0, 0.0, 0.15, 8) == 0.0  # (any length of heading)
    assert highest_ahead(*args, 0.35, 0.0, 0.0, 0.0, 1.0, 0.15, 8) == 0.0  # along the riser
    assert riser_ahead(*args, 0.38, 0.0, 0.0, 1.0, 0.0, 0.03, 8, 0.02) == pytest.approx(0.03 * 5 / 7)
    assert math.isnan(riser_ahead(*args, 0.36, 0.0, 0.0, 1.0, 0.0, 0.03, 8, 0.02))  # beyond the margin
    assert math.isnan(riser_ahead(*args, 0.38, 0.0, 0.0, 1.0, 0.0, 0.03, 8, 0.07))  # lower than the rise
    assert math.isnan(riser_ahead(*args, 0.38, 0.0, 0.0, 1.0, 0.0, 0.0, 8, 0.02))  # margin 0: off
    assert math.isnan(riser_ahead(*args, 0.42, 0.0, 0.06, 1.0, 0.0, 0.03, 8, 0.02))  # on the tread


def run_leg(s, steps, g):
    """Step one leg's state through (stance, contact, here, ahead, riser) tuples; (lift, shift) after each."""
    out = []
    for stance, contact, here, ahead, riser in steps:
        lookahead_leg(s, stance, contact, here, ahead, riser, g, DT)
        out.append((s[LK_LIFT], s[LK_SHIFT]))
    return np.array(out)


def test_a_swing_lifts_at_its_rate_and_a_stance_lowers_fast_until_the_foot_is_down_then_slowly():
    g = gains()
    s = np.zeros(LOOKAHEAD_COLUMNS)
    # lift-off at 0.0 m, a 6 cm rise ahead: the target is 8 cm, reached at 2 m/s in 40 steps
    out = run_leg(s, [(False, False, 0.0, 0.06, math.nan)] * 50, g)
    np.testing.assert_allclose(out[:40, 0], 0.002 * np.arange(1, 41), atol=1e-12)
    assert out[-1, 0] == pytest.approx(0.08) and s[LK_RISE] == pytest.approx(0.06)
    # stance over the lower tread, not yet down: back at 2 m/s; down: at 0.1 m/s
    out = run_leg(s, [(True, False, 0.0, 0.0, math.nan)] * 10 + [(True, True, 0.0, 0.0, math.nan)] * 10, g)
    np.testing.assert_allclose(out[:10, 0], 0.08 - 0.002 * np.arange(1, 11), atol=1e-12)
    np.testing.assert_allclose(out[10:, 0], 0.06 - 0.0001 * np.arange(1, 11), atol=1e-12)
    assert s[LK_RISE] == 0.0
    # the next swing measures its rise from its own lift-off height (the upper tread)
    run_leg(s, [(False, False, 0.06, 0.06, math.nan)], g)
    assert s[LK_RISE] == 0.0


def test_a_riser_right_ahead_moves_the_foot_past_its_edge_once_a_swing():
    """The shift's target is latched at the first sighting (2 cm + the 3 cm margin), held for the
    swing (a later, nearer sighting does not move it) and relaxed in stance."""
    g = gains()
    s = np.zeros(LOOKAHEAD_COLUMNS)
    out = run_leg(s, [(False, False, 0.0, 0.06, 0.02)] + [(False, False, 0.0, 0.06, 0.005)] * 40, g)
    np.testing.assert_allclose(out[:25, 1], 0.002 * np.arange(1, 26), atol=1e-12)
    assert out[-1, 1] == pytest.approx(0.05)
    out = run_leg(s, [(True, True, 0.06, 0.06, math.nan)] * 10, g)
    np.testing.assert_allclose(out[:, 1], 0.05 - 0.0001 * np.arange(1, 11), atol=1e-12)
    # without a riser the swing's shift relaxes too
    out = run_leg(s, [(False, False, 0.06, 0.06, math.nan)] * 10, g)
    np.testing.assert_allclose(out[:, 1], 0.049 - 0.0001 * np.arange(1, 11), atol=1e-12)


def flight_heights(t, x):
    """The flight of ``[ground.terrain]`` (type steps) under x, m, written out from the
    documented layout (docs/terrain.md: n risers up from steps_start, step_width apart, a
    landing, n down): numpy's own, not the kernel's."""
    n, w, h = t.n_steps, t.step_width, t.step_height
    up = t.steps_start + w * np.arange(n)
    down = up[-1] + w + t.landing + w * np.arange(n)
    levels = np.concatenate([[0.0], h * np.arange(1, n + 1), h * np.arange(n - 1, -1, -1)])
    return levels[np.searchsorted(np.concatenate([up, down]), x, side="right")]


def replay(cfg, s, contact):
    """The lookahead re-implemented with numpy from the documented rules, from the saved feet,
    trunk orientation and feet in the soil at each step's start, and the gait's references."""
    p, dt, t = cfg.control.feedback.lookahead, cfg.simulation.timestep, cfg.ground.terrain
    legs = cfg.robot.legs
    _, dq = make_gait(cfg, leg_joint_names(legs.n_legs, legs.dof)).reference(np.arange(len(s["time"])) * dt)
    w, qx, qy, qz = s["base_quat"].T
    hx, hy = 1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy + w * qz)
    norm = np.hypot(hx, hy)
    ux = hx / norm  # (the flight varies along x only: the heading's y part moves no height)
    n, n_legs = contact.shape
    out = {k: np.zeros((n, n_legs)) for k in ("rise", "lift", "shift")}
    near = p.edge_margin * np.arange(1, p.samples) / (p.samples - 1)
    ahead_s = p.distance * np.arange(p.samples) / (p.samples - 1)
    for i in range(n_legs):
        phase, base, lift, shift, touched, latched = None, 0.0, 0.0, 0.0, False, math.nan
        for k in range(n):
            x = s["foot_pos"][k, i, 0]  # (the flight is along x: y does not matter)
            stance = dq[k, 2 * i] <= 0.0
            here = flight_heights(t, x)
            if stance != phase:
                phase, touched, latched = stance, False, math.nan
                if not stance:
                    base = here
            rise = 0.0
            if stance:
                touched = touched or contact[k, i]
                target, rate = 0.0, p.relax_rate if touched else p.rate
            else:
                rise = flight_heights(t, x + ahead_s * ux[k]).max() - base
                target = min(rise + min(rise, p.clearance), p.max_lift) if rise > 0 else 0.0
                rate = p.rate
                above = flight_heights(t, x + near * ux[k]) - here > p.clearance
                if math.isnan(latched) and above.any():
                    latched = near[np.argmax(above)] + p.edge_margin
            lift = min(max(target, lift - rate * dt), lift + rate * dt)
            shift_target, shift_rate = (0.0, p.relax_rate) if math.isnan(latched) else (latched, p.rate)
            shift = min(max(shift_target, shift - shift_rate * dt), shift + shift_rate * dt)
            out["rise"][k, i], out["lift"][k, i], out["shift"][k, i] = rise, lift, shift
    return out


def test_the_term_replayed_from_the_saved_files(tmp_path):
    """From result.npz alone, sampled at every step over the first risers of walk_steps.toml
    with the preset's posture, reflexes, lookahead (its edge margin the default's 3 cm) and heading: the rises, lifts and shifts are the documented
    rules' of the saved feet, trunk heading and contacts over numpy's heights of the flight,
    every rule acted, the free body's balance closes with the saved forces, and the references are
    the gait's moved by every term's extension and retraction through numpy's kinematics."""
    cfg = legsim.load_config(
        "examples/walk_steps.toml",
        [
            "simulation.progress=false",
            "simulation.duration=2.5",
            "simulation.record_interval=0.0005",
            LOOKAHEAD,
            "control.feedback.lookahead.edge_margin=0.03",  # (the term's default: the preset's 2.4 mm barely shifts)
        ],
    )
    legsim.simulate(cfg).save(tmp_path)
    r = legsim.Result.load(tmp_path)
    s, cfg = r.signals, r.config()
    assert r.status == "ok"
    _, contact = faces_and_contacts(r)
    mine = replay(cfg, s, contact)
    for name in ("rise", "lift", "shift"):
        np.testing.assert_allclose(s[f"lookahead_{name}"], mine[name], atol=1e-9, err_msg=name)
    assert s["lookahead_lift"].max() > 0.05 and s["lookahead_shift"].max() > 0.02  # (it lifted and shifted)
    assert (s["foot_pos"][-1, :, 2] > 0.05).sum() >= 2  # (two feet on the treads by the end)
    assert np.abs(free_body_balance(r, cfg)).max() < 1e-9  # N s: nothing acted that the file misses
    q = assert_reflex_from_files(r)
    geom = LegGeometry.from_config(cfg.robot.legs)
    x0, z0 = forward(geom, q[:, 0::2], q[:, 1::2])
    x1, z1 = forward(geom, s["joint_ref"][:, 0::2], s["joint_ref"][:, 1::2])
    extension = s["posture_extension"] + s["reflex_reach"] - s["reflex_lift"] - s["lookahead_lift"]
    retraction = s["posture_lean"] + s["reflex_retraction"] - s["lookahead_shift"] + s["heading_shift"]
    np.testing.assert_allclose(x1, x0 - retraction, atol=1e-12)
    np.testing.assert_allclose(z1, z0 - extension, atol=1e-12)


def test_on_flat_ground_the_term_changes_nothing_bit_for_bit():
    over = ["simulation.progress=false", "simulation.duration=1.0"]
    off = legsim.simulate(
        legsim.load_config("examples/walk_flat.toml", [*over, "control.feedback.lookahead.enabled=false"])
    )
    on = legsim.simulate(legsim.load_config("examples/walk_flat.toml", [*over, LOOKAHEAD]))
    for name in ("base_pos", "foot_pos", "joint_ref", "joint_torque", "foot_force"):
        np.testing.assert_array_equal(on.signals[name], off.signals[name], err_msg=name)
    assert not on.signals["lookahead_lift"].any() and not on.signals["lookahead_shift"].any()
    assert "lookahead_lift" not in off.signals


def test_the_lookahead_is_refused_where_it_cannot_act():
    cfg = legsim.load_config("examples/mjcf_quadruped.toml", [LOOKAHEAD, "simulation.progress=false"])
    with pytest.raises(ConfigError, match=r"control\.feedback\.lookahead\.enabled = true needs legsim's own legs"):
        legsim.simulate(cfg)
    with pytest.raises(
        ConfigError, match=r"control\.feedback\.lookahead\.samples: .*greater than or equal to 2 \(got 1\)"
    ):
        legsim.load_config(None, ["control.feedback.lookahead.samples=1"])


def test_a_lookahead_run_draws_its_lifts_and_shifts():
    over = ["simulation.progress=false", "simulation.duration=1.6", "ground.terrain.type='steps'", LOOKAHEAD]
    r = legsim.simulate(legsim.load_config(None, over))
    axes = r.plot()["feedback"].axes
    assert [ax.get_ylabel() for ax in axes] == ["lookahead\nlift [mm]", "lookahead\nshift [mm]"]
    assert axes[0].get_lines()[0].get_ydata() == pytest.approx(1e3 * r.signals["lookahead_lift"][:, 0])
    assert axes[1].get_lines()[3].get_ydata() == pytest.approx(1e3 * r.signals["lookahead_shift"][:, 3])
    assert r.signals["lookahead_lift"].max() > 0.0
