"""How robust the walk examples' controller preset is: each example rerun with the preset's
values perturbed, for the README.

    python benchmarks/walk_robustness.py [--runs 8] [--rel 0.01] [--from CONFIG] [--set path=value ...]
        [--only EXAMPLE ...]

For each walk example (``examples/walk_*.toml``, 10 s) the fields the preset study tunes
(:data:`FIELDS`, those of ``examples/walk_presets.sh`` and ``examples/walk_presets_terms.sh``) are each scaled by an independent
uniform factor in ``[1 - rel, 1 + rel]`` (seeded: run i of every example uses seed i), ``--runs``
times; ``--from CONFIG`` takes those fields' values from another configuration (to measure
another preset, e.g. ``examples/studies/walk_faces_best.toml``) and ``--set`` overrides apply to every
run first; ``--only`` runs those examples alone. Prints per
example ``NAME_not_ok`` (runs that fell or ended otherwise not ok, of ``NAME_runs``), ``NAME_statuses``
(how many ended with each status), ``NAME_fell`` (runs that fell, whatever their status: a
fall in a run that is also ``unresolved`` has that status), ``NAME_distances_m`` (every
perturbed run's, in seed order), ``NAME_median_m``,
``NAME_min_m`` and ``NAME_max_m`` (the distances of the runs that ended ok),
``NAME_drift_max_m`` (the largest sideways drift of the centre of mass among them, ``lateral_drift_m``),
``NAME_as_shipped_m`` with ``NAME_as_shipped_status`` (and the contact's ``NAME_as_shipped_inexact_steps``
and ``NAME_as_shipped_missed_Ns``, the impulse they missed the law by), and ``NAME_rounded_m`` with
``NAME_rounded_status``: the values rounded to :data:`DIGITS` significant digits, and
``NAME_half_step_m`` with ``NAME_half_step_status``: the run at half the example's time step (a
closed-loop walk's distance moves with the step as with its gains: it is not converged in it). A preset that walks an example only at its
exact values is tuned to one case: these lines say how far its figures hold.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import NamedTuple

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

import legsim  # noqa: E402

EXAMPLES = [
    "walk_flat",
    "walk_slope",
    "walk_downhill",
    "walk_steps",
    "walk_rough",
    "walk_soft_patch",
    "walk_sand",
    "walk_clay",
    "walk_hexapod",
]
#: the preset's fields (examples/walk_presets.sh's --param list)
FIELDS = [
    "control.feedback.posture.tilt_gain",
    "control.feedback.posture.height_gain",
    "control.feedback.posture.max_extension",
    "control.feedback.posture.lean_gain",
    "control.feedback.reflex.reach_rate",
    "control.feedback.reflex.stumble_lift",
    "control.feedback.reflex.stumble_back",
    "control.feedback.reflex.stumble_rate",
    "control.feedback.reflex.face_angle_deg",
    "gait.trot.frequency",
    "gait.trot.duty_factor",
    "gait.trot.hip_amplitude",
    "gait.trot.knee_lift",
    "gait.posture.hip",
    # the later terms' (examples/walk_presets_terms.sh): last, so that the draws of the fields
    # above stay what they were (a term that is off does not read its fields)
    "control.feedback.timing.unload_force",
    "control.feedback.timing.unload_window",
    "control.feedback.timing.max_hold",
    "control.feedback.timing.touchdown_window",
    "control.feedback.timing.sync_rate",
    "control.feedback.balance.gain",
    "control.feedback.balance.integral_gain",
    "control.feedback.balance.max_shift",
    # the terrain lookahead's (last again, for the same reason)
    "control.feedback.lookahead.distance",
    "control.feedback.lookahead.clearance",
    "control.feedback.lookahead.rate",
    "control.feedback.lookahead.relax_rate",
    # the heading's (examples/walk_presets_heading.sh; last again)
    "control.feedback.heading.gain",
    "control.feedback.heading.rate_gain",
    "control.feedback.heading.max_steer",
    "control.feedback.heading.centre_filter",
    "control.feedback.posture.lean_filter",
]
#: the terms a preset turns on (copied with ``--from``)
TERMS = [
    "control.feedback.timing.enabled",
    "control.feedback.balance.enabled",
    "control.feedback.lookahead.enabled",
    "control.feedback.heading.enabled",
]
#: significant digits of the rounded run
DIGITS = 6
#: each field's upper bound in the config (a perturbed value stays valid)
CAPS = {
    "control.feedback.reflex.face_angle_deg": 90.0,
    "gait.trot.duty_factor": 0.99,
    "control.feedback.timing.unload_window": 0.99,
    "control.feedback.timing.touchdown_window": 1.0,
}


def value(cfg, path: str) -> float:
    node = cfg
    for key in path.split("."):
        node = getattr(node, key)
    return float(node)


#: the seeds of the runs that are not perturbed: the values rounded, and the step halved
ROUNDED, HALF_STEP = -1, -2


class Run(NamedTuple):
    """One run's figures: its example and seed (None as shipped, ROUNDED, HALF_STEP or >= 0
    perturbed), status, distance (m), sideways drift (m), whether it fell (the summary's: a run
    whose status is another, ``unresolved``, may have fallen too), the contact's inexact steps and
    the impulse they missed the law by (N s)."""

    example: str
    seed: int | None
    status: str
    distance: float
    drift: float
    fell: bool = False
    inexact: int = 0
    missed: float = 0.0


def one(example: str, sets: list[str], seed: int | None, rel: float) -> Run:
    """One run: as shipped (seed None), rounded (seed ROUNDED), at half the example's time step
    (seed HALF_STEP) or perturbed (seed >= 0)."""
    path = ROOT / "examples" / f"{example}.toml"
    over = ["simulation.progress=false", *sets]
    if seed == HALF_STEP:
        over.append(f"simulation.timestep={legsim.load_config(path, over).simulation.timestep / 2!r}")
    elif seed is not None:
        cfg = legsim.load_config(path, over)
        rng = np.random.default_rng(max(seed, 0))
        for f in FIELDS:
            v = value(cfg, f)
            v = float(f"{v:.{DIGITS}g}") if seed < 0 else v * (1.0 + rel * rng.uniform(-1.0, 1.0))
            over.append(f"{f}={min(v, CAPS.get(f, np.inf))!r}")
    try:
        s = legsim.simulate(legsim.load_config(path, over)).summary
    except legsim.ConfigError:  # a term the example cannot take (the hexapod's CPG and the timing)
        return Run(example, seed, "refused", math.nan, math.nan)
    return Run(
        example,
        seed,
        str(s["status"]),
        float(s["distance_m"]),
        float(s["lateral_drift_m"]),
        bool(s["fell"]),
        int(s["contact_inexact_steps"]),
        float(s["contact_unresolved_impulse_Ns"]),
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=8)
    ap.add_argument("--rel", type=float, default=0.01)
    ap.add_argument("--from", dest="source", type=Path, default=None)
    ap.add_argument("--set", dest="sets", action="append", default=[])
    ap.add_argument("--only", nargs="+", default=EXAMPLES, choices=EXAMPLES, help="these examples only")
    args = ap.parse_args()
    if args.source is not None:  # the other preset's values first, --set after them
        other = legsim.load_config(args.source, ["simulation.progress=false"])
        on = [f"{t}={str(bool(value(other, t))).lower()}" for t in TERMS]
        args.sets = on + [f"{f}={value(other, f)!r}" for f in FIELDS] + args.sets
        print(f"preset_from={args.source}")
    print(f"load: {' '.join(f'{x:.2f}' for x in os.getloadavg())} (1, 5, 15 min) before the runs")
    print(f"runs={args.runs}")
    print(f"rel={args.rel}")
    jobs = [(e, args.sets, seed, args.rel) for e in args.only for seed in [None, ROUNDED, HALF_STEP, *range(args.runs)]]
    with ProcessPoolExecutor(max_workers=min(2, os.cpu_count() or 1)) as pool:
        results = list(pool.map(one, *zip(*jobs)))
    for e in args.only:
        shipped = next(r for r in results if r.example == e and r.seed is None)
        rounded = next(r for r in results if r.example == e and r.seed == ROUNDED)
        half = next(r for r in results if r.example == e and r.seed == HALF_STEP)
        runs = [r for r in results if r.example == e and r.seed is not None and r.seed >= 0]
        ok = [r.distance for r in runs if r.status == "ok"]
        print(f"{e}_as_shipped_status={shipped.status}")
        print(f"{e}_as_shipped_m={shipped.distance:.3f}")
        print(f"{e}_as_shipped_inexact_steps={shipped.inexact}")
        print(f"{e}_as_shipped_missed_Ns={shipped.missed:.3f}")
        print(f"{e}_rounded_status={rounded.status}")
        print(f"{e}_rounded_m={rounded.distance:.3f}")
        print(f"{e}_half_step_status={half.status}")
        print(f"{e}_half_step_m={half.distance:.3f}")
        print(f"{e}_runs={len(runs)}")
        print(f"{e}_not_ok={len(runs) - len(ok)}")
        print(f"{e}_fell={sum(r.fell for r in runs)}")
        print(f"{e}_drift_max_m={max((abs(r.drift) for r in runs if not math.isnan(r.drift)), default=math.nan):.3f}")
        statuses = sorted({r.status for r in runs})
        counts = ",".join(f"{st}:{sum(r.status == st for r in runs)}" for st in statuses)
        print(f"{e}_statuses={counts}")
        print(f"{e}_distances_m={','.join(f'{r.distance:.3f}' for r in runs)}")
        if ok:
            print(f"{e}_median_m={np.median(ok):.3f}")
            print(f"{e}_min_m={min(ok):.3f}")
            print(f"{e}_max_m={max(ok):.3f}")


if __name__ == "__main__":
    main()
