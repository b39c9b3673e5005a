"""Simulation: the step loop that ties model, soil law, joint control and gait together.

Each physics step k, from t_k to t_k + h (``simulation.timestep``)::

    mj_step1   positions and velocities at t_k (foot points, actuator lengths)
    soil       the law's actuator rows from a guess of the step's velocity
               (:class:`legsim.physics.contact.SoilContact`)
    control    PD feed-forward from the gait reference, written to ctrl
    record     every ``record_interval``, the MuJoCo integration state at t_k
    mj_step2   actuation, constraint forces, implicit integration
    check      the soil force that acted against the law at the velocity the
               step applied, and every joint torque against its limit; where
               they disagree the state is restored and the step taken again
    accumulate the acted foot forces, joint torques and joint work

Signals that describe what acted over time (``foot_force``, ``joint_torque``,
``joint_power``) are the means over each sample's record interval
``[t_i, t_i + record_interval)``, so impulses and work computed from the file are
exact. Kinematic signals are the state at ``t_i``, recomputed after the run from
the recorded states with MuJoCo's forward kinematics.
"""

from __future__ import annotations

import math
import os
import sys
import time as _time
from dataclasses import dataclass
from typing import NamedTuple

import mujoco
import numpy as np

from legsim import __version__
from legsim.config import Config, config_to_toml
from legsim.physics import contact
from legsim.physics.regions import choose_soils, soil_table
from legsim.robots.terrain import mean_clearance, place_frames
from legsim.physics.contact import MAX_ITERATIONS, SoilContact, copy_frames
from legsim.physics.engine import (
    DIVERGED_ENERGY,
    DIVERGED_RESET,
    DIVERGED_SPEED,
    EngineSettings,
    recording,
    run_engine,
)
from legsim.physics.native import Native
from legsim.physics.control import JointController, acted_pd_torque_entry
from legsim.errors import ConfigError, OutOfReach, SimulationDiverged
from legsim.gaits.base import Gait
from legsim.gaits.cpg import commanded_parts, commanded_pattern
from legsim.gaits.registry import make_gait
from legsim.robots.model import RobotModel, build_model, model_key
from legsim.physics.resolution import energy_threshold, soil_resolution
from legsim.result import PEAK_WINDOW, Result, Status, fall_time, pattern_errors, schedule_parts, summarize
from legsim.physics.soil import SoilParams, spring_energy_kernel

__all__ = ["simulate", "Simulation", "initial_state", "PEAK_WINDOW", "UNRESOLVED_SHARE", "INSTABILITY_WARNINGS",
           "SOLVE_WARNINGS", "FULL_WARNINGS"]

_STATE = mujoco.mjtState.mjSTATE_INTEGRATION
_CHUNK = 2048  # gait references are evaluated this many steps at a time
_CHECK_INTERVAL = 0.01  # s between fall / divergence checks
_MAX_SPEED = 1e3  # m/s or rad/s: anything faster is a numerical blow-up
_FORCE_SATURATION = 1e8  # N m: a feed-forward this large makes MuJoCo clamp the actuator at its limit
# MuJoCo's instability warnings: any of them makes the run "diverged"
#: the signals the engine records during the run
_RECORDED = ("time", "base_pos", "base_quat", "com_pos", "trunk_height", "joint_angle", "joint_velocity", "spine_angle",
             "foot_pos", "hip_pos", "foot_vel", "foot_force", "foot_force_step", "foot_step_vel", "soil_anchor",
             "soil_damping", "contact", "soil_exact", "sliding", "slip", "joint_torque", "joint_torque_peak",
             "joint_power")
INSTABILITY_WARNINGS = ("mjWARN_BADQACC", "mjWARN_BADQVEL", "mjWARN_BADQPOS", "mjWARN_BADCTRL")
# a run whose contact force missed the law by more than this share of the weight's impulse
# (weight times simulated time) is "unresolved"
UNRESOLVED_SHARE = 1e-4
# the step's solve failed (singular or unconverged effective inertia): the run is "unresolved"
SOLVE_WARNINGS = ("mjWARN_INERTIA",)
# MuJoCo dropped contacts or constraints (its arena is full): the run is "unresolved"
FULL_WARNINGS = ("mjWARN_CONTACTFULL", "mjWARN_CNSTRFULL")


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
    terrain = robot.terrain
    if not terrain.flat:  # the lowest foot ``clearance`` above the terrain under it
        mujoco.mj_kinematics(m, d)
        feet = d.site_xpos[robot.foot_sites]
        d.qpos[2] += clearance - float((feet[:, 2] - terrain.height(feet[:, 0], feet[:, 1])).min())
        mujoco.mj_kinematics(m, d)
        place_frames(terrain.kind, terrain.prm, terrain.grid, d.site_xpos, np.asarray(robot.foot_sites, np.int64),
                     np.ones(robot.n_legs, dtype=bool), d.mocap_pos, d.mocap_quat)
    mujoco.mj_forward(m, d)
    if not terrain.flat:
        _check_start(robot, d)
    return d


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
                "move the terrain away from the start (steps_start, center) or flatten it there")


