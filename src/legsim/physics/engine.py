"""The engine: a run's steps compiled, MuJoCo stepped from numba, nothing in Python per step.

:func:`run_engine` steps a run from where its :class:`EngineState` is: each step is
``mj_step1``, the soil's first guess (:func:`legsim.physics.contact.begin_step`), the
references (a row of a table, or the compiled CPG of :mod:`legsim.gaits.cpg_kernel`
stepped with the feet's contacts), the controller's inputs (PD feed-forward, integral
and filtered-derivative terms), ``mj_step2``, then the contact's active set and the
torque limits checked against what acted, the step restored and taken again where they
do not hold. The run's signals are recorded as it goes: every ``every`` steps the state,
the kinematics and the law's inputs, and over each interval the mean force, torque and
power. Falls are tested at every step; energy and velocity (divergence) every
``check_every`` steps.

A call runs to the run's end or pauses at a step (``stop``): the run core
(:mod:`legsim.physics.run`) steps a run in parts where something in Python must happen
between steps (a hook, a Gymnasium action, a gait stepped in Python), and the counters,
controllers and soil carry on, so a run in parts is the run in one call bit for bit.
"""

from __future__ import annotations

import math
from collections import namedtuple
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NamedTuple

import mujoco
import numpy as np

from legsim.compiled import allocating_kernel, copy_to, step_kernel
from legsim.gaits.cpg_kernel import OUT_OF_REACH as CPG_OUT_OF_REACH
from legsim.gaits.cpg_kernel import CPGState, CPGTables, cpg_step
from legsim.physics.adaptation import AD_SINKAGE, AD_SLIP, AD_SPEED, ADAPT_COLUMNS, adaptation_step
from legsim.physics.balance import BALANCE_COLUMNS, BL_OFFSET, BL_SHIFT, balance_step
from legsim.physics.contact import (
    ACCEPT,
    C_EXACT,
    COUPLED,
    MAX_ITERATIONS,
    SoilBuffers,
    accept_law,
    accept_step,
    begin_step,
    bounds_hold,
    carry_contact,
    check_step,
    clamp_to_bounds,
    copy_frames,
    coupled_finish,
    coupled_setup,
    leave_soil,
    rows_velocity_into,
    set_trial,
    write_ctrl,
)
from legsim.physics.control import acted_pd_torque
from legsim.physics.feedback import (
    FB_EXTENSION,
    FB_INTEGRAL,
    FB_LEAN,
    FB_RATE,
    FB_Z,
    LEAN,
    LEAN_FILTER,
    LEG_COLUMNS,
    TR_ERROR,
    TR_INTEGRAL,
    TR_RATE,
    TRUNK_COLUMNS,
    LegPlanes,
    PostureSettings,
    TermSettings,
    extend_legs,
    lean_legs,
    lean_pitch,
    posture_step,
)
from legsim.physics.heading import (
    HD_ERROR,
    HD_RATE,
    HD_STEER,
    HEADING_COLUMNS,
    HEADING_LEG_COLUMNS,
    HL_SHIFT,
    HL_STRIDE,
    heading_step,
)
from legsim.physics.lookahead import LK_LIFT, LK_RISE, LK_SHIFT, LOOKAHEAD_COLUMNS, lookahead_step
from legsim.physics.native import call_apply_ft, call_model_data, call_state, constraint_count
from legsim.physics.reflex import (
    REFLEX_COLUMNS,
    RF_BACK,
    RF_EVENT,
    RF_LIFT,
    RF_REACH,
    RF_STANCE,
    reflex_extension,
    reflex_step,
)
from legsim.physics.regions import choose_soils, face_bounds
from legsim.physics.soil import spring_energy_kernel
from legsim.physics.timing import TIMING_COLUMNS, TM_EVENT, TM_PHASE, TM_SHIFT, TimingSettings, timing_step
from legsim.result import RECORDED, SIGNALS
from legsim.robots.terrain import SURFACE_TOLERANCE, follow_surface, mean_clearance, place_frames, refit_frame

__all__ = [
    "MjViews",
    "EngineSettings",
    "EngineState",
    "engine_state",
    "Recording",
    "recording",
    "ACCUMULATORS",
    "run_engine",
    "Work",
    "work",
    "EngineOutcome",
    "DONE",
    "DIVERGED_RESET",
    "DIVERGED_SPEED",
    "DIVERGED_ENERGY",
    "OUT_OF_REACH",
    "PAUSED",
    "SOURCE_TABLE",
    "SOURCE_CPG",
    "K_STEP",
    "K_SAMPLES",
    "K_LAST_SAMPLE",
    "K_RESTEPS",
    "K_UNRESOLVED",
    "K_FELL",
    "K_FAST",
    "K_MODE",
    "no_cpg",
    "S_BLOCK",
    "S_WORK",
    "S_ENERGY0",
    "S_WORST",
]

#: outcome codes of :func:`run_engine`: the run's end, a divergence, a CPG foot target out of
#: reach (its details in the CPG state), or stopped at the step asked for (to be continued)
DONE, DIVERGED_RESET, DIVERGED_SPEED, DIVERGED_ENERGY, OUT_OF_REACH, PAUSED = 0, 1, 2, 3, 4, 5

_TIME = int(mujoco.mjtState.mjSTATE_TIME)


class MjViews(NamedTuple):
    """Views of the run's MjData the engine reads and writes (numpy views of MuJoCo's memory)."""

    qpos: np.ndarray
    qvel: np.ndarray
    ctrl: np.ndarray
    actuator_length: np.ndarray
    actuator_velocity: np.ndarray
    actuator_moment: np.ndarray
    moment_rowadr: np.ndarray
    moment_rownnz: np.ndarray
    moment_colind: np.ndarray
    xpos: np.ndarray
    xquat: np.ndarray
    xmat: np.ndarray
    xanchor: np.ndarray
    subtree_com: np.ndarray
    site_xpos: np.ndarray
    energy: np.ndarray
    site_xmat: np.ndarray
    mocap_pos: np.ndarray
    mocap_quat: np.ndarray
    xfrc_applied: np.ndarray
    qfrc_applied: np.ndarray
    xipos: np.ndarray
    nefc: np.ndarray

    @classmethod
    def of(cls, d: mujoco.MjData) -> MjViews:
        return cls(
            d.qpos,
            d.qvel,
            d.ctrl,
            d.actuator_length,
            d.actuator_velocity,
            d.actuator_moment,
            d.moment_rowadr,
            d.moment_rownnz,
            d.moment_colind,
            d.xpos,
            d.xquat,
            d.xmat,
            d.xanchor,
            d.subtree_com,
            d.site_xpos,
            d.energy,
            d.site_xmat,
            d.mocap_pos,
            d.mocap_quat,
            d.xfrc_applied,
            d.qfrc_applied,
            d.xipos,
            constraint_count(d),
        )


