"""Gymnasium environments: any legsim robot on its soil, stepped by the compiled engine.

``import legsim.gym`` registers ``legsim/Quadruped-v0``::

    import gymnasium, legsim.gym
    env = gymnasium.make("legsim/Quadruped-v0", config="examples/mjcf_quadruped.toml")
    envs = gymnasium.make_vec("legsim/Quadruped-v0", num_envs=8, vectorization_mode="vector_entry_point")

Each ``step`` holds the action for ``control_interval`` seconds of physics: the engine's
steps (:func:`legsim.physics.engine.run_engine`, one recorded interval), with the soil law
exact at every step and every check of a run (falls, divergence, MuJoCo's warnings).

Action (``action=``), shape (n_joints,) in legsim's joint order (``env.joint_names``):

* ``"target"``: joint angle targets, rad, for legsim's PD actuators (``control.*`` gains
  and torque limits); the range is each joint's limits, or [-pi, pi] for an unlimited one;
* ``"torque"``: joint torques, N m, within ``control.*.torque_limit`` (which must be
  finite); the PD gains are set to 0;
* ``"residual"`` (CPG + RL): offsets, rad, within +-``residual_range``, added to the
  configuration's own gait (its references, e.g. a CPG trot, followed by the PD actuators);
  the observation then ends with the gait's joint references at the next step's start.

By default (``normalize_actions=True``) the action space is float32 [-1, 1] per joint, mapped
linearly onto those ranges (-1 the low end, 1 the high end); ``normalize_actions=False`` gives
the physical ranges (float64). Actions outside the space are clipped to it, and
``info["action_clipped"]`` says so.

Observation, float64, in this order (bounded: +-:data:`OBSERVATION_LIMIT` in SI units, the run
core's own bound on speeds, 1 for the quaternion and the contacts, +-:data:`FORCE_LIMIT` robot
weights for the forces):

* joint angles (n_joints) rad and rates (n_joints) rad/s;
* the trunk's orientation quaternion (4: w, x, y, z, world frame) and height (1, m, world z);
* the trunk's linear velocity (3, m/s) and angular velocity (3, rad/s), in the trunk's frame;
* foot contacts (n_legs: 1 in the soil, else 0) and the soil's force on each foot (3 n_legs,
  N, world axes), its mean over the control interval (what acted).

Reward: a weighted sum of ``forward_speed`` (the trunk's x travel over the interval / its
duration, m/s), ``speed_tracking`` (``exp(-(v - target_speed)^2 / 0.25)``, v that speed: 1 on
target), ``energy`` (minus the joints' absolute mechanical power summed, over the weight m g:
m/s), ``stability`` (minus roll^2 + pitch^2 of the trunk, rad^2), ``alive`` (1 per step) and
``fall`` (-1 on the step the robot falls, else 0). ``reward=`` is a name of :data:`REWARDS` or
a dict of weights; each term is in ``info["reward_terms"]``. The default, ``locomotion``, is the
usual locomotion reward: speed tracking, an alive bonus, energy, orientation and a fall penalty.

When an episode ends, ``info["summary"]`` has its figures: ``duration_s``, ``distance_m`` (the
trunk's x travel), ``mean_forward_speed_mps``, ``energy_J`` (the joints' absolute work),
``cost_of_transport`` (that over m g distance; None if it did not move forward), ``status`` and
``fell``.

An episode terminates when the robot falls (``fall.*``), when the run diverges or the soil
contact cannot be resolved (``info["status"]`` says which, with ``info["error"]``); it is
truncated after ``episode_time`` seconds.
"""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import mujoco
import numpy as np

from legsim.extras import missing

try:
    import gymnasium
    from gymnasium import spaces
    from gymnasium.vector import AutoresetMode, VectorEnv
except ImportError as e:  # an optional part: say which extra installs it
    raise missing("gymnasium", "gym", "legsim.gym") from e

from legsim.config import Config, load_config
from legsim.errors import ConfigError, SimulationDiverged
from legsim.physics import run as core
from legsim.physics.contact import C_IMPULSE, C_INEXACT
from legsim.physics.engine import K_RESTEPS, K_SAMPLES, K_UNRESOLVED, SOURCE_TABLE
from legsim.physics.resolution import soil_resolution
from legsim.physics.simulation import Simulation, initial_state

