"""Simulation: the step loop that ties model, soil law, joint control and gait together.

Each physics step (``simulation.timestep``)::

    mj_step1   positions and velocities of the current state (foot points,
               actuator lengths and velocities)
    soil       contact flag, touchdown point, spring force and damping
               coefficient of every foot (the paper's equations 1 and 2),
               written to the soil actuators' ctrl
    control    PD feed-forward from the gait reference, written to ctrl
    record     every ``record_interval``, the MuJoCo integration state
    mj_step2   actuation, constraint forces, implicit integration

The soil damping and the PD derivative gains are actuator terms proportional to
velocity, which MuJoCo's ``implicitfast`` integrator treats implicitly: this is
what keeps soil damping of order 1e6 N s/m stable at a 1 ms step.

Every signal of the :class:`~legsim.result.Result` is recomputed after the run
from the recorded states with MuJoCo's forward kinematics and actuation, so the
loop itself stays lean.
"""

from __future__ import annotations

import math
import sys
import time as _time
from dataclasses import dataclass

import mujoco
import numpy as np

from legsim import __version__
from legsim.config import Config, config_to_toml
from legsim.control import JointController
from legsim.errors import OutOfReach, SimulationDiverged
from legsim.gait import Gait, make_gait
from legsim.model import RobotModel, build_model
from legsim.result import Result, summarize
from legsim.soil import SoilParams

__all__ = ["simulate", "Simulation", "initial_state"]

_STATE = mujoco.mjtState.mjSTATE_INTEGRATION
_CHUNK = 2048  # gait references are evaluated this many steps at a time
_CHECK_INTERVAL = 0.01  # s between fall / divergence checks
_MAX_SPEED = 1e3  # m/s or rad/s: anything faster is a numerical blow-up


def initial_state(robot: RobotModel, gait: Gait, clearance: float) -> mujoco.MjData:
    """MjData at t = 0: joints at the first reference sample, at rest, lowest foot at ``clearance``.

    The trunk is centred over the world origin, block 1's frame level.
    """
    m = robot.model
    d = mujoco.MjData(m)
    q0, dq0 = gait.reference(np.zeros(1))
    d.qpos[robot.joint_qpos] = q0[0]
    d.qvel[robot.joint_dof] = dq0[0]
    d.qpos[3:7] = [1, 0, 0, 0]
    mujoco.mj_kinematics(m, d)
    centre = d.xpos[robot.block_bodies].mean(axis=0) - d.xpos[robot.block_bodies[0]]
    lowest = d.site_xpos[robot.foot_sites, 2].min() - d.qpos[2]
    d.qpos[0:2] = -centre[:2]
    d.qpos[2] = clearance - lowest
    mujoco.mj_forward(m, d)
    return d


@dataclass
class _Outcome:
    n_samples: int
    fell_at: float | None
    error: SimulationDiverged | OutOfReach | None


