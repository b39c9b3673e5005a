"""The Gymnasium environment: the checker, random and held rollouts, the vector variant."""

from __future__ import annotations

from pathlib import Path

import gymnasium
import numpy as np
import pytest
from conftest import requires_rendering
from gymnasium.utils.env_checker import check_env

import legsim
import legsim.gym
from legsim.gym import ENV_ID, QuadrupedEnv

ROOT = Path(__file__).resolve().parents[1]
MJCF = ROOT / "examples" / "mjcf_quadruped.toml"


@pytest.mark.filterwarnings("error")
@pytest.mark.parametrize(
    "kwargs",
    [
        {},
        {"action": "torque"},
        {"action": "residual", "overrides": ["gait.type=cpg"]},
        {"config": str(MJCF), "reward": "speed_stability"},
    ],
)
def test_the_environment_passes_gymnasiums_checker_without_a_warning(kwargs):
    """The defaults: float32 actions in [-1, 1], bounded observations (any warning fails the test)."""
    env = gymnasium.make(ENV_ID, **kwargs)
    assert env.action_space.dtype == np.float32 and (env.action_space.low == -1).all()
    assert np.isfinite(env.observation_space.high).all()
    check_env(env.unwrapped)
    env.close()


def test_make_vec_in_every_mode_gives_the_same_first_steps():
    envs = {
        mode: gymnasium.make_vec(ENV_ID, num_envs=2, vectorization_mode=mode, reset_noise=0.0, episode_time=0.1)
        for mode in ("sync", "vector_entry_point")
    }
    first = {}
    for mode, env in envs.items():
        obs, _ = env.reset(seed=1)
        a = np.full(env.action_space.shape, 0.1, dtype=np.float32)
        first[mode] = [obs] + list(env.step(a)[:2])
        env.close()
    for a, b in zip(first["sync"], first["vector_entry_point"]):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)


def test_reward_terms_and_the_episode_summary_from_the_saved_signals():
    """Zero residuals on the CPG trot are legsim.simulate's run bit for bit: each step's reward terms are
    the saved signals' (the trunk's travel, the joints' power, its attitude), and the episode's summary is
    the run's figures."""
    overrides = [
        "gait.type=cpg",
        "simulation.duration=1.0",
        "simulation.progress=false",
        "simulation.record_interval=0.02",
    ]
    env = QuadrupedEnv(overrides=overrides, action="residual", reset_noise=0.0, episode_time=1.0, target_speed=0.2)
    env.reset(seed=0)
    terms, infos = [], []
    while True:
        _, reward, terminated, truncated, info = env.step(np.zeros(env.action_space.shape, dtype=np.float32))
        terms.append(info["reward_terms"])
        infos.append(info)
        weights = legsim.gym.REWARDS["locomotion"]
        assert reward == pytest.approx(sum(w * info["reward_terms"][k] for k, w in weights.items()), rel=1e-12)
        if terminated or truncated:
            break
    r = legsim.simulate(legsim.load_config(None, overrides))
    n = len(terms)
    x = r.base_pos[: n + 1, 0]  # at each interval's start, and the last one's end
    assert x[-1] == env.data.xpos[env.robot.block_bodies[0], 0]
    speed = np.diff(x) / 0.02
    np.testing.assert_allclose([t["forward_speed"] for t in terms], speed, atol=1e-9)
    np.testing.assert_allclose([t["speed_tracking"] for t in terms], np.exp(-((speed - 0.2) ** 2) / 0.25), atol=1e-9)
    weight = r.summary["total_mass_kg"] * 9.81
    power = np.abs(r.joint_power[:n]).sum(axis=1)
    np.testing.assert_allclose([t["energy"] for t in terms], -power / weight, rtol=1e-9)
    assert all(t["alive"] == 1.0 and t["fall"] == 0.0 for t in terms)
    summary = infos[-1]["summary"]
    assert "summary" not in infos[0] and summary["status"] == "ok" and not summary["fell"]
    assert summary["distance_m"] == pytest.approx(x[-1] - x[0], abs=1e-12)
    assert summary["duration_s"] == pytest.approx(1.0)
    assert summary["energy_J"] == pytest.approx(power.sum() * 0.02, rel=1e-9)
    assert summary["cost_of_transport"] == pytest.approx(summary["energy_J"] / (weight * summary["distance_m"]))


