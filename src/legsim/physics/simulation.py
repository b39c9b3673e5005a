"""Simulation: a run of a configuration, built once and stepped through the run core.

Each physics step k, from t_k to t_k + h (``simulation.timestep``), in the compiled
engine (:mod:`legsim.physics.engine`, driven by :mod:`legsim.physics.run`)::

    mj_step1   positions and velocities at t_k (foot points, actuator lengths)
    soil       the law's actuator rows from a guess of the step's velocity
               (:mod:`legsim.physics.contact`)
    gait       the references: a precomputed table, or the compiled CPG with the feet's contacts
    control    PD feed-forward (and a stateful controller's terms), written to ctrl
    record     every ``record_interval``, the MuJoCo integration state at t_k
    mj_step2   actuation, constraint forces, implicit integration
    check      the soil force that acted against the law at the velocity the
               step applied, and every joint torque against its limit; where
               they disagree the state is restored and the step taken again
    accumulate the acted foot forces, joint torques and joint work

Signals that describe what acted over time (``foot_force``, ``joint_torque``,
``joint_power``) are the means over each sample's record interval
``[t_i, t_i + record_interval)``, so impulses and work computed from the file are
exact. Kinematic signals are the state at ``t_i``.
"""

from __future__ import annotations

import math
import os
import sys
import time as _time
from dataclasses import dataclass

import mujoco
import numpy as np

from legsim._version import __version__
from legsim.analysis.summary import fall_time, pattern_errors, schedule_parts, summarize
from legsim.config import Config, config_to_toml
from legsim.errors import ConfigError, OutOfReach, SimulationDiverged
from legsim.gaits.base import Gait
from legsim.gaits.cpg import commanded_parts, commanded_pattern
from legsim.gaits.registry import make_gait
from legsim.physics import run as core
from legsim.physics.contact import C_IMPULSE, C_INEXACT, C_PROBES, SoilBuffers
from legsim.physics.engine import (
    K_FAST,
    K_FELL,
    K_RESTEPS,
    K_SAMPLES,
    K_UNRESOLVED,
    PAUSED,
    S_ENERGY0,
    S_WORK,
    S_WORST,
    SOURCE_CPG,
    SOURCE_TABLE,
    recording,
)
from legsim.physics.resolution import soil_resolution
from legsim.physics.run import (
    FULL_WARNINGS,
    HINT,
    INSTABILITY_WARNINGS,
    MAX_SPEED,
    SOLVE_WARNINGS,
    STATE_SPEC,
    UNRESOLVED_SHARE,
    frame_sites,
    mujoco_warnings,
)
from legsim.physics.soil import SoilParams
from legsim.result import (
    ADAPTATION_SIGNALS,
    BALANCE_SIGNALS,
    HEADING_SIGNALS,
    LOOKAHEAD_SIGNALS,
    PEAK_WINDOW,
    POSTURE_SIGNALS,
    RECORDED,
    REFLEX_SIGNALS,
    TIMING_SIGNALS,
    Result,
)
from legsim.robots.model import RobotModel, build_model, model_key
from legsim.robots.terrain import place_frames

__all__ = [
    "simulate",
    "Simulation",
    "initial_state",
    "PEAK_WINDOW",
    "UNRESOLVED_SHARE",
    "INSTABILITY_WARNINGS",
    "SOLVE_WARNINGS",
    "FULL_WARNINGS",
    "mujoco_warnings",
    "frame_sites",
    "tipping_direction",
]

_STATE = STATE_SPEC
_CHUNK = 2048  # gait references are evaluated this many steps at a time


def initial_state(robot: RobotModel, gait: Gait, clearance: float) -> mujoco.MjData:
    """MjData at t = 0: joints at the first reference sample, at rest, lowest foot at ``clearance``.

    The trunk is centred over the world origin, block 1's frame level.
    """
    m = robot.model
    d = mujoco.MjData(m)
    q0, dq0 = gait.reference(np.zeros(1))
    _check_posture(robot, q0[0])
    d.qpos[robot.joint_qpos] = q0[0]
    d.qvel[robot.joint_dof] = dq0[0]
    d.qpos[3:7] = [1, 0, 0, 0]
    mujoco.mj_kinematics(m, d)
    centre = d.xpos[robot.block_bodies].mean(axis=0) - d.xpos[robot.block_bodies[0]]
    lowest = d.site_xpos[robot.foot_sites, 2].min() - d.qpos[2]
    d.qpos[0:2] = -centre[:2]
    d.qpos[2] = clearance - lowest
    terrain = robot.terrain
    if not terrain.flat:  # the lowest foot ``clearance`` above the terrain under it
        mujoco.mj_kinematics(m, d)
        feet = d.site_xpos[robot.foot_sites]
        d.qpos[2] += clearance - float((feet[:, 2] - terrain.height(feet[:, 0], feet[:, 1])).min())
        mujoco.mj_kinematics(m, d)
        place_frames(
            terrain.kind,
            terrain.prm,
            terrain.grid,
            d.site_xpos,
            np.asarray(robot.foot_sites, np.int64),
            np.ones(robot.n_legs, dtype=bool),
            d.mocap_pos,
            d.mocap_quat,
        )
    mujoco.mj_forward(m, d)
    if not terrain.flat:
        _check_start(robot, d)
    return d


