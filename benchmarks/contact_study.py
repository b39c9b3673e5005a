"""What the soil contact does on the paper trot: the paper's law against the Coulomb bound.

    python benchmarks/contact_study.py [--mu 0.5 0.8]

For the paper trot (``examples/paper_quadruped.toml``) with the paper's law, with its
tangential saturation at +-100 N, with ``ground.soil.friction = mu`` and with the first mu and
a saturation at +-300 N (outside the cone) or +-50 N (inside it) together, prints a Markdown
table: status, distance, touchdowns per stride
(all feet, counted from the contact flags of every physics step), the median contact
length, the largest |F_t| / F_n while F_n > 10 N and the share of steps with
|F_t| > F_n (i.e. beyond any real soil's friction), total slip on the cone, the
active-set re-steps per step, the inexact steps and how far the force that acted missed
the law where the active set found no consistent rows (N s). Then ``name=value`` lines
with the same figures.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import legsim
from legsim.analysis.metrics import runs

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "paper_quadruped.toml"


def figures(mu: float | None, limit: float | None = None) -> dict:
    over = ["simulation.progress=false"]
    base = legsim.load_config(EXAMPLE, over)
    over.append(f"simulation.record_interval={base.simulation.timestep}")  # every step
    if mu is not None:
        over.append(f"ground.soil.friction={mu}")
    if limit is not None:
        over.append(f"ground.soil.tangential_limit=[{-limit}, {limit}]")
    r = legsim.simulate(legsim.load_config(EXAMPLE, over))
    s = r.summary
    f = r.foot_force_step
    tang, normal = np.hypot(f[..., 0], f[..., 1]), f[..., 2]
    loaded = normal > 10.0
    touchdowns, lengths = 0, []
    for leg in range(r.contact.shape[1]):
        starts, length, values = runs(r.contact[:, leg])
        on = values.astype(bool)
        touchdowns += int(on.sum())
        lengths += (length[on] * s["timestep_s"]).tolist()
    strides = s["duration_s"] * (s["stride_frequency_hz"] or base.gait.trot.frequency)
    return {
        "law": (
            f"Coulomb mu = {mu}"
            if mu is not None and limit is None
            else f"Coulomb mu = {mu} and tangential_limit +-{limit:g} N"
            if mu is not None
            else "paper (unbounded)"
            if limit is None
            else f"paper, tangential_limit +-{limit:g} N"
        ),
        "status": s["status"],
        "distance_m": s["distance_m"],
        "touchdowns_per_stride": touchdowns / strides,
        "median_contact_ms": 1e3 * float(np.median(lengths)) if lengths else 0.0,
        "max_ft_over_fn": float((tang[loaded] / normal[loaded]).max()),
        "share_ft_above_fn": float((tang > normal)[r.contact].mean()),
        "slip_m": float(r.slip[-1].sum()),
        "resteps_per_step": s["contact_resteps"] / s["steps"],
        "inexact_steps": s["contact_inexact_steps"],
        "unresolved_Ns": s["contact_unresolved_impulse_Ns"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mu", type=float, nargs="*", default=[0.5, 0.8])
    args = parser.parse_args()
    rows = (
        [figures(None), figures(None, 100.0)]
        + [figures(mu) for mu in args.mu]
        + [figures(args.mu[0], 300.0), figures(args.mu[0], 50.0)]
    )
    print(
        "| law | status | distance (m) | touchdowns per stride | median contact (ms) | max F_t/F_n (F_n > 10 N) "
        "| steps with F_t > F_n | slip (m) | re-steps per step | inexact steps | missed law (N s) |"
    )
    print("|---" * 11 + "|")
    for f in rows:
        print(
            f"| {f['law']} | {f['status']} | {f['distance_m']:.3f} | {f['touchdowns_per_stride']:.1f} | "
            f"{f['median_contact_ms']:.1f} | {f['max_ft_over_fn']:.2f} | {100 * f['share_ft_above_fn']:.1f} % | "
            f"{f['slip_m']:.3f} | {f['resteps_per_step']:.2f} | {f['inexact_steps']} | {f['unresolved_Ns']:.3g} |"
        )
    print()
    for f in rows:
        tag = ("limit" if "limit" in f["law"] else "paper") if f["law"].startswith("paper") else f["law"].split("= ")[1]
        tag = "both_" + f["law"].split("+-")[1].split(" ")[0] if " and " in f["law"] else tag
        for k, v in f.items():
            if k not in ("law", "status"):
                print(f"{k}_{tag}={v:.4g}" if isinstance(v, float) else f"{k}_{tag}={v}")


if __name__ == "__main__":
    main()
