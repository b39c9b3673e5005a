"""Inverse dynamics: the joint torques and power a gait needs, for actuator sizing.

Two modes:

* ``simulated``: the motion of a simulated run (recorded at every physics step).
  The equations of motion of each step, ``M(q_k) (v[k+1] - v[k]) / h + c(q_k, v_k)``
  (MuJoCo's ``mj_inverse`` with actuation disabled), minus the soil forces that
  acted on the feet (the run's ``foot_force``, through the foot Jacobians), leave
  the torque each leg joint's motor supplied::

      tau_j = [M qacc + c - sum_feet J_foot^T F_foot]_j

  It equals the run's ``joint_torque`` (the torque that acted) to round-off, which
  the tests check: the two are one definition, closed by Newton's law.
* ``fixed-base``: the reference motion of the gait with the trunk held still in
  the air (no ground): ``q = q_ref``, ``dq/dt = dq_ref/dt``, ``d2q/dt2`` by finite
  differences of the reference rates, free joint and spine at rest. This is the
  torque to swing the legs against gravity and their own inertia.

Both give time series of torque ``tau`` (N m) and mechanical power ``tau dq/dt``
(W) per joint, and their peak (max absolute) and RMS values.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

__all__ = ["InverseResult", "inverse_dynamics", "inverse_of_states"]


@dataclass
class InverseResult:
    """Joint torques and power from inverse dynamics.

    Attributes:
        mode: "simulated" or "fixed-base".
        time: (n,) s.
        joint_names: (J,) columns.
        torque: (n, J) N m. velocity: (n, J) rad/s. power: (n, J) W.
        applied: (n, J) N m, the torques the simulation applied (simulated mode), else None.
    """

    mode: str
    time: np.ndarray
    joint_names: list[str]
    torque: np.ndarray
    velocity: np.ndarray
    applied: np.ndarray | None = None

    @property
    def power(self) -> np.ndarray:
        return self.torque * self.velocity

    def table(self) -> dict[str, dict[str, float]]:
        """joint -> peak_torque_Nm (of the 2 ms block means, :data:`legsim.result.PEAK_WINDOW`, the run's
        definition), peak_step_torque_Nm (of single samples), rms_torque_Nm, peak_power_W, rms_power_W."""
        from legsim.analysis.metrics import block_peak
        from legsim.result import PEAK_WINDOW

        p = self.power
        blocks = block_peak(self.time, self.torque, PEAK_WINDOW)
        out = {}
        for k, j in enumerate(self.joint_names):
            out[j] = {
                "peak_torque_Nm": float(blocks[k]),  # over 2 ms blocks, as the run's peak_joint_torque_Nm
                "peak_step_torque_Nm": float(np.abs(self.torque[:, k]).max()),
                "rms_torque_Nm": float(np.sqrt(np.mean(self.torque[:, k] ** 2))),
                "peak_power_W": float(np.abs(p[:, k]).max()),
                "rms_power_W": float(np.sqrt(np.mean(p[:, k] ** 2))),
            }
        return out

    def save(self, directory: str | Path) -> list[Path]:
        """Write ``inverse.npz`` (series), ``inverse.csv`` (the table) and ``inverse.png``."""
        out = Path(directory)
        out.mkdir(parents=True, exist_ok=True)
        arrays: dict[str, Any] = dict(
            time=self.time,
            joint_names=np.array(self.joint_names),
            torque=self.torque,
            velocity=self.velocity,
            power=self.power,
            mode=np.array(self.mode),
        )
        if self.applied is not None:
            arrays["applied"] = self.applied
        np.savez_compressed(out / "inverse.npz", **arrays)
        with (out / "inverse.csv").open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(
                ["joint", "peak_torque_Nm", "peak_step_torque_Nm", "rms_torque_Nm", "peak_power_W", "rms_power_W"]
            )
            for j, row in self.table().items():
                w.writerow([j, *(f"{v:.6g}" for v in row.values())])
        self.figure().savefig(out / "inverse.png", dpi=110)
        return [out / "inverse.npz", out / "inverse.csv", out / "inverse.png"]

    def figure(self):
        """Torque and power of every joint over time (matplotlib Figure)."""
        import matplotlib

        if matplotlib.get_backend().lower() not in ("agg", "module://matplotlib_inline.backend_inline"):
            matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
        for k, j in enumerate(self.joint_names):
            axes[0].plot(self.time, self.torque[:, k], lw=0.8, label=j)
            axes[1].plot(self.time, self.power[:, k], lw=0.8, label=j)
        axes[0].set_ylabel("torque [N m]")
        axes[1].set_ylabel("mechanical power [W]")
        axes[1].set_xlabel("time [s]")
        axes[0].set_title(f"Inverse dynamics ({self.mode}): joint torques and power")
        axes[0].legend(ncol=4, fontsize=7)
        fig.tight_layout()
        return fig


def inverse_of_states(
    robot, states: np.ndarray, dt: float, foot_force: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Inverse dynamics of consecutive recorded states (one physics step apart).

    Args:
        robot: :class:`legsim.robots.model.RobotModel` the states belong to.
        states: (n, nstate) ``mjSTATE_INTEGRATION`` rows, ``dt`` apart.
        dt: the physics step, s.
        foot_force: (n, L, 3) soil force that acted on each foot over each step, N
            (None: no ground).

    Returns:
        (torque (n-1, J) N m, velocity (n-1, J) rad/s) at states 0 .. n-2.
    """
    m = robot.model
    d = mujoco.MjData(m)
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    J = robot.n_joints
    dof = robot.joint_dof
    saved = m.opt.disableflags
    m.opt.disableflags = saved | int(mujoco.mjtDisableBit.mjDSBL_ACTUATION)
    jac = np.zeros((3, m.nv))
    try:
        n = states.shape[0] - 1
        torque, vel = np.zeros((n, J)), np.zeros((n, J))
        v_next = np.zeros(m.nv)
        for k in range(n):
            mujoco.mj_setState(m, d, states[k + 1], spec)
            v_next[:] = d.qvel
            mujoco.mj_setState(m, d, states[k], spec)
            mujoco.mj_forward(m, d)
            d.qacc[:] = (v_next - d.qvel) / dt
            mujoco.mj_inverse(m, d)
            soil = np.zeros(m.nv)
            if foot_force is not None:
                for leg, site in enumerate(robot.foot_sites):
                    mujoco.mj_jacSite(m, d, jac, None, site)
                    soil += jac.T @ foot_force[k, leg]
            torque[k] = d.qfrc_inverse[dof] - soil[dof]
            vel[k] = d.qvel[dof]
    finally:
        m.opt.disableflags = saved
    return torque, vel


