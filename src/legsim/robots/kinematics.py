"""Kinematics of the planar two-segment leg (hip and knee hinges about the lateral axis).

Frames and conventions (see the README): the foot point is given in the leg's
sagittal plane relative to the hip, ``x`` forward and ``z`` up (the paper's
``x`` and ``y``), in m. Angles are in rad:

* ``legsim`` (equal to MuJoCo's ``qpos`` of the hip and knee hinges): the hip
  angle ``h`` is the upper segment's angle from the downward vertical, the knee
  angle ``k`` the lower segment's angle from the extension of the upper one,
  both positive when the distal end moves forward;
* ``paper``: the hip angle is measured from the horizontal forward body line
  (a leg hanging straight down is -pi/2), the knee as in legsim, so
  ``h_paper = h - pi/2`` and ``k_paper = k``.

Forward kinematics, with upper and lower segment lengths ``L1`` and ``L2``::

    x =  L1 sin(h) + L2 sin(h + k)
    z = -L1 cos(h) - L2 cos(h + k)

A forward knee (the knee points forward when the leg bends) has ``k <= 0``, a
backward knee ``k >= 0``; the inverse picks the matching branch.

Three-joint legs (``robot.legs.dof = 3``) put a hip abduction hinge about the body's
``x`` axis before the flexion hinge, at the same point: an abduction angle ``a``
turns the leg's plane about ``x``, positive moving the foot to the robot's left
(``+y``). With the planar foot point ``(x, z')`` of the hip and knee angles::

    (x, y, z) = (x, -z' sin(a), z' cos(a)),  so  a = atan2(y, -z),  z' = -sqrt(y^2 + z^2)

Joints are named by role and leg: ``hip_i`` and ``knee_i``, and ``abd_i`` before them
on three-joint legs (:func:`leg_joint_names`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from legsim.errors import OutOfReach

__all__ = [
    "LegGeometry",
    "forward",
    "inverse",
    "jacobian",
    "joint_rates",
    "to_paper",
    "from_paper",
    "leg_joint_names",
    "joint_role",
    "count_legs",
    "forward_3d",
    "inverse_3d",
    "joint_rates_3d",
]

#: the joint roles of a leg, from the hip down, by joints per leg
LEG_ROLES = {2: ("hip", "knee"), 3: ("abd", "hip", "knee")}


def leg_joint_names(n_legs: int, dof: int = 2) -> tuple[str, ...]:
    """legsim's joint names in actuator order: hip_1, knee_1, hip_2, ... (abd_i first on 3-joint legs)."""
    return tuple(f"{role}_{leg}" for leg in range(1, n_legs + 1) for role in LEG_ROLES[dof])


def joint_role(name: str) -> str:
    """ "hip", "knee" or "abd" of a legsim joint name such as ``knee_3``."""
    return name.rsplit("_", 1)[0]


def count_legs(joint_names) -> int:
    """The number of legs of a robot with these legsim joint names (one hip each)."""
    return sum(joint_role(n) == "hip" for n in joint_names)


_HALF_PI = math.pi / 2


@dataclass(frozen=True)
class LegGeometry:
    """Segment lengths (m) and knee direction of a leg."""

    upper: float
    lower: float
    knee: str = "forward"

    @classmethod
    def from_config(cls, legs) -> LegGeometry:
        """From a :class:`legsim.config.LegsConfig`."""
        return cls(legs.upper_length, legs.lower_length, legs.knee)

    @property
    def reach(self) -> tuple[float, float]:
        """(min, max) hip-to-foot distance, m."""
        return abs(self.upper - self.lower), self.upper + self.lower


def to_paper(hip, knee):
    """legsim angles -> the paper's angles (rad)."""
    return np.asarray(hip) - _HALF_PI, np.asarray(knee)


def from_paper(hip, knee):
    """The paper's angles -> legsim angles (rad)."""
    return np.asarray(hip) + _HALF_PI, np.asarray(knee)


def forward(geom: LegGeometry, hip, knee, convention: str = "legsim") -> tuple[np.ndarray, np.ndarray]:
    """Foot position (x, z) relative to the hip, m, for hip and knee angles (any equal shapes)."""
    hip, knee = np.asarray(hip, dtype=float), np.asarray(knee, dtype=float)
    if convention == "paper":
        hip, knee = from_paper(hip, knee)
    a = hip + knee
    return geom.upper * np.sin(hip) + geom.lower * np.sin(a), -geom.upper * np.cos(hip) - geom.lower * np.cos(a)


