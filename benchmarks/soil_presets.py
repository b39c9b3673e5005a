"""The soil presets' derivation (legsim.soils), printed for the README's table.

    python benchmarks/soil_presets.py

For each Bekker soil: its constants, the Bekker sinkage of the paper quadruped's foot load
(a quarter of 41.63 kg on a 4 cm disc), and the law's constants ``from_bekker`` gives; then
that the shipped ``SOIL_PRESETS`` are those constants (to their 4 significant digits).
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from legsim.soils import BEKKER, PAPER, SOIL_PRESETS, from_bekker  # noqa: E402


def main() -> None:
    print(f"firm_ground_static_sinkage_mm={41.6296 * 9.81 / 4 / PAPER['normal_stiffness'] * 1e3:.3f}")
    for name, b in BEKKER.items():
        law = from_bekker(b["n"], b["k_c"], b["k_phi"], b["phi"])
        print(f"{name}_source={b['source']}")
        print(f"{name}_static_sinkage_mm={law['static_sinkage_m'] * 1e3:.2f}")
        for key, value in law.items():
            if key != "static_sinkage_m":
                print(f"{name}_{key}={value:.4g}")
                assert abs(SOIL_PRESETS[name][key] - value) <= 5e-4 * abs(value), (name, key)
    print("presets_match=1")


if __name__ == "__main__":
    main()
