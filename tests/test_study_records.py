"""The walk examples carry the values of the studies they cite, to three significant digits.

Each study behind a shipped value is recorded in ``examples/studies/`` at full precision (the
trial's configuration as ``legsim optimize`` wrote it); an example file that cites it (a
``(study)`` comment) must hold those values rounded, so that a value edited in one place and not
the other fails here, not in a reader's rerun.
"""

from __future__ import annotations

from pathlib import Path

import pytest

import legsim

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
WALKS = sorted(p.stem for p in EXAMPLES.glob("walk_*.toml"))
HEADING = [
    "control.feedback.heading.gain",
    "control.feedback.heading.rate_gain",
    "control.feedback.heading.max_steer",
    "control.feedback.heading.centre_filter",
]
LOOKAHEAD = [
    "control.feedback.lookahead.distance",
    "control.feedback.lookahead.clearance",
    "control.feedback.lookahead.rate",
    "control.feedback.lookahead.relax_rate",
    "control.feedback.lookahead.max_lift",
    "control.feedback.lookahead.edge_margin",
]
TROT = ["gait.trot.frequency", "gait.trot.duty_factor", "gait.trot.hip_amplitude", "gait.trot.knee_lift"]
#: (study record, the examples that carry it, the fields they carry)
RECORDS = [
    ("walk_heading_best", WALKS, [*HEADING, "control.feedback.posture.lean_gain"]),
    ("walk_lookahead_best", WALKS, LOOKAHEAD),
    ("walk_sand_best", ["walk_sand"], TROT),
    ("walk_rough_gait_best", ["walk_rough"], [*TROT, "gait.posture.hip"]),
    ("walk_slope_gait_best", ["walk_slope"], [*TROT, "gait.posture.hip"]),
    (
        "walk_hexapod_gait_trial92",
        ["walk_hexapod"],
        [
            "gait.cpg.frequency",
            "gait.cpg.duty_factor",
            "gait.cpg.step_length",
            "gait.cpg.clearance",
            "gait.cpg.body_height",
        ],
    ),
]


def value(cfg, path: str) -> float:
    node = cfg
    for key in path.split("."):
        node = getattr(node, key)
    return float(node)


def three_digits(x: float) -> float:
    return float(f"{x:.3g}")


@pytest.mark.parametrize("record, examples, fields", RECORDS, ids=[r[0] for r in RECORDS])
def test_each_example_holds_its_studys_values_to_three_digits(record, examples, fields):
    study = legsim.load_config(EXAMPLES / "studies" / f"{record}.toml")
    assert examples, "no example carries the record"
    for name in examples:
        cfg = legsim.load_config(EXAMPLES / f"{name}.toml")
        for field in fields:
            assert value(cfg, field) == three_digits(value(study, field)), (name, field)


def test_every_walk_example_has_the_heading_and_the_lookahead_on():
    """The heading and lookahead records apply to every walk example: each has both terms on."""
    for name in WALKS:
        cfg = legsim.load_config(EXAMPLES / f"{name}.toml").control.feedback
        assert cfg.heading.enabled and cfg.lookahead.enabled, name
