"""Whole-model physics against closed forms: equilibrium, free fall, energy, convergence."""

import mujoco
import numpy as np
import pytest

import legsim

G = 9.81


def test_standing_equilibrium_the_ground_carries_the_weight(make_config):
    cfg = make_config("gait.type=stand", "simulation.duration=3.0")
    r = legsim.simulate(cfg)
    assert r.status == "ok"
    late = r.time > 2.5
    total = r.foot_force[late, :, 2].sum(axis=1).mean()
    weight = r.summary["total_mass_kg"] * G
    assert total == pytest.approx(weight, rel=5e-3)
    assert np.all(r.contact[late])
    assert 0 < r.foot_penetration[late].max() < 1e-3  # sinks a fraction of a mm


def test_free_fall_without_ground_matches_g(make_config):
    cfg = make_config(
        "gait.type=stand",
        "simulation.ground=false",
        "simulation.duration=0.5",
        "simulation.record_interval=0.001",
        "fall.min_height=0",
        "fall.stop_after=10",
    )
    r = legsim.simulate(cfg)
    z = r.com_pos[:, 2]
    dt = 0.001
    acc = np.diff(z, 2) / dt**2  # internal forces cannot move the centre of mass
    np.testing.assert_allclose(acc, -G, rtol=0, atol=1e-6)
    np.testing.assert_allclose(np.diff(r.com_pos[:, :2], axis=0), 0.0, atol=1e-12)
    assert np.all(r.foot_force == 0)


def test_passive_robot_conserves_energy(make_config):
    """No damping, actuators or contact: total energy stays within 0.1 % of the kinetic scale."""
    cfg = make_config(
        "simulation.ground=false",
        "robot.body.spine.damping=0",
        "robot.body.spine.range=[-3,3]",
        "control.hip.kp=0",
        "control.hip.kd=0",
        "control.knee.kp=0",
        "control.knee.kd=0",
        "simulation.integrator=euler",
        "simulation.timestep=0.0001",
    )
    m = legsim.build_model(cfg).model
    m.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_ENERGY
    d = mujoco.MjData(m)
    d.qpos[2] = 1.0
    rng = np.random.default_rng(3)
    d.qvel[:] = rng.normal(0, 1.0, m.nv)
    mujoco.mj_forward(m, d)
    e0 = d.energy.sum()
    kinetic0 = d.energy[1]
    drift = []
    for _ in range(5000):  # 0.5 s
        mujoco.mj_step(m, d)
        drift.append(d.energy.sum() - e0)
    assert kinetic0 > 1.0
    assert np.abs(drift).max() < 1e-3 * kinetic0


def test_results_converge_as_the_time_step_halves(make_config):
    """Dropped from 5 mm, the settled height converges at first order."""
    heights = {}
    for dt in (0.002, 0.001, 0.0005, 0.00025, 0.000125):
        cfg = make_config(
            "gait.type=stand",
            "simulation.duration=0.4",
            f"simulation.timestep={dt}",
            "simulation.record_interval=0.002",
            "simulation.initial_clearance=0.005",
            "simulation.resolution_check=false",
        )
        r = legsim.simulate(cfg)
        heights[dt] = r.trunk_height[r.time <= 0.2 + 1e-9][-1]
    ref = heights[0.000125]
    errors = [abs(heights[dt] - ref) for dt in (0.002, 0.001, 0.0005)]
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 0.6 * errors[1] and errors[1] < 0.6 * errors[0]


def test_two_identical_runs_are_bit_identical(make_config):
    cfg = make_config("simulation.duration=1.5")
    a, b = legsim.simulate(cfg), legsim.simulate(cfg)
    for k in a.signals:
        assert np.array_equal(a.signals[k], b.signals[k]), k
    assert np.array_equal(a.state, b.state)


@pytest.mark.parametrize("gait", ["stand", "trot"])
def test_stiff_soil_2e6_at_1ms_stays_stable_and_forces_are_the_law(make_config, gait):
    """All soil constants at 2e6 at a 1 ms step (past the resolution check, run anyway): stable."""
    from test_contact import recompute_law

    soil = [
        f"ground.soil.{k}=2e6"
        for k in ("tangential_stiffness", "tangential_damping", "normal_stiffness", "normal_damping")
    ]
    cfg = make_config(
        f"gait.type={gait}",
        "simulation.duration=3",
        "simulation.timestep=0.001",
        "simulation.record_interval=0.001",
        "simulation.resolution_check=false",
        *soil,
    )
    sim = legsim.Simulation(cfg)
    r = sim.run()
    assert r.status == "ok", r.summary
    assert np.isfinite(r.foot_force).all()
    expected = recompute_law(r, sim.soil, 0.001)
    exact = r.soil_exact
    np.testing.assert_allclose(r.foot_force_step[exact], expected[exact], rtol=0, atol=1e-6 * np.abs(expected).max())
    assert np.abs(r.foot_force).max() < 10 * r.summary["total_mass_kg"] * G  # no phantom touchdown spikes
    if gait == "trot":
        assert r.summary["distance_m"] > 0.3
        assert r.contact.any(axis=0).all() and (~r.contact).any(axis=0).all()  # every foot steps


def test_divergence_is_reported_with_time_and_hint_and_keeps_the_data(make_config, tmp_path):
    cfg = make_config(
        "simulation.integrator=euler",
        "simulation.timestep=0.005",
        "simulation.record_interval=0.005",
        "robot.body.spine.stiffness=1e7",
        "ground.soil.normal_stiffness=1e4",
        "ground.soil.tangential_stiffness=1e4",
    )
    r = legsim.simulate(cfg)
    assert r.status == "diverged"
    assert isinstance(r.error, legsim.SimulationDiverged)
    assert "simulation diverged at t = " in str(r.error) and "Try a smaller simulation.timestep" in str(r.error)
    assert r.summary["diverged_at_s"] == pytest.approx(r.error.time)
    assert r.time.size > 0 and np.isfinite(r.com_pos).all()
    assert r.time[-1] <= r.error.time
    r.save(tmp_path)
    assert legsim.Result.load(tmp_path).summary["status"] == "diverged"