def test_a_fall_is_penalised_once_and_ends_the_episode():
    env = QuadrupedEnv(episode_time=5.0)
    env.reset(seed=3)
    env.action_space.seed(3)
    while True:
        _, reward, terminated, truncated, info = env.step(env.action_space.sample())
        if terminated or truncated:
            break
        assert info["reward_terms"]["fall"] == 0.0
    assert terminated and info["status"] == "fell" and info["reward_terms"]["fall"] == -1.0
    assert info["summary"]["fell"] and info["summary"]["status"] == "fell"


def test_a_random_rollout_ends_in_a_fall_with_finite_observations():
    env = gymnasium.make(ENV_ID, episode_time=5.0)
    obs, info = env.reset(seed=3)
    env.action_space.seed(3)
    steps, total = 0, 0.0
    while True:
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        steps += 1
        total += reward
        assert np.isfinite(obs).all() and env.observation_space.contains(obs)
        assert set(info["reward_terms"]) == {"forward_speed", "speed_tracking", "energy", "stability", "alive", "fall"}
        if terminated or truncated:
            break
    # random joint targets over the whole range throw the robot over within the episode
    assert terminated and info["status"] == "fell" and steps < 250
    with pytest.raises(RuntimeError, match="reset"):
        env.step(env.action_space.sample())


def test_holding_the_posture_stands_and_the_observation_is_the_state():
    env = QuadrupedEnv(normalize_actions=False, episode_time=1.0, reset_noise=0.0, reward="speed")
    obs, _ = env.reset(seed=0)
    J, L = env.robot.n_joints, env.robot.n_legs
    hold = obs[:J].copy()
    weight = env.robot.total_mass * env.config.simulation.gravity
    for _ in range(50):
        obs, reward, terminated, truncated, info = env.step(hold)
        assert not terminated
    assert truncated and info["status"] == "ok" and info["time"] == pytest.approx(1.0)
    d = env.data  # the state the observation describes
    np.testing.assert_array_equal(obs[:J], d.qpos[env.robot.joint_qpos])
    np.testing.assert_array_equal(obs[2 * J + 4], d.xpos[env.robot.block_bodies[0], 2])
    contacts, forces = obs[2 * J + 11 : 2 * J + 11 + L], obs[2 * J + 11 + L :].reshape(L, 3)
    assert (contacts == 1).all()
    # standing still: the feet carry the weight (the mean soil force over the last interval)
    assert forces[:, 2].sum() == pytest.approx(weight, rel=2e-3)
    assert abs(reward) < 1e-3  # no forward speed


def test_targets_move_the_joints_and_torques_act_directly():
    env = QuadrupedEnv(normalize_actions=False, reset_noise=0.0)
    obs, _ = env.reset(seed=0)
    J = env.robot.n_joints
    target = obs[:J].copy()
    target[0] += 0.2  # hip_1 forward
    for _ in range(10):
        obs, *_ = env.step(target)
    assert obs[0] - target[0] + 0.2 > 0.1  # it moved most of the way
    torque = QuadrupedEnv(normalize_actions=False, action="torque")
    assert torque.robot.gains.kp.max() == 0.0 and torque.action_space.high[0] == 100.0
    obs, _ = torque.reset(seed=0)
    h0 = obs[2 * J + 4]
    for _ in range(25):  # no torque: the legs fold and the trunk drops
        obs, reward, terminated, truncated, info = torque.step(np.zeros(J))
        if terminated:
            break
    assert info["status"] in ("ok", "fell") and obs[2 * J + 4] < h0 - 0.05


