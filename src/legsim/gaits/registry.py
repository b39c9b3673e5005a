"""Which gait a configuration names: ``gait.type`` -> a builder, one registered per type."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

from legsim.errors import ConfigError
from legsim.gaits.base import Gait, leg_kinematics, nominal_posture
from legsim.gaits.builtin import StandGait, TrotGait
from legsim.gaits.cpg import build_cpg
from legsim.gaits.tables import TableGait, load_joint_tables
from legsim.robots.kinematics import LegGeometry

__all__ = ["make_gait", "GAIT_BUILDERS"]


def _stand(config, joint_names, hip0, knee0, legs) -> Gait:
    return StandGait(joint_names, hip0, knee0, config.gait.posture.abduction)


def _trot(config, joint_names, hip0, knee0, legs) -> Gait:
    g = config.gait.trot
    geometry = legs[0]
    flat = g.stance == "flat"
    if flat and geometry is None:
        raise ConfigError(
            'gait.trot.stance = "flat" needs legs with a closed-form kinematics (legsim\'s own legs); '
            'this robot\'s legs have none: use stance = "arc" or a CPG gait (gait.type = "cpg")'
        )
    if flat and abs(math.sin(hip0 + knee0)) < 1e-6:
        raise ConfigError(
            'gait.trot.stance = "flat" needs a bent knee: with gait.posture\'s straight leg the foot '
            "cannot keep its height as the hip turns; bend the knee (gait.posture.hip, .knee) or use "
            'stance = "arc"'
        )
    if flat:  # the foot's depth reachable over the whole stroke, the knee not straightened
        depth = geometry.upper * math.cos(hip0) + geometry.lower * math.cos(hip0 + knee0)
        hips = [hip0 - g.hip_amplitude, hip0 + g.hip_amplitude] + ([0.0] if abs(hip0) <= g.hip_amplitude else [])
        worst = max(abs(depth - geometry.upper * math.cos(h)) / geometry.lower for h in hips)
        if worst > 1.0 - 1e-6:
            raise ConfigError(
                f'gait.trot.stance = "flat": over the stroke gait.posture.hip +- gait.trot.hip_amplitude '
                f"({hip0 - g.hip_amplitude:.3f} to {hip0 + g.hip_amplitude:.3f} rad) the leg cannot keep "
                f"the foot {depth:.3f} m below the hip; lower gait.trot.hip_amplitude, bend the knee "
                f'more (gait.posture) or use stance = "arc"'
            )
    return TrotGait(
        joint_names,
        hip0,
        knee0,
        knee_sign=-1.0 if config.robot.legs.knee == "forward" else 1.0,
        frequency=g.frequency,
        duty_factor=g.duty_factor,
        hip_amplitude=g.hip_amplitude,
        knee_lift=g.knee_lift,
        ramp_time=g.ramp_time,
        touchdown_lead=g.touchdown_lead,
        abduction=config.gait.posture.abduction,
        flat_stance=flat,
        upper=geometry.upper if flat else 0.0,
        lower=geometry.lower if flat else 0.0,
    )


def _table(config, joint_names, hip0, knee0, legs) -> Gait:
    tab = config.gait.table
    tables = load_joint_tables(tab, joint_names, Path(config.base_dir))
    return TableGait(joint_names, tables, tab.repeat, tab.interpolation)


#: gait.type -> builder(config, joint_names, hip0, knee0, (geometry, solver)); the config's ``gait.type`` values
GAIT_BUILDERS: dict[str, Callable[..., Gait]] = {"stand": _stand, "trot": _trot, "table": _table, "cpg": build_cpg}


def make_gait(config, robot) -> Gait:
    """The gait described by a :class:`legsim.config.Config` for a robot.

    Args:
        config: the configuration.
        robot: the :class:`legsim.robots.model.RobotModel` (its joints and leg kinematics),
            or the joint names of a built-in robot (its kinematics are the configuration's).
    """
    if hasattr(robot, "joint_names"):
        names, geometry, solver = leg_kinematics(config, robot, solver=config.gait.type == "cpg")
    else:
        names, geometry, solver = tuple(robot), LegGeometry.from_config(config.robot.legs), None
    hip0, knee0 = nominal_posture(config.gait.posture, geometry)
    return GAIT_BUILDERS[config.gait.type](config, names, hip0, knee0, (geometry, solver))
