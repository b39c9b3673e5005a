"""How well a swing's landing can be predicted at its lift-off, on the walk examples: figures for
the README (why the walk preset has no foothold choice from a predicted landing).

    python benchmarks/landing_prediction.py [--only EXAMPLE ...]

A foothold choice moves a swing foot so that it lands clear of a riser's face or edge; it needs
to know, at lift-off, where the foot would land. Each walk example (``examples/walk_*.toml``,
10 s, the preset as shipped) is run with every step recorded; a swing is the gait's (its hip's
reference moving forward), its landing the foot's position along x at the swing's end, and
three predictions of it, each from what the robot knows at lift-off, are compared with it:

* ``travel``: the foot lands as far from its lift-off as it travelled in the leg's last swing;
* ``reach``: the hip travels as far as in the last swing, and the foot lands as far ahead of it
  as it landed then;
* ``mirror``: the hip travels as far as in the last swing, and the planned foot lands where the
  gait's hip angle mirrored about the posture's (the stroke's far end) puts it (forward
  kinematics of the gait's references, which are the same at both ends of a stroke).

Per example and prediction, over the swings after 0.9 s (the ramp's end): ``NAME_PRED_median_cm``
and ``NAME_PRED_p90_cm``, the median and 90th percentile of |predicted - landed|, and
``NAME_swings``. On the steps a landing off by more than the foot's 2 cm radius meets the riser
it was to clear. And what a riser's face does to a foot that meets it, from the saved soil
frames (a face: the frame's normal within 30 deg of horizontal): ``NAME_face_contact_s``, the
feet's time in the soil on a face, and ``NAME_face_lift_max_N``, the largest upward force a
face put on a foot (the paper's law has no bound on its tangential force, here vertical).
"""

from __future__ import annotations

import argparse
import os
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

import legsim  # noqa: E402
from legsim.gaits.registry import make_gait  # noqa: E402
from legsim.robots.kinematics import LegGeometry, forward, leg_joint_names  # noqa: E402

EXAMPLES = ["walk_flat", "walk_steps", "walk_rough"]
PREDICTIONS = ("travel", "reach", "mirror")
#: swings that start before this (s) are left out: the gait's amplitudes still ramp up
AFTER = 0.9


def errors(example: str) -> tuple[dict[str, np.ndarray], float, float]:
    """|predicted - landed| (m) of every swing after AFTER, per prediction; the feet's time in
    the soil on a riser's face (s) and the largest upward force a face put on a foot (N)."""
    cfg = legsim.load_config(
        ROOT / "examples" / f"{example}.toml", ["simulation.progress=false", "simulation.record_interval=0.0005"]
    )
    r = legsim.simulate(cfg)
    s, t = r.signals, r.time
    legs = cfg.robot.legs
    q, dq = make_gait(cfg, leg_joint_names(legs.n_legs, legs.dof)).reference(t)
    geom = LegGeometry.from_config(legs)
    hip, knee = q[:, 0::2], q[:, 1::2]
    mirrored, _ = forward(geom, 2.0 * cfg.gait.posture.hip - hip, knee)  # (n, L) planned x at the far end
    stance = dq[:, 0::2] <= 0.0
    foot, hips = s["foot_pos"][:, :, 0], s["hip_pos"][:, :, 0]
    out: dict[str, list[float]] = {p: [] for p in PREDICTIONS}
    for leg in range(foot.shape[1]):
        st = stance[:, leg]
        lift = np.flatnonzero(st[:-1] & ~st[1:]) + 1
        land = np.flatnonzero(~st[:-1] & st[1:]) + 1
        swings = [(i, land[land > i][0]) for i in lift if (land > i).any()]
        for (i0, j0), (i, j) in zip(swings, swings[1:]):
            if t[i] < AFTER:
                continue
            landed, hip_travel = foot[j, leg], hips[j0, leg] - hips[i0, leg]
            out["travel"].append(foot[i, leg] + (foot[j0, leg] - foot[i0, leg]) - landed)
            out["reach"].append(hips[i, leg] + hip_travel + (foot[j0, leg] - hips[j0, leg]) - landed)
            out["mirror"].append(hips[i, leg] + hip_travel + mirrored[i, leg] - landed)
    face = (
        (np.abs(s["soil_frame_axes"][:, :, 2, 2]) < 0.5) & s["contact"].astype(bool) if "soil_frame_axes" in s else None
    )
    face_time = float(face.sum() * (t[1] - t[0])) if face is not None else 0.0
    lift = float(s["foot_force"][:, :, 2][face].max()) if face is not None and face.any() else 0.0
    return {p: np.abs(np.array(v)) for p, v in out.items()}, face_time, lift


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="+", default=EXAMPLES, metavar="EXAMPLE")
    args = ap.parse_args()
    print("load: {:.2f} {:.2f} {:.2f} (1, 5, 15 min) before the runs".format(*os.getloadavg()))
    with ProcessPoolExecutor(2) as ex:
        for example, (errs, face_time, lift) in zip(args.only, ex.map(errors, args.only)):
            print(f"{example}_swings={errs['travel'].size}")
            print(f"{example}_face_contact_s={face_time:.3f}")
            print(f"{example}_face_lift_max_N={lift:.0f}")
            for p in PREDICTIONS:
                print(f"{example}_{p}_median_cm={100 * np.median(errs[p]):.1f}")
                print(f"{example}_{p}_p90_cm={100 * np.percentile(errs[p], 90):.1f}")


if __name__ == "__main__":
    main()
