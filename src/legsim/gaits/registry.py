"""Which gait a configuration names: ``gait.type`` -> a builder, one registered per type."""

from __future__ import annotations

from pathlib import Path
from typing import Callable

from legsim.gaits.base import Gait, nominal_posture
from legsim.gaits.builtin import StandGait, TrotGait
from legsim.gaits.cpg import CPGGait
from legsim.gaits.tables import TableGait, load_joint_tables
from legsim.robots.kinematics import LegGeometry

__all__ = ["make_gait", "GAIT_BUILDERS"]


def _stand(config, joint_names, hip0, knee0) -> Gait:
    return StandGait(joint_names, hip0, knee0)


def _trot(config, joint_names, hip0, knee0) -> Gait:
    g, legs = config.gait.trot, config.robot.legs
    return TrotGait(joint_names, hip0, knee0, knee_sign=-1.0 if legs.knee == "forward" else 1.0,
                    frequency=g.frequency, duty_factor=g.duty_factor, hip_amplitude=g.hip_amplitude,
                    knee_lift=g.knee_lift, ramp_time=g.ramp_time)


def _table(config, joint_names, hip0, knee0) -> Gait:
    tab = config.gait.table
    tables = load_joint_tables(tab, joint_names, Path(config.base_dir))
    return TableGait(joint_names, tables, tab.repeat, tab.interpolation)


def _cpg(config, joint_names, hip0, knee0) -> Gait:
    return CPGGait(joint_names, config.gait.cpg, LegGeometry.from_config(config.robot.legs), hip0, knee0,
                   config.simulation.timestep)


#: gait.type -> builder(config, joint_names, hip0, knee0); the config's ``gait.type`` values
GAIT_BUILDERS: dict[str, Callable[..., Gait]] = {"stand": _stand, "trot": _trot, "table": _table, "cpg": _cpg}


def make_gait(config, joint_names: tuple[str, ...]) -> Gait:
    """The gait described by a :class:`legsim.config.Config` for the given joints."""
    hip0, knee0 = nominal_posture(config.gait.posture, config.robot.legs)
    return GAIT_BUILDERS[config.gait.type](config, joint_names, hip0, knee0)
