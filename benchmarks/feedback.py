"""The feedback terms (``control.feedback``) beside open loop: figures for the README.

    python benchmarks/feedback.py

Runs the paper trot (10 s) on the terrain examples and the paper's flat example, each as
shipped (open loop), with the posture feedback, with the contact reflexes, and with both (each
term's defaults), and prints ``NAME_MODE_FIELD=value`` lines: status, distance (m), fall time
(s), the trunk's mean pitch after 2 s (deg, + = nose up; block 1's x axis against the
horizontal), the largest leg extension the posture term commanded (mm), and the largest reach
and stumble lift of the reflexes (mm); then the steps with both terms at three values of
``stumble_back``, to show how far the figures move with a gain.
"""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

import legsim  # noqa: E402

#: name -> (example, overrides): the paper's flat example, the terrain examples, and a hexapod (a chain
#: of six blocks, the trot's pairs of legs) on the rough ground
EXAMPLES = {
    name: (name, [])
    for name in ["paper_quadruped", "terrain_slope", "terrain_steps", "terrain_soft_patch", "terrain_rough"]
}
EXAMPLES["hexapod_rough"] = ("terrain_rough", ["robot.legs.n_legs=6", "robot.body.layout='chain'"])
MODES = {
    "open": [],
    "posture": ["control.feedback.posture.enabled=true"],
    "reflex": ["control.feedback.reflex.enabled=true"],
    "both": ["control.feedback.posture.enabled=true", "control.feedback.reflex.enabled=true"],
}


def mean_pitch_deg(result, after: float = 2.0) -> float:
    """Block 1's mean nose-up angle after ``after`` s, deg (NaN if the run ended before)."""
    w, x, y, z = result.signals["base_quat"].T
    late = result.signals["time"] > after
    if not late.any():
        return math.nan
    return float(np.degrees(np.arcsin(np.clip(2.0 * (x * z - w * y), -1.0, 1.0))[late].mean()))


def main() -> None:
    print("load: {:.2f} {:.2f} {:.2f} (1, 5, 15 min) before the run".format(*os.getloadavg()))
    for name, (example, over) in EXAMPLES.items():
        for mode, extra in MODES.items():
            cfg = legsim.load_config(
                ROOT / "examples" / f"{example}.toml",
                ["simulation.progress=false", "simulation.duration=10", *over, *extra],
            )
            r = legsim.simulate(cfg)
            s = r.summary
            ext, reach, lift = (r.signals.get(k) for k in ("posture_extension", "reflex_reach", "reflex_lift"))
            print(f"{name}_{mode}_status={s['status']}")
            print(f"{name}_{mode}_distance_m={s['distance_m']:.3f}")
            print(f"{name}_{mode}_fell_at_s={s['fell_at_s']}")
            print(f"{name}_{mode}_pitch_deg={mean_pitch_deg(r):.2f}")
            if ext is not None:
                print(f"{name}_{mode}_max_extension_mm={1e3 * np.abs(ext).max():.1f}")
            if reach is not None:
                print(f"{name}_{mode}_max_reach_mm={1e3 * reach.max():.1f}")
                print(f"{name}_{mode}_max_lift_mm={1e3 * lift.max():.1f}")
    # how far the figures move with a gain: the steps with both terms, stumble_back 2, 3, 4 cm
    for back in (0.02, 0.03, 0.04):
        cfg = legsim.load_config(
            ROOT / "examples" / "terrain_steps.toml",
            [
                "simulation.progress=false",
                "simulation.duration=10",
                *MODES["both"],
                f"control.feedback.reflex.stumble_back={back}",
            ],
        )
        s = legsim.simulate(cfg).summary
        print(f"terrain_steps_both_stumble_back_{back}_status={s['status']}")
        print(f"terrain_steps_both_stumble_back_{back}_distance_m={s['distance_m']:.3f}")
        print(f"terrain_steps_both_stumble_back_{back}_fell_at_s={s['fell_at_s']}")


if __name__ == "__main__":
    main()
