"""Write tests/data/core_reference/*.npz: the results of the run-core cases (tests/test_engine.py).

They were written from commit 85538a1, the last one with the Python step loop, so that the
run core is tested against what the two loops gave (``python tests/make_core_reference.py``
rewrites them from the code as it is: do that only where the physics changed on purpose).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE))

from core_cases import CASES, SUMMARY_KEYS, run_case  # noqa: E402


def main() -> None:
    out = HERE / "data" / "core_reference"
    out.mkdir(parents=True, exist_ok=True)
    for name in CASES:
        r = run_case(name)
        arrays = {
            "state": r.state,
            "foot_force": r.signals["foot_force"],
            "joint_torque": r.signals["joint_torque"],
            "joint_ref": r.signals["joint_ref"],
        }
        figures = np.array([np.nan if r.summary.get(k) is None else float(r.summary[k]) for k in SUMMARY_KEYS])
        np.savez_compressed(out / f"{CASES[name]['file']}.npz", summary=figures, status=np.array(r.status), **arrays)
        print(name, r.status, r.state.shape)


if __name__ == "__main__":
    main()
