"""Automatic PD tuning: gains with which the robot walks.

Two stages, per joint type (hip, knee; a three-joint leg's abduction keeps its gains):

1. **Design from the linearisation.** The robot is held in its gait's initial
   posture (stiff temporary gains, 1 s on the ground) to find the joint torques
   that carry its weight. Then MuJoCo's finite-difference linearisation of the
   inverse dynamics (``mjd_inverseFD``) about that posture, with the trunk held
   still in the air, gives the joint-space inertia ``M = df/da`` and the gravity
   stiffness ``K = df/dq``; per joint (the others free) the effective inertia is
   ``I_j = 1 / (M^-1)_jj`` and the passive stiffness ``k_j = K_jj``. The gains meet a bandwidth and damping
   specification and a static-error specification under load::

       kp = max(I (2 pi f_bw)^2 - k,  (n_legs / 2) |tau_hold| / e_max)
       kd = 2 zeta sqrt(kp I)

   (``n_legs / 2``: a trot or walk carries the weight on half the legs; ``e_max``
   the allowed static tracking error.) The result is the closed loop
   ``I s^2 + kd s + (kp + k)``.
2. **Refinement by simulation.** Nelder-Mead over the logarithms of the four
   gains (hip and knee kp and kd, within a factor ``span`` of the design, or of the
   given gains if those cost less)
   minimises ``tracking_rms / 0.02 rad + cost_of_transport`` over full runs of
   the configuration. A fall is a hard failure: cost ``10 + 10 (1 - t_fall / T)``,
   above every walking run. Torque limits stay as configured (the actuators
   saturate), so every candidate respects them.

The tuned gains are written as ``control.hip`` and ``control.knee`` of a new
configuration; per-joint overrides are removed. If nothing beats the given gains, the
given gains are the result.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from legsim.result import Status

if TYPE_CHECKING:
    from legsim.config import Config

__all__ = ["JointPlant", "linearize_joints", "design_gains", "TuneResult", "tune", "with_gains"]


@dataclass(frozen=True)
class JointPlant:
    """Per-joint linear plant about the posture.

    Attributes:
        joint_names: (J,).
        inertia: (J,) effective inertia, kg m^2.
        stiffness: (J,) passive (gravity) stiffness, N m/rad.
        hold_torque: (J,) torque that holds the standing robot, N m.
    """

    joint_names: tuple[str, ...]
    inertia: np.ndarray
    stiffness: np.ndarray
    hold_torque: np.ndarray


def design_gains(
    inertia, stiffness, hold_torque, bandwidth_hz: float, damping_ratio: float, max_error: float, load_factor: float
) -> tuple[np.ndarray, np.ndarray]:
    """(kp, kd) per joint from the specification (see the module docstring). Pure function."""
    inertia, stiffness = np.asarray(inertia, float), np.asarray(stiffness, float)
    w = 2 * math.pi * bandwidth_hz
    kp = np.maximum(inertia * w * w - stiffness, load_factor * np.abs(hold_torque) / max_error)
    kp = np.maximum(kp, 0.0)
    kd = 2 * damping_ratio * np.sqrt(kp * inertia)
    return kp, kd


class _Hold:
    """A gait that holds fixed joint angles."""

    settle_time = 0.0
    online = False
    period = None

    def __init__(self, joint_names, q):
        self.joint_names, self.q = tuple(joint_names), np.asarray(q, float)

    def stepper(self, dt: float) -> None:
        return None

    def reference(self, t):
        t = np.asarray(t, dtype=float)
        return np.tile(self.q, (t.size, 1)), np.zeros((t.size, self.q.size))


def linearize_joints(config) -> JointPlant:
    """Effective inertia, gravity stiffness and holding torque of every leg joint (stage 1)."""
    from legsim.physics.simulation import Simulation
    from legsim.robots.model import build_model

    stiff = with_gains(config, 2000.0, 40.0, 2000.0, 40.0)
    stiff = stiff.model_copy(
        update={"simulation": stiff.simulation.model_copy(update={"duration": 1.0, "progress": False})}
    )
    sim = Simulation(stiff)
    q0 = sim.gait.reference(np.zeros(1))[0][0]
    sim.gait = _Hold(sim.robot.joint_names, q0)
    stand = sim.run()
    robot = sim.robot
    hold = stand.signals["joint_torque"][-50:].mean(axis=0)

    air = config.model_copy(update={"simulation": config.simulation.model_copy(update={"ground": False})})
    fixed = build_model(air)
    m = fixed.model
    m.actuator_biasprm[: fixed.n_joints, 1:3] = 0.0  # the plant without its controllers
    d = mujoco.MjData(m)
    d.qpos[3:7] = [1, 0, 0, 0]
    d.qpos[2] = 1.0
    d.qpos[fixed.joint_qpos] = q0
    mujoco.mj_forward(m, d)
    d.qacc[:] = 0.0
    nv = m.nv
    DfDq, DfDa = np.zeros((nv, nv)), np.zeros((nv, nv))
    mujoco.mjd_inverseFD(m, d, 1e-6, False, DfDq, None, DfDa, None, None, None, None)
    # the trunk held still: drop block 1's six free-joint coordinates
    keep = np.arange(6, nv)
    M = DfDa[np.ix_(keep, keep)]
    cols = fixed.joint_dof - 6
    inertia = 1.0 / np.diag(np.linalg.inv(M))[cols]
    stiffness = DfDq[fixed.joint_dof, fixed.joint_dof]  # the outputs are transposed: diagonal unaffected
    return JointPlant(tuple(robot.joint_names), inertia, stiffness, hold)


def with_gains(config, kp_hip: float, kd_hip: float, kp_knee: float, kd_knee: float):
    """A copy of ``config`` with these hip and knee gains and no per-joint overrides."""
    c = config.control
    control = c.model_copy(
        update={
            "hip": c.hip.model_copy(update={"kp": float(kp_hip), "kd": float(kd_hip)}),
            "knee": c.knee.model_copy(update={"kp": float(kp_knee), "kd": float(kd_knee)}),
            "joints": {},
        }
    )
    return config.model_copy(update={"control": control})


@dataclass
class Evaluation:
    """One simulated candidate."""

    gains: tuple[float, float, float, float]  # kp_hip, kd_hip, kp_knee, kd_knee
    cost: float
    status: Status
    fell_at_s: float | None
    tracking_rms_rad: float | None
    energy_per_distance_Jpm: float | None
    cost_of_transport: float | None
    distance_m: float


@dataclass
class TuneResult:
    """What the tuner did.

    Attributes:
        plant: the linearisation (stage 1).
        before: evaluation of the starting configuration's own gains.
        design: evaluation of the stage-1 design.
        best: the best evaluation (the tuned gains).
        history: every evaluation, in order.
        config: the tuned configuration.
    """

    plant: JointPlant
    before: Evaluation
    design: Evaluation
    best: Evaluation
    history: list[Evaluation] = field(default_factory=list)
    config: Config | None = None


def _cost(status: str, t_fail: float | None, tracking: float | None, cot: float | None, duration: float) -> float:
    """Refinement cost: tracking / 0.02 rad + cost of transport when walking; 10 + 10 (1 - t_fail / T) if not."""
    if status != Status.OK:
        return 10.0 + 10.0 * (1.0 - (t_fail or 0.0) / duration)
    effort = cot if cot is not None and math.isfinite(cot) else 10.0
    return (tracking or 0.0) / 0.02 + effort


def _evaluate(config, gains) -> Evaluation:
    from legsim.physics.simulation import simulate

    cfg = with_gains(config, *gains)
    cfg = cfg.model_copy(update={"simulation": cfg.simulation.model_copy(update={"progress": False})})
    s = simulate(cfg).summary
    t_fail = s.get("fell_at_s") or s.get("diverged_at_s")
    track, e_av, cot = s.get("tracking_rms_rad"), s.get("energy_per_distance_Jpm"), s.get("cost_of_transport")
    cost = _cost(s["status"], t_fail, track, cot, cfg.simulation.duration)
    kp_hip, kd_hip, kp_knee, kd_knee = (float(g) for g in gains)
    return Evaluation(
        (kp_hip, kd_hip, kp_knee, kd_knee), cost, Status(s["status"]), t_fail, track, e_av, cot, s["distance_m"]
    )


def tune(
    config,
    bandwidth_hz: float = 10.0,
    damping_ratio: float = 1.0,
    max_error: float = 0.05,
    evaluations: int = 40,
    span: float = 8.0,
    progress=None,
) -> TuneResult:
    """Tune the hip and knee PD gains of a configuration (see the module docstring).

    Args:
        config: the starting configuration (its gait, robot and torque limits are kept).
        bandwidth_hz: closed-loop natural frequency of the design, Hz.
        damping_ratio: zeta of the design.
        max_error: allowed static error under the standing load, rad.
        evaluations: simulation budget of the refinement.
        span: the refinement searches within [design / span, design * span].
        progress: optional callable(Evaluation, index) called after each run.
    """
    from scipy.optimize import minimize

    from legsim.errors import ConfigError
    from legsim.robots.kinematics import count_legs, joint_role

    if config.robot.source != "builtin" and config.robot.mapping.actuators == "file":
        raise ConfigError(
            'tune: robot.mapping.actuators = "file" takes every gain from the robot file, so '
            'control.* would change nothing; set robot.mapping.actuators = "legsim" to tune'
        )
    plant = linearize_joints(config)
    names = plant.joint_names
    kp, kd = design_gains(
        plant.inertia, plant.stiffness, plant.hold_torque, bandwidth_hz, damping_ratio, max_error, count_legs(names) / 2
    )
    hips = np.array([joint_role(n) == "hip" for n in names])
    knees = np.array([joint_role(n) == "knee" for n in names])
    design = (kp[hips].mean(), kd[hips].mean(), kp[knees].mean(), kd[knees].mean())
    c = config.control
    history: list[Evaluation] = []

    def record(ev: Evaluation) -> Evaluation:
        history.append(ev)
        if progress is not None:
            progress(ev, len(history))
        return ev

    before = record(_evaluate(config, (c.hip.kp, c.hip.kd, c.knee.kp, c.knee.kd)))
    first = record(_evaluate(config, design))
    start = min((first, before), key=lambda e: e.cost)  # refine around the better of design and given
    log0 = np.log(np.maximum(np.array(start.gains), 1e-3))
    bound = math.log(span)
    cache: dict[tuple, float] = {}

    def objective(x):
        x = np.clip(x, -bound, bound)
        key = tuple(np.round(x, 6))
        if key not in cache:
            if len(history) >= evaluations + 2:
                return 1e3  # budget spent
            cache[key] = record(_evaluate(config, np.exp(log0 + x))).cost
        return cache[key]

    simplex = np.vstack([np.zeros(4), 0.5 * np.eye(4)])
    minimize(
        objective,
        np.zeros(4),
        method="Nelder-Mead",
        options={"initial_simplex": simplex, "maxfev": evaluations, "xatol": 0.02, "fatol": 1e-3},
    )
    best = min(history, key=lambda e: e.cost)  # the given gains win if nothing beats them
    tuned = with_gains(config, *best.gains)
    return TuneResult(plant, before, first, best, history, tuned)
