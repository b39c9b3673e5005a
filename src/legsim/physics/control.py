"""Joint control: one PID controller per joint (the paper's PD controllers).

The law, per joint, with error ``e = q_ref - q``::

    tau = clip(kp * e + kd * de/dt + ki * integral(e dt), -torque_limit, torque_limit)

``de/dt = dq_ref/dt - dq/dt``; with ``derivative_filter = T > 0`` the derivative
passes through a first-order low-pass filter ``T * d(D)/dt + D = de/dt``.

In the simulation the unfiltered PD part is a MuJoCo actuator
(``tau = u - kp q - kd dq/dt``, force-limited), so MuJoCo's implicit integrator
treats the derivative gain implicitly; the loop only writes the feed-forward
``u = kp q_ref + kd dq_ref/dt + ki * integral``. Filtered derivatives are
computed explicitly: :class:`JointController` is the law's reference, the run core
(:func:`legsim.physics.engine._controls`, compiled) its fast form, tested equal bit for bit.
"""

from __future__ import annotations

import numpy as np

from legsim.compiled import step_kernel
from legsim.robots.actuators import JointGains

__all__ = ["pid_torque", "acted_pd_torque", "JointController"]


def pid_torque(
    q_ref: np.ndarray,
    dq_ref: np.ndarray,
    q: np.ndarray,
    dq: np.ndarray,
    integral: np.ndarray,
    gains: JointGains,
    derivative: np.ndarray | None = None,
) -> np.ndarray:
    """The PID law (pure). All arrays (n_joints,).

    Args:
        q_ref, dq_ref: reference angle (rad) and rate (rad/s).
        q, dq: measured angle (rad) and rate (rad/s).
        integral: integral of the error, rad s.
        gains: the gains.
        derivative: filtered error derivative (rad/s) to use instead of
            ``dq_ref - dq``, or None.

    Returns:
        (n_joints,) joint torques, N m, saturated.
    """
    e = np.asarray(q_ref) - np.asarray(q)
    de = np.asarray(dq_ref) - np.asarray(dq) if derivative is None else np.asarray(derivative)
    tau = gains.kp * e + gains.kd * de + gains.ki * np.asarray(integral)
    return np.clip(tau, -gains.torque_limit, gains.torque_limit)


class JointController:
    """The controllers' state (integral, filter) and the feed-forward they write.

    The actuator in MuJoCo computes ``u - kp q - kd_native dq``; this object gives
    ``u`` each step so that the total equals :func:`pid_torque`.

    Args:
        gains: joint gains.
        timestep: controller update period, s (one physics step).

    The integral and the filtered derivative start at zero.
    """

    def __init__(self, gains: JointGains, timestep: float):
        self.gains = gains
        self.dt = float(timestep)
        self.filtered = gains.derivative_filter > 0
        self.any_filtered = bool(self.filtered.any())
        self.any_integral = bool((gains.ki > 0).any())
        # Joints with a filter get no native derivative term: it is computed here (alpha: the
        # filter's dt / (T + dt) per joint).
        self.native_kd = np.where(self.filtered, 0.0, gains.kd)
        self.integral = np.zeros_like(gains.kp)
        self.derivative = np.zeros_like(gains.kp)
        self.alpha = np.where(self.filtered, self.dt / (gains.derivative_filter + self.dt), 1.0)

    @property
    def needs_state(self) -> bool:
        """True if ``feedforward`` must see the measured joint state every step."""
        return self.any_filtered or self.any_integral

    def feedforward(self, q_ref: np.ndarray, dq_ref: np.ndarray, q=None, dq=None) -> np.ndarray:
        """(n_joints,) actuator input u in N m for this step.

        ``q``, ``dq`` (measured) are needed only when :attr:`needs_state`.
        """
        g = self.gains
        u = g.kp * q_ref + self.native_kd * dq_ref
        if not self.needs_state:
            return u
        e = q_ref - q
        if self.any_integral:
            u = u + g.ki * self.integral
            self.integral = self.integral + e * self.dt
        if self.any_filtered:
            de = dq_ref - dq
            self.derivative = self.derivative + self.alpha * (de - self.derivative)
            u = u + np.where(self.filtered, g.kd * self.derivative, 0.0)
        return u


@step_kernel
def acted_pd_torque(
    torque, forced, qpos, qvel, jq, jd, u, kp, kd, limit, limited, q0, v0, position_next, velocity_next
):
    """The PD actuators' torques over the step just taken into ``torque`` (J,), N m, and the joints
    to clamp into ``forced`` (J,) (-1/0/+1); returns whether any is to be clamped.

    The actuator computes ``u - kp q - kd dq``; MuJoCo's integrators take q at the end
    of the step (``position_next``: discrete) or the start, and dq at the end
    (``velocity_next``: the implicit ones) or the start (euler). An actuator whose
    start-of-step force is beyond its limit is clamped by MuJoCo and has no implicit
    terms: its torque is the limit. One whose end-of-step law exceeds the limit must be
    clamped (the step taken again with a feed-forward that saturates it).

    Args: qpos, qvel: MjData's, after the step; jq, jd: (J,) the joints' addresses;
    u: (J,) feed-forward; kp, kd, limit: (J,); limited: any finite limit; q0, v0: (J,)
    the joints at the start of the step.
    """
    n = u.shape[0]
    over = False
    for i in range(n):
        forced[i] = 0.0
        q1 = qpos[jq[i]] if position_next else q0[i]
        v1 = qvel[jd[i]] if velocity_next else v0[i]
        law = u[i] - kp[i] * q1 - kd[i] * v1
        if limited:
            explicit = u[i] - kp[i] * q0[i] - kd[i] * v0[i]
            if abs(explicit) >= limit[i]:
                torque[i] = min(max(explicit, -limit[i]), limit[i])
                continue
            if abs(law) > limit[i]:
                forced[i] = 1.0 if law > 0 else -1.0
                over = True
        torque[i] = law
    return over
