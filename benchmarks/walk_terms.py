"""The walk examples with the controller's newer terms added at their defaults: figures for the README.

    python benchmarks/walk_terms.py

Runs each quadruped walk example (``examples/walk_*.toml``, 10 s) as shipped (posture feedback,
contact reflexes, the terrain lookahead and the heading), then with ``control.feedback.timing`` on (``timing``), with the timing and
``control.feedback.adaptation`` on (``adapted``), and with ``control.feedback.balance`` on
(``balance``), each at its defaults, and prints ``NAME_MODE_FIELD=value`` lines: status,
distance (m), fall time (s); with the adaptation the mean and lowest speed factor; with the
balance the mean offset of the centre of mass ahead of the feet after 2 s (m), and as shipped
the same offset measured from the saved signals. (The hexapod example runs the CPG, whose
phases are its own: the timing does not apply to it.)
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

import numpy as np  # noqa: E402
from walk_examples import TARGETS  # noqa: E402  (beside this script)

import legsim  # noqa: E402

#: the quadruped walk examples (walk_examples.py's; the hexapod's CPG has no period for the timing)
EXAMPLES = tuple(name for name in TARGETS if name != "walk_hexapod")
TIMING = ["control.feedback.timing.enabled=true"]
MODES = {
    "shipped": [],
    "timing": TIMING,
    "adapted": [*TIMING, "control.feedback.adaptation.enabled=true"],
    "balance": ["control.feedback.balance.enabled=true"],
}


def support_offset(r) -> float:
    """The mean offset (m) after 2 s of the centre of mass ahead of the feet in the soil, along the
    trunk's horizontal heading, from the saved signals (samples with a foot in the soil)."""
    s = r.signals
    w, x, y, z = s["base_quat"].T
    heading = np.stack([1 - 2 * (y * y + z * z), 2 * (x * y + w * z)], axis=1)
    heading /= np.linalg.norm(heading, axis=1, keepdims=True)
    c = s["contact"]
    n = c.sum(axis=1)
    feet = (s["foot_pos"][..., :2] * c[..., None]).sum(axis=1) / np.maximum(n, 1)[:, None]
    offset = ((s["com_pos"][:, :2] - feet) * heading).sum(axis=1)
    keep = (n > 0) & (s["time"] >= 2.0)
    return float(offset[keep].mean())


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
            if mode in ("shipped", "balance"):
                print(f"{name}_{mode}_support_offset_m={support_offset(r):.4f}")
            if "adapt_speed" in r.signals:
                print(f"{name}_{mode}_speed_mean={r.signals['adapt_speed'].mean():.3f}")
                print(f"{name}_{mode}_speed_min={r.signals['adapt_speed'].min():.3f}")


if __name__ == "__main__":
    main()