class EngineSettings(NamedTuple):
    """The run's fixed numbers (indices as int64 arrays, flags as bools).

    ``jq``, ``jd``: leg joints' qpos / dof addresses; ``kp``, ``kd``, ``limit``: PD gains
    and torque limits; ``position_next`` / ``velocity_next``: where the integrator takes
    the PD actuator's position and velocity (see :func:`acted_pd_torque`); ``soil_first``:
    first soil actuator; ``n_legs``; ``implicit``: dampers at the end-of-step velocity;
    ``blocks``, ``feet``, ``hips``, ``spine``: body, site, joint-anchor and qpos indices of
    the recorded kinematics; ``min_height``, ``cos_max_tilt``, ``stop_after`` (steps): the
    fall; ``check_every`` (steps), ``max_speed``, ``energy_threshold`` (J) and
    ``energy_on``: the divergence checks; ``com_body``: the body whose subtree is the robot (0, or
    its trunk when the file has other free bodies); ``every`` (steps per sample), ``window``
    (steps per peak-torque block); ``spec``: the recorded state's mjtState;
    ``ctrl_at``: where ctrl sits in a state row; ``max_solves``: coupled solves per step;
    ``force_saturation``: the feed-forward that clamps an actuator at its limit;
    ``t_kind``, ``t_prm``, ``t_grid``: the terrain (:func:`legsim.robots.terrain.surface`);
    ``frames``: the soil acts in per-foot frames (``frame_sites``: their site ids; the
    mocap bodies are the model's first ``n_legs``), placed on the terrain while a foot is free;
    ``regions``, ``reg_start``, ``reg_xy``, ``reg_rows``: the soil regions
    (:class:`legsim.physics.regions.SoilTable`), ``region`` (n_legs,) each foot's (written);
    ``face_mu``: a riser's face's Coulomb bound (``ground.terrain.face_friction``; < 0: none,
    the faces keep the soil's, :func:`legsim.physics.regions.face_bounds`).

    The references and the controller: ``source`` (:data:`SOURCE_TABLE`: rows of ``qref`` /
    ``dqref``; :data:`SOURCE_CPG`: the compiled CPG, stepped with the feet's contacts);
    ``direct``: the reference rows are the actuators' inputs themselves (N m, torque
    control); ``ki`` (J,) integral gains; ``kd_filtered`` (J,) the derivative gains computed
    here (filtered joints; 0 elsewhere) with ``alpha`` (J,) their filters' dt / (T + dt);
    ``integral_on``, ``filter_on``. ``soil_on``: the robot has ground and soil; ``pushes``:
    count the work of ``xfrc_applied`` / ``qfrc_applied`` (a hook's pushes).

    ``auto``: the ``auto`` integrator: a step whose start has no MuJoCo constraint (``nefc =
    0``: no contact, no joint at a limit) is taken by the implicitfast model (the fourth entry of
    the native tuple, its joint and actuator stiffnesses folded into their dampers), the others
    by the discrete one; ``kd_fast`` (J,): the PD actuators' damping in the implicitfast model.

    The feedback terms (off: the references go to the controller as they come): ``posture``
    (:class:`legsim.physics.feedback.PostureSettings`), ``reflex``
    (:class:`legsim.physics.feedback.TermSettings`), and ``planes``, the legs they move
    (:class:`legsim.physics.feedback.LegPlanes`); their extensions add up. ``timing``
    (:class:`legsim.physics.timing.TimingSettings`): each leg's phase in the gait shifted by its
    contact, before the other terms; ``adaptation``
    (:class:`legsim.physics.feedback.TermSettings`): the timed clock slowed by the
    feet's sinkage and slip; ``balance`` (:class:`legsim.physics.feedback.TermSettings`): the
    feet moved to keep the centre of mass over them; ``lookahead``
    (:class:`legsim.physics.feedback.TermSettings`): the swing feet lifted over the
    terrain ahead; ``heading`` (:class:`legsim.physics.feedback.TermSettings`): the strides
    scaled, one side against the other, to hold the trunk's heading, ``sides`` (L,) +1 for a
    leg on the left, -1 on the right.

    ``extrapolate``: the contact's first guess of a step at its start velocities extrapolated by
    the last step's change (``simulation.contact_guess = "extrapolated"``,
    :func:`legsim.physics.contact.begin_step`).
    """

    jq: np.ndarray
    jd: np.ndarray
    kp: np.ndarray
    kd: np.ndarray
    limit: np.ndarray
    limited: bool
    position_next: bool
    velocity_next: bool
    soil_first: int
    n_legs: int
    implicit: bool
    blocks: np.ndarray
    feet: np.ndarray
    hips: np.ndarray
    spine: np.ndarray
    min_height: float
    cos_max_tilt: float
    stop_after: int
    check_every: int
    max_speed: float
    energy_threshold: float
    energy_on: bool
    every: int
    window: int
    spec: int
    ctrl_at: int
    max_solves: int
    force_saturation: float
    dt: float
    t_kind: int
    t_prm: np.ndarray
    t_grid: np.ndarray
    frames: bool
    frame_sites: np.ndarray
    regions: bool
    reg_start: np.ndarray
    reg_xy: np.ndarray
    reg_rows: np.ndarray
    region: np.ndarray
    face_mu: float
    source: int
    direct: bool
    ki: np.ndarray
    kd_filtered: np.ndarray
    alpha: np.ndarray
    integral_on: bool
    filter_on: bool
    soil_on: bool
    pushes: bool
    auto: bool
    kd_fast: np.ndarray
    com_body: int
    posture: PostureSettings
    reflex: TermSettings
    planes: LegPlanes
    timing: TimingSettings
    adaptation: TermSettings
    balance: TermSettings
    lookahead: TermSettings
    heading: TermSettings
    sides: np.ndarray
    extrapolate: bool


#: :attr:`Recording.scalars` columns: steps in the current peak-torque block, the joints' work
#: so far (J), the energy at the start (J, NaN before), the worst energy created (J)
S_BLOCK, S_WORK, S_ENERGY0, S_WORST = range(4)
#: where the engine's references come from (:attr:`EngineSettings.source`)
SOURCE_TABLE, SOURCE_CPG = 0, 1
#: :class:`EngineState` counters
K_STEP, K_SAMPLES, K_LAST_SAMPLE, K_RESTEPS, K_UNRESOLVED, K_FELL, K_FAST, K_MODE = range(8)


