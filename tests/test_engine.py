"""The run core steps what the two step loops stepped before it, and records what acted during the run."""

from pathlib import Path

import numpy as np
import pytest
from core_cases import CASES, SUMMARY_KEYS, run_case

import legsim

REFERENCE = Path(__file__).parent / "data" / "core_reference"


@pytest.mark.parametrize("case", CASES)
def test_the_run_core_gives_the_saved_results_bit_for_bit(case):
    """Every case as the compiled engine and the Python loop gave it (tests/make_core_reference.py,
    written from the last commit with both loops): the same states, forces, torques and figures."""
    r = run_case(case)
    with np.load(REFERENCE / f"{CASES[case]['file']}.npz") as z:
        assert str(z["status"]) == r.status
        assert np.array_equal(z["state"], r.state)
        for name in ("foot_force", "joint_torque", "joint_ref"):
            assert np.array_equal(z[name], r.signals[name]), name
        figures = np.array([np.nan if r.summary.get(k) is None else float(r.summary[k]) for k in SUMMARY_KEYS])
        np.testing.assert_array_equal(z["summary"], figures)


def test_foot_velocity_is_the_derivative_of_the_foot_position(make_config):
    r = legsim.simulate(make_config("simulation.duration=1", "simulation.record_interval=0.0005"))
    h = r.time[1] - r.time[0]
    central = (r.foot_pos[2:] - r.foot_pos[:-2]) / (2 * h)
    error = np.abs(r.foot_vel[1:-1] - central)
    assert np.median(error) < 1e-3 * np.abs(central).max()


def test_the_saved_state_drops_its_zero_columns_and_loads_whole(make_config, tmp_path):
    r = legsim.simulate(make_config("simulation.duration=0.2"))
    r.save(tmp_path)
    with np.load(tmp_path / "result.npz") as z:
        stored = z["state"]
    assert stored.shape[1] < r.state.shape[1] and np.all(np.any(stored != 0, axis=0))
    back = legsim.Result.load(tmp_path)
    assert np.array_equal(back.state, r.state)
    assert not list(tmp_path.glob(".*.tmp"))  # no temporary left behind


def test_a_ten_second_fall_and_lie_stays_stable():
    """The looptune robot falls and lies for 10 s on its knees and blocks, feet in the soil:
    the discrete step neither diverges nor creates energy."""
    cfg = legsim.load_config(
        "examples/paper_quadruped_looptune.toml",
        ["simulation.progress=false", "simulation.duration=10", "fall.stop_after=10"],
    )
    r = legsim.simulate(cfg)
    assert r.status == "fell" and r.summary["duration_s"] == pytest.approx(10.0, abs=0.01)
    assert r.summary["mujoco_warnings"] == {}
    lying = r.time > 5.0
    speed = np.abs(np.diff(r.com_pos[lying], axis=0)).max() / (r.time[1] - r.time[0])
    assert speed < 0.05  # m/s: it lies (the gait still paddles the legs), no drift, no shaking
    assert np.ptp(r.com_pos[lying], axis=0).max() < 0.005


#: run in a fresh interpreter with numba's allocation counters on: each run twice, for 0.1 and
#: 0.2 s, after a first run that loads the kernels; prints (allocated, freed) per run
_ALLOCATIONS = """
import gc, json, sys
import legsim
from numba.core.runtime import rtsys

def config(path, over, duration):
    return legsim.load_config(path, ["simulation.progress=false", *over, f"simulation.duration={duration}"])

def counts(path, over, duration):
    cfg = config(path, over, duration)
    gc.collect()
    a = rtsys.get_allocation_stats()
    legsim.simulate(cfg)
    gc.collect()
    b = rtsys.get_allocation_stats()
    return b.mi_alloc - a.mi_alloc, b.mi_free - a.mi_free

out = {}
for name, path, over in json.loads(sys.argv[1]):
    legsim.simulate(config(path, over, 0.05))  # (numba's runtime starts at its first use)
    out[name] = [counts(path, over, d) for d in (0.1, 0.2)]
print(json.dumps(out))
"""

#: runs over the per-step paths: the paper's law, its Coulomb bound, terrain frames on steps and
#: rough ground, soil regions with Bekker's law, the CPG with contact feedback, the coupled solve
#: (about one per step on the CPG trot with a Coulomb bound), and the walk preset's feedback
#: terms with contact timing, soil adaptation and balance, the terrain lookahead on the steps and
#: the heading on flat ground
_ALLOCATION_RUNS = [
    ("paper trot", "examples/paper_quadruped.toml", []),
    ("Coulomb", "examples/paper_quadruped.toml", ["ground.soil.friction=0.5"]),
    ("steps", "examples/paper_quadruped.toml", ["ground.terrain.type='steps'"]),
    ("rough", "examples/paper_quadruped.toml", ["ground.terrain.type='rough'"]),
    ("clay strip", "examples/terrain_soft_patch.toml", []),
    ("CPG feedback", None, ["gait.type=cpg", "gait.cpg.feedback=true"]),
    ("CPG, Coulomb (coupled solves)", None, ["gait.type=cpg", "ground.soil.friction=0.5"]),
    (
        "walk terms",
        "examples/walk_sand.toml",
        [
            "control.feedback.timing.enabled=true",
            "control.feedback.adaptation.enabled=true",
            "control.feedback.balance.enabled=true",
        ],
    ),
    ("lookahead", "examples/walk_steps.toml", ["control.feedback.lookahead.enabled=true"]),
    ("heading", "examples/walk_flat.toml", ["control.feedback.heading.enabled=true"]),
]


def test_a_run_allocates_nothing_per_step_and_frees_what_it_allocates():
    """The steps allocate no compiled arrays (legsim.compiled): a run of 400 steps allocates as
    many as one of 200 (what its setup makes), and frees them all, counted by numba's own
    allocation statistics (NUMBA_NRT_STATS)."""
    import json
    import os
    import subprocess
    import sys

    env = {**os.environ, "NUMBA_NRT_STATS": "1"}
    proc = subprocess.run(
        [sys.executable, "-c", _ALLOCATIONS, json.dumps(_ALLOCATION_RUNS)],
        capture_output=True,
        text=True,
        env=env,
        cwd=Path(__file__).parent.parent,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    for name, ((alloc_short, free_short), (alloc_long, free_long)) in json.loads(proc.stdout).items():
        assert alloc_long == alloc_short, (name, alloc_short, alloc_long)
        assert free_short == alloc_short and free_long == alloc_long, name