__all__ = ["QuadrupedEnv", "QuadrupedVectorEnv", "REWARDS", "ENV_ID", "TRACKING_SIGMA", "observation_names"]

ENV_ID = "legsim/Quadruped-v0"

#: named reward weights
REWARDS = {
    "locomotion": {"speed_tracking": 1.0, "alive": 0.2, "energy": 0.5, "stability": 0.5, "fall": 10.0},
    "speed": {"forward_speed": 1.0},
    "speed_energy": {"forward_speed": 1.0, "energy": 1.0},
    "speed_stability": {"forward_speed": 1.0, "stability": 1.0, "alive": 0.1},
}
_TERMS = ("forward_speed", "speed_tracking", "energy", "stability", "alive", "fall")
#: (m/s)^2: the width of the speed-tracking term
TRACKING_SIGMA = 0.25
#: the observation space's bound on angles (rad), rates (rad/s), heights (m) and velocities (m/s):
#: the run core's divergence bound on speeds (legsim.physics.run.MAX_SPEED)
OBSERVATION_LIMIT = core.MAX_SPEED
#: the observation space's bound on each foot force, in robot weights
FORCE_LIMIT = 1e3
_ENDLESS = 2**60  # steps: an episode runs until it ends or is truncated
_REF_CHUNK = 4096  # steps of the gait's references evaluated at once


def _config(config, overrides) -> Config:
    if isinstance(config, Config):
        return _with(config, overrides) if overrides else config
    return load_config(None if config is None else Path(config), list(overrides))


def _with(config: Config, overrides) -> Config:
    from legsim.config import apply_overrides, config_from_dict

    data = config.model_dump(mode="python")
    return config_from_dict(apply_overrides(data, list(overrides)), "QuadrupedEnv config with overrides")


def _weights(reward) -> dict[str, float]:
    if isinstance(reward, str):
        if reward not in REWARDS:
            raise ConfigError(f"reward {reward!r}: choose from {', '.join(REWARDS)}, or give a dict of weights")
        reward = REWARDS[reward]
    bad = [k for k, v in reward.items() if not (isinstance(v, (int, float)) and math.isfinite(v))]
    if bad:
        raise ConfigError(f"reward weight {bad[0]!r} = {reward[bad[0]]!r}: weights must be finite numbers")
    unknown = sorted(set(reward) - set(_TERMS))
    if unknown:
        raise ConfigError(f"reward term {unknown[0]!r}: the terms are {', '.join(_TERMS)}")
    return {k: float(reward.get(k, 0.0)) for k in _TERMS}


def _observation_bounds(J: int, L: int, residual: bool, weight: float) -> np.ndarray:
    """The observation space's bounds (+-): :data:`OBSERVATION_LIMIT` for angles, rates, heights and
    velocities (the run is diverged beyond that speed), 1 for the quaternion and the contacts, and
    :data:`FORCE_LIMIT` times the robot's weight for the foot forces."""
    big = OBSERVATION_LIMIT
    parts = [
        np.full(2 * J, big),
        np.ones(4),
        np.full(1, big),
        np.full(6, big),
        np.ones(L),
        np.full(3 * L, FORCE_LIMIT * weight),
    ]
    if residual:
        parts.append(np.full(J, big))
    return np.concatenate(parts).astype(np.float64)


def observation_names(joint_names, n_legs: int, residual: bool) -> list[str]:
    """The observation's entries, named after the signals of :data:`legsim.result.SIGNALS` they are
    (``signal[column]``; tested), and the trunk's velocities in its own frame."""
    legs = [f"leg_{i + 1}" for i in range(n_legs)]
    names = [f"joint_angle[{j}]" for j in joint_names] + [f"joint_velocity[{j}]" for j in joint_names]
    names += [f"base_quat[{c}]" for c in "wxyz"] + ["base_pos[z]"]
    names += [f"trunk_velocity_body[{c}]" for c in "xyz"] + [f"trunk_angular_velocity_body[{c}]" for c in "xyz"]
    names += [f"contact[{leg}]" for leg in legs] + [f"foot_force[{leg},{c}]" for leg in legs for c in "xyz"]
    if residual:
        names += [f"joint_ref[{j}]" for j in joint_names]
    return names


