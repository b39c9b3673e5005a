"""Cost of the soil contact's per-step work, without MuJoCo: figures for finding where a step's time goes.

    python benchmarks/contact_cost.py

The paper's soil under the paper's four feet, each 0.1 mm in the soil and at rest: a compiled
loop calls what the engine calls at every step (``begin_step``, ``check_step``,
``accept_law`` of :mod:`legsim.physics.contact`: the first guess of the rows, the check of the
step against the law, the commit) and, apart, the law alone
(:func:`legsim.physics.soil.step_force_flat`). Prints ``contact_ns_per_step`` and
``law_ns_per_step``, each the best of 5 rounds of 200 000 calls.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

import numpy as np  # noqa: E402
from numba import njit  # noqa: E402

import legsim  # noqa: E402
from legsim.physics.contact import accept_law, begin_step, check_step, soil_buffers  # noqa: E402
from legsim.physics.soil import step_force_flat  # noqa: E402

N_FEET, CALLS, ROUNDS = 4, 200_000, 5


@njit
def contact_steps(b, length, vel, ctrl, n):
    """n steps of the contact's work, the step accepted as it is."""
    accepted = 0
    for _ in range(n):
        begin_step(b, length, vel, ctrl, False)
        outcome = check_step(b, vel, ctrl, 4)
        accept_law(b, vel)
        accepted += outcome == 0
    return accepted


@njit
def laws(b, vel, n):
    """n evaluations of the law."""
    total = 0.0
    for _ in range(n):
        total += step_force_flat(b.pos, vel, b.stored, b.was, b.free, b.prm, b.deep, b.ruts, b.frames)[0][2]
    return total


def best_ns(fn, *args) -> float:
    fn(*args, 10)  # compiled, warmed
    best = float("inf")
    for _ in range(ROUNDS):
        t = time.perf_counter()
        fn(*args, CALLS)
        best = min(best, time.perf_counter() - t)
    return best / CALLS * 1e9


def main() -> None:
    print("load: {:.2f} {:.2f} {:.2f} (1, 5, 15 min) before the run".format(*os.getloadavg()))
    cfg = legsim.load_config(ROOT / "examples" / "paper_quadruped.toml", ["simulation.progress=false"])
    soil = legsim.Simulation(cfg).soil
    length = np.tile([0.0, 0.0, -1e-4], N_FEET)
    b = soil_buffers(N_FEET, soil, cfg.simulation.timestep, 1.0, length)
    b.was[:] = True
    vel, ctrl = np.zeros(3 * N_FEET), np.zeros(6 * N_FEET)
    print(f"contact_ns_per_step={best_ns(contact_steps, b, length, vel, ctrl):.0f}")
    print(f"law_ns_per_step={best_ns(laws, b, vel):.0f}")


if __name__ == "__main__":
    main()