def test_the_vector_environment_equals_single_environments():
    vec = gymnasium.make_vec(
        ENV_ID, num_envs=3, vectorization_mode="vector_entry_point", episode_time=0.2, normalize_actions=False
    )
    singles = [QuadrupedEnv(normalize_actions=False, episode_time=0.2) for _ in range(3)]
    obs, _ = vec.reset(seed=10)
    for i, env in enumerate(singles):
        o, _ = env.reset(seed=10 + i)
        np.testing.assert_array_equal(obs[i], o)
    rng = np.random.default_rng(0)
    for step in range(12):  # past the end (10 steps): next-step autoreset
        a = rng.uniform(-0.2, 0.2, (3, singles[0].robot.n_joints)) + obs[:, : singles[0].robot.n_joints]
        obs, rewards, terminated, truncated, _ = vec.step(a)
        for i, env in enumerate(singles):
            if step == 10:
                o, _ = env.reset()
                r = 0.0
            else:
                o, r, *_ = env.step(a[i])
            if step < 10:
                np.testing.assert_array_equal(obs[i], o)
                assert rewards[i] == r
        if step == 9:
            assert truncated.all()
    vec.close()


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"action": "velocity"}, "choose target"),
        ({"reward": "fastest"}, "choose from locomotion, speed"),
        ({"reward": {"speed": 1.0}}, "reward term 'speed'"),
        ({"control_interval": 0.0003}, "whole number of simulation steps"),
        ({"overrides": ["simulation.ground=false"]}, "needs the ground"),
        ({"action": "torque", "overrides": ["control.knee.torque_limit=inf"]}, "finite torque limits"),
        ({"render_mode": "human"}, "choose None or 'rgb_array'"),
        ({"episode_time": 0.0}, r"episode_time \(0.0\) must be > 0"),
        ({"action": "residual", "residual_range": 0.0}, "residual_range = 0.0: must be > 0"),
        ({"overrides": ["ground.soil.normal_stiffness=1e9"]}, "normal_stiffness"),
        ({"reward": {"forward_speed": float("nan")}}, "reward weight 'forward_speed' = nan: weights must be finite"),
        ({"episode_time": float("nan")}, "episode_time = nan: must be a finite number"),
        ({"control_interval": float("inf")}, "control_interval = inf: must be a finite number"),
    ],
)
def test_bad_environment_arguments_are_config_errors(kwargs, message):
    with pytest.raises(legsim.ConfigError, match=message):
        QuadrupedEnv(**kwargs, normalize_actions=False)


@pytest.mark.parametrize("control", [[], ["control.hip.ki=200", "control.knee.derivative_filter=0.002"]])
def test_residual_actions_of_zero_are_the_configured_gait_bit_for_bit(control):
    """CPG + RL: a zero offset on the CPG trot steps the robot exactly as legsim.simulate does (the same
    run core, stateful controllers included)."""
    overrides = ["gait.type=cpg", "simulation.duration=1.0", "simulation.progress=false", *control]
    env = QuadrupedEnv(
        normalize_actions=False, overrides=overrides, action="residual", reset_noise=0.0, episode_time=1.0
    )
    obs, _ = env.reset(seed=0)
    J = env.robot.n_joints
    assert env.observation_space.shape == (2 * J + 11 + 4 * env.robot.n_legs + J,)
    for _ in range(50):
        obs, reward, terminated, truncated, info = env.step(np.zeros(J))
    assert truncated and info["status"] == "ok"
    r = legsim.simulate(legsim.load_config(None, overrides))
    np.testing.assert_array_equal(env.data.qpos, r.state[-1][1 : 1 + env.model.nq])
    assert reward > 0.05  # the trot moves forward
    # the observation's last J entries are the gait's references at the next step
    np.testing.assert_array_equal(obs[-J:], env.sim.gait.reference(np.array([1.0]))[0][0])
    with pytest.raises(legsim.ConfigError, match="feedback = false"):
        QuadrupedEnv(normalize_actions=False, overrides=["gait.type=cpg", "gait.cpg.feedback=true"], action="residual")


