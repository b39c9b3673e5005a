"""Every entry point runs through the one run core: the same run gives the same status, message and
figures from legsim.simulate, a run stepped in parts (the viewer's hook), a sweep point and the
Gymnasium environment (residual actions of zero replay the configuration's gait)."""

import numpy as np
import pytest

import legsim
from legsim.config import config_to_toml
from legsim.gym import QuadrupedEnv
from legsim.studies.sweep import run_point

FIGURES = (
    "status",
    "error",
    "fell_at_s",
    "diverged_at_s",
    "distance_m",
    "peak_joint_torque_Nm",
    "contact_resteps",
    "energy_created_J",
)

CASES = {
    "a fall": ("examples/paper_quadruped_looptune.toml", ["simulation.duration=1"]),
    "a divergence": (
        "examples/paper_quadruped.toml",
        [
            "simulation.duration=0.4",
            "simulation.integrator=euler",
            "simulation.resolution_check=false",
            "ground.soil.normal_stiffness=5e7",
            "ground.soil.tangential_stiffness=5e7",
        ],
    ),
}


def episode(cfg: legsim.Config) -> dict:
    """The Gymnasium episode of zero residuals on the configuration's gait: its last step's info."""
    env = QuadrupedEnv(
        cfg,
        action="residual",
        reset_noise=0.0,
        episode_time=cfg.simulation.duration,
        control_interval=cfg.simulation.record_interval,
        normalize_actions=False,
    )
    env.reset(seed=0)
    zero = np.zeros(env.robot.n_joints)
    while True:
        _, _, terminated, truncated, info = env.step(zero)
        if terminated or truncated:
            return info


@pytest.mark.parametrize("case", CASES)
def test_every_entry_point_gives_the_same_status_message_and_figures(case):
    path, over = CASES[case]
    cfg = legsim.load_config(path, ["simulation.progress=false", *over])
    one = legsim.simulate(cfg).summary
    parts = legsim.Simulation(cfg).run(hook=lambda d: True).summary  # (the live viewer's path)
    point = run_point(config_to_toml(cfg), {})
    assert one["status"] == {"a fall": "fell", "a divergence": "diverged"}[case]
    for key in FIGURES:
        assert parts[key] == one[key], key
        assert point[key] == one[key], key
    info = episode(cfg)
    if case == "a divergence":
        assert info["status"] == "diverged" and info["error"] == one["error"]
    else:  # an episode ends at the fall; the run goes on for fall.stop_after
        assert info["status"] == "fell" and info["time"] == pytest.approx(one["fell_at_s"], abs=0.01)


def test_an_unresolved_soil_is_the_same_message_everywhere():
    cfg = legsim.load_config(
        "examples/paper_quadruped.toml", ["simulation.progress=false", "ground.soil.normal_stiffness=1e9"]
    )
    one = legsim.simulate(cfg).summary
    assert one["status"] == "unresolved" and "normal_stiffness" in one["error"]
    point = run_point(config_to_toml(cfg), {})
    assert point["status"] == "unresolved" and point["error"] == one["error"]
    with pytest.raises(legsim.ConfigError) as e:
        QuadrupedEnv(cfg, normalize_actions=False)
    assert str(e.value) == one["error"]


def test_sweep_points_reuse_the_model_where_it_is_the_same():
    """A worker builds a model once for points that change only values outside it (soil, gait); a
    contact constant or a gain is part of the model (model_key), so it gets its own."""
    from legsim.studies import sweep

    sweep._MODELS.clear()
    base = legsim.load_config(
        "examples/paper_quadruped.toml", ["simulation.progress=false", "simulation.duration=0.05"]
    )
    toml = config_to_toml(base)
    a = run_point(toml, {"ground.soil.normal_stiffness": 1.0e6})
    b = run_point(toml, {"gait.trot.frequency": 1.5})
    assert len(sweep._MODELS) == 1
    run_point(toml, {"ground.contact_timeconst": 0.05})
    run_point(toml, {"control.hip.kp": 500.0})
    assert len(sweep._MODELS) == 3
    fresh = legsim.simulate(
        legsim.load_config(
            "examples/paper_quadruped.toml",
            ["simulation.progress=false", "simulation.duration=0.05", "ground.soil.normal_stiffness=1e6"],
        )
    ).summary
    assert a["distance_m"] == fresh["distance_m"] and a["peak_joint_torque_Nm"] == fresh["peak_joint_torque_Nm"]
    assert b["status"] == "ok"


def test_inverse_dynamics_and_the_vector_environment_report_the_runs_own_outcome():
    """legsim inverse of a diverging run raises the run's own error; the vector environment's
    episodes end as the single environment's do (the same run core underneath)."""
    from legsim.gym import QuadrupedVectorEnv

    path, over = CASES["a divergence"]
    cfg = legsim.load_config(path, ["simulation.progress=false", *over])
    one = legsim.simulate(cfg).summary
    with pytest.raises(legsim.SimulationDiverged) as e:
        legsim.inverse_dynamics(cfg, "simulated")
    assert str(e.value) == one["error"]  # (its run records every step: the checks are at the same steps)
    single = episode(cfg)
    envs = QuadrupedVectorEnv(
        normalize_actions=False,
        num_envs=2,
        threads=2,
        config=cfg,
        action="residual",
        reset_noise=0.0,
        episode_time=cfg.simulation.duration,
        control_interval=cfg.simulation.record_interval,
    )
    envs.reset(seed=0)
    zero = np.zeros((2, envs.envs[0].robot.n_joints))
    while True:
        _, _, terminated, truncated, info = envs.step(zero)
        if terminated.all():
            break
    assert list(info["status"]) == [single["status"]] * 2 and list(info["error"]) == [single["error"]] * 2
    envs.close()
