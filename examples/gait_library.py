"""Run every gait of the CPG library for 10 s and print Markdown tables: the quadruped patterns
on the default robot, then tripod, wave and ripple on a hexapod and an octopod (chain body).

    python examples/gait_library.py            # the tables in docs/configuration.md
    python examples/gait_library.py --set gait.cpg.feedback=true
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor

import legsim
from legsim.gaits.cpg import DEFAULT_DUTY, phase_offsets


QUADRUPED = ("walk", "trot", "pace", "bound", "gallop")
MORE_LEGS = [(n, p) for n in (6, 8) for p in ("tripod", "wave", "ripple")]


def run(args: tuple[str, int, list[str]]) -> dict:
    pattern, n_legs, extra = args
    body = [] if n_legs == 4 else ["robot.body.layout=chain", f"robot.legs.n_legs={n_legs}",
                                   f"robot.body.n_blocks={n_legs // 2}"]
    cfg = legsim.load_config(None, ["simulation.progress=false", "simulation.duration=10", "gait.type=cpg",
                                    f"gait.cpg.pattern={pattern}", *body, *extra])
    s = legsim.simulate(cfg).summary
    return {"pattern": pattern, "legs": n_legs, "duty": cfg.gait.cpg.duty_factor or DEFAULT_DUTY[pattern], **s}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", action="append", default=[], help="config override, repeatable")
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()
    with ProcessPoolExecutor(a.workers) as ex:
        rows = list(ex.map(run, [(p, 4, a.set) for p in QUADRUPED] + [(p, n, a.set) for n, p in MORE_LEGS]))
    table(rows[:len(QUADRUPED)], "legs 1-4")
    print()
    table(rows[len(QUADRUPED):], "legs 1-n", legs=True)


def table(rows: list[dict], legs_label: str, legs: bool = False) -> None:
    print(("| legs " if legs else "") + f"| gait | commanded duty | measured duty ({legs_label}) | commanded phase lag | "
          "measured phase lag | stride Hz | speed m/s | distance m | fell |")
    print("|---" * (10 if legs else 9) + "|")
    for r in rows:
        duty = ", ".join(f"{d:.2f}" for d in r["duty_factor"])
        lags = ", ".join("-" if x is None else f"{x:.2f}" for x in r["phase_lag"])
        commanded = ", ".join(f"{x:.2f}" for x in phase_offsets(r["pattern"], len(r["phase_lag"])))
        fell = f"yes, {r['fall_direction']} at {r['fell_at_s']:.1f} s" if r["fell"] else "no"
        print((f"| {r['legs']} " if legs else "") + f"| {r['pattern']} | {r['duty']:.2f} | {duty} | {commanded} | "
              f"{lags} | {r['stride_frequency_hz']:.2f} | {r['mean_forward_speed_mps']:.3f} | {r['distance_m']:.2f} | "
              f"{fell} |")


if __name__ == "__main__":
    main()
