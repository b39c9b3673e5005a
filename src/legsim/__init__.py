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
from legsim.soil import SoilParams, soil_force, step_force

# Heavier tools load on first use: legsim.tune_gains, legsim.run_sweep, ... (see _LAZY).
# (tune_gains and run_optimization are named apart from their modules legsim.tune and
# legsim.optimize, which Python binds to the same attribute names once imported.)
_LAZY = {
    "simulate": "legsim.simulation",  # (numba, for the contact kernel, loads with it)
    "Simulation": "legsim.simulation",
    "tune_gains": ("legsim.tune", "tune"),
    "inverse_dynamics": "legsim.inverse",
    "metrics_of_result": "legsim.metrics",
    "locomotion_metrics": "legsim.metrics",
    "gait_statistics": "legsim.metrics",
    "run_sweep": "legsim.study",
    "parse_param": "legsim.study",
    "load_results": "legsim.study",
    "run_optimization": ("legsim.optimize", "optimize"),
    "parse_objective": "legsim.optimize",
    "parse_constraint": "legsim.optimize",
    "make_executor": "legsim.executors",
    "write_video": "legsim.video",
    "build_report": "legsim.report",
    "view": "legsim.viewer",
}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        where = _LAZY[name]
        module, attr = where if isinstance(where, tuple) else (where, name)
        value = getattr(importlib.import_module(module), attr)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'legsim' has no attribute {name!r}")


__all__ = [*_LAZY, 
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
    "SoilParams",
    "soil_force",
    "step_force",
]
