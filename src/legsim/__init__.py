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

from legsim import extensions as _extensions  # noqa: E402
from legsim._version import __version__  # noqa: E402
from legsim.errors import (  # noqa: E402
    ConfigError,
    GaitTableError,
    LegsimError,
    ModelError,
    OutOfReach,
    OutputError,
    SimulationDiverged,
    SoilDataError,
)


def _result_figures(result, names):
    from legsim.seeing.plots import plot_all

    return plot_all(result, names)


def _save_result_figures(figures, directory, fmt):
    from legsim.seeing.plots import save_figures

    save_figures(figures, directory, fmt)


_extensions.set_figures(_result_figures, _save_result_figures)  # Result.plot's, loaded on first use

# Everything else loads on first use (see _LAZY), so that ``import legsim`` and the CLI
# stay cheap: pydantic, MuJoCo and numba are imported by the first name that needs them.
# (tune_gains and run_optimization are named apart from their modules legsim.analysis.tune and
# legsim.studies.optimize, which Python binds to the same attribute names once imported.)
_LAZY = {
    "Config": "legsim.config",
    "apply_overrides": "legsim.config",
    "config_from_dict": "legsim.config",
    "config_to_toml": "legsim.config",
    "load_config": "legsim.config",
    "JointGains": "legsim.robots.actuators",
    "pid_torque": "legsim.physics.control",
    "PATTERNS": "legsim.gaits.cpg",
    "CPGGait": "legsim.gaits.cpg",
    "cpg_table": "legsim.gaits.cpg",
    "StandGait": "legsim.gaits.builtin",
    "TrotGait": "legsim.gaits.builtin",
    "make_gait": "legsim.gaits.registry",
    "TableGait": "legsim.gaits.tables",
    "write_table": "legsim.gaits.tables",
    "LegGeometry": "legsim.robots.kinematics",
    "RobotModel": "legsim.robots.model",
    "build_model": "legsim.robots.model",
    "model_summary": "legsim.robots.model",
    "SIGNALS": "legsim.result",
    "Result": "legsim.result",
    "SoilParams": "legsim.physics.soil",  # (the soil law's compiled form loads numba)
    "soil_force": "legsim.physics.soil",
    "step_force": "legsim.physics.soil",
    "simulate": "legsim.physics.simulation",  # (numba, for the contact kernel, loads with it)
    "Simulation": "legsim.physics.simulation",
    "tune_gains": ("legsim.analysis.tune", "tune"),
    "inverse_dynamics": "legsim.analysis.inverse",
    "metrics_of_result": "legsim.analysis.metrics",
    "locomotion_metrics": "legsim.analysis.metrics",
    "gait_statistics": "legsim.analysis.metrics",
    "run_sweep": "legsim.studies.sweep",
    "parse_param": "legsim.studies.sweep",
    "load_results": "legsim.studies.sweep",
    "run_optimization": ("legsim.studies.optimize", "optimize"),
    "parse_objective": "legsim.studies.optimize",
    "parse_constraint": "legsim.studies.optimize",
    "make_executor": "legsim.studies.executors",
    "write_video": "legsim.seeing.video",
    "build_report": "legsim.seeing.report",
    "view": "legsim.seeing.viewer",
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


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    *_LAZY,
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
    "OutputError",
    "SoilDataError",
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
]
