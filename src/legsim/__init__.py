"""legsim: multi-legged walking robots with a compliant body and a soil-mechanics
foot-ground contact model, simulated with MuJoCo.

Typical use::

    import legsim
    cfg = legsim.load_config("examples/paper_quadruped.toml", ["gait.trot.frequency=1.2"])
    result = legsim.simulate(cfg)
    print(result.summary["distance_m"])
    result.save("out/run")
"""

import os as _os

if "MUJOCO_GL" not in _os.environ and not (_os.environ.get("DISPLAY") or _os.environ.get("WAYLAND_DISPLAY")):
    # headless: MuJoCo's offscreen renderer through EGL (set MUJOCO_GL=osmesa to choose OSMesa)
    _os.environ["MUJOCO_GL"] = "egl"

from legsim._version import __version__  # noqa: E402
from legsim.config import Config, apply_overrides, config_from_dict, config_to_toml, load_config
from legsim.control import JointGains, pid_torque
from legsim.cpg import PATTERNS, CPGGait, cpg_table
from legsim.errors import (
    ConfigError,
    GaitTableError,
    LegsimError,
    ModelError,
    OutOfReach,
    SimulationDiverged,
)
from legsim.gait import StandGait, TableGait, TrotGait, make_gait, write_table
from legsim.kinematics import LegGeometry
from legsim.model import RobotModel, build_model, model_summary
from legsim.result import SIGNALS, Result
from legsim.simulation import Simulation, simulate
from legsim.soil import SoilParams, soil_force

__all__ = [
    "__version__",
    "Config",
    "load_config",
    "config_from_dict",
    "apply_overrides",
    "config_to_toml",
    "JointGains",
    "pid_torque",
    "LegsimError",
    "ConfigError",
    "GaitTableError",
    "ModelError",
    "SimulationDiverged",
    "OutOfReach",
    "PATTERNS",
    "CPGGait",
    "cpg_table",
    "write_table",
    "LegGeometry",
    "StandGait",
    "TableGait",
    "TrotGait",
    "make_gait",
    "RobotModel",
    "build_model",
    "model_summary",
    "Result",
    "SIGNALS",
    "Simulation",
    "simulate",
    "SoilParams",
    "soil_force",
]
