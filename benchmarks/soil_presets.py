"""The paper trot on every soil preset (and the Hunt-Crossley and RFT laws), for the README's soil table.

    python benchmarks/soil_presets.py

For each soil: its law; the trot of examples/paper_quadruped.toml for 7 s on it (status,
distance, largest sinkage, foot slip, cost of transport); the Bekker sinkage of a quarter of the
robot's weight on one foot (closed form, Bekker soils); and the drawbar pull of the standing
robot pulled at ground level (``legsim.analysis.soiltest.drawbar_pull``), as name=value lines,
then the README's Markdown table. It renders the footprints of each trot to
docs/images/soil_NAME.png (the frame at 3 s).
"""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
os.environ.setdefault("MUJOCO_GL", "egl")

import legsim  # noqa: E402

#: name -> the overrides on examples/paper_quadruped.toml
SOILS = {
    "firm_ground": ["ground.soil.preset=firm_ground"],
    "hunt_crossley": ["ground.soil.law=hunt_crossley", "ground.soil.normal_damping=0"],
    "dry_sand": ["ground.soil.preset=dry_sand"],
    "clay": ["ground.soil.preset=clay"],
    "snow": ["ground.soil.preset=snow"],
    "rft": ["ground.soil.law=rft", "ground.soil.normal_damping=0", "ground.soil.tangential_damping=0"],
}


def main() -> None:
    from legsim.analysis.soiltest import drawbar_pull
    from legsim.seeing.video import save_picture

    example = ROOT / "examples" / "paper_quadruped.toml"
    values: dict[str, str] = {}

    def emit(key: str, value) -> None:
        values[key] = str(value)
        print(f"{key}={value}")

    for name, over in SOILS.items():
        cfg = legsim.load_config(example, ["simulation.progress=false", *over])
        r = legsim.simulate(cfg)
        s, m = r.summary, legsim.metrics_of_result(r)
        soil = cfg.ground.soil
        emit(f"{name}_law", f"{soil.law}")
        emit(f"{name}_status", f"{s['status']}")
        emit(f"{name}_distance_m", f"{s['distance_m']:.3f}")
        emit(f"{name}_fell_at_s", f"{s['fell_at_s'] if s['fell_at_s'] is None else round(s['fell_at_s'], 2)}")
        emit(f"{name}_max_sinkage_mm", f"{s['max_penetration_m'] * 1e3:.2f}")
        emit(f"{name}_slip_m", f"{m['slip_total_m']:.4f}")
        emit(f"{name}_cost_of_transport", f"{m['cost_of_transport']:.3f}")
        if soil.law == "bekker":
            radius = cfg.robot.legs.foot_radius
            load = s["total_mass_kg"] * cfg.simulation.gravity / 4
            z = (load / (math.pi * radius**2 * (soil.k_c / radius + soil.k_phi))) ** (1 / soil.sinkage_exponent)
            emit(f"{name}_bekker_static_sinkage_mm", f"{z * 1e3:.2f}")
        stand = legsim.load_config(None, ["simulation.progress=false", "gait.type=stand", *over])
        pull = drawbar_pull(stand, rate=50.0, max_time=30.0)
        emit(f"{name}_drawbar_pull_N", f"{pull.summary['max_drawbar_pull_N']:.1f}")
        emit(f"{name}_drawbar_pull_per_weight", f"{pull.summary['max_drawbar_pull_per_weight']:.3f}")
        emit(f"{name}_drawbar_gave_way", f"{int(pull.summary['gave_way'])}")
        if soil.law == "bekker":  # the Mohr-Coulomb strength of the four feet, for comparison
            area = math.pi * cfg.robot.legs.foot_radius**2
            strength = 4 * area * soil.cohesion + pull.summary["weight_N"] * math.tan(math.radians(soil.friction_angle))
            emit(f"{name}_mohr_coulomb_strength_N", f"{strength:.1f}")
        save_picture(r, ROOT / "docs" / "images" / f"soil_{name}.png")

    table(values)


def table(v: dict[str, str]) -> None:
    """The README's table, from the figures above."""
    label = {
        "firm_ground": "`firm_ground` (paper)",
        "hunt_crossley": '`law = "hunt_crossley"` (defaults)',
        "dry_sand": "`dry_sand` (bekker)",
        "clay": "`clay` (bekker)",
        "snow": "`snow` (bekker)",
        "rft": '`law = "rft"`, zeta 1 N/cm^3',
    }
    print()
    print(
        "| soil | status | distance | largest sinkage | Bekker static sinkage | foot slip | cost of transport | "
        "drawbar pull, standing (Mohr-Coulomb strength of the feet) |"
    )
    print("|---" * 8 + "|")
    for n in SOILS:
        static = f"{v[n + '_bekker_static_sinkage_mm']} mm" if n + "_bekker_static_sinkage_mm" in v else "-"
        strength = f", {v[n + '_mohr_coulomb_strength_N']} N" if n + "_mohr_coulomb_strength_N" in v else ""
        print(
            f"| {label[n]} | {v[n + '_status']} | {v[n + '_distance_m']} m | {v[n + '_max_sinkage_mm']} mm | {static} | "
            f"{v[n + '_slip_m']} m | {v[n + '_cost_of_transport']} | {v[n + '_drawbar_pull_N']} N = "
            f"{v[n + '_drawbar_pull_per_weight']} W{strength} |"
        )


if __name__ == "__main__":
    main()