class EngineState(NamedTuple):
    """What carries over between calls of :func:`engine_loop` (a run stepped in parts).

    ``counters`` (int64, the ``K_*`` columns): the next step k, samples recorded, the last
    sample's step, re-steps, unresolved steps, the fall's step (-1: none), the steps the
    ``auto`` integrator took by implicitfast, and its last step's mode (1: implicitfast); ``integral``,
    ``derivative`` (J,): the controllers' integral (rad s) and filtered error rate (rad/s);
    ``qr``, ``dqr`` (J,): the current step's references (rad, rad/s); ``qfrc`` (nv,) scratch;
    the posture feedback's ``posture_legs`` (L, LEG_COLUMNS) and ``posture_trunk`` (TRUNK_COLUMNS,)
    (the ``FB_*`` and ``TR_*`` columns of :mod:`legsim.physics.feedback`), the reflexes'
    ``reflex_legs`` (L, REFLEX_COLUMNS) (the ``RF_*`` columns of :mod:`legsim.physics.reflex`), ``extension`` (L,) the legs' summed
    extensions and ``retraction`` (L,) their feet moved back (m), and ``qfb`` (J,) the
    references with their offsets (rad); the timing's ``timing_legs`` (L, TIMING_COLUMNS) (the
    ``TM_*`` columns of :mod:`legsim.physics.timing`) and ``qtm``, ``dqtm`` (J,) the timed
    references (rad, rad/s); the soil adaptation's ``adapt`` (ADAPT_COLUMNS,) (the ``AD_*``
    columns of :mod:`legsim.physics.adaptation`); the balance's ``balance`` (BALANCE_COLUMNS,)
    (the ``BL_*`` columns of :mod:`legsim.physics.balance`); the lookahead's ``lookahead`` (L,
    LOOKAHEAD_COLUMNS) (the ``LK_*`` columns of :mod:`legsim.physics.lookahead`); the heading's
    ``heading`` (HEADING_COLUMNS,) and ``heading_legs`` (L, HEADING_LEG_COLUMNS) (the ``HD_*`` and
    ``HL_*`` columns of :mod:`legsim.physics.heading`)."""

    counters: np.ndarray
    integral: np.ndarray
    derivative: np.ndarray
    qr: np.ndarray
    dqr: np.ndarray
    qfrc: np.ndarray
    posture_legs: np.ndarray
    posture_trunk: np.ndarray
    reflex_legs: np.ndarray
    extension: np.ndarray
    retraction: np.ndarray
    qfb: np.ndarray
    timing_legs: np.ndarray
    qtm: np.ndarray
    dqtm: np.ndarray
    adapt: np.ndarray
    balance: np.ndarray
    lookahead: np.ndarray
    heading: np.ndarray
    heading_legs: np.ndarray


def engine_state(n_steps: int, n_joints: int, nv: int, n_legs: int) -> EngineState:
    """The state of a run of ``n_steps`` steps before its first step."""
    counters = np.zeros(8, dtype=np.int64)
    counters[K_LAST_SAMPLE], counters[K_FELL] = n_steps, -1
    z = np.zeros(n_joints)
    return EngineState(
        counters,
        z.copy(),
        z.copy(),
        z.copy(),
        z.copy(),
        np.zeros(nv),
        np.zeros((n_legs, LEG_COLUMNS)),
        np.zeros(TRUNK_COLUMNS),
        np.zeros((n_legs, REFLEX_COLUMNS)),
        np.zeros(n_legs),
        np.zeros(n_legs),
        z.copy(),
        np.zeros((n_legs, TIMING_COLUMNS)),
        z.copy(),
        z.copy(),
        np.zeros(ADAPT_COLUMNS),
        np.zeros(BALANCE_COLUMNS),
        np.zeros((n_legs, LOOKAHEAD_COLUMNS)),
        np.zeros(HEADING_COLUMNS),
        np.zeros((n_legs, HEADING_LEG_COLUMNS)),
    )


#: the recording's accumulators over the current interval / block, and its scalars: acc_impulse
#: (3 L), acc_torque, acc_block, acc_peak, acc_work (J), acc_depth (L: the feet's deepest
#: penetration at the steps' starts, m), scalars (the S_* columns)
ACCUMULATORS = ("acc_impulse", "acc_torque", "acc_block", "acc_peak", "acc_work", "acc_depth", "scalars")

if TYPE_CHECKING:  # its fields are the signal table's, which a type checker does not read
    Recording = Any
else:
    Recording = namedtuple("Recording", ("states", *RECORDED, *ACCUMULATORS))
    Recording.__doc__ = """The run's signals, one row per sample: ``states`` (n, nstate) the recorded MuJoCo
integration states, then every signal of :data:`legsim.result.RECORDED` (their shapes and units in
:data:`legsim.result.SIGNALS`), then the :data:`ACCUMULATORS`."""


def recording(n_rec: int, nstate: int, n_legs: int, n_joints: int, n_spine: int) -> Recording:
    """Zeroed signals for ``n_rec`` samples (``soil_exact`` True), shaped from :data:`legsim.result.SIGNALS`."""
    sizes = {"n": n_rec, "L": n_legs, "J": n_joints, "S": n_spine}
    arrays: dict[str, np.ndarray] = {"states": np.zeros((n_rec, nstate))}
    for name in RECORDED:
        sig = SIGNALS[name]
        shape = tuple(sizes[x] if isinstance(x, str) else x for x in sig.dims)
        arrays[name] = np.zeros(shape, dtype=np.dtype(sig.dtype))
    arrays["soil_exact"][:] = True
    z = np.zeros
    arrays.update(
        acc_impulse=z(3 * n_legs),
        acc_torque=z(n_joints),
        acc_block=z(n_joints),
        acc_peak=z(n_joints),
        acc_work=z(n_joints),
        acc_depth=z(n_legs),
        scalars=np.array([0.0, 0.0, math.nan, 0.0]),
    )
    return Recording(**arrays)


@dataclass
class EngineOutcome:
    """How :func:`run_engine` ended: ``code`` (DONE or a DIVERGED_*), the step it reached,
    the samples recorded, the fall's step (None), and the counters."""

    code: int
    step: int
    n_samples: int
    fell_step: int | None
    resteps: int
    unresolved_steps: int
    energy_created: float
    detail: float  # the created energy (J) or the speed for a divergence


@step_kernel
def _record_kinematics(v, c, r, i, saved, qref):
    """Sample i: the state and kinematics after ``mj_step1`` (the start of its interval)."""
    copy_to(r.states[i], saved)
    copy_to(r.joint_ref[i], qref)
    r.time[i] = saved[0]
    b0 = c.blocks[0]
    copy_to(r.base_pos[i], v.xpos[b0])
    copy_to(r.base_quat[i], v.xquat[b0])
    copy_to(r.com_pos[i], v.subtree_com[c.com_body])
    r.trunk_height[i] = _clearance(v, c)
    qpos, qvel, jq, jd, spine = v.qpos, v.qvel, c.jq, c.jd, c.spine  # (held once, see engine_loop)
    angle, rate, spine_angle = r.joint_angle, r.joint_velocity, r.spine_angle
    for j in range(jq.shape[0]):
        angle[i, j] = qpos[jq[j]]
        rate[i, j] = qvel[jd[j]]
    for j in range(spine.shape[0]):
        spine_angle[i, j] = qpos[spine[j]]
    vel, foot_vel, site_xmat = v.actuator_velocity, r.foot_vel, v.site_xmat
    for leg in range(c.n_legs):
        copy_to(r.foot_pos[i, leg], v.site_xpos[c.feet[leg]])
        copy_to(r.hip_pos[i, leg], v.xanchor[c.hips[leg]])
        j = c.soil_first + 3 * leg
        if not c.soil_on:  # (no soil actuators: the feet's velocities come from the saved states)
            continue
        if c.frames:  # the soil actuators' velocity is the foot's in its soil frame: to world axes
            R = site_xmat[c.frame_sites[leg]]
            for a in range(3):
                foot_vel[i, leg, a] = R[3 * a] * vel[j] + R[3 * a + 1] * vel[j + 1] + R[3 * a + 2] * vel[j + 2]
        else:
            for a in range(3):  # the soil actuators' velocity: the foot's, world frame
                foot_vel[i, leg, a] = vel[j + a]