class QuadrupedEnv(gymnasium.Env):
    """A legsim robot as a Gymnasium environment (see the module docstring).

    Args:
        config: a TOML file, a :class:`legsim.config.Config`, or None (the paper's quadruped).
        overrides: ``path.to.field=value`` strings applied to it.
        action: "target" (joint angles, rad), "torque" (N m) or "residual" (rad, added to the gait's).
        reward: a name of :data:`REWARDS` or a dict of term weights.
        target_speed: m/s, the forward speed ``speed_tracking`` rewards.
        control_interval: seconds of physics per step (a multiple of ``simulation.timestep``).
        episode_time: episode length, s (then truncated).
        reset_noise: the joint angles start within +-this of the posture, rad (uniform).
        render_mode: None or "rgb_array" (the video's camera; needs ``MUJOCO_GL``).
        normalize_actions: the action space is float32 [-1, 1] per joint, mapped onto the ranges
            (the default); False: the physical ranges, float64.
        residual_range: ``action = "residual"``: the largest offset, rad.

    Raises:
        ConfigError: a bad argument or configuration, or a soil the time step cannot resolve.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(
        self,
        config=None,
        overrides=(),
        action: str = "target",
        reward="locomotion",
        control_interval: float = 0.02,
        episode_time: float = 10.0,
        reset_noise: float = 0.02,
        render_mode: str | None = None,
        normalize_actions: bool = True,
        residual_range: float = 0.3,
        target_speed: float = 0.3,
    ):
        cfg = _config(config, overrides)
        for name, value in (
            ("control_interval", control_interval),
            ("episode_time", episode_time),
            ("reset_noise", reset_noise),
            ("residual_range", residual_range),
            ("target_speed", target_speed),
        ):
            if not (isinstance(value, (int, float)) and math.isfinite(value)):
                raise ConfigError(f"{name} = {value!r}: must be a finite number")
        if action not in ("target", "torque", "residual"):
            raise ConfigError(
                f"action {action!r}: choose target (joint angles, rad), torque (N m) or residual "
                "(rad, added to the configuration's gait)"
            )
        if not residual_range > 0:
            raise ConfigError(f"residual_range = {residual_range}: must be > 0 rad")
        if render_mode not in (None, "rgb_array"):
            raise ConfigError(f"render_mode {render_mode!r}: choose None or 'rgb_array'")
        if action == "torque":
            zero = {
                r: getattr(cfg.control, r).model_copy(update={"kp": 0.0, "kd": 0.0})
                for r in ("abduction", "hip", "knee")
            }
            cfg = cfg.model_copy(update={"control": cfg.control.model_copy(update={**zero, "joints": {}})})
        # the gait gives the posture the episodes start from (and, for residual actions, the references)
        gait = cfg.gait if action == "residual" else cfg.gait.model_copy(update={"type": "stand"})
        cfg = cfg.model_copy(update={"gait": gait, "simulation": cfg.simulation.model_copy(update={"progress": False})})
        if not cfg.simulation.ground:
            raise ConfigError("simulation.ground = false: the environment needs the ground and its soil")
        self.config = cfg
        self.sim = Simulation(cfg)
        if action == "residual" and getattr(self.sim.gait, "online", False):
            raise ConfigError(
                'action = "residual": the gait\'s references must not depend on the run; set gait.cpg.feedback = false'
            )
        robot = self.sim.robot
        self.robot = robot
        self.model = robot.model
        dt = self.model.opt.timestep
        self.substeps = int(round(control_interval / dt))
        if self.substeps < 1 or abs(self.substeps * dt - control_interval) > 1e-9 * max(control_interval, 1.0):
            raise ConfigError(
                f"control_interval = {control_interval} s must be a whole number of simulation steps ({dt} s)"
            )
        if episode_time <= 0 or reset_noise < 0:
            raise ConfigError(f"episode_time ({episode_time}) must be > 0 and reset_noise ({reset_noise}) >= 0")
        self.action_mode, self.weights, self.target_speed = action, _weights(reward), float(target_speed)
        self.episode_time, self.reset_noise, self.render_mode = float(episode_time), float(reset_noise), render_mode
        self.joint_names = robot.joint_names
        J, L = robot.n_joints, robot.n_legs
        if action == "target":
            low, high = self._joint_ranges()
        elif action == "residual":
            low, high = np.full(J, -float(residual_range)), np.full(J, float(residual_range))
        else:
            limit = robot.gains.torque_limit
            if not np.isfinite(limit).all():
                bad = robot.joint_names[int(np.flatnonzero(~np.isfinite(limit))[0])]
                raise ConfigError(
                    f'action = "torque" needs finite torque limits: {bad} has none; set control.*.torque_limit'
                )
            low, high = -limit, limit
        #: the physical range of each action (rad or N m)
        self.action_low, self.action_high = low.astype(np.float64), high.astype(np.float64)
        self.normalized = bool(normalize_actions)
        if self.normalized:
            self.action_space = spaces.Box(-1.0, 1.0, shape=low.shape, dtype=np.float32)
        else:
            self.action_space = spaces.Box(low=self.action_low, high=self.action_high, dtype=np.float64)
        #: each observation entry's name: the recorded signal it is (:data:`legsim.result.SIGNALS`)
        #: and its column, or the trunk's body-frame velocities
        self.observation_names = observation_names(robot.joint_names, L, action == "residual")
        self.weight = robot.total_mass * cfg.simulation.gravity
        high = _observation_bounds(J, L, action == "residual", self.weight)
        self.observation_space = spaces.Box(-high, high, dtype=np.float64)
        self._data: mujoco.MjData | None = None
        self._renderer = None
        self._ref_cache = (0, np.zeros((0, J)), np.zeros((0, J)))
        self._check_resolution()

    @property
    def data(self) -> mujoco.MjData | None:
        """The episode's MuJoCo data (the state the last observation describes), None before reset."""
        return self._data

    def _joint_ranges(self) -> tuple[np.ndarray, np.ndarray]:
        m = self.model
        jid = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in self.joint_names]
        low = np.array([m.jnt_range[j, 0] if m.jnt_limited[j] else -math.pi for j in jid])
        high = np.array([m.jnt_range[j, 1] if m.jnt_limited[j] else math.pi for j in jid])
        return low, high

    def _check_resolution(self) -> None:
        cfg = self.config
        d = initial_state(self.robot, self.sim.gait, cfg.simulation.initial_clearance)
        res = soil_resolution(self.robot, d, self.sim.soil, cfg.simulation)
        if not res.resolved and cfg.simulation.resolution_check:
            raise ConfigError(res.message)

    # -- the episode -------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        robot, cfg = self.robot, self.config
        d = initial_state(robot, self.sim.gait, cfg.simulation.initial_clearance)
        if self.reset_noise > 0:
            d.qpos[robot.joint_qpos] += self.np_random.uniform(-self.reset_noise, self.reset_noise, robot.n_joints)
            mujoco.mj_forward(self.model, d)
        self._data = d
        # the episode is one run of the run core, stepped one interval per action (its checks at
        # the run's steps); the recording holds the last interval only
        self._run = core.setup(
            self.sim, d, _ENDLESS, self.substeps, 1, SOURCE_TABLE, direct=self.action_mode == "torque"
        )
        self._done = False
        self._k = 0  # physics steps taken
        self._x_start, self._work = float(d.xpos[robot.block_bodies[0], 0]), 0.0
        return self._observation(), {"time": float(d.time), "status": "ok"}

    def _live(self) -> mujoco.MjData:
        """The episode's data; an error before the first reset."""
        if self._data is None:
            raise RuntimeError("call reset() before step()")
        return self._data

    def step(self, action):
        d = self._live()
        if self._done:
            raise RuntimeError("the episode has ended: call reset()")
        robot, run = self.robot, self._run
        a = np.asarray(action, dtype=np.float64).reshape(self.action_space.shape)
        if not np.isfinite(a).all():
            bad = int(np.flatnonzero(~np.isfinite(a))[0])
            raise ValueError(
                f"the action is not finite: {a[bad]} for joint {self.joint_names[bad]} (entry {bad}); "
                "an action must be finite numbers (a policy that outputs NaN has diverged)"
            )
        clipped = bool(((a < self.action_space.low) | (a > self.action_space.high)).any())
        a = np.clip(a, self.action_space.low, self.action_space.high)
        if self.normalized:
            a = self.action_low + 0.5 * (a + 1.0) * (self.action_high - self.action_low)
        n = self.substeps
        rates = None
        if self.action_mode == "residual":  # the gait's references of each step, offset
            q, rates = self._references(self._k, n)
            ref = q + a
        else:  # joint targets (at rest), or torques (the actuators' inputs)
            ref = np.ascontiguousarray(np.broadcast_to(a, (n, a.size)))
        x0 = float(d.xpos[robot.block_bodies[0], 0])
        cnt = run.state.counters
        resteps0 = int(cnt[K_RESTEPS])
        cnt[K_SAMPLES] = 0  # (this interval's sample in the recording's one row)
        out = core.advance(run, self._k + n, ref, rates, self._k)
        self._k += n
        mujoco.mj_step1(self.model, d)  # the kinematics of the state the interval ended in
        error = core.outcome_error(run, out)
        if error is None and not np.isfinite(d.qvel).all():
            error = SimulationDiverged(float(d.time), "non-finite velocities", core.HINT)
        b = run.buffers
        fell = out.fell_step is not None  # (the run core's fall test, at every step's start)
        status, message = core.run_status(
            error,
            core.mujoco_warnings(d),
            int(cnt[K_UNRESOLVED]),
            int(b.counters[C_INEXACT]),
            float(b.counters[C_IMPULSE]),
            self.weight * d.time,
            self._k,
            fell,
            float(d.time),
        )
        terms = self._terms(x0, status == "fell")
        reward = sum(self.weights[k] * terms[k] for k in _TERMS) if status in ("ok", "fell") else 0.0
        terminated = status != "ok"
        truncated = not terminated and d.time >= self.episode_time - 1e-9
        self._done = terminated or truncated
        self._work += float(np.abs(run.rec.joint_power[0]).sum()) * n * self.model.opt.timestep
        info = {
            "time": float(d.time),
            "status": status,
            "error": message,
            "reward_terms": terms,
            "action_clipped": clipped,
            "contact_resteps": int(cnt[K_RESTEPS]) - resteps0,
        }
        if self._done:
            info["summary"] = self._summary(status)
        return self._observation(), float(reward), terminated, truncated, info

    def _summary(self, status: str) -> dict:
        """The ended episode's figures (see the module docstring)."""
        d = self._live()
        distance = float(d.xpos[self.robot.block_bodies[0], 0]) - self._x_start
        return {
            "duration_s": float(d.time),
            "distance_m": distance,
            "mean_forward_speed_mps": distance / float(d.time) if d.time > 0 else 0.0,
            "energy_J": self._work,
            "cost_of_transport": self._work / (self.weight * distance) if distance > 0 else None,
            "status": status,
            "fell": status == "fell",
        }

    def _references(self, k0: int, n: int) -> tuple[np.ndarray, np.ndarray]:
        """The gait's joint references and rates at steps k0 .. k0 + n - 1, (n, J) each (evaluated
        in chunks of :data:`_REF_CHUNK` steps and kept: the gait is the same every episode)."""
        start, q, dq = self._ref_cache
        if not (start <= k0 and k0 + n <= start + q.shape[0]):
            start = k0
            q, dq = self.sim.gait.reference((k0 + np.arange(max(n, _REF_CHUNK))) * self.model.opt.timestep)
            self._ref_cache = (start, q, dq)
        return q[k0 - start : k0 - start + n], dq[k0 - start : k0 - start + n]

    def _terms(self, x0: float, fell: bool) -> dict[str, float]:
        d, rec = self._live(), self._run.rec
        dt = self.substeps * self.model.opt.timestep
        R = d.xmat[self.robot.block_bodies[0]].reshape(3, 3)
        roll, pitch = math.atan2(R[2, 1], R[2, 2]), math.asin(max(-1.0, min(1.0, -R[2, 0])))
        speed = (float(d.xpos[self.robot.block_bodies[0], 0]) - x0) / dt
        return {
            "forward_speed": speed,
            "speed_tracking": math.exp(-((speed - self.target_speed) ** 2) / TRACKING_SIGMA),
            "energy": -float(np.abs(rec.joint_power[0]).sum()) / self.weight,
            "stability": -(roll * roll + pitch * pitch),
            "alive": 1.0,
            "fall": -1.0 if fell else 0.0,
        }

    def _observation(self) -> np.ndarray:
        d, robot, rec = self._live(), self.robot, self._run.rec
        b = robot.block_bodies[0]
        vel = np.zeros(6)
        mujoco.mj_objectVelocity(self.model, d, mujoco.mjtObj.mjOBJ_BODY, int(b), vel, 1)  # (rot, lin), local
        contact = self._run.buffers.contact.astype(np.float64)
        parts = [
            d.qpos[robot.joint_qpos],
            d.qvel[robot.joint_dof],
            d.xquat[b],
            [d.xpos[b, 2]],
            vel[3:],
            vel[:3],
            contact,
            rec.foot_force[0].ravel(),
        ]
        if self.action_mode == "residual":
            parts.append(self._references(self._k, 1)[0][0])
        return np.concatenate(parts).astype(np.float64)

    def render(self):
        if self.render_mode != "rgb_array" or self._data is None:
            return None
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, 480, 640)
        self._renderer.update_scene(self._data, camera="track")
        return self._renderer.render()

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


