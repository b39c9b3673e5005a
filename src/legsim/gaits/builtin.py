"""Built-in gaits: hold the posture (:class:`StandGait`) and a parametric trot (:class:`TrotGait`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from legsim.robots.kinematics import count_legs, joint_role

__all__ = ["StandGait", "TrotGait", "trot_phase_offsets"]


@dataclass(frozen=True)
class StandGait:
    """Hold the nominal posture on every leg."""

    joint_names: tuple[str, ...]
    hip: float
    knee: float
    abduction: float = 0.0
    settle_time = 0.0  # s: steady from the start
    online = False
    period = None  # (held: no cycle)

    def stepper(self, dt: float) -> None:
        return None

    def reference(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float)
        value = {"hip": self.hip, "knee": self.knee, "abd": self.abduction}
        q = np.array([value[joint_role(n)] for n in self.joint_names])
        return np.broadcast_to(q, (t.size, q.size)).copy(), np.zeros((t.size, q.size))


def trot_phase_offsets(n_legs: int) -> np.ndarray:
    """(n_legs,) phase offsets in rad: diagonal legs together, neighbours in antiphase."""
    legs = np.arange(n_legs)
    pair, side = legs // 2, legs % 2
    return np.pi * ((pair + side) % 2)


def _ramp(t: np.ndarray, duration: float) -> tuple[np.ndarray, np.ndarray]:
    """Smooth 0 -> 1 ramp ``3x^2 - 2x^3`` (x = t / duration) and its rate, 1/s."""
    if duration <= 0:
        return np.ones_like(t), np.zeros_like(t)
    x = np.clip(t / duration, 0.0, 1.0)
    return x * x * (3 - 2 * x), 6 * x * (1 - x) / duration


@dataclass(frozen=True)
class TrotGait:
    """Parametric trot in joint space.

    Leg i runs through the cycle with phase ``u = frac(f t + psi_i / 2 pi)``;
    ``u < beta`` (the duty factor) is stance, the rest swing. With
    ``s`` the progress through the current phase (0 to 1) and the smooth
    ramp ``a(t)`` from 0 to 1 over ``ramp_time`` (``3x^2 - 2x^3``)::

        stance: hip = hip0 + a A cos(pi s),   knee = knee0
        swing:  hip = hip0 - a A cos(pi s),   knee = knee0 + sigma a A_lift sin^2(pi r)

    with ``r = min(s / (1 - lead), 1)`` (``touchdown_lead``, 0 by default: ``r = s``): with a
    lead the knee's lift is over by ``s = 1 - lead`` and the foot is back at its stance height
    while the hip ends its swing, ahead of the PD's lag.

    With ``flat_stance`` (``gait.trot.stance = "flat"``) ``knee0`` is replaced, in both phases,
    by the knee that keeps the foot at the posture's height ``z0`` below the hip for the
    current hip angle (two-link inverse kinematics with the leg's ``upper`` and ``lower``
    lengths, the knee on the posture's side): the stance is a straight line, not the arc
    whose ends rise ``(upper cos hip0 + lower cos(hip0 + knee0)) A^2 / 2`` (to second order).

    (a three-joint leg holds its abduction), so the foot pushes back in stance and swings forward with the knee flexed
    (``sigma = -1`` for a forward knee, +1 backward). Positions and rates are
    continuous. Diagonal legs (1-4, 2-3) share a phase, the pairs are half a
    cycle apart. At t = 0 the references equal the posture with zero rate, so a
    run starts without a transient (the paper's JIC blocks).
    """

    joint_names: tuple[str, ...]
    hip0: float
    knee0: float
    knee_sign: float
    frequency: float
    duty_factor: float
    hip_amplitude: float
    knee_lift: float
    ramp_time: float
    touchdown_lead: float = 0.0
    abduction: float = 0.0
    flat_stance: bool = False
    upper: float = 0.0
    lower: float = 0.0
    online = False

    def stepper(self, dt: float) -> None:
        return None

    @property
    def settle_time(self) -> float:
        """Time after which the gait is steady (the ramp is done), s."""
        return self.ramp_time

    @property
    def period(self) -> float:
        """The cycle's period, s."""
        return 1.0 / self.frequency

    def stance_phases(self) -> tuple[np.ndarray, np.ndarray]:
        """(touchdown, duty) (n_legs,) each: the phase of the cycle (cycles, 0 at t = 0) at which
        each leg's stance begins, and its length (cycles)."""
        n_legs = count_legs(self.joint_names)
        touchdown = np.mod(-trot_phase_offsets(n_legs) / (2 * np.pi), 1.0)
        return touchdown, np.full(n_legs, self.duty_factor)

    def reference(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float)[:, None]
        n_legs = count_legs(self.joint_names)
        f, beta = self.frequency, self.duty_factor
        u = np.mod(f * t + trot_phase_offsets(n_legs)[None, :] / (2 * np.pi), 1.0)
        a, da = _ramp(t, self.ramp_time)
        stance = u < beta
        s = np.where(stance, u / beta, (u - beta) / (1.0 - beta))
        ds = np.where(stance, f / beta, f / (1.0 - beta))  # ds/dt
        sign = np.where(stance, 1.0, -1.0)
        A, lift = self.hip_amplitude, self.knee_sign * self.knee_lift
        cs, sn = np.cos(np.pi * s), np.sin(np.pi * s)
        hip = self.hip0 + a * A * sign * cs
        dhip = A * sign * (da * cs - a * np.pi * sn * ds)
        w = 1.0 - self.touchdown_lead  # the lift over the swing's first 1 - lead, then none
        r = np.minimum(s / w, 1.0)
        bump = np.where(stance, 0.0, np.sin(np.pi * r) ** 2)
        dbump = np.where(stance | (s >= w), 0.0, np.pi * np.sin(2 * np.pi * r) * ds / w)
        knee0, dknee0 = self._flat_knee(hip, dhip) if self.flat_stance else (self.knee0, 0.0)
        knee = knee0 + lift * a * bump
        dknee = dknee0 + lift * (da * bump + a * dbump)
        q = np.full((t.shape[0], len(self.joint_names)), self.abduction)  # (3-joint legs: the abduction is held)
        dq = np.zeros_like(q)
        dof = len(self.joint_names) // n_legs
        q[:, dof - 2 :: dof], q[:, dof - 1 :: dof] = hip, knee
        dq[:, dof - 2 :: dof], dq[:, dof - 1 :: dof] = dhip, dknee
        return q, dq

    def _flat_knee(self, hip: np.ndarray, dhip: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(knee, its rate): the knee (rad) that puts the foot at the posture's height below the
        hip for the hip angles ``hip`` (rad), and its rate (rad/s) for the hip rates ``dhip``."""
        u, low, phi0 = self.upper, self.lower, self.hip0 + self.knee0
        z0 = u * np.cos(self.hip0) + low * np.cos(phi0)  # the foot's depth below the hip, m
        phi = np.copysign(np.arccos(np.clip((z0 - u * np.cos(hip)) / low, -1.0, 1.0)), phi0)  # hip + knee
        # u cos(hip) + low cos(phi) = z0, so u sin(hip) dhip + low sin(phi) dphi = 0
        dphi = -u * np.sin(hip) * dhip / (low * np.sin(phi))
        return phi - hip, dphi - dhip