@step_kernel
def _record_posture(r, es, i):
    """Sample i: the posture feedback's measurements and the extensions that acted."""
    legs, trunk = es.posture_legs, es.posture_trunk
    for leg in range(legs.shape[0]):
        r.posture_tilt[i, leg] = legs[leg, FB_Z]
        r.posture_tilt_rate[i, leg] = legs[leg, FB_RATE]
        r.posture_tilt_integral[i, leg] = legs[leg, FB_INTEGRAL]
        r.posture_extension[i, leg] = legs[leg, FB_EXTENSION]
        r.posture_lean[i, leg] = legs[leg, FB_LEAN]
    r.posture_height_error[i] = trunk[TR_ERROR]
    r.posture_height_rate[i] = trunk[TR_RATE]
    r.posture_height_integral[i] = trunk[TR_INTEGRAL]


@step_kernel
def _record_reflex(r, es, i):
    """Sample i: the reflexes' phase, reach, lift and event of each leg."""
    legs = es.reflex_legs
    for leg in range(legs.shape[0]):
        r.reflex_stance[i, leg] = legs[leg, RF_STANCE] != 0.0
        r.reflex_reach[i, leg] = legs[leg, RF_REACH]
        r.reflex_lift[i, leg] = legs[leg, RF_LIFT]
        r.reflex_retraction[i, leg] = legs[leg, RF_BACK]
        r.reflex_event[i, leg] = int(legs[leg, RF_EVENT])


@step_kernel
def _record_timing(r, es, i):
    """Sample i: each leg's phase shift, its progress since its touchdown phase, and its event."""
    legs = es.timing_legs
    for leg in range(legs.shape[0]):
        r.timing_shift[i, leg] = legs[leg, TM_SHIFT]
        r.timing_phase[i, leg] = legs[leg, TM_PHASE]
        r.timing_event[i, leg] = int(legs[leg, TM_EVENT])


@step_kernel
def _record_lookahead(r, es, i):
    """Sample i: each leg's rise of the terrain ahead, its lift and its forward shift."""
    for leg in range(es.lookahead.shape[0]):
        r.lookahead_rise[i, leg] = es.lookahead[leg, LK_RISE]
        r.lookahead_lift[i, leg] = es.lookahead[leg, LK_LIFT]
        r.lookahead_shift[i, leg] = es.lookahead[leg, LK_SHIFT]


@step_kernel
def _record_heading(r, es, i):
    """Sample i: the heading's error and rate, the steer, and each leg's stride and move back."""
    r.heading_error[i] = es.heading[HD_ERROR]
    r.heading_rate[i] = es.heading[HD_RATE]
    r.heading_steer[i] = es.heading[HD_STEER]
    for leg in range(es.heading_legs.shape[0]):
        r.heading_stride[i, leg] = es.heading_legs[leg, HL_STRIDE]
        r.heading_shift[i, leg] = es.heading_legs[leg, HL_SHIFT]


@step_kernel
def _record_balance(r, es, i):
    """Sample i: the centre of mass's offset ahead of the support and the feet's shift forward."""
    r.balance_offset[i] = es.balance[BL_OFFSET]
    r.balance_shift[i] = es.balance[BL_SHIFT]


@step_kernel
def _record_adaptation(r, es, i):
    """Sample i: the filtered sinkage and slip speed and the gait's speed factor."""
    r.adapt_sinkage[i] = es.adapt[AD_SINKAGE]
    r.adapt_slip[i] = es.adapt[AD_SLIP]
    r.adapt_speed[i] = es.adapt[AD_SPEED]


@step_kernel
def _clearance(v, c):
    """Mean height of the block centres above the terrain under each, m."""
    return mean_clearance(c.t_kind, c.t_prm, c.t_grid, v.xpos, c.blocks)


@step_kernel
def _record_first_step(b, r, i, n_legs):
    """Sample i: the law's inputs and force at the first step of its interval."""
    for leg in range(n_legs):
        for a in range(3):
            j = 3 * leg + a
            r.foot_force_step[i, leg, a] = b.force[j]
            r.foot_step_vel[i, leg, a] = b.velocity[j]
            r.soil_damping[i, leg, a] = b.damping[j]
        r.soil_anchor[i, leg, 0] = b.anchor[2 * leg]
        r.soil_anchor[i, leg, 1] = b.anchor[2 * leg + 1]
        r.contact[i, leg] = b.contact[leg]
        r.sliding[i, leg] = b.sliding[leg]
    r.soil_exact[i] = b.counters[C_EXACT] != 0.0


@step_kernel
def _record_add(
    force,
    frames,
    site_xmat,
    frame_sites,
    acc_impulse,
    acc_torque,
    acc_block,
    acc_peak,
    acc_work,
    scalars,
    torque,
    work,
    window,
):
    """This step into the interval's accumulators (the :data:`ACCUMULATORS` of the recording):
    the soil force (3 L,) N, in world axes where the soil acts in per-foot ``frames``, the
    torques (J,) N m and the joints' work (J,) J. Arrays, not the records: a record passed to
    a compiled call has each of its arrays reference-counted at every call."""
    if frames:  # each step's force in world axes (its frames are the step's)
        for leg in range(frame_sites.shape[0]):
            R = site_xmat[frame_sites[leg]]
            j = 3 * leg
            for a in range(3):
                acc_impulse[j + a] += R[3 * a] * force[j] + R[3 * a + 1] * force[j + 1] + R[3 * a + 2] * force[j + 2]
    else:
        for j in range(force.shape[0]):
            acc_impulse[j] += force[j]
    for j in range(torque.shape[0]):
        acc_torque[j] += torque[j]
        acc_block[j] += torque[j]
    scalars[S_BLOCK] += 1.0
    if scalars[S_BLOCK] == window:  # a peak-torque block is complete: its mean counts
        for j in range(torque.shape[0]):
            acc_peak[j] = max(acc_peak[j], abs(acc_block[j]) / window)
        acc_block[:] = 0.0
        scalars[S_BLOCK] = 0.0
    for j in range(work.shape[0]):
        acc_work[j] += work[j]