def test_residual_actions_of_zero_on_the_timed_trot_are_its_run_bit_for_bit():
    """The contact-timed phases under residual actions: the timed references are the gait's with
    each leg's pattern shifted, so a zero offset steps the robot as legsim.simulate does."""
    overrides = ["simulation.duration=2.0", "simulation.progress=false", "control.feedback.timing.enabled=true"]
    env = QuadrupedEnv(
        normalize_actions=False, overrides=overrides, action="residual", reset_noise=0.0, episode_time=2.0
    )
    env.reset(seed=0)
    for _ in range(100):
        *_, truncated, info = env.step(np.zeros(env.robot.n_joints))
    assert truncated and info["status"] == "ok"
    r = legsim.simulate(legsim.load_config(None, overrides))
    assert np.abs(r.signals["timing_shift"]).max() > 0.01  # (the phases moved)
    np.testing.assert_array_equal(env.data.qpos, r.state[-1][1 : 1 + env.model.nq])


@requires_rendering
def test_rgb_array_rendering_shows_the_robot():
    env = QuadrupedEnv(normalize_actions=False, render_mode="rgb_array", episode_time=0.1)
    assert env.render() is None  # nothing to draw before reset
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (480, 640, 3) and frame.dtype == np.uint8 and frame.std() > 10
    env.close()


def test_a_diverging_episode_terminates_and_says_so():
    env = QuadrupedEnv(
        normalize_actions=False,
        action="torque",
        overrides=["control.hip.torque_limit=1e7", "control.knee.torque_limit=1e7"],
    )
    env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(env.action_space.high)  # 1e7 N m at every joint
    assert terminated and not truncated and reward == 0.0
    assert info["status"] == "diverged" and "diverged at t = " in info["error"]


def test_a_contact_that_misses_the_law_ends_the_episode_unresolved(monkeypatch):
    """As in a run: rows kept at a saturation (the box solve switched off) miss the law; the episode
    says so instead of going on."""
    import legsim.physics.contact

    monkeypatch.setattr(legsim.physics.contact, "MAX_COUPLED_SOLVES", 0)
    env = QuadrupedEnv(
        normalize_actions=False,
        overrides=["gait.type=trot", "ground.soil.tangential_limit=[-100, 100]"],
        action="residual",
        reset_noise=0.0,
        episode_time=3.0,
    )
    env.reset(seed=0)
    while True:
        obs, reward, terminated, truncated, info = env.step(np.zeros(env.robot.n_joints))
        if terminated or truncated:
            break
    assert terminated and info["status"] == "unresolved" and "could not match the law" in info["error"]
    assert reward == 0.0


def test_posture_feedback_refuses_torque_actions_and_offsets_targets():
    posture = ["control.feedback.posture.enabled=true"]
    with pytest.raises(legsim.ConfigError, match="control.feedback.posture.enabled"):
        env = QuadrupedEnv(None, posture, action="torque", normalize_actions=False)
        env.reset(seed=0)
    env = QuadrupedEnv(None, posture, reset_noise=0.0, normalize_actions=False)
    obs, _ = env.reset(seed=0)
    for _ in range(5):
        obs, reward, terminated, truncated, info = env.step(obs[: env.robot.n_joints].copy())
    assert info["status"] == "ok" and not terminated


def test_a_nan_action_is_reported_as_a_nan_action():
    env = QuadrupedEnv()
    env.reset(seed=0)
    a = np.zeros(env.action_space.shape, dtype=np.float32)
    a[2] = np.nan
    with pytest.raises(ValueError, match=f"the action is not finite: nan for joint {env.joint_names[2]} "):
        env.step(a)


def test_the_ppo_example_sets_up_its_environment_and_runs_the_cpg_alone():
    """examples/train_ppo.py --check (no Stable-Baselines3 needed): 1 s of the CPG trot on the
    rough ground through the environment it trains on, zero residuals; it walks forward."""
    import subprocess
    import sys

    root = Path(__file__).resolve().parents[1]
    out = subprocess.run(
        [sys.executable, str(root / "examples" / "train_ppo.py"), "--check"],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=root,
    )
    assert out.returncode == 0, out.stderr
    lines = dict(line.split("=") for line in out.stdout.split())
    assert float(lines["cpg_distance_m"]) > 0.02 and lines["cpg_falls"] == "0"
