"""The posture feedback (legsim.physics.feedback): its law against its equation, the term
recomputed from a run's saved files, a level trunk on a slope, and bad input.

With the term off (the default) every run is unchanged bit for bit: the core's saved results
(tests/test_engine.py, tests/data/core_reference) are those of runs without it."""

import math

import numpy as np
import pytest

import legsim
from legsim.errors import ConfigError
from legsim.physics.feedback import (
    D_HEIGHT,
    D_TILT,
    FILTER,
    G_HEIGHT,
    G_TILT,
    GAINS,
    I_HEIGHT,
    I_TILT,
    MAX_EXTENSION,
    extend_leg,
    filter_weight,
    posture_extension,
)
from legsim.robots.kinematics import LegGeometry, forward

SLOPE = ["ground.terrain.type='slope'", "ground.terrain.slope_deg=10"]
POSTURE = "control.feedback.posture.enabled=true"


def gains(g_t=1.0, d_t=0.05, i_t=5.0, g_h=0.5, d_h=0.02, i_h=2.0, bound=0.05, weight=0.05):
    g = np.zeros(GAINS)
    g[G_TILT], g[D_TILT], g[I_TILT], g[G_HEIGHT], g[D_HEIGHT], g[I_HEIGHT] = g_t, d_t, i_t, g_h, d_h, i_h
    g[MAX_EXTENSION], g[FILTER] = bound, weight
    return g


def test_the_law_is_its_equation():
    rng = np.random.default_rng(1)
    for _ in range(200):
        z, rate, integral, error, h_rate, h_int = rng.normal(0.0, 0.02, 6)
        g = gains(*rng.uniform(0.0, 3.0, 6), bound=0.03)
        s = (
            -g[G_TILT] * z
            - g[D_TILT] * rate
            - g[I_TILT] * integral
            + g[G_HEIGHT] * error
            - g[D_HEIGHT] * h_rate
            + g[I_HEIGHT] * h_int
        )
        assert posture_extension(z, rate, integral, error, h_rate, h_int, g) == pytest.approx(
            min(max(s, -0.03), 0.03), abs=1e-15
        )
    assert filter_weight(0.001, 0.009) == pytest.approx(0.1)


@pytest.mark.parametrize("knee", ["forward", "backward"])
def test_a_leg_extends_along_its_hips_axis(knee):
    """The new angles put the foot the extension further down, x unchanged (numpy's kinematics)."""
    geom = LegGeometry(0.2, 0.2, knee)
    sign = -1.0 if knee == "forward" else 1.0
    for hip, bend, s in [(0.5, 0.9, 0.02), (0.2, 0.6, -0.03), (-0.3, 1.2, 0.04), (0.1, 0.3, 0.0)]:
        k = sign * bend
        h2, k2 = extend_leg(0.2, 0.2, sign, hip, k, s)
        x0, z0 = forward(geom, hip, k)
        x1, z1 = forward(geom, h2, k2)
        assert x1 == pytest.approx(x0, abs=1e-12) and z1 == pytest.approx(z0 - s, abs=1e-12)
        assert np.sign(k2) == sign or k2 == 0.0
    h2, k2 = extend_leg(0.2, 0.2, -1.0, 0.0, -0.1, 0.05)  # beyond reach: 0.1 % short of the stretched leg
    x1, z1 = forward(geom, h2, k2)
    assert math.hypot(x1, z1) == pytest.approx(0.999 * 0.4, rel=1e-12)


@pytest.fixture(scope="module")
def slope_runs():
    """0.6 s of the paper trot up 10 degrees sampled at every step, with the posture term and without."""
    over = ["simulation.duration=0.6", "simulation.record_interval=0.0005", *SLOPE]
    on = legsim.simulate(legsim.load_config(None, ["simulation.progress=false", *over, POSTURE]))
    off = legsim.simulate(legsim.load_config(None, ["simulation.progress=false", *over]))
    return on, off


def test_the_term_recomputed_from_the_saved_files(slope_runs, tmp_path):
    """From result.npz alone: the measurements from the recorded kinematics, the extensions
    their law, and the references the gait's moved by them through numpy's kinematics."""
    on, off = slope_runs
    on.save(tmp_path)
    r = legsim.Result.load(tmp_path)
    assert r.status == "ok"
    assert_posture_from_files(r)
    s = r.signals
    assert np.abs(s["posture_extension"]).max() > 1e-3  # (the term acted)
    # the gait's references (a table: the same without the term) moved by the extensions
    geom = LegGeometry.from_config(r.config().robot.legs)
    gait = off.signals["joint_ref"]
    x0, z0 = forward(geom, gait[:, 0::2], gait[:, 1::2])
    x1, z1 = forward(geom, s["joint_ref"][:, 0::2], s["joint_ref"][:, 1::2])
    np.testing.assert_allclose(x1, x0, atol=1e-12)
    np.testing.assert_allclose(z1, z0 - s["posture_extension"], atol=1e-12)


