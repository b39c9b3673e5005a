"""Is the resolution check conservative? A sweep of the soil's omega * h up to and past the limit.

The paper trot (7 s) on soils of rising stiffness (``normal_stiffness`` and
``tangential_stiffness`` both K, the dampers as the paper's), each at the default step and at a
step 8 times smaller (the reference), with the resolution check off so that every run is made.
Prints a Markdown table of K, omega * h at the default step (as the check computes it), whether
the check accepts it, and each headline figure's relative difference from the reference
(distance, mean speed, E_av, minimum trunk height, peak torque, peak penetration over every
step), then ``name=value`` lines: ``limit`` (the check's :data:`MAX_OMEGA_H`),
``worst_error_accepted`` (the largest difference of any figure over the accepted runs) and
``worst_figure_accepted``, and ``largest_omega_h_within_1pct`` (the largest omega * h of the
sweep below which every run keeps every figure within 1 %), and ``reference_spread_*``: how far
the paper's soil at the reference step is from itself at a step half as long (how well the
reference knows each figure).

    python benchmarks/resolution_sweep.py [--set key=value ...]
"""

from __future__ import annotations

import sys

import legsim
from legsim.physics.resolution import MAX_OMEGA_H

EXAMPLE = "examples/paper_quadruped.toml"
FIGURES = [
    ("distance_m", "distance"),
    ("mean_forward_speed_mps", "mean speed"),
    ("energy_per_distance_Jpm", "E_av"),
    ("min_body_height_m", "min trunk height"),
    ("peak_joint_torque_Nm", "peak torque"),
    ("max_penetration_m", "peak penetration"),
]
STIFFNESS = (1e5, 3e5, 6e5, 9e5, 1.2e6, 1.23e6, 1.25e6, 1.3e6, 1.5e6, 1.7e6, 2.0e6, 2.5e6)


def run(k: float, dt: float, extra: list[str]) -> dict:
    cfg = legsim.load_config(
        EXAMPLE,
        [
            "simulation.progress=false",
            "simulation.resolution_check=false",
            f"ground.soil.normal_stiffness={k}",
            f"ground.soil.tangential_stiffness={k}",
            f"simulation.timestep={dt}",
            *extra,
        ],
    )
    return legsim.simulate(cfg).summary


def main(argv: list[str]) -> None:
    extra = [a for a in argv if "=" in a]
    dt0 = legsim.load_config(EXAMPLE, extra).simulation.timestep
    print(f"{EXAMPLE}, dt = {dt0 * 1e3:g} ms against {dt0 / 8 * 1e3:g} ms; limit omega h <= {MAX_OMEGA_H:g}\n")
    print("| K (N/m) | omega h | accepted | status | " + " | ".join(label for _, label in FIGURES) + " |")
    print("|---" * (len(FIGURES) + 4) + "|")
    worst, worst_name, rows = 0.0, "", []
    for k in STIFFNESS:
        s, ref = run(k, dt0, extra), run(k, dt0 / 8, extra)
        wh = s["soil_step_resolution"]
        errors = {}
        for key, label in FIGURES:
            errors[label] = abs(s[key] - ref[key]) / max(abs(ref[key]), 1e-12)
        accepted = wh <= MAX_OMEGA_H
        rows.append((wh, max(errors.values())))
        if accepted and max(errors.values()) > worst:
            worst, worst_name = max(errors.values()), max(errors, key=errors.get)
        print(
            f"| {k:.3g} | {wh:.3f} | {'yes' if accepted else 'no'} | {s['status']} | "
            + " | ".join(f"{100 * errors[label]:.2f} %" for _, label in FIGURES)
            + " |"
        )
    within = 0.0
    for wh, err in sorted(rows):
        if err > 0.01:
            break
        within = wh
    print()
    print(f"limit={MAX_OMEGA_H}")
    print(f"worst_error_accepted={worst:.4f}")
    print(f"worst_figure_accepted={worst_name.replace(' ', '_')}")
    print(f"largest_omega_h_within_1pct={within:.3f}")
    paper = legsim.load_config(EXAMPLE, extra).ground.soil.normal_stiffness
    ref, finer = run(paper, dt0 / 8, extra), run(paper, dt0 / 16, extra)
    for key, label in FIGURES:
        print(f"reference_spread_{label.replace(' ', '_')}={abs(ref[key] - finer[key]) / abs(finer[key]):.4f}")


if __name__ == "__main__":
    main(sys.argv[1:])