@step_kernel
def _record_close(b, r, i, every, dt, n_legs):
    """Sample i's interval is complete: the means over it."""
    for leg in range(n_legs):
        for a in range(3):
            r.foot_force[i, leg, a] = r.acc_impulse[3 * leg + a] / every
        r.slip[i, leg] = b.slip[leg]
    for j in range(r.acc_torque.shape[0]):
        r.joint_torque[i, j] = r.acc_torque[j] / every
        r.joint_power[i, j] = r.acc_work[j] / (every * dt)
    copy_to(r.joint_torque_peak[i], r.acc_peak)
    copy_to(r.foot_penetration_peak[i], r.acc_depth)
    r.acc_impulse[:] = 0.0
    r.acc_torque[:] = 0.0
    r.acc_peak[:] = 0.0
    r.acc_work[:] = 0.0
    r.acc_depth[:] = 0.0


@step_kernel
def _applied(out, implicit, soil_vel, moment, rowadr, rownnz, colind, first, qvel):
    """The soil rows' velocities the step applied the law with into ``out`` (3 L,): the actuators'
    velocity ``soil_vel`` (euler), else ``J(q_k) v_(k+1)`` from the actuator moments (rows from
    ``first``)."""
    if not implicit:
        copy_to(out, soil_vel)
    else:
        rows_velocity_into(out, moment, rowadr, rownnz, colind, first, qvel)


@step_kernel
def _step_again(nat, mm, v, c, b, saved, u):
    """The current step once more from its saved start, with the rows in ``b`` (model ``mm``).

    ``mj_step1`` is not called again: the restored state has the positions and velocities it
    computed from, and ``mj_step2`` leaves what it computed (kinematics, inertia, constraints,
    velocity-dependent forces) as it was, so the step is the same (tested bit for bit)."""
    fn = nat[0]
    call_state(fn[3], mm, nat[2], saved.ctypes.data, c.spec)
    write_ctrl(b, v.ctrl[c.soil_first : c.soil_first + 6 * c.n_legs])
    copy_to(v.ctrl[: u.shape[0]], u)
    call_model_data(fn[1], mm, nat[2])


@step_kernel
def _energy(nat, v, b):
    """Mechanical energy now (kinetic, gravity, joint springs) plus the soil springs', J."""
    fn = nat[0]
    call_model_data(fn[5], nat[1], nat[2])
    call_model_data(fn[6], nat[1], nat[2])
    return v.energy[0] + v.energy[1] + spring_energy_kernel(b.pos, b.stored, b.was, b.prm, b.deep)


@step_kernel
def _controls(
    direct, kp, kd, integral_on, ki, integral, qpos, jq, dt, filter_on, alpha, kdf, deriv, qvel, jd, qr, dqr, u
):
    """The PD actuators' inputs ``u`` (J,) of this step from the references, N m: the
    feed-forward ``kp q_ref + kd dq_ref`` and, for stateful controllers, the integral and
    filtered-derivative terms of :class:`legsim.physics.control.JointController` (the same
    operations in the same order, so the two agree bit for bit). ``integral``, ``deriv``:
    the controllers' state (:class:`EngineState`'s), written; the rest
    :class:`EngineSettings`'s and the run's ``qpos`` / ``qvel``."""
    nj = u.shape[0]
    if direct:
        copy_to(u, qr)
        return
    for j in range(nj):
        u[j] = kp[j] * qr[j] + kd[j] * dqr[j]
    if integral_on:
        for j in range(nj):
            u[j] = u[j] + ki[j] * integral[j]
            integral[j] = integral[j] + (qr[j] - qpos[jq[j]]) * dt
    if filter_on:
        for j in range(nj):
            de = dqr[j] - qvel[jd[j]]
            deriv[j] = deriv[j] + alpha[j] * (de - deriv[j])
            u[j] = u[j] + (kdf[j] * deriv[j] if kdf[j] != 0.0 else 0.0)


@step_kernel
def _acted_torque(w, v, c, kd_step, position_next):
    """The PD torques of this try into ``w.torque`` and the joints to clamp into ``w.forced``
    (:func:`legsim.physics.control.acted_pd_torque`, the damping ``kd_step`` of the step's model);
    whether any joint is to be clamped."""
    return acted_pd_torque(
        w.torque,
        w.forced,
        v.qpos,
        v.qvel,
        c.jq,
        c.jd,
        w.u,
        c.kp,
        kd_step,
        c.limit,
        c.limited,
        w.q0,
        w.v0,
        position_next,
        c.velocity_next,
    )


@allocating_kernel
def _push_power(nat, v, es):
    """Power of ``qfrc_applied`` and ``xfrc_applied`` (at the bodies' centres of mass) at the
    current ``qvel``, W (the kinematics those forces act at: after ``mj_step1``)."""
    fn = nat[0]
    es.qfrc[:] = v.qfrc_applied
    for body in range(v.xfrc_applied.shape[0]):
        f = v.xfrc_applied[body]
        if f[0] != 0.0 or f[1] != 0.0 or f[2] != 0.0 or f[3] != 0.0 or f[4] != 0.0 or f[5] != 0.0:
            force, torque, point = f[:3].copy(), f[3:].copy(), v.xipos[body].copy()
            call_apply_ft(
                fn[7],
                nat[1],
                nat[2],
                force.ctypes.data,
                torque.ctypes.data,
                point.ctypes.data,
                body,
                es.qfrc.ctypes.data,
            )
    total = 0.0
    for i in range(es.qfrc.shape[0]):
        total += es.qfrc[i] * v.qvel[i]
    return total


@step_kernel
def _stop(es, k, n_rec, last_sample, resteps, unresolved, fell, fast_steps, fast):
    """Write the loop's counters back into ``es`` (the run goes on from there, or ends)."""
    cnt = es.counters
    cnt[K_STEP], cnt[K_SAMPLES], cnt[K_LAST_SAMPLE] = k, n_rec, last_sample
    cnt[K_RESTEPS], cnt[K_UNRESOLVED], cnt[K_FELL] = resteps, unresolved, fell
    cnt[K_FAST], cnt[K_MODE] = fast_steps, 1 if fast else 0


class Work(NamedTuple):
    """The loop's scratch (:func:`work`, made once per run; J joints, L legs):
    ``saved`` (nstate,) the step's start state; ``movable`` (L,) feet out of the soil; ``clock``
    (1,) MuJoCo's time; ``q0``, ``v0`` (J,) the joints at the step's start; ``work`` (J,) their work
    over the step, J; ``u`` (J,) the PD inputs; ``torque`` (J,) the acted torques, N m, and
    ``forced`` (J,) the joints to clamp; ``applied``, ``trial_vel`` (3 L,) the soil rows' applied
    velocities (the step's, a coupled solve's trial step's), m/s; ``hip_z`` (L,) the hips' heights, m."""

    saved: np.ndarray
    movable: np.ndarray
    clock: np.ndarray
    q0: np.ndarray
    v0: np.ndarray
    work: np.ndarray
    u: np.ndarray
    torque: np.ndarray
    forced: np.ndarray
    applied: np.ndarray
    trial_vel: np.ndarray
    hip_z: np.ndarray


