"""PD tuning (design law, linearisation, the paper's looptune story) and inverse dynamics."""

import math

import numpy as np
import pytest
from typer.testing import CliRunner

import legsim
from legsim.analysis.inverse import inverse_dynamics
from legsim.analysis.tune import design_gains, linearize_joints, tune
from legsim.cli import app


def leg_mass_matrix(cfg, hip, knee):
    """Closed-form mass matrix of one two-cylinder leg on a fixed hip."""
    legs = cfg.robot.legs
    r, L1, L2 = legs.radius, legs.upper_length, legs.lower_length
    m1, m2 = legs.density * math.pi * r * r * L1, legs.density * math.pi * r * r * L2
    I1, I2 = m1 * (3 * r * r + L1 * L1) / 12, m2 * (3 * r * r + L2 * L2) / 12
    c = math.cos(knee)
    M11 = I1 + m1 * (L1 / 2) ** 2 + I2 + m2 * (L1**2 + (L2 / 2) ** 2 + L1 * L2 * c)
    M12 = I2 + m2 * ((L2 / 2) ** 2 + L1 * (L2 / 2) * c)
    M22 = I2 + m2 * (L2 / 2) ** 2
    return np.array([[M11, M12], [M12, M22]]), (m1, m2, L1, L2)


def test_design_meets_the_specification():
    inertia, k, hold = np.array([0.03, 0.005]), np.array([0.5, -0.2]), np.array([0.0, 0.0])
    kp, kd = design_gains(inertia, k, hold, bandwidth_hz=8.0, damping_ratio=0.7, max_error=0.05, load_factor=2)
    for j in range(2):
        poles = np.roots([inertia[j], kd[j], kp[j] + k[j]])
        wn = math.sqrt(np.prod(np.abs(poles)))
        assert wn == pytest.approx(2 * math.pi * 8.0, rel=1e-9)
    # the load rule: with a large holding torque the static error under n_legs/2 times it is max_error
    kp2, _ = design_gains(inertia, k, np.array([10.0, 20.0]), 1.0, 1.0, 0.05, 2.0)
    assert kp2 == pytest.approx([2 * 10 / 0.05, 2 * 20 / 0.05])


def test_linearisation_gives_the_leg_inertia(make_config):
    cfg = make_config("gait.type=stand")
    plant = linearize_joints(cfg)
    hip, knee = legsim.gaits.base.nominal_posture(cfg.gait.posture, cfg.robot.legs)
    M, _ = leg_mass_matrix(cfg, hip, knee)
    det = np.linalg.det(M)
    # leg 1 hangs from block 1, which is welded: its joints see the two-link leg alone
    assert plant.inertia[0] == pytest.approx(det / M[1, 1], rel=2e-3)  # hip, knee free
    assert plant.inertia[1] == pytest.approx(det / M[0, 0], rel=2e-3)  # knee, hip free
    # standing: the knees carry the weight, the holding torques add up to a plausible share
    assert np.all(np.abs(plant.hold_torque[1::2]) > np.abs(plant.hold_torque[0::2]))


def test_tuning_rescues_the_looptune_gains():
    cfg = legsim.load_config(
        "examples/paper_quadruped_looptune.toml", ["simulation.progress=false", "simulation.duration=3"]
    )
    seen = []
    res = tune(cfg, evaluations=10, progress=lambda ev, i: seen.append(i))
    assert res.before.status == "fell"  # the paper's looptune gains: the robot falls forward
    assert res.best.status == "ok" and res.best.distance_m > 0.5
    assert res.best.cost < res.design.cost or res.design.status == "ok"
    assert seen == list(range(1, len(res.history) + 1)) and len(res.history) <= 12
    tuned = legsim.simulate(res.config)
    assert tuned.status == "ok"
    assert tuned.summary["peak_joint_torque_Nm"] <= cfg.control.knee.torque_limit + 1e-9


def test_tune_command_writes_a_runnable_config(tmp_path):
    out = tmp_path / "tuned.toml"
    res = CliRunner().invoke(
        app,
        [
            "tune",
            "examples/paper_quadruped_looptune.toml",
            "--evaluations",
            "6",
            "--set",
            "simulation.duration=2",
            "--out",
            str(out),
        ],
    )
    assert res.exit_code == 0, res.output
    assert "before" in res.output and "tuned" in res.output and "walks" in res.output
    cfg = legsim.load_config(out)
    assert cfg.control.hip.kp > 10 and legsim.simulate(cfg).status == "ok"


@pytest.mark.parametrize("integrator", ["implicitfast", "discrete"])
def test_inverse_dynamics_reproduces_the_acted_torques(make_config, integrator):
    """Newton's law on the saved states, minus the acted soil forces, gives the recorded joint torque."""
    tol = 1e-6  # the iterative solve of the discrete step (model tolerance 1e-11)
    cfg = make_config(f"simulation.integrator={integrator}", "simulation.duration=2")
    res = inverse_dynamics(cfg, "simulated")
    peak = np.abs(res.applied).max()
    assert peak > 20  # a real load: the robot trots
    assert np.abs(res.torque - res.applied).max() < tol * peak


def test_fixed_base_inverse_of_a_held_posture_is_the_gravity_torque(make_config):
    cfg = make_config("gait.type=stand", "simulation.duration=0.1")
    res = inverse_dynamics(cfg, "fixed-base")
    hip, knee = legsim.gaits.base.nominal_posture(cfg.gait.posture, cfg.robot.legs)
    _, (m1, m2, L1, L2) = leg_mass_matrix(cfg, hip, knee)
    g = 9.81
    knee_t = m2 * g * (L2 / 2) * math.sin(hip + knee)
    hip_t = m1 * g * (L1 / 2) * math.sin(hip) + m2 * g * (L1 * math.sin(hip) + (L2 / 2) * math.sin(hip + knee))
    # hinges about -y, angle + = distal end forward: gravity pulls the end back down
    assert res.torque[:, 0] == pytest.approx(np.full(res.time.size, hip_t), rel=1e-9)
    assert res.torque[:, 1] == pytest.approx(np.full(res.time.size, knee_t), rel=1e-9)
    assert np.abs(res.power).max() == 0


def test_inverse_and_metrics_commands(tmp_path):
    r = CliRunner().invoke(
        app,
        [
            "inverse",
            "examples/paper_quadruped.toml",
            "--set",
            "simulation.duration=1",
            "--mode",
            "fixed-base",
            "--out",
            str(tmp_path / "inv"),
        ],
    )
    assert r.exit_code == 0, r.output
    assert "hip_1" in r.output and (tmp_path / "inv" / "inverse.csv").read_text().startswith("joint,peak_torque_Nm")
    r = CliRunner().invoke(app, ["inverse", "examples/paper_quadruped.toml", "--mode", "free"])
    assert r.exit_code == 2 and "choose simulated or fixed-base" in r.output
    run = CliRunner().invoke(
        app, ["run", "examples/paper_quadruped.toml", "--set", "simulation.duration=2", "--out", str(tmp_path / "run")]
    )
    assert run.exit_code == 0
    r = CliRunner().invoke(app, ["metrics", str(tmp_path / "run")])
    assert r.exit_code == 0 and "energy_per_distance_Jpm" in r.output and "J/m" in r.output
    r = CliRunner().invoke(app, ["metrics", str(tmp_path / "run"), "--json"])
    assert '"cost_of_transport"' in r.output