class Simulation:
    """One run of a configuration: build once, then :meth:`run`.

    Args:
        config: the resolved configuration.
        robot: a model built from it (built here if omitted).
    """

    def __init__(self, config: Config, robot: RobotModel | None = None):
        self.config = config
        self.robot = robot if robot is not None else build_model(config)
        self.gait = make_gait(config, self.robot.joint_names)
        self.soil = SoilParams.from_config(config.ground.soil)

    def run(self, hook=None) -> Result:
        """Simulate ``simulation.duration`` seconds and return the result.

        ``hook(data)``, if given, is called every 10 ms of simulated time (a live
        viewer); returning False stops the run there.

        A fall does not raise: it is reported in the summary. A divergence stops
        the run; the result holds everything up to it, its status is
        ``"diverged"`` and ``result.error`` is the :class:`SimulationDiverged`.
        A gait that cannot go on (an online CPG whose foot target leaves the
        workspace: :class:`legsim.errors.OutOfReach`) stops the run the same way,
        with status ``"error"``.
        """
        cfg, robot = self.config, self.robot
        m = robot.model
        sim = cfg.simulation
        dt = m.opt.timestep
        n_steps = int(round(sim.duration / dt))
        every = int(round(sim.record_interval / dt))
        n_rec = n_steps // every + 1
        nstate = mujoco.mj_stateSize(m, _STATE)
        states = np.zeros((n_rec, nstate))
        refs = np.zeros((n_rec, robot.n_joints))
        qnext = np.full((n_rec, m.nv), np.nan)

        d = initial_state(robot, self.gait, sim.initial_clearance)
        wall0 = _time.perf_counter()
        outcome = self._loop(d, n_steps, every, states, refs, qnext, hook)
        states = states[: outcome.n_samples]
        signals = self._signals(states, refs[: outcome.n_samples], qnext[: outcome.n_samples])
        wall = _time.perf_counter() - wall0  # stepping and signal reconstruction
        if isinstance(outcome.error, SimulationDiverged):
            status = "diverged"
        elif outcome.error is not None:
            status = "error"
        elif outcome.fell_at is not None:
            status = "fell"
        else:
            status = "ok"
        info = {
            "name": cfg.name,
            "status": status,
            "fell": outcome.fell_at is not None,
            "fell_at_s": outcome.fell_at,
            "diverged_at_s": outcome.error.time if isinstance(outcome.error, SimulationDiverged) else None,
            "error": None if outcome.error is None else str(outcome.error),
            "total_mass_kg": robot.total_mass,
            "n_legs": robot.n_legs,
            "timestep_s": dt,
            "steps": int(round(signals["time"][-1] / dt)) if signals["time"].size else 0,
            "wall_time_s": wall,
            "legsim_version": __version__,
            "mujoco_version": mujoco.__version__,
        }
        summary = summarize(signals, settle_time=self.gait.settle_time, joint_names=robot.joint_names,
                            gravity=cfg.simulation.gravity, **info)
        return Result(
            signals=signals,
            joint_names=list(robot.joint_names),
            spine_names=list(robot.spine_names),
            summary=summary,
            config_toml=config_to_toml(cfg),
            state=states,
            error=outcome.error,
        )

    # -- the step loop ----------------------------------------------------------------

    def _loop(self, d: mujoco.MjData, n_steps: int, every: int, states: np.ndarray, refs: np.ndarray,
              qnext: np.ndarray | None = None, hook=None) -> _Outcome:
        cfg, robot = self.config, self.robot
        m = robot.model
        dt = m.opt.timestep
        nj = robot.n_joints
        gains = robot.gains
        controller = JointController(gains, dt)
        stateful = controller.needs_state
        native_kd = controller.native_kd
        kp = gains.kp
        online = getattr(self.gait, "online", False)
        stepper = self.gait.stepper(dt) if online else None
        kp_list, kd_list = kp.tolist(), native_kd.tolist()

        ctrl_pd = d.ctrl[:nj]
        contacts = [False] * robot.n_legs
        soil_kernel = self._soil_kernel(d, contacts) if robot.has_ground else None
        step1, step2, get_state = mujoco.mj_step1, mujoco.mj_step2, mujoco.mj_getState

        fall = cfg.fall
        check_every = max(1, int(round(_CHECK_INTERVAL / dt)))
        blocks = robot.block_bodies
        xpos, xmat = d.xpos, d.xmat
        qvel = d.qvel
        jq, jd = robot.joint_qpos, robot.joint_dof
        fell_at = None
        stop_at = n_steps
        n_rec = 0
        progress = _progress(cfg.simulation.progress, n_steps * dt)

        try:
            for chunk0 in range(0, n_steps + 1, _CHUNK):
                chunk1 = min(chunk0 + _CHUNK, n_steps + 1)
                if not online:
                    q_ref, dq_ref = self.gait.reference(np.arange(chunk0, chunk1) * dt)
                    ff = kp * q_ref + native_kd * dq_ref
                for k in range(chunk0, chunk1):
                    t_expected = k * dt
                    step1(m, d)
                    if d.time < t_expected - 0.5 * dt:
                        # MuJoCo resets the data when it detects an instability.
                        raise SimulationDiverged(t_expected, "MuJoCo detected a bad state and reset", _HINT)
                    if soil_kernel is not None:
                        soil_kernel()
                    if online:
                        qr, dqr = stepper.step(contacts)
                        if stateful:
                            ctrl_pd[:] = controller.feedforward(np.array(qr), np.array(dqr), d.qpos[jq], d.qvel[jd])
                        else:
                            ctrl_pd[:] = [a * q + b * v for a, q, b, v in zip(kp_list, qr, kd_list, dqr)]
                    else:
                        qr = q_ref[k - chunk0]
                        if stateful:
                            ctrl_pd[:] = controller.feedforward(qr, dq_ref[k - chunk0], d.qpos[jq], d.qvel[jd])
                        else:
                            ctrl_pd[:] = ff[k - chunk0]
                    recorded = k % every == 0
                    if recorded:
                        get_state(m, d, states[n_rec], _STATE)
                        refs[n_rec] = qr
                        n_rec += 1
                    if k % check_every == 0:
                        if not np.isfinite(qvel).all() or np.abs(qvel).max() > _MAX_SPEED:
                            if recorded:
                                n_rec -= 1  # this sample is already bad
                            raise SimulationDiverged(d.time, "velocities exceeded 1e3 (m/s or rad/s)", _HINT)
                        if fell_at is None:
                            height = xpos[blocks, 2].mean()
                            tilt = math.acos(max(-1.0, min(1.0, xmat[blocks[0], 8])))
                            if height < fall.min_height or tilt > fall.max_tilt:
                                fell_at = round(d.time, 9)
                                stop_at = min(n_steps, k + int(round(fall.stop_after / dt)))
                        if progress is not None:
                            progress.update(check_every * dt)
                        if hook is not None and hook(d) is False:
                            return _Outcome(n_rec, fell_at, None)
                    if k >= stop_at:
                        return _Outcome(n_rec, fell_at, None)
                    step2(m, d)
                    if recorded and qnext is not None:
                        qnext[n_rec - 1] = qvel  # the velocity the recorded step produced
        except (SimulationDiverged, OutOfReach) as err:
            return _Outcome(n_rec, fell_at, err)
        finally:
            if progress is not None:
                progress.close()
        return _Outcome(n_rec, fell_at, None)

    def _soil_kernel(self, d: mujoco.MjData, contacts: list[bool]):
        """A closure that evaluates the soil law for every foot and writes ctrl.

        It also sets ``contacts[i]`` (foot i inside the soil) for the gait's feedback.

        Scalar Python on purpose: for a handful of feet it is several times faster
        than NumPy on tiny arrays. Its output is checked against the reference
        implementation :func:`legsim.soil.soil_force` by the tests.
        """
        robot = self.robot
        n = robot.n_legs
        s0, d0 = robot.soil_spring, robot.soil_damper
        length = d.actuator_length[s0 : s0 + 3 * n]
        velocity = d.actuator_velocity[s0 : s0 + 3 * n]
        ctrl = d.ctrl[s0 : d0 + 3 * n]
        p = self.soil
        kx, bx, ky, by, mexp = p.kx, p.bx, p.ky, p.by, p.m
        tlo, thi = p.t_limit
        nlo, nhi = p.n_limit
        anchor = [0.0] * (2 * n)
        pos0 = length.tolist()
        for i in range(n):
            anchor[2 * i], anchor[2 * i + 1] = pos0[3 * i], pos0[3 * i + 1]
        out = [0.0] * (6 * n)
        off = 3 * n

        def kernel():
            L = length.tolist()
            V = velocity.tolist()
            for i in range(n):
                j = 3 * i
                z = L[j + 2]
                contacts[i] = z < 0.0
                if z < 0.0:
                    # In contact: spring about the stored touchdown point.
                    fx = -kx * (L[j] - anchor[2 * i])
                    fy = -kx * (L[j + 1] - anchor[2 * i + 1])
                    fz = -ky * z
                    cx = cy = bx
                    cz = by * (-z) ** mexp
                    # Saturation: a clipped force no longer depends on velocity.
                    tx = fx - cx * V[j]
                    if tx < tlo or tx > thi:
                        fx, cx = (tlo if tx < tlo else thi), 0.0
                    ty = fy - cy * V[j + 1]
                    if ty < tlo or ty > thi:
                        fy, cy = (tlo if ty < tlo else thi), 0.0
                    tz = fz - cz * V[j + 2]
                    if tz < nlo or tz > nhi:
                        fz, cz = (nlo if tz < nlo else nhi), 0.0
                    out[j], out[j + 1], out[j + 2] = fx, fy, fz
                    out[off + j], out[off + j + 1], out[off + j + 2] = cx, cy, cz
                else:
                    # Out of contact: the stored point tracks the foot.
                    anchor[2 * i], anchor[2 * i + 1] = L[j], L[j + 1]
                    out[j] = out[j + 1] = out[j + 2] = 0.0
                    out[off + j] = out[off + j + 1] = out[off + j + 2] = 0.0
            ctrl[:] = out

        return kernel

    # -- after the run ----------------------------------------------------------------

    def _signals(self, states: np.ndarray, refs: np.ndarray, qnext: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """Recompute every recorded signal from the saved integration states.

        ``refs`` (n, J) are the joint references the loop commanded at the samples.
        ``qnext`` (n, nv) are the generalized velocities the step after each sample
        produced (NaN where none followed). The integrator treats the soil damping
        implicitly, so the force that acted over that step is
        ``spring(x_k) - c_k J(q_k) v_{k+1}`` (J the foot Jacobian at the sample):
        that is ``foot_force``. With the explicit velocity instead, touchdowns
        would show spikes of 1e5 N that never acted.
        """
        robot = self.robot
        m = robot.model
        d = mujoco.MjData(m)
        n = states.shape[0]
        L, J, S = robot.n_legs, robot.n_joints, len(robot.spine_names)
        out = {
            "time": np.zeros(n),
            "base_pos": np.zeros((n, 3)),
            "base_quat": np.zeros((n, 4)),
            "com_pos": np.zeros((n, 3)),
            "trunk_height": np.zeros(n),
            "joint_angle": np.zeros((n, J)),
            "joint_velocity": np.zeros((n, J)),
            "joint_torque": np.zeros((n, J)),
            "spine_angle": np.zeros((n, S)),
            "foot_pos": np.zeros((n, L, 3)),
            "hip_pos": np.zeros((n, L, 3)),
            "foot_vel": np.zeros((n, L, 3)),
            "foot_force": np.zeros((n, L, 3)),
        }
        b0 = robot.block_bodies[0]
        s0, d0 = robot.soil_spring, robot.soil_damper
        vel = np.zeros(6)
        hips = [m.joint(f"hip_{leg + 1}").id for leg in range(L)]
        jacp = np.zeros((3, m.nv))
        for i in range(n):
            mujoco.mj_setState(m, d, states[i], _STATE)
            mujoco.mj_fwdPosition(m, d)
            mujoco.mj_fwdVelocity(m, d)
            mujoco.mj_fwdActuation(m, d)
            out["time"][i] = d.time
            out["base_pos"][i] = d.xpos[b0]
            out["base_quat"][i] = d.xquat[b0]
            out["com_pos"][i] = d.subtree_com[0]
            out["trunk_height"][i] = d.xpos[robot.block_bodies, 2].mean()
            out["joint_angle"][i] = d.qpos[robot.joint_qpos]
            out["joint_velocity"][i] = d.qvel[robot.joint_dof]
            out["joint_torque"][i] = d.actuator_force[:J]
            out["spine_angle"][i] = d.qpos[robot.spine_qpos]
            out["foot_pos"][i] = d.site_xpos[robot.foot_sites]
            out["hip_pos"][i] = d.xanchor[hips]
            if robot.has_ground:
                v = d.actuator_velocity[s0 : s0 + 3 * L]
                out["foot_vel"][i] = v.reshape(L, 3)
                if qnext is not None and np.isfinite(qnext[i, 0]):
                    v = np.empty(3 * L)
                    for leg, site in enumerate(robot.foot_sites):
                        mujoco.mj_jacSite(m, d, jacp, None, site)
                        v[3 * leg : 3 * leg + 3] = jacp @ qnext[i]
                out["foot_force"][i] = (d.actuator_force[s0 : s0 + 3 * L] - d.ctrl[d0 : d0 + 3 * L] * v).reshape(L, 3)
            else:
                for leg, site in enumerate(robot.foot_sites):
                    mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, site, vel, 0)
                    out["foot_vel"][i, leg] = vel[3:]
        out["joint_ref"] = refs
        out["foot_penetration"] = np.maximum(0.0, -out["foot_pos"][..., 2])
        out["contact"] = out["foot_pos"][..., 2] < 0.0
        return out


_HINT = (
    "Try a smaller simulation.timestep, simulation.integrator = \"discrete\", lower soil stiffness "
    "(ground.soil.*_stiffness) or lower PD gains"
)


class _Progress:
    def __init__(self, total: float):
        from tqdm import tqdm

        self.bar = tqdm(total=round(total, 3), unit="sim s", file=sys.stderr, leave=False,
                        bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} sim s [{elapsed}<{remaining}]")

    def update(self, dt: float) -> None:
        self.bar.update(dt)

    def close(self) -> None:
        self.bar.close()


def _progress(enabled: bool, total: float):
    if not enabled or not sys.stderr.isatty():
        return None
    return _Progress(total)


def simulate(config: Config, robot: RobotModel | None = None) -> Result:
    """Run a configuration and return its :class:`~legsim.result.Result`.

    Args:
        config: resolved configuration (see :func:`legsim.load_config`).
        robot: optionally, the model already built from ``config``.
    """
    return Simulation(config, robot).run()