def inverse_dynamics(config, mode: str = "simulated") -> InverseResult:
    """Joint torques and power a configuration's gait needs (see the module docstring).

    Args:
        config: :class:`legsim.config.Config`.
        mode: "simulated" (the simulated motion) or "fixed-base" (the reference
            motion, trunk held in the air).

    Raises:
        ConfigError: unknown mode.
    """
    from legsim.errors import ConfigError

    if mode == "simulated":
        from legsim.physics.simulation import Simulation

        sim_cfg = config.model_copy(
            update={"simulation": config.simulation.model_copy(update={"record_interval": config.simulation.timestep})}
        )
        sim = Simulation(sim_cfg)
        result = sim.run()
        if result.status in ("diverged", "unresolved", "error"):
            from legsim.errors import SimulationDiverged

            if isinstance(result.error, SimulationDiverged):
                raise result.error
            raise ConfigError(f"inverse dynamics of a run that ended {result.status}: {result.summary['error']}")
        forces = result.signals["foot_force"] if sim.robot.has_ground else None
        assert result.state is not None  # (a simulated run records its states)
        torque, vel = inverse_of_states(sim.robot, result.state, sim_cfg.simulation.timestep, forces)
        return InverseResult(
            "simulated",
            result.signals["time"][:-1],
            list(sim.robot.joint_names),
            torque,
            vel,
            result.signals["joint_torque"][:-1],
        )
    if mode == "fixed-base":
        from legsim.gaits.registry import make_gait
        from legsim.robots.model import build_model

        air = config.model_copy(update={"simulation": config.simulation.model_copy(update={"ground": False})})
        robot = build_model(air)
        gait = make_gait(air, robot)
        h = config.simulation.record_interval
        t = np.arange(int(round(config.simulation.duration / h)) + 1) * h
        q, dq = gait.reference(t)
        ddq = np.gradient(dq, h, axis=0)
        m = robot.model
        d = mujoco.MjData(m)
        d.qpos[3:7] = [1, 0, 0, 0]
        d.qpos[2] = 1.0
        torque = np.zeros_like(q)
        for k in range(t.size):
            d.qpos[robot.joint_qpos] = q[k]
            d.qvel[:] = 0
            d.qvel[robot.joint_dof] = dq[k]
            d.qacc[:] = 0
            d.qacc[robot.joint_dof] = ddq[k]
            mujoco.mj_inverse(m, d)
            torque[k] = d.qfrc_inverse[robot.joint_dof]
        return InverseResult("fixed-base", t, list(robot.joint_names), torque, dq)
    raise ConfigError(f"inverse dynamics mode {mode!r}: choose simulated or fixed-base")
