"""The run core: every run, episode and study steps through here.

::

    RunSetup (setup)  ->  advance (the compiled engine, in one call or in parts)  ->  run_status  ->  Result
    model, soil buffers,     references: a table, the compiled CPG, or rows        ok / fell / diverged /
    gait source, controller, given per part (an episode's actions, a Python         unresolved / error,
    recording, counters      gait's steps); a hook between parts                   with its message

:func:`setup` builds the record of one run from a :class:`legsim.physics.simulation.Simulation`
and its initial :class:`mujoco.MjData`; :func:`advance` steps it (:func:`legsim.physics.engine.run_engine`)
up to a step or to its end; :func:`outcome_error` turns how the engine stopped into the run's
error; :func:`run_status` decides the status and its message from the run's counters and
MuJoCo's warnings. :meth:`Simulation.run`, the Gymnasium environment, the viewer (a hook),
tune, inverse and the studies all go through these functions; there is no other step loop.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from legsim import kernel_cache
from legsim.errors import OutOfReach, SimulationDiverged
from legsim.physics import contact
from legsim.physics.adaptation import adaptation_settings
from legsim.physics.auto_integrator import folded_damping, twin_of
from legsim.physics.balance import balance_settings
from legsim.physics.contact import MAX_ITERATIONS, SoilBuffers, SoilContact, copy_frames, soil_buffers
from legsim.physics.control import JointController
from legsim.physics.engine import (
    DIVERGED_ENERGY,
    DIVERGED_RESET,
    DIVERGED_SPEED,
    K_STEP,
    OUT_OF_REACH,
    SOURCE_CPG,
    SOURCE_TABLE,
    EngineOutcome,
    EngineSettings,
    EngineState,
    MjViews,
    Recording,
    Work,
    engine_state,
    recording,
    run_engine,
    work,
)
from legsim.physics.feedback import check_feedback, leg_planes, posture_settings
from legsim.physics.heading import heading_settings, leg_sides
from legsim.physics.lookahead import lookahead_settings
from legsim.physics.native import Native
from legsim.physics.reflex import reflex_settings
from legsim.physics.regions import choose_soils, soil_table
from legsim.physics.resolution import energy_threshold
from legsim.physics.soil import SoilParams, spring_energy_kernel
from legsim.physics.timing import timing_settings
from legsim.result import PEAK_WINDOW, Status

if TYPE_CHECKING:
    from legsim.gaits.cpg_kernel import CPGState, CPGTables

__all__ = [
    "RunSetup",
    "setup",
    "advance",
    "outcome_error",
    "run_status",
    "EnergyMonitor",
    "frame_sites",
    "mujoco_warnings",
    "instability_error",
    "check_every",
    "STATE_SPEC",
    "CHECK_INTERVAL",
    "MAX_SPEED",
    "FORCE_SATURATION",
    "UNRESOLVED_SHARE",
    "INSTABILITY_WARNINGS",
    "SOLVE_WARNINGS",
    "FULL_WARNINGS",
    "HINT",
]

#: the recorded state's mjtState
STATE_SPEC = mujoco.mjtState.mjSTATE_INTEGRATION
#: s between fall / divergence checks (and the calls of a run's hook)
CHECK_INTERVAL = 0.01
#: m/s or rad/s: anything faster is a numerical blow-up
MAX_SPEED = 1e3
#: N m: a feed-forward this large makes MuJoCo clamp the actuator at its limit
FORCE_SATURATION = 1e8
#: a run whose contact force missed the law by more than this share of the weight's impulse
#: (weight times simulated time) is "unresolved"
UNRESOLVED_SHARE = 1e-4
#: MuJoCo's instability warnings: any of them makes the run "diverged"
INSTABILITY_WARNINGS = ("mjWARN_BADQACC", "mjWARN_BADQVEL", "mjWARN_BADQPOS", "mjWARN_BADCTRL")
#: the step's solve failed (singular or unconverged effective inertia): the run is "unresolved"
SOLVE_WARNINGS = ("mjWARN_INERTIA",)
#: MuJoCo dropped contacts or constraints (its arena is full): the run is "unresolved"
FULL_WARNINGS = ("mjWARN_CONTACTFULL", "mjWARN_CNSTRFULL")
HINT = (
    'Try a smaller simulation.timestep, simulation.integrator = "discrete", lower soil stiffness '
    "(ground.soil.*_stiffness) or lower PD gains"
)


@dataclass
class RunSetup:
    """One run's record: what the engine steps and what it carries between parts.

    ``buffers``: the soil's :class:`SoilBuffers` (a stand-in that stays out of the soil
    without ground); ``settings``: the :class:`EngineSettings`; ``energy``: the
    :class:`EnergyMonitor`; ``state``: the :class:`EngineState` (counters, controllers);
    ``rec``: the :class:`Recording`; ``native``: the model and data for compiled code;
    ``cpg``: the compiled CPG's (tables, state) when it runs inside the engine; ``fast``: the
    ``auto`` integrator's implicitfast twin of the model (None: every step discrete), held
    while the run is. ``nat``, ``views`` and ``scratch`` (the loop's :class:`Work`) are what the
    engine takes, made once (a run stepped in parts calls it often).
    """

    data: mujoco.MjData
    buffers: SoilBuffers
    settings: EngineSettings
    energy: EnergyMonitor
    state: EngineState
    rec: Recording
    native: Native
    cpg: tuple[CPGTables, CPGState] | None
    fast: mujoco.MjModel | None = None
    nat: tuple = field(init=False)
    views: MjViews = field(init=False)
    scratch: Work = field(init=False)

    def __post_init__(self):
        self.nat = self.native.as_tuple()
        self.views = MjViews.of(self.data)
        self.scratch = work(self.rec.states.shape[1], self.settings.jq.shape[0], self.settings.n_legs)

    @property
    def step(self) -> int:
        """The next step to take."""
        return int(self.state.counters[K_STEP])


_NOTICE: list[bool] = []  # (the compile notice was considered in this process)


def frame_sites(robot) -> np.ndarray:
    """(L,) site ids of the feet's soil frames (empty on flat ground)."""
    m = robot.model
    if not len(robot.soil_frames):
        return np.zeros(0, dtype=np.int64)
    return np.array([m.site(f"soil_frame_{leg + 1}").id for leg in range(robot.n_legs)], dtype=np.int64)


def setup(
    sim,
    d: mujoco.MjData,
    n_steps: int,
    every: int,
    n_rec: int,
    source: int = SOURCE_TABLE,
    pushes: bool = False,
    direct: bool = False,
) -> RunSetup:
    """The record of a run of ``sim`` (a :class:`legsim.physics.simulation.Simulation`) from ``d``.

    Args:
        n_steps: the run's steps (it runs one interval past the last sample).
        every: steps per recorded sample.
        n_rec: samples the recording holds.
        source: where the references come from (:data:`SOURCE_TABLE` or :data:`SOURCE_CPG`:
            the gait's compiled CPG, stepped inside the engine with the feet's contacts).
        pushes: count the work of forces a hook applies.
        direct: the reference rows are the actuators' inputs (torque control).
    """
    cfg, robot = sim.config, sim.robot
    check_feedback(cfg, direct)
    m = robot.model
    dt = m.opt.timestep
    integrator = cfg.simulation.integrator
    gains = robot.gains
    controller = JointController(gains, dt)
    theta = 0.0 if integrator == "euler" else 1.0
    soil = None
    table = soil_table(cfg.ground.soil, dt, theta, cfg.robot.legs.foot_radius)
    region = np.zeros(robot.n_legs, dtype=np.int64)
    if robot.has_ground:
        soil = SoilContact(
            m, d, robot.soil_spring, robot.n_legs, sim.soil, position_weight=theta, implicit=integrator != "euler"
        )
        if len(robot.soil_frames):  # footprints are kept in the world: the feet's frames
            copy_frames(soil.buffers, d.mocap_pos, d.mocap_quat)
        if table.has_regions:  # each foot's region, from where the feet start
            choose_soils(
                table.start,
                table.xy,
                table.rows,
                d.site_xpos,
                np.asarray(robot.foot_sites, np.int64),
                np.ones(robot.n_legs, dtype=bool),
                soil.buffers.prm,
                region,
            )
        buffers = soil.buffers
    else:  # no soil actuators: buffers that stay out of the soil
        buffers = soil_buffers(robot.n_legs, sim.soil, dt, theta, np.zeros(3 * robot.n_legs))
    energy = EnergyMonitor(m, d, robot, sim.soil, soil, table if robot.has_ground else None)
    ctrl_bit = int(mujoco.mjtState.mjSTATE_CTRL)
    regions = robot.has_ground and table.has_regions
    fast, _ = twin_of(m) if integrator == "auto" else (None, None)
    kd = np.asarray(controller.native_kd, dtype=float)
    settings = EngineSettings(
        jq=np.asarray(robot.joint_qpos, dtype=np.int64),
        jd=np.asarray(robot.joint_dof, dtype=np.int64),
        kp=np.asarray(gains.kp, dtype=float),
        kd=kd,
        limit=np.asarray(gains.torque_limit, dtype=float),
        limited=bool(np.isfinite(gains.torque_limit).any()),
        position_next=integrator in ("discrete", "auto"),
        velocity_next=integrator != "euler",
        soil_first=int(robot.soil_spring),
        n_legs=int(robot.n_legs),
        implicit=integrator != "euler",
        blocks=np.asarray(robot.block_bodies, dtype=np.int64),
        feet=np.asarray(robot.foot_sites, dtype=np.int64),
        hips=np.array([m.joint(f"hip_{leg + 1}").id for leg in range(robot.n_legs)], dtype=np.int64),
        spine=np.asarray(robot.spine_qpos, dtype=np.int64),
        min_height=float(cfg.fall.min_height),
        cos_max_tilt=math.cos(cfg.fall.max_tilt),
        stop_after=int(round(cfg.fall.stop_after / dt)),
        check_every=check_every(dt),
        max_speed=MAX_SPEED,
        energy_threshold=float(energy.threshold),
        energy_on=bool(energy.enabled),
        every=int(every),
        window=max(1, int(round(PEAK_WINDOW / dt))),
        spec=int(STATE_SPEC),
        ctrl_at=mujoco.mj_stateSize(m, int(STATE_SPEC) & (ctrl_bit - 1)),
        max_solves=contact.MAX_COUPLED_SOLVES,  # read at each run: a test switches the solve off
        force_saturation=FORCE_SATURATION,
        dt=dt,
        t_kind=int(robot.terrain.kind),
        t_prm=np.asarray(robot.terrain.prm, dtype=float),
        t_grid=np.ascontiguousarray(robot.terrain.grid, dtype=float),
        frames=bool(len(robot.soil_frames)),
        frame_sites=frame_sites(robot),
        regions=bool(regions),
        reg_start=table.start,
        reg_xy=np.ascontiguousarray(table.xy),
        reg_rows=table.rows,
        region=region,
        face_mu=-1.0 if cfg.ground.terrain.face_friction is None else float(cfg.ground.terrain.face_friction),
        source=int(source),
        direct=bool(direct),
        ki=np.asarray(gains.ki, dtype=float),
        kd_filtered=np.where(controller.filtered, gains.kd, 0.0).astype(float),
        alpha=np.asarray(controller.alpha, dtype=float),
        integral_on=bool(controller.any_integral),
        filter_on=bool(controller.any_filtered),
        soil_on=bool(robot.has_ground),
        pushes=bool(pushes),
        auto=fast is not None,
        kd_fast=folded_damping(kd, np.asarray(gains.kp, dtype=float), dt),
        com_body=int(robot.com_body),
        posture=posture_settings(cfg, dt),
        reflex=reflex_settings(cfg),
        planes=leg_planes(cfg, robot.n_legs),
        timing=timing_settings(cfg, sim.gait, robot.n_joints, robot.n_legs),
        adaptation=adaptation_settings(cfg, dt),
        balance=balance_settings(cfg, dt),
        lookahead=lookahead_settings(cfg),
        heading=heading_settings(cfg, dt),
        sides=leg_sides(robot.n_legs),
        extrapolate=cfg.simulation.contact_guess == "extrapolated",
    )
    nstate = mujoco.mj_stateSize(m, int(STATE_SPEC))
    rec = recording(n_rec, nstate, robot.n_legs, robot.n_joints, len(robot.spine_qpos))
    cpg = None
    if source == SOURCE_CPG:
        from legsim.gaits.cpg_kernel import cpg_state

        cpg = (sim.gait.tables, cpg_state(sim.gait.tables, sim.gait.initial_state()))
    return RunSetup(
        d,
        buffers,
        settings,
        energy,
        engine_state(n_steps, robot.n_joints, m.nv, robot.n_legs),
        rec,
        Native.of(m, d, fast),
        cpg,
        fast,
    )


def check_every(dt: float) -> int:
    """Steps between the fall / divergence checks (and a hook's calls)."""
    return max(1, int(round(CHECK_INTERVAL / dt)))


def advance(
    run: RunSetup,
    stop: int | None = None,
    reference: np.ndarray | None = None,
    rates: np.ndarray | None = None,
    ref_base: int = 0,
) -> EngineOutcome:
    """Step ``run`` from its next step to ``stop`` (None: its end) through the compiled engine.

    ``reference``, ``rates`` (rows, J): q_ref and dq_ref of steps ``ref_base`` on (or the
    actuators' inputs, for a ``direct`` run); not needed when the compiled CPG is the source.
    """
    if not _NOTICE:  # the first call in this process: say so if it must compile
        _NOTICE.append(True)
        if not kernel_cache.engine_cached():
            print(kernel_cache.COMPILE_NOTICE, file=sys.stderr, flush=True)
    if reference is not None:
        reference = np.ascontiguousarray(reference, dtype=float)
        rates = None if rates is None else np.ascontiguousarray(rates, dtype=float)
    return run_engine(
        run.nat,
        run.views,
        run.settings,
        run.buffers,
        run.rec,
        run.state,
        reference,
        rates,
        ref_base,
        stop,
        run.cpg,
        run.scratch,
    )


def outcome_error(run: RunSetup, out: EngineOutcome) -> SimulationDiverged | OutOfReach | None:
    """The error a stopped engine call means (None: it ended or paused normally)."""
    dt = run.settings.dt
    if out.code == DIVERGED_RESET:
        return SimulationDiverged(out.step * dt, "MuJoCo detected a bad state and reset", HINT)
    if out.code == DIVERGED_SPEED:
        return SimulationDiverged(out.step * dt, "velocities exceeded 1e3 (m/s or rad/s)", HINT)
    if out.code == DIVERGED_ENERGY:
        return SimulationDiverged(
            out.step * dt,
            f"the mechanical energy rose {out.detail:.3g} J above the work the joints did: the step creates energy",
            HINT,
        )
    if out.code == OUT_OF_REACH and run.cpg is not None:  # (only a CPG's foot target is out of reach)
        leg, t, x, z, lo, hi = run.cpg[1].err
        return OutOfReach(int(leg), float(t), (float(x), float(z)), float(lo), float(hi))
    return None


#: MuJoCo's warnings by their index in ``MjData.warning``
_WARNING_NAMES = {int(w): name for name, w in mujoco.mjtWarning.__members__.items() if name != "mjNWARNING"}


def mujoco_warnings(d: mujoco.MjData) -> dict[str, int]:
    """MuJoCo's warning counters that fired during a run: name -> count."""
    numbers = d.warning.number  # (one read of every counter: the Gymnasium environment asks at each action)
    return {_WARNING_NAMES[i]: int(n) for i, n in enumerate(numbers) if n}


def instability_error(warnings: dict[str, int], time: float) -> SimulationDiverged | None:
    """The divergence MuJoCo's instability warnings mean (None: none of them fired)."""
    bad = {k: v for k, v in warnings.items() if k in INSTABILITY_WARNINGS}
    return SimulationDiverged(time, f"MuJoCo warned {bad}", HINT) if bad else None


def run_status(
    error,
    warnings: dict[str, int],
    unresolved_steps: int,
    inexact_steps: int,
    unresolved_impulse: float,
    weight_impulse: float,
    steps: int,
    fell: bool,
    time: float,
    off_grid: float | None = None,
    refused: str | None = None,
) -> tuple[str, str | None]:
    """The status of a run (or an episode so far) and its message, the one rule for every entry point.

    Args:
        error: the run's :class:`SimulationDiverged` / :class:`OutOfReach` or None.
        warnings: MuJoCo's warnings that fired (:func:`mujoco_warnings`).
        unresolved_steps: steps whose contact found no force within its bounds.
        inexact_steps, unresolved_impulse: steps kept at a saturation, and how far (N s) the
            force that acted was from the law there.
        weight_impulse: the robot's weight times the simulated time, N s.
        steps: the steps taken.
        fell: the robot fell.
        time: the simulated time now, s (where MuJoCo's instability warnings are reported).
        off_grid: when a foot left the height field, s (None: never). A run that diverged after
            that is an error of the field, and its message says both.
        refused: the resolution check's message when the soil was refused before the run.

    Returns:
        (status, message): "ok", "fell", "diverged", "unresolved" or "error"; None for ok / fell.
    """
    bad = instability_error(warnings, time)
    if refused is not None:
        return Status.UNRESOLVED, refused
    missed = ""  # a diverged run whose contact had also missed the law says both
    if unresolved_steps > 0 or unresolved_impulse > UNRESOLVED_SHARE * weight_impulse:
        missed = (
            f" Before that, the soil contact could not match the law in {unresolved_steps + inexact_steps} steps "
            f"({unresolved_impulse:.3g} N s off it in all): try a smaller simulation.timestep."
        )
    left = None
    if off_grid is not None:
        left = (
            f"a foot left the height field at t = {off_grid:.3f} s (there MuJoCo has no ground and the soil only "
            "continues the border cells); enlarge ground.terrain.size or move ground.terrain.center"
        )
    diverged = error if isinstance(error, SimulationDiverged) else bad if error is None else None
    if off_grid is not None and diverged is not None and off_grid <= diverged.time:
        # off the ground first: the divergence follows from it, and the field is what to fix
        return Status.ERROR, f"{left}. After that, the {diverged}"
    if isinstance(error, SimulationDiverged):
        return Status.DIVERGED, str(error) + missed
    if error is not None:
        return Status.ERROR, str(error)
    if bad is not None:
        return Status.DIVERGED, str(bad) + missed
    if any(k in warnings for k in FULL_WARNINGS):
        full = {k: warnings[k] for k in FULL_WARNINGS if k in warnings}
        return Status.UNRESOLVED, (
            f"MuJoCo ran out of room for contacts or constraints ({full}) and dropped some: the results are not "
            f"those of the model; raise the model's memory (legsim model --mjcf, <size memory>) or keep the trunk "
            f"and knees off the ground"
        )
    if any(k in warnings for k in SOLVE_WARNINGS):
        failed = {k: warnings[k] for k in SOLVE_WARNINGS if k in warnings}
        return Status.UNRESOLVED, (
            f"MuJoCo's step solve did not converge ({failed}, of {steps} steps): the results are not those of "
            f"the model; try a smaller simulation.timestep or fewer legs"
        )
    if unresolved_steps > 0:
        return Status.UNRESOLVED, (
            f"in {unresolved_steps} steps the soil contact found no force within its bounds in {MAX_ITERATIONS} "
            f"active-set iterations; try a smaller simulation.timestep"
        )
    if unresolved_impulse > UNRESOLVED_SHARE * weight_impulse:
        return Status.UNRESOLVED, (
            f"in {inexact_steps} steps the soil contact could not match the law with its saturations (rows kept "
            f"at a bound); there the force that acted differs from the law by {unresolved_impulse:.3g} N s in "
            f"all, more than {100 * UNRESOLVED_SHARE:g} % of the weight's impulse; try a smaller "
            f"simulation.timestep, or ground.soil.friction instead of ground.soil.tangential_limit"
        )
    if left is not None:
        return Status.ERROR, left
    if fell:
        return Status.FELL, None
    return Status.OK, None


class EnergyMonitor:
    """Mechanical energy of the robot (kinetic, gravity, joint springs, soil springs), and the
    threshold above which its rise beyond the joints' work means the step creates energy (the
    engine checks it every 10 ms; the run's end is checked with :meth:`energy`). Soil damping,
    joint damping and the implicit integrators only dissipate.
    """

    def __init__(self, m, d, robot, params: SoilParams, soil: SoilContact | None, table=None):
        self.m, self.d, self.soil = m, d, soil
        self.threshold = energy_threshold(robot, m)
        # A saturated spring does not store what its force does (the paper's saturation
        # blocks hold the anchor): the law is then not passive and the check is off.
        every = [params] if table is None else table.params
        saturating = any(
            math.isfinite(p.t_limit[0]) or math.isfinite(p.t_limit[1]) or math.isfinite(p.n_limit[1]) for p in every
        )
        self.enabled = soil is None or not saturating

    def energy(self) -> float:
        """The mechanical energy now, J."""
        m, d = self.m, self.d
        mujoco.mj_energyPos(m, d)
        mujoco.mj_energyVel(m, d)
        e = float(d.energy[0] + d.energy[1])
        if self.soil is not None:
            b = self.soil.buffers  # (each foot on its own soil's constants, as the engine counts it)
            e += spring_energy_kernel(b.pos, b.stored, b.was, b.prm, b.deep)
        return e