def _check_posture(robot: RobotModel, q0: np.ndarray) -> None:
    """Raise :class:`ConfigError` if the gait's first reference puts a leg joint outside its range (a
    robot's mirrored legs, one posture for all): the joint limit would fire at full stiffness at once."""
    m = robot.model
    for k, name in enumerate(robot.joint_names):
        j = m.joint(name).id
        lo, hi = m.jnt_range[j]
        if m.jnt_limited[j] and not lo - 1e-9 <= q0[k] <= hi + 1e-9:
            leg = int(name.rsplit("_", 1)[1])
            file_name = robot.joint_map.get(name)
            where = f" (the file's {file_name!r})" if file_name else ""
            fix = (
                f"mirrored legs turn the other way: set robot.mapping.legs[{leg - 1}].signs or .offsets, or "
                'robot.mapping.posture = "file" with gait.posture.hip = 0 and knee = 0'
                if file_name
                else "change gait.posture or the joint's range (robot.legs.hip_range, knee_range)"
            )
            raise ConfigError(
                f"gait.posture: the robot starts with joint {name}{where} at {q0[k]:.4f} rad, outside "
                f"its range [{lo:.4f}, {hi:.4f}] rad; {fix}"
            )


def _check_start(robot: RobotModel, d: mujoco.MjData) -> None:
    """Raise :class:`ConfigError` if a block or knee starts inside the terrain (the feet start above it)."""
    m = robot.model
    for c in d.contact[: d.ncon]:
        if c.dist < -1e-4:
            names = [m.geom(g).name for g in (c.geom1, c.geom2)]
            part = next(n for n in names if not (n == "ground" or n.startswith("step_")))
            raise ConfigError(
                f"ground.terrain: the robot starts with {part} {-c.dist * 1e3:.1f} mm inside the terrain at "
                f"x = {c.pos[0]:.3f}, y = {c.pos[1]:.3f} m (the feet are placed on it, the rest must clear it); "
                "move the terrain away from the start (steps_start, center) or flatten it there"
            )


@dataclass
class _Outcome:
    n_samples: int
    fell_at: float | None
    error: SimulationDiverged | OutOfReach | None
    unresolved_steps: int = 0
    resteps: int = 0  # the engine's re-steps; the contact's trial steps are added in all_resteps
    energy_created: float = 0.0
    buffers: SoilBuffers | None = None  # the soil's buffers: their counters (inexact steps, unresolved impulse)
    integrator_steps: dict | None = None  # steps each MuJoCo integrator took

    @property
    def all_resteps(self) -> int:
        return self.resteps + (0 if self.buffers is None else int(self.buffers.counters[C_PROBES]))

    @property
    def inexact_steps(self) -> int:
        return 0 if self.buffers is None else int(self.buffers.counters[C_INEXACT])

    @property
    def unresolved_impulse(self) -> float:
        return 0.0 if self.buffers is None else float(self.buffers.counters[C_IMPULSE])


