"""The heading term (legsim.physics.heading): its law on worked numbers, the term replayed from a
run's saved files by an independent re-implementation of its documented rules, the trunk turned
to a target heading, and the runs it refuses.

With the term off (the default) every run is unchanged bit for bit: the core's saved results
(tests/test_engine.py, tests/data/core_reference) are those of runs without it."""

import math

import numpy as np
import pytest
from test_contact import free_body_balance

import legsim
from legsim.errors import ConfigError
from legsim.gaits.registry import make_gait
from legsim.physics.heading import (
    H_GAIN,
    H_MAX_STEER,
    H_RATE_GAIN,
    HEADING_GAINS,
    heading_law,
    leg_sides,
    trunk_heading,
    wrap_angle,
)
from legsim.robots.kinematics import LegGeometry, forward, leg_joint_names

HEADING = "control.feedback.heading.enabled=true"
#: the open-loop trot of walk_flat.toml: its posture feedback and reflexes off (its heading is on)
OPEN_LOOP = ["control.feedback.posture.enabled=false", "control.feedback.reflex.enabled=false"]


def test_the_law_is_its_equation():
    g = np.zeros(HEADING_GAINS)
    g[H_GAIN], g[H_RATE_GAIN], g[H_MAX_STEER] = 2.0, 0.5, 0.3
    assert heading_law(0.1, 0.04, g) == pytest.approx(2.0 * 0.1 - 0.5 * 0.04)
    assert heading_law(0.5, 0.0, g) == 0.3 and heading_law(-0.5, 0.0, g) == -0.3  # bounded both ways
    assert heading_law(0.0, -1.0, g) == 0.3
    assert wrap_angle(math.pi + 0.1) == pytest.approx(-math.pi + 0.1)
    assert wrap_angle(-math.pi - 0.1) == pytest.approx(math.pi - 0.1)
    assert wrap_angle(0.3) == pytest.approx(0.3)
    a = math.radians(30.0)  # a body turned 30 deg to the left and pitched 10 deg: its heading is 30 deg
    b = math.radians(10.0)
    rz = np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])
    ry = np.array([[math.cos(b), 0, math.sin(b)], [0, 1, 0], [-math.sin(b), 0, math.cos(b)]])
    assert trunk_heading((rz @ ry).ravel()) == pytest.approx(a)
    np.testing.assert_array_equal(leg_sides(6), [1, -1, 1, -1, 1, -1])  # legs 1, 3, 5 on the left


def yaw(quat: np.ndarray) -> np.ndarray:
    """(n,) the heading of block 1 from its saved quaternions (w, x, y, z), rad, unwrapped."""
    w, x, y, z = quat.T
    return np.unwrap(np.arctan2(2 * (x * y + w * z), 1 - 2 * (y * y + z * z)))


def replay(cfg, s):
    """The term re-implemented with numpy from its documented rules: the heading from the saved
    quaternions, the target ``target_deg`` or the first heading, the rate's and the centres' filters stepped at every
    step, the strides from the gait's references at the steps (k dt)."""
    p, dt = cfg.control.feedback.heading, cfg.simulation.timestep
    legs = cfg.robot.legs
    psi = yaw(s["base_quat"])
    n = psi.size
    w_rate, w_centre = dt / (p.rate_filter + dt), dt / (p.centre_filter + dt)
    rate = np.zeros(n)
    for k in range(1, n):
        rate[k] = rate[k - 1] + w_rate * ((psi[k] - psi[k - 1]) / dt - rate[k - 1])
    target = psi[0] if p.target_deg is None else math.radians(p.target_deg)
    error = (target - psi + math.pi) % (2 * math.pi) - math.pi
    steer = np.clip(p.gain * error - p.rate_gain * rate, -p.max_steer, p.max_steer)
    q, _ = make_gait(cfg, leg_joint_names(legs.n_legs, legs.dof)).reference(np.arange(n) * dt)
    x, _ = forward(LegGeometry.from_config(legs), q[:, 0::2], q[:, 1::2])
    centre = np.empty_like(x)
    centre[0] = x[0]
    for k in range(1, n):
        centre[k] = centre[k - 1] + w_centre * (x[k] - centre[k - 1])
    stride = x - centre
    shift = leg_sides(legs.n_legs) * steer[:, None] * stride
    return {"error": error, "rate": rate, "steer": steer, "stride": stride, "shift": shift}, q