class QuadrupedVectorEnv(VectorEnv):
    """``num_envs`` :class:`QuadrupedEnv` stepped side by side on threads (the engine releases
    the GIL), with Gymnasium's next-step autoreset: the step after an episode ends resets it
    and returns its first observation with reward 0.

    Args:
        num_envs: number of environments.
        threads: threads stepping them (default: one per core, at most ``num_envs``).
        **kwargs: :class:`QuadrupedEnv`'s arguments.
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int, threads: int | None = None, **kwargs):
        import os

        if num_envs < 1:
            raise ConfigError(f"num_envs = {num_envs}: need at least 1")
        kwargs.pop("render_mode", None)
        self.envs = [QuadrupedEnv(**kwargs) for _ in range(num_envs)]
        self.num_envs = num_envs
        self.single_action_space = self.envs[0].action_space
        self.single_observation_space = self.envs[0].observation_space
        self.action_space = gymnasium.vector.utils.batch_space(self.single_action_space, num_envs)
        self.observation_space = gymnasium.vector.utils.batch_space(self.single_observation_space, num_envs)
        self._pool = ThreadPoolExecutor(threads or min(num_envs, os.cpu_count() or 1))
        self._ended = np.zeros(num_envs, dtype=bool)

    def reset(self, *, seed=None, options=None):
        seeds = (
            [None] * self.num_envs
            if seed is None
            else ([seed + i for i in range(self.num_envs)] if isinstance(seed, int) else list(seed))
        )
        out = [env.reset(seed=s) for env, s in zip(self.envs, seeds)]
        self._ended[:] = False
        return np.stack([o for o, _ in out]), self._infos([i for _, i in out])

    def step(self, actions):
        actions = np.asarray(actions, dtype=np.float64)

        def one(i):
            env = self.envs[i]
            if self._ended[i]:
                obs, info = env.reset()
                return obs, 0.0, False, False, info
            return env.step(actions[i])

        out = list(self._pool.map(one, range(self.num_envs)))
        obs = np.stack([o[0] for o in out])
        rewards = np.array([o[1] for o in out])
        terminated = np.array([o[2] for o in out])
        truncated = np.array([o[3] for o in out])
        self._ended = terminated | truncated
        return obs, rewards, terminated, truncated, self._infos([o[4] for o in out])

    def _infos(self, infos: list[dict]) -> dict:
        merged: dict = {}
        for i, info in enumerate(infos):
            merged = self._add_info(merged, info, i)
        return merged

    def close_extras(self, **kwargs):
        self._pool.shutdown()
        for env in self.envs:
            env.close()


gymnasium.register(id=ENV_ID, entry_point="legsim.gym:QuadrupedEnv", vector_entry_point="legsim.gym:QuadrupedVectorEnv")