@dataclass
class _Outcome:
    n_samples: int
    fell_at: float | None
    error: SimulationDiverged | OutOfReach | None
    unresolved_steps: int = 0
    resteps: int = 0  # the loop's re-steps; the contact's trial steps are added in all_resteps
    energy_created: float = 0.0
    soil: SoilContact | None = None  # its counters: inexact steps, unresolved impulse

    @property
    def all_resteps(self) -> int:
        return self.resteps + (0 if self.soil is None else self.soil.probe_steps)

    @property
    def inexact_steps(self) -> int:
        return 0 if self.soil is None else self.soil.inexact_steps

    @property
    def unresolved_impulse(self) -> float:
        return 0.0 if self.soil is None else self.soil.unresolved_impulse


class _Recorder:
    """Per-sample arrays the loop fills: states, references and what acted over each interval."""

    def __init__(self, n_rec: int, nstate: int, n_legs: int, n_joints: int, every: int, window: int):
        L, J = n_legs, n_joints
        self.every = every
        self._window = max(1, window)  # steps per block of the peak torque
        self._block = np.zeros(J)
        self._block_n = 0
        self.states = np.zeros((n_rec, nstate))
        self.refs = np.zeros((n_rec, J))
        self.step = {
            "foot_force": np.zeros((n_rec, L, 3)),
            "foot_force_step": np.zeros((n_rec, L, 3)),
            "foot_step_vel": np.zeros((n_rec, L, 3)),
            "soil_anchor": np.zeros((n_rec, L, 2)),
            "soil_damping": np.zeros((n_rec, L, 3)),
            "contact": np.zeros((n_rec, L), dtype=bool),
            "soil_exact": np.ones(n_rec, dtype=bool),
            "sliding": np.zeros((n_rec, L), dtype=bool),
            "slip": np.zeros((n_rec, L)),
            "joint_torque": np.zeros((n_rec, J)),
            "joint_torque_peak": np.zeros((n_rec, J)),
            "joint_power": np.zeros((n_rec, J)),
            "soil_region": np.zeros((n_rec, L), dtype=np.int64),
        }
        self._impulse = np.zeros(3 * L)
        self._torque = np.zeros(J)
        self._peak = np.zeros(J)
        self._work = np.zeros(J)

    def first_step(self, i: int, soil: SoilContact | None, region: np.ndarray | None = None) -> None:
        """The law's inputs and force at the first step of sample i's interval (and each foot's soil region)."""
        if soil is None:
            return
        if region is not None:
            self.step["soil_region"][i] = region
        L = soil.n
        s = self.step
        s["foot_force_step"][i] = np.reshape(soil.force, (L, 3))
        s["foot_step_vel"][i] = np.reshape(soil.velocity, (L, 3))
        s["soil_anchor"][i] = np.reshape(soil.anchor, (L, 2))
        s["soil_damping"][i] = np.reshape(soil.damping, (L, 3))
        s["contact"][i] = soil.contact
        s["soil_exact"][i] = soil.exact
        s["sliding"][i] = soil.sliding

    def add(self, soil: SoilContact | None, torque: np.ndarray, work: np.ndarray, axes=None) -> None:
        """One step: its soil force (in its frames' ``axes`` (L, 3, 3) if given, to world axes), torque, work."""
        if soil is not None:
            if axes is None:
                self._impulse += soil.force
            else:
                f = np.reshape(soil.force, (-1, 3))  # (the engine's sum, term by term)
                world = axes[:, :, 0] * f[:, 0:1] + axes[:, :, 1] * f[:, 1:2] + axes[:, :, 2] * f[:, 2:3]
                self._impulse += world.ravel()
        self._torque += torque
        self._block += torque
        self._block_n += 1
        if self._block_n == self._window:  # a block of PEAK_WINDOW is complete: its mean counts
            np.maximum(self._peak, np.abs(self._block) / self._window, out=self._peak)
            self._block[:] = 0.0
            self._block_n = 0
        self._work += work

    def close(self, i: int, soil: SoilContact | None, h: float) -> None:
        """Sample i's interval is complete: store the means over it."""
        s, R = self.step, self.every
        if soil is not None:
            s["foot_force"][i] = (self._impulse / R).reshape(-1, 3)
            s["slip"][i] = soil.slip
        s["joint_torque"][i] = self._torque / R
        s["joint_torque_peak"][i] = self._peak
        s["joint_power"][i] = self._work / (R * h)
        self._impulse[:] = 0.0
        self._torque[:] = 0.0
        self._peak[:] = 0.0
        self._work[:] = 0.0