def test_the_term_replayed_from_the_saved_files(tmp_path):
    """From result.npz alone, sampled at every step, on walk_flat.toml's open-loop trot held to a
    heading 20 deg to its left: the errors, rates, steers, strides and moves are the documented
    rules' of the saved trunk orientations and the gait's references, the references are the
    gait's with each foot moved back by its shift through numpy's kinematics, and the free body's
    balance closes with the saved forces."""
    cfg = legsim.load_config(
        "examples/walk_flat.toml",
        [
            "simulation.progress=false",
            "simulation.duration=2.0",
            "simulation.record_interval=0.0005",
            *OPEN_LOOP,
            HEADING,
            "control.feedback.heading.target_deg=20",
        ],
    )
    legsim.simulate(cfg).save(tmp_path)
    r = legsim.Result.load(tmp_path)
    s, cfg = r.signals, r.config()
    assert r.status == "ok"
    mine, q = replay(cfg, s)
    p = cfg.control.feedback.heading
    for name in ("error", "rate", "steer", "stride", "shift"):
        np.testing.assert_allclose(s[f"heading_{name}"], mine[name], atol=1e-9, err_msg=name)
    assert np.abs(s["heading_steer"]).max() == pytest.approx(p.max_steer)  # (it steered, to its bound)
    geom = LegGeometry.from_config(cfg.robot.legs)
    x0, z0 = forward(geom, q[:, 0::2], q[:, 1::2])
    x1, z1 = forward(geom, s["joint_ref"][:, 0::2], s["joint_ref"][:, 1::2])
    np.testing.assert_allclose(x1, x0 - s["heading_shift"], atol=1e-12)
    np.testing.assert_allclose(z1, z0, atol=1e-12)
    assert np.abs(free_body_balance(r, cfg)).max() < 1e-9  # N s: nothing acted that the file misses


@pytest.mark.parametrize("target", [15.0, -15.0])
def test_the_trunk_turns_to_its_target_heading(target):
    """walk_flat.toml's open-loop trot told to hold a heading 15 deg left (or right) of its start:
    over its last 2 s of 6 the trunk's mean heading is within 5 deg of the target; without the
    term it stays within 5 deg of its start."""
    over = ["simulation.progress=false", "simulation.duration=6.0", *OPEN_LOOP]
    on = legsim.simulate(
        legsim.load_config("examples/walk_flat.toml", [*over, HEADING, f"control.feedback.heading.target_deg={target}"])
    )
    off = legsim.simulate(
        legsim.load_config("examples/walk_flat.toml", [*over, "control.feedback.heading.enabled=false"])
    )
    late = on.signals["time"] > 4.0
    assert on.status == "ok" and off.status == "ok"
    assert abs(np.degrees(yaw(on.signals["base_quat"])[late]).mean() - target) < 5.0
    assert abs(np.degrees(yaw(off.signals["base_quat"])[late]).mean()) < 5.0


def test_the_heading_is_refused_where_it_cannot_act():
    cfg = legsim.load_config("examples/mjcf_quadruped.toml", [HEADING, "simulation.progress=false"])
    with pytest.raises(ConfigError, match=r"control\.feedback\.heading\.enabled = true needs legsim's own legs"):
        legsim.simulate(cfg)
    with pytest.raises(ConfigError, match=r"control\.feedback\.heading\.max_steer: .*less than 1"):
        legsim.load_config(None, ["control.feedback.heading.max_steer=1.5"])


def test_a_heading_run_draws_its_error_and_steer():
    over = ["simulation.progress=false", "simulation.duration=0.6", HEADING]
    r = legsim.simulate(legsim.load_config(None, over))
    axes = r.plot()["feedback"].axes
    assert [ax.get_ylabel() for ax in axes] == ["heading"]
    lines = axes[0].get_lines()
    assert lines[0].get_ydata() == pytest.approx(np.degrees(r.signals["heading_error"]))
    assert lines[1].get_ydata() == pytest.approx(100 * r.signals["heading_steer"])
