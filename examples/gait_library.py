"""Run every gait of the CPG library for 10 s with its preset and print Markdown tables: the
quadruped patterns on the default robot on the paper's soil and with a Coulomb bound (mu = 0.5),
the walk-trot-bound transition, then tripod, wave and ripple on a hexapod and an octopod (chain
body).

    python examples/gait_library.py            # the tables in the README and docs/configuration.md
    python examples/gait_library.py --set gait.cpg.feedback=true
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import legsim
from legsim.gaits.cpg import DEFAULT_DUTY, phase_offsets

QUADRUPED = ("walk", "trot", "pace", "bound", "gallop")
MORE_LEGS = [(n, p) for n in (6, 8) for p in ("tripod", "wave", "ripple")]
SOILS = {"paper": [], "Coulomb 0.5": ["ground.soil.friction=0.5"]}
#: walk, then trot, then a faster, longer-stepping bound in one run of 17 s
TRANSITION = Path(__file__).with_name("cpg_transitions.toml")


def run(args: tuple[str, int, list[str]]) -> dict:
    pattern, n_legs, extra = args
    if pattern == "transition":
        cfg = legsim.load_config(TRANSITION, ["simulation.progress=false", *extra])
        return {"pattern": pattern, "legs": n_legs, "duty": None, **legsim.simulate(cfg).summary}
    body = (
        []
        if n_legs == 4
        else ["robot.body.layout=chain", f"robot.legs.n_legs={n_legs}", f"robot.body.n_blocks={n_legs // 2}"]
    )
    cfg = legsim.load_config(
        None,
        [
            "simulation.progress=false",
            "simulation.duration=10",
            "gait.type=cpg",
            f"gait.cpg.pattern={pattern}",
            *body,
            *extra,
        ],
    )
    s = legsim.simulate(cfg).summary
    return {"pattern": pattern, "legs": n_legs, "duty": cfg.gait.cpg.duty_factor or DEFAULT_DUTY[pattern], **s}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", action="append", default=[], help="config override, repeatable")
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()
    jobs = [(p, 4, SOILS[soil] + a.set) for p in QUADRUPED for soil in SOILS]
    jobs += [("transition", 4, SOILS[soil] + a.set) for soil in SOILS]
    jobs += [(p, n, a.set) for n, p in MORE_LEGS]
    with ProcessPoolExecutor(a.workers) as ex:
        rows = list(ex.map(run, jobs))
    n_quad = len(QUADRUPED) * len(SOILS)
    readme(rows[:n_quad])
    print()
    presets(rows[:n_quad])
    print()
    transitions(rows[n_quad : n_quad + len(SOILS)])
    print()
    table(rows[n_quad + len(SOILS) :], "legs 1-n", legs=True)


def readme(rows: list[dict]) -> None:
    """The README's gait table: each preset on both soils, with the worse of its two runs' errors."""
    print(
        "| gait | paper soil: distance m, speed m/s, CoT, E_av J/m | Coulomb 0.5: distance m, speed m/s, CoT, "
        "E_av J/m | largest duty error | largest phase-lag error | fell |"
    )
    print("|---" * 6 + "|")
    for paper, coulomb in zip(rows[::2], rows[1::2]):
        cells = [
            f"{r['distance_m']:.2f}, {r['mean_forward_speed_mps']:.3f}, {r['cost_of_transport']:.2f}, "
            f"{r['energy_per_distance_Jpm']:.0f}"
            for r in (paper, coulomb)
        ]
        duty = max(paper["duty_factor_error"], coulomb["duty_factor_error"])
        lag = max(paper["phase_lag_error"], coulomb["phase_lag_error"])
        fell = "no" if not (paper["fell"] or coulomb["fell"]) else "yes"
        print(f"| {paper['pattern']} | {cells[0]} | {cells[1]} | {duty:.3f} | {lag:.3f} | {fell} |")


def presets(rows: list[dict]) -> None:
    """The quadruped patterns with their presets, each on both soils: the issue-14 targets."""
    print(
        "| gait | soil | distance m | speed m/s | measured duty (commanded) | duty error | measured phase lag "
        "(commanded) | lag error | stride Hz | CoT | E_av J/m | fell |"
    )
    print("|---" * 12 + "|")
    for r, soil in zip(rows, list(SOILS) * len(QUADRUPED)):
        duty = ", ".join(f"{d:.2f}" for d in r["duty_factor"])
        lags = ", ".join("-" if x is None else f"{x:.2f}" for x in r["phase_lag"])
        commanded = ", ".join(f"{x:.2f}" for x in r["commanded_phase_lag"])
        print(
            f"| {r['pattern']} | {soil} | {r['distance_m']:.2f} | {r['mean_forward_speed_mps']:.3f} | {duty} "
            f"({r['duty']:.3f}) | {r['duty_factor_error']:.3f} | {lags} ({commanded}) | {r['phase_lag_error']:.3f} | "
            f"{r['stride_frequency_hz']:.2f} | {r['cost_of_transport']:.2f} | {r['energy_per_distance_Jpm']:.0f} | "
            f"{_fell(r)} |"
        )


def transitions(rows: list[dict]) -> None:
    """Each part of examples/cpg_transitions.toml, measured from 2 s after its switch (the ramp's end for the walk)."""
    print("| soil | part | window s | speed m/s | duty error | lag error | stride Hz | run: distance m, fell |")
    print("|---" * 8 + "|")
    for r, soil in zip(rows, SOILS):
        for part in r["schedule_parts"]:
            print(
                f"| {soil} | {part['pattern']} | {part['start_s']:.0f}-{part['end_s']:.0f} | "
                f"{part['mean_speed_mps']:.3f} | {part['duty_factor_error']:.3f} | {part['phase_lag_error']:.3f} | "
                f"{part['stride_frequency_hz']:.2f} | {r['distance_m']:.2f}, {_fell(r)} |"
            )


def _fell(r: dict) -> str:
    return f"yes, {r['fall_direction']} at {r['fell_at_s']:.1f} s" if r["fell"] else "no"


def table(rows: list[dict], legs_label: str, legs: bool = False) -> None:
    print(
        ("| legs " if legs else "") + f"| gait | commanded duty | measured duty ({legs_label}) | commanded phase lag | "
        "measured phase lag | stride Hz | speed m/s | distance m | fell |"
    )
    print("|---" * (10 if legs else 9) + "|")
    for r in rows:
        duty = ", ".join(f"{d:.2f}" for d in r["duty_factor"])
        lags = ", ".join("-" if x is None else f"{x:.2f}" for x in r["phase_lag"])
        commanded = ", ".join(f"{x:.2f}" for x in phase_offsets(r["pattern"], len(r["phase_lag"])))
        fell = _fell(r)
        print(
            (f"| {r['legs']} " if legs else "") + f"| {r['pattern']} | {r['duty']:.2f} | {duty} | {commanded} | "
            f"{lags} | {r['stride_frequency_hz']:.2f} | {r['mean_forward_speed_mps']:.3f} | {r['distance_m']:.2f} | "
            f"{fell} |"
        )


if __name__ == "__main__":
    main()