class EngineSetup(NamedTuple):
    """A run's soil contact, engine settings and energy monitor (:meth:`Simulation.engine_setup`)."""

    soil: SoilContact
    settings: EngineSettings
    energy: object  # the run's energy monitor (its threshold, initial energy)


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
                "integrator, gravity or ground differ); build it with legsim.build_model(config) or leave it out")
        self.robot = robot if robot is not None else build_model(config)
        self.gait = make_gait(config, self.robot)
        self.soil = SoilParams.from_config(config.ground.soil, config.robot.legs.foot_radius)

    def run(self, hook=None) -> Result:
        """Simulate ``simulation.duration`` seconds and return the result.

        ``hook(data)``, if given, is called every 10 ms of simulated time (a live
        viewer); returning False stops the run there.

        A fall does not raise: it is reported in the summary. A divergence stops
        the run; the result holds everything up to it, its status is
        ``"diverged"`` and ``result.error`` is the :class:`SimulationDiverged`.
        A gait that cannot go on (an online CPG whose foot target leaves the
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
        rec = _Recorder(n_rec, nstate, robot.n_legs, robot.n_joints, every, int(round(PEAK_WINDOW / dt)))

        d = initial_state(robot, self.gait, sim.initial_clearance)
        resolution = None
        if robot.has_ground:  # the stiffest soil decides (the ground's or a region's)
            soils = [self.soil] + [SoilParams.from_config(r, cfg.robot.legs.foot_radius) for r in cfg.ground.soil.regions]
            resolution = max((soil_resolution(robot, d, p, sim) for p in soils), key=lambda r: r.omega_h)
        refused = resolution is not None and not resolution.resolved and sim.resolution_check
        wall0 = _time.perf_counter()
        compiled = self.uses_engine(hook) and not refused
        stepped = self.step_gait
        if compiled:
            try:
                references = self._references(n_steps + every)
            except OutOfReach:  # a CPG target leaves the workspace: stop where the stepper asks for it
                compiled, stepped = False, True
        if refused:
            outcome = _Outcome(0, None, None)
        elif compiled:
            outcome, recording_ = self._run_engine(d, n_steps, every, n_rec, nstate, references)
        else:
            outcome = self._loop(d, n_steps, every, rec, hook, stepped)
        warnings = mujoco_warnings(d)
        bad = {k: v for k, v in warnings.items() if k in INSTABILITY_WARNINGS}
        if bad and outcome.error is None:
            outcome.error = SimulationDiverged(float(d.time), f"MuJoCo warned {bad}", _HINT)
        n = outcome.n_samples
        if compiled:
            signals = {name: getattr(recording_, name)[:n] for name in _RECORDED}
            signals["foot_penetration"] = np.maximum(0.0, -signals["foot_pos"][..., 2])
            signals["joint_ref"] = recording_.refs[:n]
            states = recording_.states[:n]
        else:
            signals = self._signals(rec.states[:n])
            signals["joint_ref"] = rec.refs[:n]
            for k, v in rec.step.items():
                signals[k] = v[:n]
            states = rec.states[:n]
        if compiled:
            signals["soil_region"] = recording_.soil_region[:n]
        if not self._table_has_regions():
            signals.pop("soil_region", None)
        if len(robot.soil_frames):
            signals.update(soil_frames(robot, states))
            signals["foot_penetration"] = frame_penetration(signals["foot_pos"], signals["soil_frame_origin"],
                                                            signals["soil_frame_axes"])
        wall = _time.perf_counter() - wall0  # stepping and signal reconstruction
        feet = signals["foot_pos"]
        left = robot.terrain.outside(feet[..., 0], feet[..., 1]).any(axis=1)
        off_grid = float(signals["time"][np.argmax(left)]) if left.any() else None
        simulated = float(signals["time"][-1]) if signals["time"].size else 0.0
        if refused:
            status, error = Status.UNRESOLVED, resolution.message
        elif isinstance(outcome.error, SimulationDiverged):
            status, error = Status.DIVERGED, str(outcome.error)
        elif outcome.error is not None:
            status, error = Status.ERROR, str(outcome.error)
        elif any(k in warnings for k in FULL_WARNINGS):
            full = {k: warnings[k] for k in FULL_WARNINGS if k in warnings}
            status = Status.UNRESOLVED
            error = (f"MuJoCo ran out of room for contacts or constraints ({full}) and dropped some: the results "
                     f"are not those of the model; raise the model's memory (legsim model --mjcf, <size memory>) "
                     f"or keep the trunk and knees off the ground")
        elif any(k in warnings for k in SOLVE_WARNINGS):
            failed = {k: warnings[k] for k in SOLVE_WARNINGS if k in warnings}
            status = Status.UNRESOLVED
            error = (f"MuJoCo's step solve did not converge ({failed}, of {outcome.n_samples * every} steps): "
                     f"the results are not those of the model; try a smaller simulation.timestep or fewer legs")
        elif outcome.unresolved_steps > 0:
            status = Status.UNRESOLVED
            error = (f"in {outcome.unresolved_steps} steps the soil contact found no force within its bounds in "
                     f"{MAX_ITERATIONS} active-set iterations; try a smaller simulation.timestep")
        elif outcome.unresolved_impulse > UNRESOLVED_SHARE * robot.total_mass * cfg.simulation.gravity * simulated:
            status = Status.UNRESOLVED
            error = (f"in {outcome.inexact_steps} steps the soil contact could not match the law with its "
                     f"saturations (rows kept at a bound); there the force that acted differs from the law by "
                     f"{outcome.unresolved_impulse:.3g} N s in all, more than {100 * UNRESOLVED_SHARE:g} % of the "
                     f"weight's impulse; try a smaller simulation.timestep, or ground.soil.friction instead of "
                     f"ground.soil.tangential_limit")
        elif off_grid is not None:
            status = Status.ERROR
            error = (f"a foot left the height field at t = {off_grid:.3f} s (there MuJoCo has no ground and the "
                     "soil only continues the border cells); enlarge ground.terrain.size or move "
                     "ground.terrain.center")
        elif outcome.fell_at is not None:
            status, error = Status.FELL, None
        else:
            status, error = Status.OK, None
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
            "soil_step_resolution": None if resolution is None else resolution.omega_h,
            "wall_time_s": wall,
            "legsim_version": __version__,
            "mujoco_version": mujoco.__version__,
        }
        if outcome.fell_at is not None and signals["time"].size:
            # the crossing itself, not the 10 ms check that saw it
            crossed = fall_time(signals["time"], signals["trunk_height"], signals["base_quat"],
                                cfg.fall.min_height, cfg.fall.max_tilt)
            info["fell_at_s"] = outcome.fell_at if crossed is None else crossed
            info["fall_direction"] = tipping_direction(robot, states, signals["time"], info["fell_at_s"])
        summary = summarize(signals, settle_time=self.gait.settle_time, joint_names=robot.joint_names,
                            gravity=cfg.simulation.gravity, **info)
        if cfg.gait.type == "cpg":
            summary.update(pattern_errors(summary, *commanded_pattern(cfg.gait.cpg, robot.n_legs)))
            summary["schedule_parts"] = schedule_parts(signals, commanded_parts(cfg.gait.cpg, robot.n_legs),
                                                       cfg.gait.cpg.ramp_time)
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

    def _soils(self, soil: SoilContact, d: mujoco.MjData):
        """The run's soil table and each foot's region (chosen now from where the feet start)."""
        table = soil_table(self.config.ground.soil, soil.h, float(soil.buffers.prm[0, 11]),
                           self.config.robot.legs.foot_radius)
        region = np.zeros(self.robot.n_legs, dtype=np.int64)
        if table.has_regions:
            choose_soils(table.start, table.xy, table.rows, d.site_xpos, np.asarray(self.robot.foot_sites, np.int64),
                         np.ones(self.robot.n_legs, dtype=bool), soil.buffers.prm, region)
        return table, region

    def _table_has_regions(self) -> bool:
        return bool(self.config.ground.soil.regions) and self.robot.has_ground

    def uses_engine(self, hook=None) -> bool:
        """Whether :meth:`run` steps compiled (:mod:`legsim.physics.engine`): everything but an
        online gait, a stateful controller (integral or filtered derivative), a hook, or no
        ground; those run the Python loop over the same compiled steps."""
        controller = JointController(self.robot.gains, self.robot.model.opt.timestep)
        return (hook is None and self.robot.has_ground and not getattr(self.gait, "online", False)
                and not controller.needs_state and not self.python_loop and not self.step_gait)

    #: set True to run the Python loop whatever :meth:`uses_engine` says (for comparison)
    python_loop = False
    #: set True to advance a gait's stepper at every step even when it is not online (the
    #: Python loop; a run whose offline references raise OutOfReach falls back to it)
    step_gait = False

    def _references(self, total: int) -> tuple[np.ndarray, np.ndarray]:
        """(feed-forward, q_ref), (total, J) each: the gait's references of every step, in the
        Python loop's chunks (so that they are the same bit for bit)."""
        robot = self.robot
        dt = robot.model.opt.timestep
        controller = JointController(robot.gains, dt)
        ff = np.empty((total, robot.n_joints))
        qref = np.empty((total, robot.n_joints))
        for c0 in range(0, total, _CHUNK):
            q, dq = self.gait.reference(np.arange(c0, c0 + _CHUNK) * dt)
            n = min(_CHUNK, total - c0)
            qref[c0 : c0 + n] = q[:n]
            ff[c0 : c0 + n] = (robot.gains.kp * q + controller.native_kd * dq)[:n]
        return ff, qref

    def engine_setup(self, d: mujoco.MjData, every: int) -> "EngineSetup":
        """What the compiled engine needs to step this run from ``d``: its soil, settings and
        energy monitor (``every``: steps per recorded sample). Also for stepping a run in
        parts, as :mod:`legsim.gym` does (:func:`legsim.physics.engine.run_engine` with
        ``n_steps = 0`` steps one interval)."""
        cfg, robot = self.config, self.robot
        m = robot.model
        dt = m.opt.timestep
        integrator = cfg.simulation.integrator
        gains = robot.gains
        controller = JointController(gains, dt)
        soil = SoilContact(m, d, robot.soil_spring, robot.n_legs, self.soil,
                           position_weight=0.0 if integrator == "euler" else 1.0, implicit=integrator != "euler")
        if len(robot.soil_frames):  # footprints are kept in the world: the feet's frames
            copy_frames(soil.buffers, d.mocap_pos, d.mocap_quat)
        table, region = self._soils(soil, d)
        energy = _EnergyMonitor(m, d, robot, self.soil, soil, table)
        ctrl_bit = int(mujoco.mjtState.mjSTATE_CTRL)
        settings = EngineSettings(
            jq=np.asarray(robot.joint_qpos, dtype=np.int64), jd=np.asarray(robot.joint_dof, dtype=np.int64),
            kp=np.asarray(gains.kp, dtype=float), kd=np.asarray(controller.native_kd, dtype=float),
            limit=np.asarray(gains.torque_limit, dtype=float), limited=bool(np.isfinite(gains.torque_limit).any()),
            position_next=integrator == "discrete", velocity_next=integrator != "euler",
            soil_first=int(robot.soil_spring), n_legs=int(robot.n_legs), implicit=integrator != "euler",
            blocks=np.asarray(robot.block_bodies, dtype=np.int64), feet=np.asarray(robot.foot_sites, dtype=np.int64),
            hips=np.array([m.joint(f"hip_{leg + 1}").id for leg in range(robot.n_legs)], dtype=np.int64),
            spine=np.asarray(robot.spine_qpos, dtype=np.int64), min_height=float(cfg.fall.min_height),
            cos_max_tilt=math.cos(cfg.fall.max_tilt), stop_after=int(round(cfg.fall.stop_after / dt)),
            check_every=max(1, int(round(_CHECK_INTERVAL / dt))), max_speed=_MAX_SPEED,
            energy_threshold=float(energy.threshold), energy_on=bool(energy.enabled), every=every,
            window=max(1, int(round(PEAK_WINDOW / dt))), spec=int(_STATE),
            ctrl_at=mujoco.mj_stateSize(m, int(_STATE) & (ctrl_bit - 1)),
            max_solves=contact.MAX_COUPLED_SOLVES,  # read at each run: a test switches the solve off
            force_saturation=_FORCE_SATURATION, dt=dt, t_kind=int(robot.terrain.kind),
            t_prm=np.asarray(robot.terrain.prm, dtype=float), t_grid=np.ascontiguousarray(robot.terrain.grid, dtype=float),
            frames=bool(len(robot.soil_frames)), frame_sites=frame_sites(robot), regions=table.has_regions,
            reg_start=table.start, reg_xy=np.ascontiguousarray(table.xy), reg_rows=table.rows, region=region)
        return EngineSetup(soil, settings, energy)

    def _run_engine(self, d: mujoco.MjData, n_steps: int, every: int, n_rec: int, nstate: int, references):
        """The run through the compiled engine: (outcome, recording)."""
        cfg, robot = self.config, self.robot
        m = robot.model
        dt = m.opt.timestep
        soil, settings, energy = self.engine_setup(d, every)
        ff, qref = references
        rec = recording(n_rec, nstate, robot.n_legs, robot.n_joints, len(robot.spine_qpos))
        progress = _progress(cfg.simulation.progress, n_steps * dt)
        try:
            out = run_engine(Native.of(m, d), d, settings, soil.buffers, rec, ff, qref, n_steps)
        finally:
            if progress is not None:
                progress.update(n_steps * dt)
                progress.close()
        fell_at = None if out.fell_step is None else round(out.fell_step * dt, 9)
        error = None
        if out.code == DIVERGED_RESET:
            error = SimulationDiverged(out.step * dt, "MuJoCo detected a bad state and reset", _HINT)
        elif out.code == DIVERGED_SPEED:
            error = SimulationDiverged(out.step * dt, "velocities exceeded 1e3 (m/s or rad/s)", _HINT)
        elif out.code == DIVERGED_ENERGY:
            error = SimulationDiverged(out.step * dt, f"the mechanical energy rose {out.detail:.3g} J above the work "
                                                      f"the joints did: the step creates energy", _HINT)
        worst = out.energy_created
        if error is None:
            mujoco.mj_step1(m, d)  # the state after the last interval, for the final checks
            if not np.isfinite(d.qvel).all() or np.abs(d.qvel).max() > _MAX_SPEED:
                error = SimulationDiverged(d.time, "velocities exceeded 1e3 (m/s or rad/s) at the end of the run",
                                           _HINT)
            elif energy.enabled and math.isfinite(rec.scalars[2]):
                worst = max(worst, energy.energy() - rec.scalars[2] - rec.scalars[1])
        outcome = _Outcome(out.n_samples, fell_at, error, out.unresolved_steps, out.resteps, worst, soil)
        return outcome, rec

    def _loop(self, d: mujoco.MjData, n_steps: int, every: int, rec: _Recorder, hook=None,
              stepped: bool = False) -> _Outcome:
        cfg, robot = self.config, self.robot
        m = robot.model
        dt = m.opt.timestep
        nj = robot.n_joints
        gains = robot.gains
        controller = JointController(gains, dt)
        stateful = controller.needs_state
        native_kd = controller.native_kd
        kp = gains.kp
        limit = gains.torque_limit
        limited = bool(np.isfinite(limit).any())
        online = getattr(self.gait, "online", False) or stepped
        stepper = self.gait.stepper(dt) if online else None
        online = stepper is not None  # (an offline gait has no stepper to force)
        kp_list, kd_list = kp.tolist(), native_kd.tolist()
        integrator = cfg.simulation.integrator
        # Where the PD actuator's position and velocity terms are taken (see the README's
        # "what acted" section): discrete is implicit in both, implicitfast/implicit in velocity.
        pd_position_next = integrator == "discrete"
        pd_velocity_next = integrator != "euler"

        ctrl_pd = d.ctrl[:nj]
        soil = None
        if robot.has_ground:
            soil = SoilContact(m, d, robot.soil_spring, robot.n_legs, self.soil,
                               position_weight=0.0 if integrator == "euler" else 1.0,
                               implicit=integrator != "euler")
            if len(robot.soil_frames):  # footprints are kept in the world: the feet's frames
                copy_frames(soil.buffers, d.mocap_pos, d.mocap_quat)
        table, region = self._soils(soil, d) if soil is not None else (None, np.zeros(robot.n_legs, np.int64))
        no_contacts = [False] * robot.n_legs
        step1, step2 = mujoco.mj_step1, mujoco.mj_step2
        get_state, set_state = mujoco.mj_getState, mujoco.mj_setState
        saved = np.zeros(mujoco.mj_stateSize(m, _STATE))
        ctrl_bit = int(mujoco.mjtState.mjSTATE_CTRL)
        ctrl_at = mujoco.mj_stateSize(m, int(_STATE) & (ctrl_bit - 1))  # where ctrl sits in a state row

        fall = cfg.fall
        terrain = robot.terrain
        frames = frame_sites(robot)
        feet = np.asarray(robot.foot_sites, dtype=np.int64)
        check_every = max(1, int(round(_CHECK_INTERVAL / dt)))
        blocks = [int(b) for b in robot.block_bodies]
        block_ids = np.asarray(blocks, dtype=np.int64)
        n_blocks = len(blocks)
        cos_max_tilt = math.cos(fall.max_tilt)  # tilt > max_tilt (<= pi): the z axis' z component below this
        xpos, xmat = d.xpos, d.xmat
        qvel, qpos = d.qvel, d.qpos
        jq, jd = robot.joint_qpos, robot.joint_dof
        fell_at = None
        last_sample = n_steps  # the last recorded step; its interval runs to last_sample + every
        n_rec = 0
        resteps = unresolved = 0
        progress = _progress(cfg.simulation.progress, n_steps * dt)
        energy = _EnergyMonitor(m, d, robot, self.soil, soil, table)
        work_total = 0.0

        def step_again() -> None:
            """The current step once more from its saved start, with the rows written now."""
            set_state(m, d, saved, _STATE)
            step1(m, d)
            soil.rewrite()
            ctrl_pd[:] = u
            step2(m, d)

        if soil is not None:
            soil.attach_stepper(step_again)

        try:
            k = 0
            while k < last_sample + every:
                chunk0 = k
                chunk1 = chunk0 + _CHUNK
                if not online:
                    q_ref, dq_ref = self.gait.reference(np.arange(chunk0, chunk1) * dt)
                    ff = kp * q_ref + native_kd * dq_ref
                while k < chunk1 and k < last_sample + every:
                    step1(m, d)
                    if d.time < k * dt - 0.5 * dt:
                        # MuJoCo resets the data when it detects an instability.
                        raise SimulationDiverged(k * dt, "MuJoCo detected a bad state and reset", _HINT)
                    if soil is not None:
                        soil.begin()
                    if online:
                        qr, dqr = stepper.step(soil.contact if soil is not None else no_contacts)
                        if stateful:
                            ctrl_pd[:] = controller.feedforward(np.array(qr), np.array(dqr), qpos[jq], qvel[jd])
                        else:
                            ctrl_pd[:] = [a * q + b * v for a, q, b, v in zip(kp_list, qr, kd_list, dqr)]
                    else:
                        qr = q_ref[k - chunk0]
                        if stateful:
                            ctrl_pd[:] = controller.feedforward(qr, dq_ref[k - chunk0], qpos[jq], qvel[jd])
                        else:
                            ctrl_pd[:] = ff[k - chunk0]
                    u = ctrl_pd.copy()
                    q0, v0 = qpos[jq], qvel[jd]
                    recorded = k % every == 0 and k <= last_sample
                    if fell_at is None:  # at every step: the run's end must not jump with a check interval
                        height = (sum(xpos[b, 2] for b in blocks) / n_blocks if terrain.flat else
                                  mean_clearance(terrain.kind, terrain.prm, terrain.grid, xpos, block_ids))
                        if height < fall.min_height or xmat[blocks[0], 8] < cos_max_tilt:
                            fell_at = round(d.time, 9)
                            stop = min(n_steps, k + int(round(fall.stop_after / dt)))
                            last_sample = min(last_sample, -(-stop // every) * every)
                    if k % check_every == 0:
                        created = energy.created(work_total) if energy.enabled else 0.0
                        if created > energy.threshold:
                            raise SimulationDiverged(
                                d.time, f"the mechanical energy rose {created:.3g} J above the work the joints "
                                        f"did: the step creates energy", _HINT)
                        if not np.isfinite(qvel).all() or np.abs(qvel).max() > _MAX_SPEED:
                            raise SimulationDiverged(d.time, "velocities exceeded 1e3 (m/s or rad/s)", _HINT)
                        if progress is not None:
                            progress.update(check_every * dt)
                        if hook is not None and hook(d) is False:
                            n_rec = min(n_rec, k // every)  # drop samples whose interval is incomplete
                            return _Outcome(n_rec, fell_at, None, unresolved, resteps, energy.worst, soil)
                    get_state(m, d, saved, _STATE)  # after the hook: what it applies is part of the step
                    if recorded:
                        rec.states[n_rec] = saved
                        rec.refs[n_rec] = qr
                        n_rec += 1
                    step2(m, d)
                    iterations = 0
                    while True:
                        torque, forced = _acted_torque(d, u, kp, native_kd, limit, limited, q0, v0, jq, jd, dt,
                                                       pd_position_next, pd_velocity_next)
                        ok = True
                        if soil is not None:
                            applied = soil.applied_velocity()
                            ok = soil.retry(applied)
                        if ok and forced is None:
                            break
                        iterations += 1
                        if iterations >= MAX_ITERATIONS:
                            # accepted as it is: inexact (counted) if its bounds hold; else one more
                            # step with constant forces inside them; unresolved if even that fails
                            if soil is not None and not soil.bounds_hold(applied):
                                soil.clamp_to_bounds(applied)
                                set_state(m, d, saved, _STATE)
                                step1(m, d)
                                soil.rewrite()
                                ctrl_pd[:] = u
                                step2(m, d)
                                resteps += 1
                                torque, _ = _acted_torque(d, u, kp, native_kd, limit, limited, q0, v0, jq, jd,
                                                          dt, pd_position_next, pd_velocity_next)
                                applied = soil.applied_velocity()
                                if not soil.bounds_hold(applied):
                                    unresolved += 1
                            break
                        resteps += 1
                        set_state(m, d, saved, _STATE)
                        step1(m, d)
                        if soil is not None:
                            soil.rewrite()
                        if forced is not None:
                            u = np.where(forced != 0, forced * _FORCE_SATURATION, u)
                        ctrl_pd[:] = u
                        step2(m, d)
                    if soil is not None:
                        soil.accept(applied)
                    axes = None
                    if frames.size:  # the step's soil frames (for its force in world axes)
                        axes = d.site_xmat[frames].reshape(-1, 3, 3).copy()
                    if recorded:
                        rec.first_step(n_rec - 1, soil, region)
                    if frames.size or (table is not None and table.has_regions):  # the free feet's next frames, soils
                        movable = ~(soil.buffers.was | soil.buffers.contact)
                        if frames.size:
                            place_frames(terrain.kind, terrain.prm, terrain.grid, d.site_xpos, feet, movable,
                                         d.mocap_pos, d.mocap_quat)
                            copy_frames(soil.buffers, d.mocap_pos, d.mocap_quat)
                        if table.has_regions:
                            choose_soils(table.start, table.xy, table.rows, d.site_xpos, feet, movable,
                                         soil.buffers.prm, region)
                    if recorded and iterations:
                        rec.states[n_rec - 1, ctrl_at : ctrl_at + m.nu] = d.ctrl  # the controls that acted
                    work = torque * (qpos[jq] - q0)
                    work_total += float(work.sum())
                    if hook is not None and (d.xfrc_applied.any() or d.qfrc_applied.any()):
                        work_total += applied_power(m, d) * dt  # a hook's pushes are work done too
                    rec.add(soil, torque, work, axes)
                    if (k + 1) % every == 0:
                        rec.close(n_rec - 1, soil, dt)
                    k += 1
        except (SimulationDiverged, OutOfReach) as err:
            n_rec = min(n_rec, k // every)  # steps 0..k-1 were taken: drop samples whose interval is incomplete
            return _Outcome(n_rec, fell_at, err, unresolved, resteps, energy.worst, soil)
        finally:
            if progress is not None:
                progress.close()
        step1(m, d)  # the state after the last interval, for the final checks
        if not np.isfinite(qvel).all() or np.abs(qvel).max() > _MAX_SPEED:
            return _Outcome(n_rec, fell_at, SimulationDiverged(d.time, "velocities exceeded 1e3 (m/s or rad/s) "
                                                                      "at the end of the run", _HINT),
                            unresolved, resteps, energy.worst, soil)
        if energy.enabled:
            energy.created(work_total)
        return _Outcome(n_rec, fell_at, None, unresolved, resteps, energy.worst, soil)

    # -- after the run ----------------------------------------------------------------

    def _signals(self, states: np.ndarray) -> dict[str, np.ndarray]:
        """The kinematic signals at the samples, from the saved integration states."""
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
            "spine_angle": np.zeros((n, S)),
            "foot_pos": np.zeros((n, L, 3)),
            "hip_pos": np.zeros((n, L, 3)),
            "foot_vel": np.zeros((n, L, 3)),
        }
        b0 = robot.block_bodies[0]
        block_ids = np.asarray(robot.block_bodies, dtype=np.int64)
        vel = np.zeros(6)
        hips = [m.joint(f"hip_{leg + 1}").id for leg in range(L)]
        for i in range(n):
            mujoco.mj_setState(m, d, states[i], _STATE)
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            mujoco.mj_comVel(m, d)  # the body velocities mj_objectVelocity reads
            out["time"][i] = d.time
            out["base_pos"][i] = d.xpos[b0]
            out["base_quat"][i] = d.xquat[b0]
            out["com_pos"][i] = d.subtree_com[0]
            if robot.terrain.flat:
                out["trunk_height"][i] = d.xpos[robot.block_bodies, 2].mean()
            else:
                t = robot.terrain
                out["trunk_height"][i] = mean_clearance(t.kind, t.prm, t.grid, d.xpos, block_ids)
            out["joint_angle"][i] = d.qpos[robot.joint_qpos]
            out["joint_velocity"][i] = d.qvel[robot.joint_dof]
            out["spine_angle"][i] = d.qpos[robot.spine_qpos]
            out["foot_pos"][i] = d.site_xpos[robot.foot_sites]
            out["hip_pos"][i] = d.xanchor[hips]
            for leg, site in enumerate(robot.foot_sites):
                mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, site, vel, 0)
                out["foot_vel"][i, leg] = vel[3:]
        out["foot_penetration"] = np.maximum(0.0, -out["foot_pos"][..., 2])  # (on terrain: along the frames, later)
        return out


def frame_sites(robot: RobotModel) -> np.ndarray:
    """(L,) site ids of the feet's soil frames (empty on flat ground)."""
    m = robot.model
    if not len(robot.soil_frames):
        return np.zeros(0, dtype=np.int64)
    return np.array([m.site(f"soil_frame_{leg + 1}").id for leg in range(robot.n_legs)], dtype=np.int64)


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
            f"this machine's {have / 2**30:.1f} GiB: raise simulation.record_interval or shorten simulation.duration")


def applied_power(m: mujoco.MjModel, d: mujoco.MjData) -> float:
    """Power of ``qfrc_applied`` and ``xfrc_applied`` (at the body centres of mass) at ``d.qvel``, W.

    The kinematics in ``d`` must be those the forces act at (after ``mj_step1``).
    """
    qfrc = d.qfrc_applied.copy()
    for body in np.nonzero(np.abs(d.xfrc_applied).sum(axis=1))[0]:
        mujoco.mj_applyFT(m, d, d.xfrc_applied[body, :3], d.xfrc_applied[body, 3:], d.xipos[body], int(body), qfrc)
    return float(qfrc @ d.qvel)


def mujoco_warnings(d: mujoco.MjData) -> dict[str, int]:
    """MuJoCo's warning counters that fired during a run: name -> count."""
    out = {}
    for name, w in mujoco.mjtWarning.__members__.items():
        if name == "mjNWARNING":
            continue
        count = int(d.warning[int(w)].number)
        if count:
            out[name] = count
    return out


def _acted_torque(d, u, kp, kd, limit, limited, q0, v0, jq, jd, h, position_next, velocity_next):
    """(J,) PD torques that acted over the step just taken, and the joints to force into saturation.

    The actuator computes ``u - kp q - kd dq``; MuJoCo's integrators take q at the end
    of the step (discrete) or the start, and dq at the end (implicit ones) or the
    start (euler). An actuator whose start-of-step force is beyond its limit is
    clamped by MuJoCo and has no implicit terms: its torque is the limit.

    Returns:
        torque (J,) in N m, and None or a (J,) array of -1/0/+1: joints whose torque
        exceeded the limit and must be clamped (re-step).
    """
    torque, forced, over = acted_pd_torque_entry(d.qpos, d.qvel, jq, jd, u, kp, kd, limit, limited, q0, v0,
                                          position_next, velocity_next)
    return torque, (forced if over else None)


class _EnergyMonitor:
    """Mechanical energy of the robot (kinetic, gravity, joint springs, soil springs) against joint work.

    ``created(work)`` is how far the energy rose above its start plus the work the
    joint actuators did: zero or negative for a correct step (soil damping, joint
    damping and the implicit integrator only dissipate).
    """

    def __init__(self, m, d, robot, params: SoilParams, soil: SoilContact | None, table=None):
        self.m, self.d, self.soil = m, d, soil
        self.e0 = None
        self.worst = 0.0
        self.threshold = energy_threshold(robot, m)
        # A saturated spring does not store what its force does (the paper's saturation
        # blocks hold the anchor): the law is then not passive and the check is off.
        every = [params] if table is None else table.params
        saturating = any(math.isfinite(p.t_limit[0]) or math.isfinite(p.t_limit[1]) or math.isfinite(p.n_limit[1])
                         for p in every)
        self.enabled = soil is None or not saturating

    def energy(self) -> float:
        m, d = self.m, self.d
        mujoco.mj_energyPos(m, d)
        mujoco.mj_energyVel(m, d)
        e = float(d.energy[0] + d.energy[1])
        if self.soil is not None:
            b = self.soil.buffers  # (each foot on its own soil's constants, as the engine counts it)
            e += spring_energy_kernel(b.pos, b.stored, b.was, b.prm, b.deep)
        return e

    def created(self, work: float) -> float:
        e = self.energy()
        if self.e0 is None:
            self.e0 = e
        created = e - self.e0 - work
        self.worst = max(self.worst, created)
        return created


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
