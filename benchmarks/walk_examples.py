"""The closed-loop walk examples (``examples/walk_*.toml``) against issue 24's targets: figures for the README.

    MUJOCO_GL=egl python benchmarks/walk_examples.py

Runs each example as shipped (the paper's robot and trot with posture feedback, contact
reflexes, the terrain lookahead and the heading, 10 s; ``walk_hexapod`` six of its blocks and legs on
the CPG's ripple), again as the preset was before the heading (``noheading``: the term off and the
posture's lean at 0.741 on the pitch as measured), before the lookahead too (``nolook``), and with every
feedback term off (open loop), and prints
``NAME_MODE_FIELD=value`` lines: status, distance (m), fall time (s), and for the closed loop
the target distance (m) and whether the run met it (ok, not fallen, at least that far); then
each example at the other values of ``lean_gain`` (0, 0.3, 0.5 and 0.741 against the preset's), and
``walk_soft_patch`` on the paper's 2 cm feet (``walk_soft_patch_feet_2cm_*``). Writes
``docs/images/NAME.png``: the closed-loop run seen by the tracking camera at :data:`PICTURE_AT`
(or 0.3 s before a fall), 480 x 360.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
os.environ.setdefault("MUJOCO_GL", "egl")

import legsim  # noqa: E402

#: example -> the distance it must cover in 10 s, m (issue 24)
TARGETS = {
    "walk_flat": 1.5,
    "walk_slope": 1.0,
    "walk_downhill": 1.0,
    "walk_steps": 1.5,
    "walk_rough": 1.5,
    "walk_soft_patch": 1.5,
    "walk_sand": 1.0,
    "walk_clay": 1.5,
    "walk_hexapod": 1.5,
}
#: the time of each example's picture, s (as the terrain examples': on the steps, on the flight's risers)
PICTURE_AT = 3.0
NO_LOOKAHEAD = ["control.feedback.lookahead.enabled=false"]
#: the preset before the heading term: the term off and the posture's lean at its earlier value
NO_HEADING = [
    "control.feedback.heading.enabled=false",
    "control.feedback.posture.lean_gain=0.741",
    "control.feedback.posture.lean_filter=0",
]
OPEN = [
    "control.feedback.posture.enabled=false",
    "control.feedback.reflex.enabled=false",
    *NO_LOOKAHEAD,
    "control.feedback.heading.enabled=false",
]


def main() -> None:
    from legsim.seeing.video import save_picture

    print("load: {:.2f} {:.2f} {:.2f} (1, 5, 15 min) before the run".format(*os.getloadavg()))
    for name, target in TARGETS.items():
        for mode, extra in (
            ("closed", []),
            ("noheading", NO_HEADING),
            ("nolook", [*NO_HEADING, *NO_LOOKAHEAD]),
            ("open", OPEN),
        ):
            cfg = legsim.load_config(ROOT / "examples" / f"{name}.toml", ["simulation.progress=false", *extra])
            result = legsim.simulate(cfg)
            s = result.summary
            print(f"{name}_{mode}_status={s['status']}")
            print(f"{name}_{mode}_distance_m={s['distance_m']:.3f}")
            print(f"{name}_{mode}_fell_at_s={s['fell_at_s']}")
            if mode == "closed":
                met = s["status"] == "ok" and s["distance_m"] >= target
                print(f"{name}_target_m={target}")
                print(f"{name}_met={met}")
                save_picture(result, ROOT / "docs" / "images" / f"{name}.png", t=PICTURE_AT)
    cfg = legsim.load_config(
        ROOT / "examples" / "walk_soft_patch.toml", ["simulation.progress=false", "robot.legs.foot_radius=0.02"]
    )
    s = legsim.simulate(cfg).summary
    print(f"walk_soft_patch_feet_2cm_status={s['status']}")
    print(f"walk_soft_patch_feet_2cm_distance_m={s['distance_m']:.3f}")
    # each example at the other values of lean_gain (the one value the examples do not share)
    for name in TARGETS:
        shipped = legsim.load_config(ROOT / "examples" / f"{name}.toml").control.feedback.posture.lean_gain
        for lean in [g for g in (0.0, 0.3, 0.5, 0.741) if g != shipped]:
            cfg = legsim.load_config(
                ROOT / "examples" / f"{name}.toml",
                ["simulation.progress=false", f"control.feedback.posture.lean_gain={lean}"],
            )
            s = legsim.simulate(cfg).summary
            print(f"{name}_lean_{lean}_status={s['status']}")
            print(f"{name}_lean_{lean}_distance_m={s['distance_m']:.3f}")
            print(f"{name}_lean_{lean}_fell_at_s={s['fell_at_s']}")


if __name__ == "__main__":
    main()