def work(nstate: int, n_joints: int, n_legs: int) -> Work:
    """Zeroed :class:`Work` scratch for a run of ``n_joints`` joints and ``n_legs`` legs whose
    recorded state has ``nstate`` columns (made once per run; a run in parts reuses it)."""
    z = np.zeros
    return Work(
        z(nstate),
        z(n_legs, dtype=np.bool_),
        z(1),
        z(n_joints),
        z(n_joints),
        z(n_joints),
        z(n_joints),
        z(n_joints),
        z(n_joints),
        z(3 * n_legs),
        z(3 * n_legs),
        z(n_legs),
    )


@step_kernel
def _coupled(nat, m, v, c, b, w, soil_ctrl, vel0):
    """The cycling rows' active set (:func:`legsim.physics.contact.coupled_setup`): the trial steps
    that measure the feet's mobility, then the box solve."""
    k = coupled_setup(b, w.applied, soil_ctrl)
    rows, speeds = b.coupled.rows, b.coupled.speeds
    vel = w.trial_vel
    for t in range(k + 1):
        set_trial(b, k, t, soil_ctrl)
        _step_again(nat, m, v, c, b, w.saved, w.u)
        _applied(
            vel,
            c.implicit,
            vel0,
            v.actuator_moment,
            v.moment_rowadr,
            v.moment_rownnz,
            v.moment_colind,
            c.soil_first,
            v.qvel,
        )
        for q in range(k):
            speeds[t, q] = vel[rows[q]]
    coupled_finish(b, k, nat[0][4], soil_ctrl)


