"""The walk examples with the contact-timed phases and the soil adaptation: figures for the README.

    python benchmarks/walk_timing.py

Runs each quadruped walk example (``examples/walk_*.toml``, 10 s) as shipped (posture feedback
and contact reflexes), then with ``control.feedback.timing`` on at its defaults, then with the
timing and ``control.feedback.adaptation`` on at their defaults, and prints
``NAME_MODE_FIELD=value`` lines: status, distance (m), fall time (s), and with the adaptation
the mean and lowest speed factor. (The hexapod example runs the CPG, whose phases are its own:
the timing does not apply to it.)
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

import legsim  # noqa: E402

EXAMPLES = (
    "walk_flat",
    "walk_slope",
    "walk_downhill",
    "walk_steps",
    "walk_rough",
    "walk_soft_patch",
    "walk_sand",
    "walk_clay",
)
TIMING = ["control.feedback.timing.enabled=true"]
MODES = {"shipped": [], "timing": TIMING, "adapted": [*TIMING, "control.feedback.adaptation.enabled=true"]}


def main() -> None:
    print("load: {:.2f} {:.2f} {:.2f} (1, 5, 15 min) before the run".format(*os.getloadavg()))
    for name in EXAMPLES:
        for mode, extra in MODES.items():
            cfg = legsim.load_config(ROOT / "examples" / f"{name}.toml", ["simulation.progress=false", *extra])
            r = legsim.simulate(cfg)
            s = r.summary
            print(f"{name}_{mode}_status={s['status']}")
            print(f"{name}_{mode}_distance_m={s['distance_m']:.3f}")
            print(f"{name}_{mode}_fell_at_s={s['fell_at_s']}")
            if "adapt_speed" in r.signals:
                print(f"{name}_{mode}_speed_mean={r.signals['adapt_speed'].mean():.3f}")
                print(f"{name}_{mode}_speed_min={r.signals['adapt_speed'].min():.3f}")


if __name__ == "__main__":
    main()
