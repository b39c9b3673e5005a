"""Which integrator and step reach 1 % at the least cost, and stay stable when the robot falls.

``auto`` (the default) is implicitfast with the stiffnesses folded into the dampers while
MuJoCo has no constraint, discrete otherwise (:mod:`legsim.physics.auto_integrator`).

For each (integrator, dt) candidate: the paper trot's headline figures (distance, mean
speed, E_av, min trunk height, peak torque) against the small-step reference
(``discrete`` at the default step / 8), the worst relative error, the wall time per
simulated second, and three stability runs: the looptune fall, every soil constant at
2e6 (the trot), and a 10 s fall-and-lie (the looptune robot left lying). Prints a
Markdown table, then ``name=value`` lines per candidate (``worst_error``,
``wall_per_sim_s``, ``stable``).

    python benchmarks/integrators.py
"""

from __future__ import annotations

import time
from pathlib import Path

import legsim

HERE = Path(__file__).resolve().parent.parent / "examples"
TROT, LOOPTUNE = HERE / "paper_quadruped.toml", HERE / "paper_quadruped_looptune.toml"
FIGURES = (
    "distance_m",
    "mean_forward_speed_mps",
    "energy_per_distance_Jpm",
    "min_body_height_m",
    "peak_joint_torque_Nm",
)
CANDIDATES = [
    ("auto", 0.0005),
    ("discrete", 0.0005),
    ("discrete", 0.001),
    ("implicitfast", 0.0005),
    ("implicitfast", 0.00025),
    ("implicitfast", 0.001),
]
STIFF = [
    "ground.soil.tangential_stiffness=2e6",
    "ground.soil.tangential_damping=2e6",
    "ground.soil.normal_stiffness=2e6",
    "ground.soil.normal_damping=2e6",
]


def run(path: Path, over: list[str]):
    cfg = legsim.load_config(path, ["simulation.progress=false", "simulation.resolution_check=false", *over])
    t0 = time.perf_counter()
    r = legsim.simulate(cfg)
    return r.summary, time.perf_counter() - t0


def main() -> None:
    base = legsim.load_config(TROT, []).simulation.timestep
    ref, _ = run(TROT, ["simulation.integrator=discrete", f"simulation.timestep={base / 8}"])
    print(f"reference: discrete at {base / 8 * 1e3:g} ms\n")
    print("| integrator | dt (ms) | worst error | wall per sim s | looptune fall | soil 2e6 | 10 s fall and lie |")
    print("|---|---|---|---|---|---|---|")
    lines = []
    for integrator, dt in CANDIDATES:
        over = [f"simulation.integrator={integrator}", f"simulation.timestep={dt}"]
        s, wall = run(TROT, over)
        worst = max(abs(s[k] - ref[k]) / abs(ref[k]) for k in FIGURES)
        fall, _ = run(LOOPTUNE, over)
        stiff, _ = run(TROT, [*over, *STIFF, "simulation.duration=2"])
        lie, _ = run(LOOPTUNE, [*over, "simulation.duration=10", "fall.stop_after=10"])
        outcomes = [fall["status"], stiff["status"], lie["status"]]
        stable = outcomes[0] == "fell" and outcomes[1] == "ok" and outcomes[2] == "fell"
        print(
            f"| {integrator} | {dt * 1e3:g} | {100 * worst:.2f} % ({s['status']}) | {wall / s['duration_s']:.3f} s | "
            f"{outcomes[0]} | {outcomes[1]} | {outcomes[2]} |"
        )
        tag = f"{integrator}_{dt * 1e3:g}ms"
        lines += [
            f"worst_error_{tag}={worst:.4f}",
            f"wall_per_sim_s_{tag}={wall / s['duration_s']:.4f}",
            f"stable_{tag}={int(stable)}",
        ]
    print()
    print("\n".join(lines))


if __name__ == "__main__":
    main()
