"""How far the walk preset goes before it fails, beside the open-loop CPG trot: figures for the README.

    python benchmarks/walk_limits.py [--set path=value ...] [--preset-only]

Sweeps the terrain of the walk examples (``examples/walk_*.toml``: the closed-loop preset) and
runs the same terrain with the paper's example (``examples/paper_quadruped.toml``) on the CPG
trot preset, open loop (``gait.type = "cpg"``, ``gait.cpg.pattern = "trot"``), 10 s each: slopes up and
down, step heights, rough ground's RMS height, and rough ground of other seeds. A terrain is
handled when the run ends ``ok`` (no fall) at least 1.0 m ahead. Prints
``MODE_SWEEP_VALUE_status`` / ``_distance_m`` lines and ``MODE_SWEEP_largest`` (the largest value
handled with every smaller one handled too; none: ``none``). Then the hexapod of
``walk_hexapod.toml`` (six blocks in a chain, the CPG's ripple, the preset's feedback) on the
rough ground of other seeds, and the same hexapod on the built-in trot of ``walk_rough.toml``.
Last, ``walk_steps.toml`` on a Coulomb-bounded soil (``ground.soil.friction = 0.8``): its status,
distance, inexact steps and the impulse they miss the law by (docs/terrain.md). ``--set``
overrides apply to the preset's runs (e.g. the preset before its heading term); ``--preset-only``
skips the open-loop CPG's sweeps.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

import legsim  # noqa: E402

HANDLED_M = 1.0
SLOPE = ["ground.terrain.type='slope'"]
STEPS = ["ground.terrain.type='steps'", "ground.terrain.steps_start=0.4"]
ROUGH = ["ground.terrain.type='rough'", "ground.terrain.amplitude=0.04", "ground.terrain.wavelength=0.3"]
#: sweep -> (the walk example of the preset, the terrain, the field, its values in order of difficulty)
SWEEPS = {
    "uphill_deg": ("walk_slope", SLOPE, "ground.terrain.slope_deg", [15, 20, 25, 30]),
    "downhill_deg": ("walk_downhill", SLOPE, "ground.terrain.slope_deg", [-15, -20, -25, -30]),
    "step_m": ("walk_steps", STEPS, "ground.terrain.step_height", [0.04, 0.06, 0.08, 0.10]),
    "rough_rms_m": ("walk_rough", ROUGH, "ground.terrain.amplitude", [0.04, 0.05, 0.06, 0.08]),
    "rough_seed": ("walk_rough", ROUGH, "ground.terrain.seed", [1, 2, 3]),
}
CPG = ["gait.type='cpg'", "gait.cpg.pattern='trot'"]


#: overrides of the preset's runs (--set)
PRESET_SETS: list[str] = []


def run(example: str, over: list[str]) -> dict:
    sets = PRESET_SETS if example.startswith("walk_") else []
    cfg = legsim.load_config(ROOT / "examples" / f"{example}.toml", ["simulation.progress=false", *sets, *over])
    return legsim.simulate(cfg).summary


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", dest="sets", action="append", default=[])
    ap.add_argument("--preset-only", action="store_true")
    args = ap.parse_args()
    PRESET_SETS.extend(args.sets)
    print("load: {:.2f} {:.2f} {:.2f} (1, 5, 15 min) before the run".format(*os.getloadavg()))
    for mode in ("preset",) if args.preset_only else ("preset", "cpg_open"):
        for sweep, (example, terrain, field, values) in SWEEPS.items():
            largest, broken = "none", False
            for value in values:
                if mode == "preset":
                    s = run(example, [*terrain, f"{field}={value}"])
                else:
                    s = run("paper_quadruped", [*CPG, *terrain, f"{field}={value}"])
                ok = s["status"] == "ok" and s["distance_m"] >= HANDLED_M
                print(f"{mode}_{sweep}_{value}_status={s['status']}")
                print(f"{mode}_{sweep}_{value}_distance_m={s['distance_m']:.3f}")
                if ok and not broken:
                    largest = value
                broken = broken or not ok
            print(f"{mode}_{sweep}_largest={largest}")
    for seed in (1, 2, 3):
        s = run("walk_hexapod", [f"ground.terrain.seed={seed}"])
        print(f"hexapod_ripple_seed_{seed}_status={s['status']}")
        print(f"hexapod_ripple_seed_{seed}_distance_m={s['distance_m']:.3f}")
        print(f"hexapod_ripple_seed_{seed}_fell_at_s={s['fell_at_s']}")
    s = run("walk_rough", ["robot.legs.n_legs=6", "robot.body.layout='chain'"])
    print(f"hexapod_trot_walk_rough_status={s['status']}")
    print(f"hexapod_trot_walk_rough_distance_m={s['distance_m']:.3f}")
    s = run("walk_steps", ["ground.soil.friction=0.8"])
    print(f"steps_friction_status={s['status']}")
    print(f"steps_friction_distance_m={s['distance_m']:.3f}")
    print(f"steps_friction_inexact_steps={s['contact_inexact_steps']}")
    print(f"steps_friction_unresolved_impulse_Ns={s['contact_unresolved_impulse_Ns']:.2f}")


if __name__ == "__main__":
    main()
