"""Run every gait of the CPG library on the default robot for 10 s and print a Markdown table.

    python examples/gait_library.py            # the table in the README
    python examples/gait_library.py --set gait.cpg.feedback=true
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor

import legsim
from legsim.gaits.cpg import DEFAULT_DUTY, PATTERNS, phase_offsets


def run(args: tuple[str, list[str]]) -> dict:
    pattern, extra = args
    cfg = legsim.load_config(None, ["simulation.progress=false", "simulation.duration=10", "gait.type=cpg",
                                    f"gait.cpg.pattern={pattern}", *extra])
    s = legsim.simulate(cfg).summary
    return {"pattern": pattern, "duty": cfg.gait.cpg.duty_factor or DEFAULT_DUTY[pattern], **s}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", action="append", default=[], help="config override, repeatable")
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()
    with ProcessPoolExecutor(a.workers) as ex:
        rows = list(ex.map(run, [(p, a.set) for p in PATTERNS]))
    print("| gait | commanded duty | measured duty (legs 1-4) | commanded phase lag | measured phase lag | "
          "stride Hz | speed m/s | distance m | fell |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        duty = ", ".join(f"{d:.2f}" for d in r["duty_factor"])
        lags = ", ".join("-" if x is None else f"{x:.2f}" for x in r["phase_lag"])
        commanded = ", ".join(f"{x:.2f}" for x in phase_offsets(r["pattern"], len(r["phase_lag"])))
        fell = f"yes, {r['fall_direction']} at {r['fell_at_s']:.1f} s" if r["fell"] else "no"
        print(f"| {r['pattern']} | {r['duty']:.2f} | {duty} | {commanded} | {lags} | {r['stride_frequency_hz']:.2f} | "
              f"{r['mean_forward_speed_mps']:.3f} | {r['distance_m']:.2f} | {fell} |")


if __name__ == "__main__":
    main()
