"""Robots from files: the shipped quadruped as MJCF and as URDF, trotting on the paper's soil.

    MUJOCO_GL=egl python benchmarks/imported_robots.py

Runs ``examples/mjcf_quadruped.toml`` and ``examples/urdf_quadruped.toml`` (10 s, CPG trot with
3-D foot targets), prints ``NAME_FIELD=value`` lines for the README (status, distance, speed,
duty factor and phase-lag errors, the largest difference between the two runs' trunk
paths) and writes ``docs/images/imported_quadruped.png`` (the MJCF run at 5 s, 480 x 360).
It also runs the paper's robot with three-joint legs (``robot.legs.dof = 3``, the CPG trot with
``gait.cpg.stance_width = 0.03``) and its two-joint original, 10 s each (``builtin3``, ``builtin2``),
and the Menagerie Go1 mapping on its stand-in ``tests/data/go1_like.toml`` (4 s; ``go1_like``, and
``go1_like_file_servos`` with the file's own servos) for docs/robots.md.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
os.environ.setdefault("MUJOCO_GL", "egl")

import legsim  # noqa: E402


def main() -> None:
    from legsim.seeing.video import save_picture

    runs = {}
    trot = ["simulation.progress=false", "gait.type=cpg", "simulation.duration=10"]
    configs = {
        "mjcf": legsim.load_config(ROOT / "examples" / "mjcf_quadruped.toml", ["simulation.progress=false"]),
        "urdf": legsim.load_config(ROOT / "examples" / "urdf_quadruped.toml", ["simulation.progress=false"]),
        "builtin2": legsim.load_config(None, trot),
        "builtin3": legsim.load_config(None, [*trot, "robot.legs.dof=3", "gait.cpg.stance_width=0.03"]),
        "go1_like": legsim.load_config(ROOT / "tests" / "data" / "go1_like.toml", ["simulation.progress=false"]),
        "go1_like_file_servos": legsim.load_config(
            ROOT / "tests" / "data" / "go1_like.toml", ["simulation.progress=false", 'robot.mapping.actuators="file"']
        ),
    }
    for name, cfg in configs.items():
        r = runs[name] = legsim.simulate(cfg)
        s = r.summary
        print(f"{name}_status={s['status']}")
        print(f"{name}_mass_kg={s['total_mass_kg']:.3f}")
        print(f"{name}_distance_m={s['distance_m']:.3f}")
        print(f"{name}_speed_mps={s['mean_forward_speed_mps']:.3f}")
        print(f"{name}_duty_factor_error={s['duty_factor_error']:.3f}")
        print(f"{name}_phase_lag_error={s['phase_lag_error']:.3f}")
        print(f"{name}_cost_of_transport={s['cost_of_transport']:.3f}")
        print(f"{name}_tracking_rms_rad={s['tracking_rms_rad']:.3f}")
    gap = np.abs(runs["mjcf"].signals["base_pos"] - runs["urdf"].signals["base_pos"]).max()
    print(f"mjcf_vs_urdf_max_trunk_difference_m={gap:.3g}")
    save_picture(runs["mjcf"], ROOT / "docs" / "images" / "imported_quadruped.png", t=5.0)


if __name__ == "__main__":
    main()
