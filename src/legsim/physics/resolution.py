"""Whether a time step resolves the soil, and how much energy a step may create before a run is diverged.

The soil springs are integrated at the end of each step (backward Euler), which is
stable for any stiffness but damps a spring whose natural frequency the step does
not resolve. The stiffest mode is a single foot on the soil: its apparent mass
along the normal, ``m_a = 1 / (J M^-1 J^T)_zz`` at the foot, on the normal
stiffness ``K_y`` (and the tangential one on ``K_x``) gives ``omega = sqrt(K / m_a)``.
A run with ``omega h`` above :data:`MAX_OMEGA_H` is refused as "unresolved": its
figures would depend on the step, not on the soil.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

__all__ = ["MAX_OMEGA_H", "Resolution", "soil_resolution", "apparent_masses", "energy_threshold"]

#: largest omega * h accepted (omega: the soil's stiffest natural frequency, rad/s). Measured on
#: the paper trot (``benchmarks/resolution_sweep.py``: soils of rising stiffness at 0.5 ms against
#: the 1/8 step): up to omega h = 1.001 (the paper's own soil at 0.5 ms) the distance, speed,
#: E_av and trunk height are within 1 %, the peak torque within 1.4 % and the peak penetration
#: within 2.6 %; from 1.013 on the peak torque is 7-13 % off (a touchdown's impact the step no
#: longer resolves). The limit sits between the two.
MAX_OMEGA_H = 1.005


@dataclass(frozen=True)
class Resolution:
    """Attributes:
    omega_h: omega * h of the stiffest soil mode, dimensionless.
    omega: its natural frequency, rad/s.
    constant: the config field of the stiffness that sets it.
    max_timestep: the largest step that resolves it, s.
    resolved: omega_h <= MAX_OMEGA_H.
    message: what to change, when not resolved.
    """

    omega_h: float
    omega: float
    constant: str
    max_timestep: float
    resolved: bool
    message: str | None


def apparent_masses(robot, data: mujoco.MjData) -> np.ndarray:
    """(n_legs, 3) apparent mass of each foot along x, y, z at the state in ``data``, kg.

    ``1 / (J M^-1 J^T)_aa``: the mass a force on the foot along axis a accelerates.
    """
    m = robot.model
    mujoco.mj_forward(m, data)
    out = np.zeros((robot.n_legs, 3))
    jac = np.zeros((3, m.nv))
    for leg, site in enumerate(robot.foot_sites):
        mujoco.mj_jacSite(m, data, jac, None, site)
        minv_jt = np.zeros((3, m.nv))  # rows: M^-1 J_a^T
        mujoco.mj_solveM(m, data, minv_jt, np.ascontiguousarray(jac))
        out[leg] = 1.0 / np.einsum("an,an->a", jac, minv_jt)
    return out


def soil_resolution(robot, data: mujoco.MjData, params, sim) -> Resolution:
    """How well ``sim.timestep`` resolves the soil of ``params`` on ``robot`` (state in ``data``)."""
    h = float(robot.model.opt.timestep)
    masses = apparent_masses(robot, data)
    m_t = float(masses[:, :2].min())
    m_n = float(masses[:, 2].min())
    if params.law == "paper":
        k_n, k_t = params.ky, params.kx
        names = ("ground.soil.normal_stiffness", "ground.soil.tangential_stiffness")
    else:  # a nonlinear law: its stiffness about a foot carrying half the weight (two feet in stance)
        weight = robot.total_mass * float(np.linalg.norm(robot.model.opt.gravity))
        k_n, k_t = params.stiffness(max(weight, 1e-9) / 2.0)
        names = (
            f"the {params.law} law's normal stiffness at rest (ground.soil)",
            f"the {params.law} law's tangential stiffness at rest (ground.soil)",
        )
    modes = [(math.sqrt(k_n / m_n), names[0], k_n), (math.sqrt(k_t / m_t), names[1], k_t)]
    omega, field, value = max(modes)
    omega_h = omega * h
    max_dt = MAX_OMEGA_H / omega if omega > 0 else math.inf
    resolved = omega_h <= MAX_OMEGA_H
    message = None
    if not resolved:
        message = (
            f"{field} = {value:g} N/m is too stiff for simulation.timestep = {h:g} s: the foot's "
            f"natural frequency on it is {omega:.4g} rad/s and omega * timestep = {omega_h:.3g} > "
            f"{MAX_OMEGA_H:g}; use simulation.timestep <= {max_dt:.3g} s or a softer soil (simulation.resolution_check = false runs it anyway)"
        )
    return Resolution(omega_h, omega, field, max_dt, resolved, message)


def energy_threshold(robot, model: mujoco.MjModel) -> float:
    """Energy (J) a run may gain beyond the joints' work before it counts as diverged.

    5 % of the robot's weight times its leg length, at least 1 J: far above the
    round-off of a correct step, far below a numerical blow-up.
    """
    g = float(np.linalg.norm(model.opt.gravity))
    length = float(model.stat.extent) * 0.5
    return max(1.0, 0.05 * robot.total_mass * max(g, 1.0) * length)
