"""Convergence of the headline figures in the time step, for the README.

Runs an example (default: the paper trot) at twice the default step (with the
resolution check off, to show what a coarser step does), at the default step and at 2, 4
and 8 times smaller steps, and prints a Markdown table of dt, distance, mean speed, E_av,
minimum trunk height, peak torque, peak penetration (over every step) and wall time (and omega h, the step's resolution of the
soil, see legsim.physics.resolution), each figure's relative difference from
the smallest step, then ``name=value`` lines: ``worst_error_at_default`` (largest
relative error of the default step's figures against the reference) and
``wall_per_sim_s`` at each step. For an example that falls, a second table gives the
figures of the walk up to the fall (``legsim.analysis.metrics.figures_to_fall``), and
``worst_error_at_default`` is theirs (the whole run's is ``worst_error_at_default_whole_run``).

    python benchmarks/convergence.py [CONFIG] [--set key=value ...]
"""

from __future__ import annotations

import sys
import time

import legsim

FIGURES = [
    ("distance_m", "distance (m)"),
    ("mean_forward_speed_mps", "mean speed (m/s)"),
    ("energy_per_distance_Jpm", "E_av (J/m)"),
    ("min_body_height_m", "min trunk height (m)"),
    ("peak_joint_torque_Nm", "peak torque (N m)"),
    ("max_penetration_m", "peak penetration (mm)"),
]
FALL_FIGURES = [
    ("fell_at_s", "fall (s)"),
    ("distance_to_fall_m", "distance (m)"),
    ("mean_speed_to_fall_mps", "mean speed (m/s)"),
    ("energy_per_distance_to_fall_Jpm", "E_av (J/m)"),
    ("min_body_height_to_fall_m", "min trunk height (m)"),
    ("peak_joint_torque_to_fall_Nm", "peak torque (N m)"),
]


def main(argv: list[str]) -> None:
    config = argv[0] if argv and not argv[0].startswith("--") else "examples/paper_quadruped.toml"
    overrides = [a for a in argv if "=" in a and not a.startswith("--")]
    base = legsim.load_config(config, ["simulation.progress=false", *overrides])
    dt0 = base.simulation.timestep
    legsim.simulate(legsim.load_config(config, ["simulation.progress=false", "simulation.duration=0.01", *overrides]))
    rows = []  # (the run above loads the compiled engine, so that no timed run pays for it)
    for factor in (0.5, 1, 2, 4, 8):
        dt = dt0 / factor
        extra = ["simulation.resolution_check=false"] if factor < 1 else []
        cfg = legsim.load_config(config, ["simulation.progress=false", *overrides, f"simulation.timestep={dt}", *extra])
        t0 = time.perf_counter()
        r = legsim.simulate(cfg)
        wall = time.perf_counter() - t0
        rows.append((dt, r.summary, wall))
    ref = rows[-1][1]
    print(f"{config}, integrator {base.simulation.integrator}, reference dt = {rows[-1][0] * 1e3:g} ms\n")
    worst = table(rows, dt0, FIGURES)
    if ref["fell"]:
        print("\nUp to the fall (the walk; summary.json's *_to_fall figures):\n")
        worst_walk = table(rows, dt0, FALL_FIGURES)
        print(f"\nworst_error_at_default_whole_run={worst:.4f}")
        worst = max(worst, worst_walk)
    print()
    print(f"worst_error_at_default={worst:.4f}")
    for key, _ in FIGURES:
        d = [r for r in rows if r[0] == dt0][0][1]
        print(f"error_at_default_{key}={(d[key] - ref[key]) / abs(ref[key]) if ref[key] else 0.0:+.4f}")
    for dt, s, wall in rows:
        print(f"wall_per_sim_s_at_{dt * 1e3:g}ms={wall / s['duration_s']:.4f}")


def table(rows, dt0: float, figures) -> float:
    """Print the Markdown table of ``figures`` against the step; return the default step's worst error."""
    ref = rows[-1][1]
    print("| dt (ms) | omega h | status | " + " | ".join(label for _, label in figures) + " | wall (s) |")
    print("|---" * (len(figures) + 4) + "|")
    worst = 0.0
    for dt, s, wall in rows:
        cells = []
        for key, _ in figures:
            scale = 1e3 if key == "max_penetration_m" else 1.0  # (shown in mm)
            v, v_ref = s[key] * scale, ref[key] * scale
            err = (v - v_ref) / abs(v_ref) if v_ref else 0.0
            if dt == dt0:
                worst = max(worst, abs(err))
            cells.append(f"{v:.4g} ({100 * err:+.2f} %)" if dt != rows[-1][0] else f"{v:.4g}")
        label = f"{dt * 1e3:g}" + (" (default)" if dt == dt0 else "") + (" (check off)" if dt > dt0 else "")
        status = s["status"] + (f" at {s['fell_at_s']:.4f} s, {s['fall_direction']}" if s["fell"] else "")
        print(f"| {label} | {s['soil_step_resolution']:.2f} | {status} | " + " | ".join(cells) + f" | {wall:.2f} |")
    return worst


if __name__ == "__main__":
    main(sys.argv[1:])