def assert_posture_from_files(r) -> None:
    """The posture term of a run saved with a sample at every step, from its files alone: the
    hips' heights above their mean from the recorded hips, the trunk's height error against its
    reference (the configured one, or the first sample's), both rates filtered as documented,
    the integrals wound to the extension's bound, and each extension the law of them."""
    cfg = r.config()
    p, dt = cfg.control.feedback.posture, cfg.simulation.timestep
    s = r.signals
    hip_z = s["hip_pos"][..., 2]
    tilt = hip_z - hip_z.mean(axis=1, keepdims=True)
    np.testing.assert_allclose(s["posture_tilt"], tilt, atol=1e-12)
    a = dt / (p.rate_filter + dt)
    bound = p.max_extension
    wind_tilt = bound / p.tilt_integral_gain if p.tilt_integral_gain > 0 else np.inf
    wind_height = bound / p.height_integral_gain if p.height_integral_gain > 0 else np.inf
    rate, integral = np.zeros(tilt.shape[1]), np.zeros(tilt.shape[1])
    h_rate = h_int = 0.0
    h_ref = s["trunk_height"][0] if p.height is None else p.height
    for k in range(len(s["time"])):
        h = s["trunk_height"][k]
        if k:
            rate = rate + a * ((tilt[k] - tilt[k - 1]) / dt - rate)
            h_rate = h_rate + a * ((h - s["trunk_height"][k - 1]) / dt - h_rate)
        integral = np.clip(integral + tilt[k] * dt, -wind_tilt, wind_tilt)
        error = h_ref - h
        h_int = float(np.clip(h_int + error * dt, -wind_height, wind_height))
        ext = np.clip(
            -p.tilt_gain * tilt[k]
            - p.tilt_rate_gain * rate
            - p.tilt_integral_gain * integral
            + p.height_gain * error
            - p.height_rate_gain * h_rate
            + p.height_integral_gain * h_int,
            -bound,
            bound,
        )
        scale = 1.0 + max(
            p.tilt_gain,
            p.tilt_rate_gain,
            p.tilt_integral_gain,
            p.height_gain,
            p.height_rate_gain,
            p.height_integral_gain,
        )
        np.testing.assert_allclose(s["posture_tilt_rate"][k], rate, atol=1e-9, rtol=1e-9)
        np.testing.assert_allclose(s["posture_tilt_integral"][k], integral, atol=1e-12)
        assert s["posture_height_error"][k] == pytest.approx(error, abs=1e-12)
        assert s["posture_height_rate"][k] == pytest.approx(h_rate, abs=1e-9)
        assert s["posture_height_integral"][k] == pytest.approx(h_int, abs=1e-12)
        np.testing.assert_allclose(s["posture_extension"][k], ext, atol=1e-9 * scale)


def trunk_pitch(result) -> np.ndarray:
    """Block 1's nose-up angle, rad, from its recorded quaternion (w, x, y, z)."""
    w, x, y, z = result.signals["base_quat"].T
    return np.arcsin(np.clip(2.0 * (x * z - w * y), -1.0, 1.0))  # the x axis's world z


def test_the_trunk_stays_level_on_a_slope():
    over = ["simulation.duration=3.0", *SLOPE]
    on = legsim.simulate(legsim.load_config(None, ["simulation.progress=false", *over, POSTURE]))
    off = legsim.simulate(legsim.load_config(None, ["simulation.progress=false", *over]))
    late = on.signals["time"] > 1.5
    pitch_on, pitch_off = np.degrees(trunk_pitch(on)[late]).mean(), np.degrees(trunk_pitch(off)[late]).mean()
    assert on.status == "ok"
    assert abs(pitch_on) < 2.0, pitch_on
    assert abs(pitch_off) > 2.0, pitch_off


def test_an_imported_robot_is_refused_with_the_field(make_config):
    from pathlib import Path

    example = Path(__file__).resolve().parents[1] / "examples" / "mjcf_quadruped.toml"
    with pytest.raises(ConfigError, match="control.feedback.posture.enabled"):
        legsim.simulate(legsim.load_config(example, ["simulation.progress=false", "simulation.duration=0.01", POSTURE]))


