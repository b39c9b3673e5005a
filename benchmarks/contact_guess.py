"""The contact's first guess of a step: at the start-of-step velocities, or extrapolated.

    python benchmarks/contact_guess.py [--duration 3]

``simulation.contact_guess = "start"`` (the default) evaluates each step's first guess of the
soil's active set at the feet's start-of-step velocities; ``"extrapolated"`` at those velocities
extrapolated by the last step's change. Both accept a step only where the force that acted is
the law (the same tolerances), so they differ in the re-steps a step takes and, where a step
has several consistent answers within the tolerance, in which one they accept. For each case,
``--duration`` seconds under each guess, after one untimed run of the case (its model, terrain and
kernels loaded), ``--rounds`` times, the guesses alternating, prints
``<case>_resteps_per_step_start`` / ``_extrapolated``, ``<case>_time_ratio`` (extrapolated over
start, the median wall time of a run) and ``<case>_distance_start`` / ``_extrapolated`` (m).
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path

import legsim

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"

#: case -> (config file, overrides)
CASES = {
    "paper_trot": (EXAMPLES / "paper_quadruped.toml", []),
    "coulomb_trot": (EXAMPLES / "paper_quadruped.toml", ["ground.soil.friction=0.5"]),
    "cpg_coulomb": (None, ["gait.type=cpg", "ground.soil.friction=0.5"]),
    "walk_steps": (EXAMPLES / "walk_steps.toml", []),
    "walk_soft_patch": (EXAMPLES / "walk_soft_patch.toml", []),
    "walk_sand": (EXAMPLES / "walk_sand.toml", []),
    "walk_clay": (EXAMPLES / "walk_clay.toml", []),
}
GUESSES = ("start", "extrapolated")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=3.0)
    parser.add_argument("--rounds", type=int, default=7)
    args = parser.parse_args()
    duration = args.duration
    print("load: {:.2f} {:.2f} {:.2f} (1, 5, 15 min) before the run".format(*os.getloadavg()))
    legsim.simulate(legsim.load_config(None, ["simulation.progress=false", "simulation.duration=0.1"]))  # (kernels)
    for name, (path, over) in CASES.items():
        results, seconds = {}, {guess: [] for guess in GUESSES}
        configs = {
            guess: legsim.load_config(
                path,
                [
                    "simulation.progress=false",
                    *over,
                    f"simulation.duration={duration}",
                    f"simulation.contact_guess={guess}",
                ],
            )
            for guess in GUESSES
        }
        dt = configs["start"].simulation.timestep
        legsim.simulate(configs["start"])  # untimed: the case's first run loads what it needs
        for _ in range(args.rounds):
            for guess in GUESSES:
                t = time.perf_counter()
                results[guess] = legsim.simulate(configs[guess])
                seconds[guess].append(time.perf_counter() - t)
        for guess in GUESSES:
            s = results[guess].summary
            print(f"{name}_resteps_per_step_{guess}={s['contact_resteps'] / round(s['duration_s'] / dt):.3f}")
        print(
            f"{name}_time_ratio={statistics.median(seconds['extrapolated']) / statistics.median(seconds['start']):.3f}"
        )
        for guess in GUESSES:
            s = results[guess].summary
            print(f"{name}_distance_{guess}={s['distance_m']:.4f} ({s['status']})")


if __name__ == "__main__":
    main()
