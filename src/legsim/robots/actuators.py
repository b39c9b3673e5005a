"""The joints' PD actuators: gains per joint, resolved from the configuration.

Each leg joint is a MuJoCo actuator ``tau = u - kp q - kd dq/dt``, force-limited at
``torque_limit``; the control law that writes ``u`` is :mod:`legsim.physics.control`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from legsim.errors import ConfigError
from legsim.robots.kinematics import joint_role

_ROLE_GAINS = {"hip": "hip", "knee": "knee", "abd": "abduction"}  # joint role -> its control section

__all__ = ["JointGains", "resolve_gains"]


@dataclass(frozen=True)
class JointGains:
    """Gains of all joints, arrays of shape (n_joints,).

    Attributes:
        kp: proportional gains, N m/rad.
        kd: derivative gains, N m s/rad.
        ki: integral gains, N m/(rad s).
        torque_limit: saturation, N m (inf = none).
        derivative_filter: filter time constants, s (0 = no filter).
    """

    kp: np.ndarray
    kd: np.ndarray
    ki: np.ndarray
    torque_limit: np.ndarray
    derivative_filter: np.ndarray


def resolve_gains(control, joint_names: list[str]) -> JointGains:
    """Gains per joint from a :class:`legsim.config.ControlConfig`.

    Joint ``hip_i`` starts from ``control.hip``, ``knee_i`` from ``control.knee``,
    ``abd_i`` from ``control.abduction``, then ``control.joints[name]`` overrides any
    field it sets.

    Raises:
        ConfigError: an override names a joint that does not exist.
    """
    unknown = sorted(set(control.joints) - set(joint_names))
    if unknown:
        raise ConfigError(f"control.joints: unknown joint {unknown[0]!r}; choose from: {', '.join(joint_names)}")
    fields = ("kp", "kd", "ki", "torque_limit", "derivative_filter")
    values: dict[str, list[float]] = {f: [] for f in fields}
    for name in joint_names:
        base = getattr(control, _ROLE_GAINS[joint_role(name)])
        over = control.joints.get(name)
        for f in fields:
            v = getattr(over, f) if over is not None else None
            values[f].append(getattr(base, f) if v is None else v)
    return JointGains(**{f: np.asarray(v, dtype=float) for f, v in values.items()})