def jacobian(geom: LegGeometry, hip, knee) -> np.ndarray:
    """d(x, z)/d(hip, knee), shape (..., 2, 2), legsim angles."""
    hip, knee = np.asarray(hip, dtype=float), np.asarray(knee, dtype=float)
    a = hip + knee
    c1, ca, s1, sa = np.cos(hip), np.cos(a), np.sin(hip), np.sin(a)
    L1, L2 = geom.upper, geom.lower
    J = np.empty(hip.shape + (2, 2))
    J[..., 0, 0] = L1 * c1 + L2 * ca
    J[..., 0, 1] = L2 * ca
    J[..., 1, 0] = L1 * s1 + L2 * sa
    J[..., 1, 1] = L2 * sa
    return J


def inverse(
    geom: LegGeometry,
    x,
    z,
    convention: str = "legsim",
    *,
    leg: int | str | None = None,
    time=None,
) -> tuple[np.ndarray, np.ndarray]:
    """Hip and knee angles (rad) that put the foot at (x, z) relative to the hip.

    Args:
        geom: segment lengths and knee direction.
        x, z: foot targets, m, any equal shapes.
        convention: "legsim" (MuJoCo qpos) or "paper" for the returned angles.
        leg, time: named in the error message (``time``: same shape as ``x``, s).

    Raises:
        OutOfReach: if a target is farther than ``upper + lower`` or nearer than
            ``|upper - lower|``; names the leg, the first such time and target.
    """
    x, z = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(z, dtype=float))
    L1, L2 = geom.upper, geom.lower
    d2 = x * x + z * z
    lo, hi = geom.reach
    tol = 1e-12 * (L1 + L2)
    bad = (d2 > (hi + tol) ** 2) | (d2 < max(lo - tol, 0.0) ** 2)
    if bad.any():
        i = np.flatnonzero(bad.ravel())[0]
        t = None if time is None else float(np.broadcast_to(np.asarray(time, dtype=float), x.shape).ravel()[i])
        raise OutOfReach(leg, t, (float(x.ravel()[i]), float(z.ravel()[i])), lo, hi)
    # |knee| = 2 atan(sqrt(((L1 + L2)^2 - d^2) / (d^2 - (L1 - L2)^2))): the half-angle form of the
    # law of cosines, well conditioned near the stretched and the folded leg (unlike arccos)
    knee = 2 * np.arctan2(np.sqrt(np.maximum(hi * hi - d2, 0.0)), np.sqrt(np.maximum(d2 - lo * lo, 0.0)))
    if geom.knee == "forward":
        knee = -knee
    hip = np.arctan2(x, -z) - np.arctan2(L2 * np.sin(knee), L1 + L2 * np.cos(knee))
    if convention == "paper":
        return to_paper(hip, knee)
    return hip, knee


def joint_rates(geom: LegGeometry, hip, knee, dx, dz) -> tuple[np.ndarray, np.ndarray]:
    """Joint rates (rad/s) that move the foot at (dx, dz) m/s, legsim angles.

    Solves ``J(q) dq = dp``; at a singular (fully stretched) leg the rates are
    those of the least-squares solution.
    """
    J = jacobian(geom, hip, knee)
    dp = np.stack(np.broadcast_arrays(np.asarray(dx, dtype=float), np.asarray(dz, dtype=float)), axis=-1)
    dq = (np.linalg.pinv(J) @ dp[..., None])[..., 0]
    return dq[..., 0], dq[..., 1]


def forward_3d(geom: LegGeometry, abd, hip, knee) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Foot position (x, y, z) relative to the hip of a three-joint leg, m (legsim angles, rad)."""
    x, zp = forward(geom, hip, knee)
    abd = np.asarray(abd, dtype=float)
    return x, -np.sin(abd) * zp, np.cos(abd) * zp


def inverse_3d(geom: LegGeometry, x, y, z, *, leg: int | str | None = None, time=None):
    """Abduction, hip and knee angles (rad) that put a three-joint leg's foot at (x, y, z) m.

    The abduction turns the leg's plane through the foot with the foot below the hip
    (``a = atan2(y, -z)``, |a| < pi/2 for z < 0), the hip and knee are :func:`inverse` in
    that plane. Raises :class:`OutOfReach` as :func:`inverse`.
    """
    x, y, z = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (x, y, z)))
    abd = np.arctan2(y, -z)
    hip, knee = inverse(geom, x, -np.hypot(y, z), leg=leg, time=time)
    return abd, hip, knee


def joint_rates_3d(geom: LegGeometry, abd, hip, knee, dx, dy, dz):
    """Joint rates (rad/s) of a three-joint leg that move its foot at (dx, dy, dz) m/s."""
    x, y, z = forward_3d(geom, abd, hip, knee)
    r2 = np.maximum(y * y + z * z, 1e-300)
    dabd = (-z * dy + y * dz) / r2
    dr = (y * dy + z * dz) / np.sqrt(r2)
    dhip, dknee = joint_rates(geom, hip, knee, dx, -dr)
    return dabd, dhip, dknee