@step_kernel
def engine_loop(nat, v, c, b, r, es, w, qref, dqref, ref_base, stop, cpg_t, cpg_s):
    """Step a run from the step ``es.counters[K_STEP]`` to ``stop`` or the run's end (see the module docstring).

    Args:
        nat: (function addresses (8,) int64: step1, step2, getState, setState, boxQP,
            energyPos, energyVel, applyFT; model; data).
        v, c, b, r, es: :class:`MjViews`, :class:`EngineSettings`, the soil's
            :class:`legsim.physics.contact.SoilBuffers`, the :class:`Recording`, the
            :class:`EngineState` (read and written).
        w: the :class:`Work` scratch (:func:`work`): nothing is allocated, no reference
            counted (see :mod:`legsim.compiled`).
        qref, dqref: (rows, J) the references of steps ``ref_base`` .. (``SOURCE_TABLE``).
        stop: the step to pause at (PAUSED), or beyond the run's end.
        cpg_t, cpg_s: the compiled CPG's tables and state (``SOURCE_CPG``; else empty ones).

    Returns:
        (code, detail): DONE, PAUSED, OUT_OF_REACH, or a DIVERGED_* code with the speed / energy
        that tripped it.
    """
    fn = nat[0]
    m, d = nat[1], nat[2]
    nj = c.jq.shape[0]
    every = c.every
    soil_ctrl = v.ctrl[c.soil_first : c.soil_first + 6 * c.n_legs]
    vel0 = v.actuator_velocity[c.soil_first : c.soil_first + 3 * c.n_legs]
    length = v.actuator_length[c.soil_first : c.soil_first + 3 * c.n_legs]
    saved, movable, clock, q0, v0, work, u = w.saved, w.movable, w.clock, w.q0, w.v0, w.work, w.u
    torque, forced, applied = w.torque, w.forced, w.applied
    cnt = es.counters
    # the arrays the per-step loops index, held once (a record's field read in a loop is
    # reference-counted at each read)
    qpos, qvel, jq, jd, was, contact = v.qpos, v.qvel, c.jq, c.jd, b.was, b.contact
    k, n_rec, last_sample = cnt[K_STEP], cnt[K_SAMPLES], cnt[K_LAST_SAMPLE]
    resteps, unresolved, fell = cnt[K_RESTEPS], cnt[K_UNRESOLVED], cnt[K_FELL]
    fast_steps, fast = cnt[K_FAST], cnt[K_MODE] == 1
    m_disc, m_fast = nat[1], nat[3]
    # what the per-step helpers take, unpacked once (a record passed to a compiled call has each
    # of its arrays reference-counted at every call)
    t_kind, t_prm, t_grid, xpos, blocks = c.t_kind, c.t_prm, c.t_grid, v.xpos, c.blocks
    moment, rowadr, rownnz, colind = v.actuator_moment, v.moment_rowadr, v.moment_rownnz, v.moment_colind
    kp_c, kd_c, ki_c, integral, alpha, kdf, deriv = c.kp, c.kd, c.ki, es.integral, c.alpha, c.kd_filtered, es.derivative
    force, site_xmat, frame_sites = b.force, v.site_xmat, c.frame_sites
    acc_impulse, acc_torque, acc_block, acc_peak, acc_work, scalars = (
        r.acc_impulse,
        r.acc_torque,
        r.acc_block,
        r.acc_peak,
        r.acc_work,
        r.scalars,
    )
    acc_depth, soil_pos = r.acc_depth, b.pos
    pg, rf, planes, tm, ad, bl, la = c.posture, c.reflex, c.planes, c.timing, c.adaptation, c.balance, c.lookahead
    posture_on, reflex_on, timing_on, adapt_on, balance_on, lookahead_on = pg.on, rf.on, tm.on, ad.on, bl.on, la.on
    hd = c.heading
    heading_on = hd.on
    extension, retraction = es.extension, es.retraction
    hip_z = w.hip_z
    pos_next, kd_step = c.position_next, c.kd
    while k < last_sample + every:
        if k >= stop:
            _stop(es, k, n_rec, last_sample, resteps, unresolved, fell, fast_steps, fast)
            return PAUSED, 0.0
        m = m_fast if fast else m_disc
        call_model_data(fn[0], m, d)
        if c.auto and (v.nefc[0] == 0) != fast:  # the other integrator's step: its own mj_step1
            fast = not fast
            m = m_fast if fast else m_disc
            call_model_data(fn[0], m, d)
        if fast:  # MuJoCo's PD law under implicitfast: u - kp q0 - (kd + h kp) v1
            pos_next, kd_step = False, c.kd_fast
            fast_steps += 1
        else:
            pos_next, kd_step = c.position_next, c.kd
        call_state(fn[2], m, d, clock.ctypes.data, _TIME)
        if clock[0] < k * c.dt - 0.5 * c.dt:  # MuJoCo reset the data: it detected an instability
            _stop(es, k, min(n_rec, k // every), last_sample, resteps, unresolved, fell, fast_steps, fast)
            return DIVERGED_RESET, 0.0
        if c.soil_on:
            begin_step(b, length, vel0, soil_ctrl, c.extrapolate)
        if c.source == SOURCE_CPG:
            if cpg_step(cpg_t, cpg_s, c.dt, b.contact, es.qr, es.dqr) == CPG_OUT_OF_REACH:
                _stop(es, k, min(n_rec, k // every), last_sample, resteps, unresolved, fell, fast_steps, fast)
                return OUT_OF_REACH, 0.0
            qr, dqr = es.qr, es.dqr
        else:
            qr, dqr = qref[k - ref_base], dqref[k - ref_base]
        if adapt_on:  # the gait's speed by the feet's sinkage and slip
            adaptation_step(ad.gains, contact, soil_pos, b.velocity, es.adapt)
        if timing_on:  # each leg's phase by its contact (the last step's)
            timing_step(
                k * c.dt,
                tm.gains,
                tm.pattern,
                tm.pattern_rate,
                tm.first,
                tm.dof,
                tm.touchdown,
                tm.duty,
                tm.frequency,
                tm.start,
                contact,
                force,
                c.dt,
                adapt_on,
                es.adapt,
                qr,
                dqr,
                es.qtm,
                es.dqtm,
                es.timing_legs,
            )
            qr, dqr = es.qtm, es.dqtm
        clearance = mean_clearance(t_kind, t_prm, t_grid, xpos, blocks) if posture_on or fell < 0 else 0.0
        if (
            posture_on or reflex_on or balance_on or lookahead_on or heading_on
        ):  # feedback: offsets to the references (their rates are the gait's)
            extension[:] = 0.0
            retraction[:] = 0.0
            if posture_on and pg.gains[LEAN] != 0.0:  # the legs along gravity (block 1's pitch)
                sin_pitch = lean_pitch(pg.gains[LEAN_FILTER], es.posture_trunk, v.xmat[c.blocks[0], 6])
                lean_legs(pg.gains[LEAN], planes.legs, planes.geometry, qr, sin_pitch, retraction)
                for leg in range(c.n_legs):
                    es.posture_legs[leg, FB_LEAN] = retraction[leg]
            if posture_on:
                for leg in range(c.n_legs):
                    hip_z[leg] = v.xanchor[c.hips[leg], 2]
                posture_step(pg.gains, pg.height, hip_z, clearance, c.dt, es.posture_legs, es.posture_trunk)
                for leg in range(c.n_legs):
                    extension[leg] += es.posture_legs[leg, FB_EXTENSION]
            if reflex_on:  # the feet in the soil at the step's start (the last step's outcome)
                reflex_step(rf.gains, planes.legs, planes.geometry, qr, dqr, was, b.frames, c.dt, es.reflex_legs)
                for leg in range(c.n_legs):
                    extension[leg] += reflex_extension(es.reflex_legs[leg])
                    retraction[leg] += es.reflex_legs[leg, RF_BACK]
            if lookahead_on:  # the swing feet over the terrain ahead
                lookahead_step(
                    la.gains,
                    t_kind,
                    t_prm,
                    t_grid,
                    v.site_xpos,
                    c.feet,
                    dqr,
                    planes.legs,
                    was,
                    v.xmat[c.blocks[0]],
                    c.dt,
                    es.lookahead,
                    extension,
                    retraction,
                )
            if balance_on:  # the feet under the centre of mass
                balance_step(
                    bl.gains,
                    v.subtree_com[c.com_body],
                    v.site_xpos,
                    c.feet,
                    contact,
                    v.xmat[c.blocks[0]],
                    c.dt,
                    es.balance,
                    retraction,
                )
            if heading_on:  # the strides scaled, left against right, back to the heading
                heading_step(
                    hd.gains,
                    v.xmat[c.blocks[0]],
                    planes.legs,
                    planes.geometry,
                    qr,
                    c.sides,
                    c.dt,
                    es.heading,
                    es.heading_legs,
                    retraction,
                )
            extend_legs(planes.legs, planes.geometry, qr, extension, retraction, es.qfb)
            qr = es.qfb
        _controls(
            c.direct,
            kp_c,
            kd_c,
            c.integral_on,
            ki_c,
            integral,
            qpos,
            jq,
            c.dt,
            c.filter_on,
            alpha,
            kdf,
            deriv,
            qvel,
            jd,
            qr,
            dqr,
            u,
        )
        copy_to(v.ctrl[:nj], u)
        for j in range(nj):
            q0[j] = qpos[jq[j]]
            v0[j] = qvel[jd[j]]
        recorded = k % every == 0 and k <= last_sample
        if fell < 0:  # at every step: the run's end must not jump with a check interval
            if clearance < c.min_height or v.xmat[c.blocks[0], 8] < c.cos_max_tilt:
                fell = k
                stop_at = min(last_sample, k + c.stop_after)  # (before the fall, the run's last step)
                last_sample = min(last_sample, -(-stop_at // every) * every)
        if k % c.check_every == 0:
            if c.energy_on:
                e = _energy(nat, v, b)
                if math.isnan(r.scalars[S_ENERGY0]):
                    r.scalars[S_ENERGY0] = e
                created = e - r.scalars[S_ENERGY0] - r.scalars[S_WORK]
                r.scalars[S_WORST] = max(r.scalars[S_WORST], created)
                if created > c.energy_threshold:
                    _stop(es, k, min(n_rec, k // every), last_sample, resteps, unresolved, fell, fast_steps, fast)
                    return DIVERGED_ENERGY, created
            fastest = 0.0
            for x in v.qvel:
                if not math.isfinite(x):
                    fastest = math.inf
                    break
                fastest = max(fastest, abs(x))
            if fastest > c.max_speed:
                _stop(es, k, min(n_rec, k // every), last_sample, resteps, unresolved, fell, fast_steps, fast)
                return DIVERGED_SPEED, fastest
        call_state(fn[2], m, d, saved.ctypes.data, c.spec)
        if recorded:
            _record_kinematics(v, c, r, n_rec, saved, qr)
            if posture_on:
                _record_posture(r, es, n_rec)
            if reflex_on:
                _record_reflex(r, es, n_rec)
            if timing_on:
                _record_timing(r, es, n_rec)
            if adapt_on:
                _record_adaptation(r, es, n_rec)
            if balance_on:
                _record_balance(r, es, n_rec)
            if lookahead_on:
                _record_lookahead(r, es, n_rec)
            if heading_on:
                _record_heading(r, es, n_rec)
            n_rec += 1
        call_model_data(fn[1], m, d)
        iterations = 0
        checked = False
        while True:
            over = _acted_torque(w, v, c, kd_step, pos_next)
            outcome = ACCEPT
            if c.soil_on:
                _applied(applied, c.implicit, vel0, moment, rowadr, rownnz, colind, c.soil_first, qvel)
                outcome = check_step(b, applied, soil_ctrl, c.max_solves)
                checked = True
            if outcome == COUPLED:
                _coupled(nat, m, v, c, b, w, soil_ctrl, vel0)
            if outcome == ACCEPT and not over:
                break
            iterations += 1
            if iterations >= MAX_ITERATIONS:
                # accepted as it is: inexact (counted) if its bounds hold; else one more step with
                # constant forces inside them; unresolved if even that fails
                if c.soil_on and not bounds_hold(b, applied):
                    clamp_to_bounds(b, applied, 0.999, soil_ctrl)
                    _step_again(nat, m, v, c, b, saved, u)
                    resteps += 1
                    over = _acted_torque(w, v, c, kd_step, pos_next)
                    _applied(applied, c.implicit, vel0, moment, rowadr, rownnz, colind, c.soil_first, qvel)
                    checked = False  # (a new velocity: the law is evaluated again to accept it)
                    if not bounds_hold(b, applied):
                        unresolved += 1
                break
            resteps += 1
            if over:
                for j in range(nj):
                    if forced[j] != 0.0:
                        u[j] = forced[j] * c.force_saturation
            _step_again(nat, m, v, c, b, saved, u)
        if c.soil_on:
            if checked:
                accept_law(b, applied)
            else:
                accept_step(b, applied)
        if recorded and iterations:
            copy_to(r.states[n_rec - 1, c.ctrl_at : c.ctrl_at + v.ctrl.shape[0]], v.ctrl)  # the controls that acted
        total = 0.0
        for j in range(nj):
            work[j] = torque[j] * (qpos[jq[j]] - q0[j])
            total += work[j]
        r.scalars[S_WORK] += total
        if c.pushes:  # a hook's pushes are work done too
            r.scalars[S_WORK] += _push_power(nat, v, es) * c.dt
        if recorded and c.soil_on:
            _record_first_step(b, r, n_rec - 1, c.n_legs)
            for leg in range(c.n_legs):
                r.soil_region[n_rec - 1, leg] = c.region[leg]
        _record_add(
            force,
            c.frames,
            site_xmat,
            frame_sites,
            acc_impulse,
            acc_torque,
            acc_block,
            acc_peak,
            acc_work,
            scalars,
            torque,
            work,
            c.window,
        )
        if c.soil_on:  # the deepest each foot was at a step's start (along its frame's normal)
            for leg in range(c.n_legs):
                if -soil_pos[3 * leg + 2] > acc_depth[leg]:
                    acc_depth[leg] = -soil_pos[3 * leg + 2]
        if c.frames or c.regions:  # free feet: their frames onto the terrain and their soils, for the next step
            for leg in range(c.n_legs):
                movable[leg] = not was[leg] and not contact[leg]
                if not (was[leg] and c.frames):
                    continue
                foot, at, quat = v.site_xpos[c.feet[leg]], v.mocap_pos[leg], v.mocap_quat[leg]
                if refit_frame(c.t_kind, c.t_prm, c.t_grid, foot, at, quat):
                    leave_soil(b, leg)  # it slid off a riser's face or into one: it starts afresh there
                elif b.sliding[leg] and follow_surface(c.t_kind, c.t_prm, c.t_grid, foot, at, quat, SURFACE_TOLERANCE):
                    carry_contact(b, leg, at, quat)  # off its stance's plane on a height field: onto the field
            if c.frames:
                place_frames(c.t_kind, c.t_prm, c.t_grid, v.site_xpos, c.feet, movable, v.mocap_pos, v.mocap_quat)
                copy_frames(b, v.mocap_pos, v.mocap_quat)
            if c.regions:
                choose_soils(c.reg_start, c.reg_xy, c.reg_rows, v.site_xpos, c.feet, movable, b.prm, c.region)
            if c.face_mu >= 0.0:  # a foot whose frame is a riser's face: its Coulomb bound
                face_bounds(b.frames, was, c.reg_rows, c.region, c.face_mu, b.prm)  # (was: after the refits)
        if (k + 1) % every == 0:
            _record_close(b, r, n_rec - 1, every, c.dt, c.n_legs)
        k += 1
    _stop(es, k, n_rec, last_sample, resteps, unresolved, fell, fast_steps, fast)
    return DONE, 0.0


_NONE: dict = {}  # the CPG stand-in, made once


def no_cpg() -> tuple[CPGTables, CPGState]:
    """The CPG stand-in of a run whose references are tables (the compiled loop's arguments keep
    one type), made once per process."""
    if not _NONE:
        from legsim.gaits.cpg_kernel import cpg_state

        tables = CPGTables(
            np.zeros(1),
            np.zeros((1, 7)),
            np.zeros((1, 0), np.complex128),
            np.zeros((1, 0), np.complex128),
            np.zeros((1, 4)),
            np.zeros(0),
            np.zeros(4, np.int64),
            np.zeros(15),
        )
        _NONE["cpg"] = (tables, cpg_state(tables, np.zeros((0, 2))))
    return _NONE["cpg"]


def run_engine(
    native: tuple,
    views: MjViews,
    settings: EngineSettings,
    soil: SoilBuffers,
    rec: Recording,
    state: EngineState,
    reference: np.ndarray | None = None,
    rates: np.ndarray | None = None,
    ref_base: int = 0,
    stop: int | None = None,
    cpg=None,
    scratch: Work | None = None,
) -> EngineOutcome:
    """Step a run compiled (:func:`engine_loop`) from where ``state`` is, and say how it ended.

    Args:
        native: the run's model and data for compiled code (:meth:`Native.as_tuple`).
        views: :meth:`MjViews.of` the run's MjData (what the engine steps).
        settings: the run's :class:`EngineSettings`.
        soil: the soil's buffers (:func:`legsim.physics.contact.soil_buffers`).
        rec: where the signals go (:func:`recording`).
        state: the run's :class:`EngineState` (:func:`engine_state`), advanced.
        reference, rates: (rows, J) C-contiguous float64 q_ref and dq_ref of steps ``ref_base`` on
            (or, with ``settings.direct``, the actuators' inputs in ``reference``); None with a CPG.
        stop: pause before this step (None: run to the end).
        cpg: (:class:`CPGTables`, :class:`CPGState`) of a compiled CPG (``SOURCE_CPG``).
        scratch: the run's :class:`Work` (:func:`work`; made here if None).
    """
    if reference is None:
        reference = np.zeros((0, settings.jq.shape[0]))
    if rates is None:
        rates = np.zeros_like(reference)
    tables, cstate = cpg if cpg is not None else no_cpg()
    if scratch is None:
        scratch = work(rec.states.shape[1], settings.jq.shape[0], settings.n_legs)
    code, detail = engine_loop(
        native,
        views,
        settings,
        soil,
        rec,
        state,
        scratch,
        reference,
        rates,
        int(ref_base),
        _FOREVER if stop is None else int(stop),
        tables,
        cstate,
    )
    cnt = state.counters
    fell = int(cnt[K_FELL])
    return EngineOutcome(
        code=int(code),
        step=int(cnt[K_STEP]),
        n_samples=int(cnt[K_SAMPLES]),
        fell_step=None if fell < 0 else fell,
        resteps=int(cnt[K_RESTEPS]),
        unresolved_steps=int(cnt[K_UNRESOLVED]),
        energy_created=float(rec.scalars[S_WORST]),
        detail=float(detail),
    )


_FOREVER = np.iinfo(np.int64).max