def test_a_posture_run_shows_the_law_and_the_momentum_balance_in_its_files(tmp_path):
    """Through the CLI, on flat ground: from the saved files alone every step's soil force is
    equations (1)-(2) and the impulses close the centre of mass's momentum with the term on (and,
    to rounding, the free body's balance MuJoCo integrates: tests/test_contact.py's
    free_body_balance)."""
    from test_contact import assert_the_files_show_the_law, free_body_balance, momentum_residual
    from typer.testing import CliRunner

    from legsim.cli import app

    out = tmp_path / "run"
    res = CliRunner().invoke(
        app,
        [
            "run",
            "examples/paper_quadruped.toml",
            "--out",
            str(out),
            "--set",
            POSTURE,
            "--set",
            "simulation.duration=1",
            "--set",
            "simulation.record_interval=0.0005",
        ],
    )
    assert res.exit_code == 0, res.output
    r, cfg, obeys = assert_the_files_show_the_law(out)
    assert obeys.sum() > 1000 and np.abs(r.posture_extension).max() > 1e-3
    residual = momentum_residual(r, cfg)
    assert np.abs(residual).max() < 3e-3  # N s per interval (as for the open-loop trot)
    # the balance MuJoCo integrates, without that kinematic remainder: to rounding
    assert np.abs(free_body_balance(r, cfg)).max() < 1e-9
    assert np.abs(residual.sum(axis=0)).max() < 1e-2  # N s over 1 s


def test_the_cli_refuses_an_imported_robot_with_the_field_and_exit_2(tmp_path):
    from typer.testing import CliRunner

    from legsim.cli import app

    res = CliRunner().invoke(
        app,
        [
            "run",
            "examples/mjcf_quadruped.toml",
            "--out",
            str(tmp_path / "run"),
            "--set",
            POSTURE,
            "--set",
            "simulation.duration=0.01",
        ],
    )
    assert res.exit_code == 2
    assert (
        'control.feedback.posture.enabled = true needs legsim\'s own legs (robot.source = "builtin"), not '
        'robot.source = "mjcf": set it false for this robot' in res.output
    )
    assert "Traceback" not in res.output


@pytest.mark.parametrize("lean_filter", [0.0, 0.2])
def test_the_lean_recomputed_from_the_saved_files(tmp_path, lean_filter):
    """lean_gain on a 10 degree slope, sampled at every step: from result.npz alone each foot's
    retraction is gain * -z tan(pitch) (z its planned height below the hip from the gait's
    references, pitch block 1's from its saved quaternion: its sine as measured, or passed
    through the first-order filter of time constant lean_filter from its first value), and the
    references are the gait's with each foot moved back by it and down by the extension (numpy's
    kinematics)."""
    from legsim.gaits.registry import make_gait
    from legsim.robots.kinematics import leg_joint_names

    over = [
        "simulation.progress=false",
        "simulation.duration=0.6",
        "simulation.record_interval=0.0005",
        *SLOPE,
        POSTURE,
        "control.feedback.posture.lean_gain=0.8",
        f"control.feedback.posture.lean_filter={lean_filter}",
    ]
    legsim.simulate(legsim.load_config(None, over)).save(tmp_path)
    r = legsim.Result.load(tmp_path)
    assert r.status == "ok"
    cfg, s = r.config(), r.signals
    legs = cfg.robot.legs
    q, _ = make_gait(cfg, leg_joint_names(legs.n_legs, legs.dof)).reference(
        np.arange(len(s["time"])) * cfg.simulation.timestep
    )
    z = -legs.upper_length * np.cos(q[:, 0::2]) - legs.lower_length * np.cos(q[:, 0::2] + q[:, 1::2])
    w, x, y, zq = s["base_quat"].T
    sin_pitch = 2.0 * (x * zq - w * y)  # block 1's x axis's world z (MuJoCo's xmat[6]): the nose-up pitch's sine
    if lean_filter > 0.0:
        dt = cfg.simulation.timestep
        weight, measured = dt / (lean_filter + dt), sin_pitch.copy()
        for k in range(1, len(sin_pitch)):
            sin_pitch[k] = sin_pitch[k - 1] + weight * (measured[k] - sin_pitch[k - 1])
    lean = 0.8 * -z * (sin_pitch / np.sqrt(1.0 - sin_pitch**2))[:, None]
    np.testing.assert_allclose(s["posture_lean"], lean, atol=1e-12)
    assert np.abs(s["posture_lean"]).max() > 0.01  # (it acted: the trunk pitches on the slope at first)
    geom = LegGeometry.from_config(legs)
    x0, z0 = forward(geom, q[:, 0::2], q[:, 1::2])
    x1, z1 = forward(geom, s["joint_ref"][:, 0::2], s["joint_ref"][:, 1::2])
    np.testing.assert_allclose(x1, x0 - s["posture_lean"], atol=1e-12)
    np.testing.assert_allclose(z1, z0 - s["posture_extension"], atol=1e-12)
