"""Whether the walks hold a heading, which term turns them, and how much a stride turns: for the README.

    python benchmarks/walk_heading.py

On ``examples/walk_flat.toml`` (10 s; flat ground, where the terrain lookahead changes nothing)
runs the preset as shipped, without its heading term, with its posture feedback alone and its
contact reflexes alone (the heading off in both), with neither, with the heading alone, without
the posture's lean (``lean_gain`` 0), with the previous lean of 0.741 on the pitch filtered over
1 s (``lean_filter``), and the preset as it was before the heading (``previous``: the term off and the lean at 0.741 on
the pitch as measured) as it is, with each of its two terms alone, with the
reflexes' offsets relaxing five times faster (``relax_rate`` 0.5 m/s against the default 0.1)
and with the heading on, and prints per case ``CASE_status``, ``CASE_yaw_range_deg`` (the trunk's
heading, block 1's yaw, from its lowest to its highest after the 2 s of the ramp and settling),
``CASE_yaw_end_deg`` and ``CASE_drift_m`` (the centre of mass's sideways drift, ``lateral_drift_m``).

Then the steering a stride gives: the trot's references recorded from the run with neither term,
each hip's swing about the posture scaled by ``1 + side * u`` from 2 s on (``side`` +1 for the legs
on the left, -1 on the right; ``u`` = +-0.1), replayed as a joint table (``gait.type = "table"``,
every millisecond, pchip), with neither term, with the shipped preset's terms, with them
without the lean, and with the previous preset's (the heading term off in each), printing
``steer_MODE_U_yaw_rate_dps``, the trunk's mean yaw rate from 4 s to 10 s (a least-squares slope;
+ = to the left). The replay at ``u`` = 0 is ``steer_MODE_0_yaw_rate_dps``.
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

import numpy as np  # noqa: E402

import legsim  # noqa: E402

EXAMPLE = ROOT / "examples" / "walk_flat.toml"
POSTURE_OFF = "control.feedback.posture.enabled=false"
REFLEX_OFF = "control.feedback.reflex.enabled=false"
LOOKAHEAD_OFF = "control.feedback.lookahead.enabled=false"
HEADING_ON = "control.feedback.heading.enabled=true"
HEADING_OFF = "control.feedback.heading.enabled=false"
LEAN_OFF = "control.feedback.posture.lean_gain=0"
#: the preset before the heading term: the term off, the posture's lean at its earlier value
PREVIOUS = [HEADING_OFF, "control.feedback.posture.lean_gain=0.741", "control.feedback.posture.lean_filter=0"]
CASES = {
    "shipped": [],
    "heading_off": [HEADING_OFF],
    "posture_only": [REFLEX_OFF, HEADING_OFF],
    "reflex_only": [POSTURE_OFF, HEADING_OFF],
    "neither": [POSTURE_OFF, REFLEX_OFF, HEADING_OFF],
    "heading_only": [POSTURE_OFF, REFLEX_OFF, HEADING_ON],
    "no_lean": [LEAN_OFF],
    "lean_filtered": [
        HEADING_ON,
        "control.feedback.posture.lean_gain=0.741",
        "control.feedback.posture.lean_filter=1.0",
    ],
    "previous": PREVIOUS,
    "previous_posture_only": [*PREVIOUS, REFLEX_OFF],
    "previous_reflex_only": [*PREVIOUS, POSTURE_OFF],
    "previous_relax_0.5": [*PREVIOUS, "control.feedback.reflex.relax_rate=0.5"],
    "previous_heading_on": [*PREVIOUS, HEADING_ON],
}
#: the time after which the heading is measured and the stride is scaled, s
SETTLED = 2.0


def yaw_deg(r) -> np.ndarray:
    """(n,) block 1's heading about the vertical, deg, unwrapped."""
    w, x, y, z = r.signals["base_quat"].T
    return np.degrees(np.unwrap(np.arctan2(2 * (x * y + w * z), 1 - 2 * (y * y + z * z))))


def run(over: list[str]):
    return legsim.simulate(legsim.load_config(EXAMPLE, ["simulation.progress=false", *over]))


def steered_table(reference, u: float, path: Path) -> None:
    """Write the recorded references of ``reference`` with each hip's swing about the posture
    scaled by ``1 + side * u`` from SETTLED on, as a joint table at ``path``."""
    t, q = reference.signals["time"], reference.signals["joint_ref"].copy()
    hip0 = reference.config().gait.posture.hip
    side = np.sign(reference.signals["hip_pos"][0, :, 1])  # + = left (y up the robot's left)
    names = []
    for leg in range(q.shape[1] // 2):
        q[:, 2 * leg] = hip0 + (1.0 + side[leg] * u * (t > SETTLED)) * (q[:, 2 * leg] - hip0)
        names += [f"hip_{leg + 1}", f"knee_{leg + 1}"]
    np.savetxt(path, np.column_stack([t, q]), delimiter=",", header="time," + ",".join(names), comments="")


def yaw_rate(r, start: float = 4.0) -> float:
    """The trunk's mean yaw rate after ``start`` s, deg/s (a least-squares slope)."""
    t = r.signals["time"]
    keep = t >= start
    return float(np.polyfit(t[keep], yaw_deg(r)[keep], 1)[0])


def main() -> None:
    print("load: {:.2f} {:.2f} {:.2f} (1, 5, 15 min) before the run".format(*os.getloadavg()))
    for name, over in CASES.items():
        r = run(over)
        yaw = yaw_deg(r)[r.signals["time"] >= SETTLED]
        print(f"{name}_status={r.status}")
        print(f"{name}_yaw_range_deg={yaw.max() - yaw.min():.1f}")
        print(f"{name}_yaw_end_deg={yaw[-1]:.1f}")
        print(f"{name}_drift_m={r.summary['lateral_drift_m']:.3f}")
    reference = run([POSTURE_OFF, REFLEX_OFF, LOOKAHEAD_OFF, HEADING_OFF, "simulation.record_interval=0.001"])
    with tempfile.TemporaryDirectory() as tmp:
        for u in (0.0, 0.1, -0.1):
            table = Path(tmp) / f"steer_{u}.csv"
            steered_table(reference, u, table)
            replay = ["gait.type=table", f"gait.table.file='{table}'", "gait.table.repeat=false"]
            replay.append("gait.table.interpolation=pchip")
            for mode, over in (
                ("open", [POSTURE_OFF, REFLEX_OFF, HEADING_OFF]),
                ("shipped", [HEADING_OFF]),
                ("no_lean", [HEADING_OFF, LEAN_OFF]),
                ("previous", PREVIOUS),
            ):
                r = run([*replay, *over])
                print(f"steer_{mode}_{u:g}_status={r.status}")
                print(f"steer_{mode}_{u:g}_yaw_rate_dps={yaw_rate(r):+.2f}")


if __name__ == "__main__":
    main()