class Simulation:
    """One run of a configuration: build once, then :meth:`run`.

    Args:
        config: the resolved configuration.
        robot: a model built from it (built here if omitted).

    Raises:
        ConfigError: ``robot`` was built from a configuration whose model differs.
    """

    def __init__(self, config: Config, robot: RobotModel | None = None):
        self.config = config
        if robot is not None and robot.config_key != model_key(config):
            raise ConfigError(
                "simulate: the robot was built from another configuration (robot, control or simulation step, "
                "integrator, gravity or ground differ); build it with legsim.build_model(config) or leave it out"
            )
        self.robot = robot if robot is not None else build_model(config)
        self.gait = make_gait(config, self.robot)
        self.soil = SoilParams.from_config(config.ground.soil, config.robot.legs.foot_radius)

    def run(self, hook=None) -> Result:
        """Simulate ``simulation.duration`` seconds and return the result.

        ``hook(data)``, if given, is called every 10 ms of simulated time, between two
        steps, with the kinematics of the current state (a live viewer; a test that pushes
        the robot: the work of ``xfrc_applied`` / ``qfrc_applied`` is counted); returning
        False stops the run there.

        A fall does not raise: it is reported in the summary. A divergence stops
        the run; the result holds everything up to it, its status is
        ``"diverged"`` and ``result.error`` is the :class:`SimulationDiverged`.
        A gait that cannot go on (a CPG whose foot target leaves the
        workspace: :class:`legsim.errors.OutOfReach`) stops the run the same way,
        with status ``"error"``. A soil the time step cannot resolve (see
        :func:`legsim.physics.resolution.soil_resolution`) is not simulated: status
        ``"unresolved"``, with the message in ``summary["error"]``.
        """
        cfg, robot = self.config, self.robot
        m = robot.model
        sim = cfg.simulation
        dt = m.opt.timestep
        n_steps = int(round(sim.duration / dt))
        every = int(round(sim.record_interval / dt))
        n_rec = n_steps // every + 1
        nstate = mujoco.mj_stateSize(m, _STATE)
        _check_memory(n_rec, nstate, robot)

        d = initial_state(robot, self.gait, sim.initial_clearance)
        resolution = None
        if robot.has_ground:  # the stiffest soil decides (the ground's or a region's)
            soils = [self.soil] + [
                SoilParams.from_config(r, cfg.robot.legs.foot_radius) for r in cfg.ground.soil.regions
            ]
            resolution = max((soil_resolution(robot, d, p, sim) for p in soils), key=lambda r: r.omega_h)
        refused = resolution is not None and not resolution.resolved and sim.resolution_check
        wall0 = _time.perf_counter()  # (a run's: from its first step, see _step)
        if refused:
            outcome, rec = _Outcome(0, None, None), None
        else:
            outcome, rec, wall0 = self._step(d, n_steps, every, n_rec, hook)
        warnings = mujoco_warnings(d)
        n = outcome.n_samples
        if rec is None:
            rec = recording(0, nstate, robot.n_legs, robot.n_joints, len(robot.spine_qpos))
        signals = {name: getattr(rec, name)[:n] for name in RECORDED}
        signals["foot_penetration"] = np.maximum(0.0, -signals["foot_pos"][..., 2])
        states = rec.states[:n]
        if not robot.has_ground:  # no soil actuators to read them from: the feet's velocities from the states
            signals["foot_vel"] = foot_velocities(robot, states)
        if not self._table_has_regions():
            del signals["soil_region"]
        feedback = self.config.control.feedback
        terms = (
            (feedback.posture.enabled, POSTURE_SIGNALS),
            (feedback.reflex.enabled, REFLEX_SIGNALS),
            (feedback.timing.enabled, TIMING_SIGNALS),
            (feedback.adaptation.enabled, ADAPTATION_SIGNALS),
            (feedback.balance.enabled, BALANCE_SIGNALS),
            (feedback.lookahead.enabled, LOOKAHEAD_SIGNALS),
            (feedback.heading.enabled, HEADING_SIGNALS),
        )
        for on, names in terms:
            for name in () if on else names:
                del signals[name]
        if len(robot.soil_frames):
            signals.update(soil_frames(robot, states))
            signals["foot_penetration"] = frame_penetration(
                signals["foot_pos"], signals["soil_frame_origin"], signals["soil_frame_axes"]
            )
        wall = _time.perf_counter() - wall0  # stepping and signal reconstruction (not numba's loading)
        feet = signals["foot_pos"]
        left = robot.terrain.outside(feet[..., 0], feet[..., 1]).any(axis=1)
        off_grid = float(signals["time"][np.argmax(left)]) if left.any() else None
        simulated = float(signals["time"][-1]) if signals["time"].size else 0.0
        status, error = core.run_status(
            outcome.error,
            warnings,
            outcome.unresolved_steps,
            outcome.inexact_steps,
            outcome.unresolved_impulse,
            robot.total_mass * cfg.simulation.gravity * simulated,
            outcome.n_samples * every,
            outcome.fell_at is not None,
            float(d.time),
            off_grid,
            resolution.message if refused and resolution is not None else None,
        )
        if outcome.error is None and not refused:  # a MuJoCo instability warning is the run's error too
            outcome.error = core.instability_error(warnings, float(d.time))
        info = {
            "name": cfg.name,
            "status": status,
            "fell": outcome.fell_at is not None,
            "fell_at_s": outcome.fell_at,
            "diverged_at_s": outcome.error.time if isinstance(outcome.error, SimulationDiverged) else None,
            "error": error,
            "total_mass_kg": robot.total_mass,
            "n_legs": robot.n_legs,
            "timestep_s": dt,
            "steps": int(round(signals["time"][-1] / dt)) if signals["time"].size else 0,
            "contact_resteps": outcome.all_resteps,
            "contact_unresolved_steps": outcome.unresolved_steps,
            "contact_inexact_steps": outcome.inexact_steps,
            "contact_unresolved_impulse_Ns": outcome.unresolved_impulse,
            "mujoco_warnings": warnings,
            "energy_created_J": outcome.energy_created,
            "integrator_steps": outcome.integrator_steps,
            "soil_step_resolution": None if resolution is None else resolution.omega_h,
            "wall_time_s": wall,
            "legsim_version": __version__,
            "mujoco_version": mujoco.__version__,
        }
        if outcome.fell_at is not None and signals["time"].size:
            # the crossing itself, not the 10 ms check that saw it
            crossed = fall_time(
                signals["time"], signals["trunk_height"], signals["base_quat"], cfg.fall.min_height, cfg.fall.max_tilt
            )
            info["fell_at_s"] = outcome.fell_at if crossed is None else crossed
            info["fall_direction"] = tipping_direction(robot, states, signals["time"], info["fell_at_s"])
        summary = summarize(
            signals,
            settle_time=self.gait.settle_time,
            joint_names=robot.joint_names,
            gravity=cfg.simulation.gravity,
            **info,
        )
        if cfg.gait.type == "cpg":
            summary.update(pattern_errors(summary, *commanded_pattern(cfg.gait.cpg, robot.n_legs)))
            summary["schedule_parts"] = schedule_parts(
                signals, commanded_parts(cfg.gait.cpg, robot.n_legs), cfg.gait.cpg.ramp_time
            )
        return Result(
            signals=signals,
            joint_names=list(robot.joint_names),
            spine_names=list(robot.spine_names),
            summary=summary,
            config_toml=config_to_toml(cfg),
            state=states,
            error=outcome.error,
        )

    # -- stepping ----------------------------------------------------------------------

    def _table_has_regions(self) -> bool:
        return bool(self.config.ground.soil.regions) and self.robot.has_ground

    @property
    def compiled_gait(self) -> bool:
        """Whether the gait is stepped inside the compiled engine (an online CPG whose output
        needs no numeric solver); other online gaits are stepped from Python between steps."""
        return bool(getattr(self.gait, "online", False) and getattr(self.gait, "compiled", False))

    def _references(self, total: int) -> tuple[np.ndarray, np.ndarray]:
        """(q_ref, dq_ref), (total, J) each: the gait's references of every step, evaluated in
        chunks of :data:`_CHUNK` steps (the interpolation of a table gait sees the same times)."""
        robot = self.robot
        dt = robot.model.opt.timestep
        q = np.empty((total, robot.n_joints))
        dq = np.empty((total, robot.n_joints))
        for c0 in range(0, total, _CHUNK):
            qc, dqc = self.gait.reference(np.arange(c0, c0 + _CHUNK) * dt)
            n = min(_CHUNK, total - c0)
            q[c0 : c0 + n], dq[c0 : c0 + n] = qc[:n], dqc[:n]
        return q, dq

    def setup(
        self, d: mujoco.MjData, n_steps: int, every: int, n_rec: int = 1, pushes: bool = False, direct: bool = False
    ) -> core.RunSetup:
        """The run core's record of this run from ``d`` (:func:`legsim.physics.run.setup`); also for
        stepping it in parts, as :mod:`legsim.gym` does."""
        source = SOURCE_CPG if self.compiled_gait else SOURCE_TABLE
        return core.setup(self, d, n_steps, every, n_rec, source, pushes=pushes, direct=direct)

    def _step(self, d: mujoco.MjData, n_steps: int, every: int, n_rec: int, hook=None):
        """The run through the run core: (outcome, recording, the perf_counter time its stepping started).

        The references come from the compiled CPG (inside the engine), from a table of every
        step (one call), or, for an online gait stepped from Python or a table that fails
        part-way (a target out of reach), step by step; a hook is called between parts."""
        run = self.setup(d, n_steps, every, n_rec, pushes=hook is not None)
        dt = run.settings.dt
        stepper, table = None, None
        if run.cpg is None:
            if getattr(self.gait, "online", False):
                stepper = self.gait.stepper(dt)
            else:
                try:
                    table = self._references(n_steps + every)
                except OutOfReach:  # stepped one at a time, up to the step that asks for it
                    stepper = self.gait.stepper(dt)
        hook_every = core.check_every(dt)
        # numba loads the engine's compiled code (from its cache) at the first call of a process: a
        # call that takes no step, so that the wall time is the stepping's
        core.advance(run, 0, None if table is None else table[0][:1], None if table is None else table[1][:1], 0)
        wall0 = _time.perf_counter()
        progress = _progress(self.config.simulation.progress, n_steps * dt)
        error: SimulationDiverged | OutOfReach | None = None
        out = None
        try:
            while True:
                k = run.step
                stop = None
                if hook is not None:
                    if k % hook_every == 0:
                        mujoco.mj_kinematics(self.robot.model, d)
                        mujoco.mj_comPos(self.robot.model, d)
                        if hook(d) is False:
                            break
                    stop = (k // hook_every + 1) * hook_every
                if run.cpg is not None or table is not None:
                    q, dq = (None, None) if table is None else table
                    out = core.advance(run, stop, q, dq, 0)
                elif stepper is not None:
                    try:
                        qr, dqr = stepper.step(run.buffers.contact.copy())
                    except OutOfReach as e:
                        error = e
                        break
                    out = core.advance(run, k + 1, np.asarray([qr]), np.asarray([dqr]), k)
                else:  # an offline gait's references in chunks (one failed as a whole)
                    c0 = k - k % _CHUNK
                    try:
                        q, dq = self.gait.reference(np.arange(c0, c0 + _CHUNK) * dt)
                    except OutOfReach as e:
                        error = e
                        break
                    end = c0 + _CHUNK if stop is None else min(stop, c0 + _CHUNK)
                    out = core.advance(run, end, q, dq, c0)
                if progress is not None:
                    progress.update((run.step - k) * dt)
                if out.code != PAUSED:
                    break
        finally:
            if progress is not None:
                progress.close()
        k = run.step
        cnt = run.state.counters
        fell_step = int(cnt[K_FELL])
        fell_at = None if fell_step < 0 else round(fell_step * dt, 9)
        if out is not None and error is None:
            error = core.outcome_error(run, out)
        stopped = error is not None or out is None or out.code == PAUSED
        n_samples = min(int(cnt[K_SAMPLES]), k // every) if stopped else int(cnt[K_SAMPLES])
        worst = float(run.rec.scalars[S_WORST])
        if not stopped:
            mujoco.mj_step1(self.robot.model, d)  # the state after the last interval, for the final checks
            if not np.isfinite(d.qvel).all() or np.abs(d.qvel).max() > MAX_SPEED:
                error = SimulationDiverged(d.time, "velocities exceeded 1e3 (m/s or rad/s) at the end of the run", HINT)
            elif run.energy.enabled and math.isfinite(run.rec.scalars[S_ENERGY0]):
                worst = max(worst, run.energy.energy() - run.rec.scalars[S_ENERGY0] - run.rec.scalars[S_WORK])
        integrator = self.config.simulation.integrator
        if integrator == "auto":
            steps = {"implicitfast": int(cnt[K_FAST]), "discrete": k - int(cnt[K_FAST])}
        else:
            steps = {integrator: k}
        outcome = _Outcome(
            n_samples,
            fell_at,
            error,
            int(cnt[K_UNRESOLVED]),
            int(cnt[K_RESTEPS]),
            worst,
            run.buffers if self.robot.has_ground else None,
            steps,
        )
        return outcome, run.rec, wall0


def foot_velocities(robot: RobotModel, states: np.ndarray) -> np.ndarray:
    """(n, L, 3) the feet's velocities at the samples, world frame, m/s (MuJoCo's
    ``mj_objectVelocity`` of the foot sites on the saved states)."""
    m = robot.model
    d = mujoco.MjData(m)
    out = np.zeros((states.shape[0], robot.n_legs, 3))
    vel = np.zeros(6)
    for i in range(states.shape[0]):
        mujoco.mj_setState(m, d, states[i], _STATE)
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_comVel(m, d)  # the body velocities mj_objectVelocity reads
        for leg, site in enumerate(robot.foot_sites):
            mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, site, vel, 0)
            out[i, leg] = vel[3:]
    return out


def frame_penetration(foot_pos: np.ndarray, origin: np.ndarray, axes: np.ndarray) -> np.ndarray:
    """(n, L) depth of the feet along their soil frames' normals, m (>= 0): on terrain the tread's
    or, against a step, the riser's (``origin`` (n, L, 3), ``axes`` (n, L, 3, 3) from :func:`soil_frames`)."""
    return np.maximum(0.0, -np.einsum("nla,nla->nl", foot_pos - origin, axes[..., 2]))


def soil_frames(robot: RobotModel, states: np.ndarray) -> dict[str, np.ndarray]:
    """The feet's soil frames at the samples, from the saved states: ``soil_frame_origin`` (n, L, 3), m,
    and ``soil_frame_axes`` (n, L, 3, 3), columns = the frame's x, y, z (normal) axes in world."""
    m = robot.model
    d = mujoco.MjData(m)
    n, L = states.shape[0], robot.n_legs
    origin, axes = np.zeros((n, L, 3)), np.zeros((n, L, 3, 3))
    mat = np.zeros(9)
    for i in range(n):
        mujoco.mj_setState(m, d, states[i], _STATE)
        for leg, k in enumerate(robot.soil_frames):
            origin[i, leg] = d.mocap_pos[k]
            mujoco.mju_quat2Mat(mat, d.mocap_quat[k])
            axes[i, leg] = mat.reshape(3, 3)
    return {"soil_frame_origin": origin, "soil_frame_axes": axes}


#: rad: a trunk tilted less than this at the fall collapsed "down", not towards a side
TIP_ANGLE = 0.1


def tipping_direction(robot: RobotModel, states: np.ndarray, time: np.ndarray, fell_at: float) -> str:
    """Which way the trunk tipped as it fell: "forward", "backward", "left", "right" or "down".

    From the body blocks' heights at the fall against t = 0 (MuJoCo's kinematics of the
    recorded states): the trunk's pitch is the difference of the front and rear blocks'
    drops over their distance, its roll that of the left and right blocks (for a body
    without lateral extent, block 1's roll). The larger tilt names the direction if it
    exceeds :data:`TIP_ANGLE`; else the robot sank "down" more or less level.
    """
    m = robot.model
    d = mujoco.MjData(m)
    i = min(int(np.searchsorted(time, fell_at)), len(states) - 1)
    pos, roll = [], 0.0
    for k in (0, i):
        mujoco.mj_setState(m, d, states[k], _STATE)
        mujoco.mj_kinematics(m, d)
        pos.append(d.xpos[robot.block_bodies].copy())
        if k == i:
            r = d.xmat[robot.block_bodies[0]].reshape(3, 3)
            roll = math.atan2(r[2, 1], r[2, 2])
    start, now = pos
    drop = start[:, 2] - now[:, 2]
    x, y = start[:, 0] - start[:, 0].mean(), start[:, 1] - start[:, 1].mean()

    def tilt(coord):
        ahead, behind = coord > 1e-6, coord < -1e-6
        if not ahead.any() or not behind.any():
            return None
        span = coord[ahead].mean() - coord[behind].mean()
        return math.atan2(drop[ahead].mean() - drop[behind].mean(), span)

    pitch = tilt(x) or 0.0  # > 0: the front dropped more
    side = tilt(y)
    side = -roll if side is None else side  # > 0: the left dropped more (roll about +x lifts the left)
    if max(abs(pitch), abs(side)) < TIP_ANGLE:
        return "down"
    if abs(pitch) >= abs(side):
        return "forward" if pitch > 0 else "backward"
    return "left" if side > 0 else "right"


def _check_memory(n_rec: int, nstate: int, robot: RobotModel) -> None:
    """Refuse a run whose recording cannot fit in half the machine's memory (ConfigError)."""
    per_sample = nstate + 4 * robot.n_joints + len(robot.spine_qpos) + 26 * robot.n_legs + 12  # float64s
    need = 8.0 * per_sample * n_rec * 2  # (the signals and their copy in the result)
    try:
        have = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return
    if need > 0.5 * have:
        raise ConfigError(
            f"the recording of this run needs about {need / 2**30:.1f} GiB ({n_rec} samples), more than half of "
            f"this machine's {have / 2**30:.1f} GiB: raise simulation.record_interval or shorten simulation.duration"
        )


class _Progress:
    def __init__(self, total: float):
        from tqdm import tqdm

        self.bar = tqdm(
            total=round(total, 3),
            unit="sim s",
            file=sys.stderr,
            leave=False,
            bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} sim s [{elapsed}<{remaining}]",
        )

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
