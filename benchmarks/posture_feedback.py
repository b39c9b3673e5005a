"""The posture feedback (``control.feedback.posture``) beside open loop: figures for the README.

    python benchmarks/posture_feedback.py

Runs the paper trot (joint tables, 10 s) on the terrain examples and the paper's flat example,
each as shipped and with ``control.feedback.posture.enabled = true`` (its defaults), and prints
``NAME_MODE_FIELD=value`` lines: status, distance (m), fall time (s), the trunk's mean pitch
after 2 s (deg, + = nose up; block 1's x axis against the horizontal) and the largest leg
extension the term commanded (mm).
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

EXAMPLES = ["paper_quadruped", "terrain_slope", "terrain_steps", "terrain_soft_patch", "terrain_rough"]
MODES = {"open": [], "posture": ["control.feedback.posture.enabled=true"]}


def mean_pitch_deg(result, after: float = 2.0) -> float:
    """Block 1's mean nose-up angle after ``after`` s, deg (NaN if the run ended before)."""
    w, x, y, z = result.signals["base_quat"].T
    late = result.signals["time"] > after
    if not late.any():
        return math.nan
    return float(np.degrees(np.arcsin(np.clip(2.0 * (x * z - w * y), -1.0, 1.0))[late].mean()))


def main() -> None:
    print("load: %.2f %.2f %.2f (1, 5, 15 min) before the run" % os.getloadavg())
    for name in EXAMPLES:
        for mode, extra in MODES.items():
            cfg = legsim.load_config(ROOT / "examples" / f"{name}.toml",
                                     ["simulation.progress=false", "simulation.duration=10", *extra])
            r = legsim.simulate(cfg)
            s = r.summary
            ext = r.signals.get("posture_extension")
            print(f"{name}_{mode}_status={s['status']}")
            print(f"{name}_{mode}_distance_m={s['distance_m']:.3f}")
            print(f"{name}_{mode}_fell_at_s={s['fell_at_s']}")
            print(f"{name}_{mode}_pitch_deg={mean_pitch_deg(r):.2f}")
            if ext is not None:
                print(f"{name}_{mode}_max_extension_mm={1e3 * np.abs(ext).max():.1f}")


if __name__ == "__main__":
    main()
