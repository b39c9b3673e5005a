"""The gait contract and the posture every gait starts from.

A gait maps time to reference angles and rates for all leg joints, in legsim's
angle convention (radians; hip from the downward vertical, knee relative to the
extension of the upper segment, positive = distal end forward; see README).
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from legsim.errors import ConfigError

__all__ = ["Gait", "nominal_posture", "leg_kinematics"]


class Gait(Protocol):
    """Anything that gives joint references over time.

    A gait whose ``online`` attribute is true (the CPG) also offers
    ``stepper(dt)``, an object advanced once per physics step with the feet's
    contact flags; the simulation then uses it instead of :meth:`reference`.
    ``settle_time`` (s) is when the gait has reached its steady pattern, from
    which gait statistics (duty factor, stride frequency) are measured.
    """

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The joints the references are for, in their columns' order."""
        ...

    @property
    def settle_time(self) -> float:
        """When the gait has reached its steady pattern, s."""
        ...

    #: the references depend on the run (contact feedback): step them with :meth:`stepper`
    online: bool

    @property
    def period(self) -> float | None:
        """The cycle's period (s) of a periodic gait, else None (``control.feedback.timing`` needs one)."""
        ...

    def reference(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """References at times ``t`` (k,) in s: angles (k, n_joints) rad and rates (k, n_joints) rad/s."""
        ...

    def stepper(self, dt: float):
        """For an online gait: an object whose ``step(contacts)`` returns the next step's
        (angles, rates) given the feet's (n_legs,) contact flags; offline gaits return None."""
        ...


def leg_kinematics(config, robot=None, solver: bool = True):
    """(joint names, closed-form :class:`legsim.robots.kinematics.LegGeometry` or None, numeric
    solver or None) of a robot's legs.

    Args:
        config: the configuration.
        robot: the built :class:`legsim.robots.model.RobotModel`; None: the configuration's
            (a built-in robot from its fields, an imported one built from its file).
        solver: give a :class:`legsim.robots.numeric_legs.NumericLegs` for legs without a closed
            form when the CPG's foot output needs one.
    """
    from legsim.robots.kinematics import LegGeometry, leg_joint_names

    if robot is None and config.robot.source == "builtin":
        legs = config.robot.legs
        return leg_joint_names(legs.n_legs, legs.dof), LegGeometry.from_config(legs), None
    if robot is None:
        from legsim.robots.model import build_model

        robot = build_model(config)
    numeric = None
    if robot.geometry is None and solver and config.gait.cpg.output == "foot":
        from legsim.robots.numeric_legs import NumericLegs

        numeric = NumericLegs(robot)
    return robot.joint_names, robot.geometry, numeric


def nominal_posture(posture, legs) -> tuple[float, float]:
    """(hip, knee) in rad: the configured posture; knee defaults to foot-under-hip.

    Args:
        posture: :class:`legsim.config.PostureConfig`.
        legs: the legs' :class:`legsim.robots.kinematics.LegGeometry` (segment lengths, knee
            direction), or a :class:`legsim.config.LegsConfig`; None for legs without closed-form
            kinematics, which then need ``gait.posture.knee``.
    """
    if legs is not None and hasattr(legs, "upper_length"):
        from legsim.robots.kinematics import LegGeometry

        legs = LegGeometry.from_config(legs)
    knee_dir = "forward" if legs is None else legs.knee
    hip = posture.hip if knee_dir == "forward" else -posture.hip
    if posture.knee is not None:
        return hip, posture.knee
    if legs is None:
        raise ConfigError(
            "gait.posture.knee: this robot's legs are not of legsim's form (hip and knee about -y, "
            "foot below the knee), so the knee that puts the foot under the hip is not known; give "
            "gait.posture.knee"
        )
    s = legs.upper * math.sin(hip) / legs.lower
    if abs(s) > 1:
        raise ConfigError(
            f"gait.posture.hip = {posture.hip}: the foot cannot be put under the hip with "
            f"upper/lower lengths {legs.upper}/{legs.lower} m; give gait.posture.knee"
        )
    return hip, -math.asin(s) - hip
