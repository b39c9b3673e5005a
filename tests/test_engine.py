"""The compiled engine steps exactly what the Python loop steps, and records what acted during the run."""

import numpy as np
import pytest

import legsim
from legsim.physics.simulation import Simulation

CASES = {
    "paper trot": ("examples/paper_quadruped.toml", ["simulation.duration=1"]),
    "saturated trot (coupled solve)": ("examples/paper_quadruped.toml",
                                       ["simulation.duration=1", "ground.soil.tangential_limit=[-100, 100]"]),
    "Coulomb trot": ("examples/paper_quadruped.toml", ["simulation.duration=1", "ground.soil.friction=0.5"]),
    "looptune fall, torque limits": ("examples/paper_quadruped_looptune.toml", ["simulation.duration=1"]),
    "implicitfast": ("examples/paper_quadruped.toml", ["simulation.duration=0.5", "simulation.integrator=implicitfast"]),
    "CPG walk to trot (offline references against the stepper)": ("examples/cpg_walk_trot.toml",
                                                                   ["simulation.duration=6"]),
    "slope with a Coulomb bound": ("examples/paper_quadruped.toml",
                                   ["simulation.duration=1", "ground.terrain.type='slope'", "ground.soil.friction=0.5"]),
    "steps (a riser met)": ("examples/paper_quadruped.toml", ["simulation.duration=2", "ground.terrain.type='steps'"]),
    "rough ground": ("examples/paper_quadruped.toml", ["simulation.duration=1", "ground.terrain.type='rough'"]),
}


@pytest.mark.parametrize("case", CASES)
def test_the_engine_is_the_python_loop_bit_for_bit(case):
    path, over = CASES[case]
    cfg = legsim.load_config(path, ["simulation.progress=false", *over])
    compiled = Simulation(cfg)
    assert compiled.uses_engine()
    looped = Simulation(cfg)
    looped.python_loop = True
    looped.step_gait = True  # a CPG without feedback: stepped at every step, as an online gait
    a, b = compiled.run(), looped.run()
    assert np.array_equal(a.state, b.state)
    for name in a.signals:
        if name == "foot_vel":  # the engine reads the soil actuators' velocity, the loop replays mj_objectVelocity
            np.testing.assert_allclose(a.signals[name], b.signals[name], rtol=0, atol=1e-12)
        else:
            assert np.array_equal(a.signals[name], b.signals[name]), name
    for key in ("status", "fell_at_s", "contact_resteps", "contact_inexact_steps", "contact_unresolved_impulse_Ns",
                "energy_created_J", "distance_m", "peak_joint_torque_Nm"):
        assert a.summary[key] == b.summary[key], key


def test_foot_velocity_is_the_derivative_of_the_foot_position(make_config):
    r = legsim.simulate(make_config("simulation.duration=1", "simulation.record_interval=0.0005"))
    h = r.time[1] - r.time[0]
    central = (r.foot_pos[2:] - r.foot_pos[:-2]) / (2 * h)
    error = np.abs(r.foot_vel[1:-1] - central)
    assert np.median(error) < 1e-3 * np.abs(central).max()


def test_the_saved_state_drops_its_zero_columns_and_loads_whole(make_config, tmp_path):
    r = legsim.simulate(make_config("simulation.duration=0.2"))
    r.save(tmp_path)
    with np.load(tmp_path / "result.npz") as z:
        stored, columns = z["state"], z["state_columns"]
    assert stored.shape[1] < r.state.shape[1] and np.all(np.any(stored != 0, axis=0))
    back = legsim.Result.load(tmp_path)
    assert np.array_equal(back.state, r.state)
    assert not list(tmp_path.glob(".*.tmp"))  # no temporary left behind


def test_a_ten_second_fall_and_lie_stays_stable():
    """The looptune robot falls and lies for 10 s on its knees and blocks, feet in the soil:
    the discrete step neither diverges nor creates energy."""
    cfg = legsim.load_config("examples/paper_quadruped_looptune.toml",
                             ["simulation.progress=false", "simulation.duration=10", "fall.stop_after=10"])
    r = legsim.simulate(cfg)
    assert r.status == "fell" and r.summary["duration_s"] == pytest.approx(10.0, abs=0.01)
    assert r.summary["mujoco_warnings"] == {}
    lying = r.time > 5.0
    speed = np.abs(np.diff(r.com_pos[lying], axis=0)).max() / (r.time[1] - r.time[0])
    assert speed < 0.05  # m/s: it lies (the gait still paddles the legs), no drift, no shaking
    assert np.ptp(r.com_pos[lying], axis=0).max() < 0.005
