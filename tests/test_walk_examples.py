"""The closed-loop walk examples (examples/walk_*.toml): each loads, has both feedback terms on,
and a short run starts and walks forward without a fall. Their 10 s figures against the targets
are the benchmark's (benchmarks/walk_examples.py), not a test."""

from pathlib import Path

import pytest

import legsim

EXAMPLES = sorted((Path(__file__).resolve().parents[1] / "examples").glob("walk_*.toml"))


def test_the_walk_examples_are_the_benchmarks():
    import sys

    sys.path.insert(0, str(EXAMPLES[0].parents[1] / "benchmarks"))
    from walk_examples import TARGETS

    assert sorted(TARGETS) == [p.stem for p in EXAMPLES]


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_a_walk_example_starts_and_walks_forward(path):
    cfg = legsim.load_config(path, ["simulation.progress=false", "simulation.duration=1.2"])
    assert cfg.control.feedback.posture.enabled and cfg.control.feedback.reflex.enabled
    r = legsim.simulate(cfg)
    assert r.status == "ok", r.summary
    x = r.signals["base_pos"][:, 0]
    assert x[-1] - x[0] > 0.01, x[-1] - x[0]


ALL_CONFIGS = sorted((Path(__file__).resolve().parents[1] / "examples").rglob("*.toml"))


@pytest.mark.parametrize("path", ALL_CONFIGS, ids=lambda p: str(p.relative_to(p.parents[1])))
def test_every_example_config_loads_and_runs(path):
    """Every configuration the repository ships (examples/, its robot files' configs and studies
    included) loads and runs its first 50 ms to an ok status."""
    r = legsim.simulate(legsim.load_config(path, ["simulation.progress=false", "simulation.duration=0.05"]))
    assert r.status == "ok", r.summary.get("error")
