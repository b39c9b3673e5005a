"""The run-core cases: configurations whose results are kept in tests/data/core_reference."""

from __future__ import annotations

import legsim

SUMMARY_KEYS = (
    "fell_at_s",
    "contact_resteps",
    "contact_inexact_steps",
    "contact_unresolved_impulse_Ns",
    "energy_created_J",
    "distance_m",
    "peak_joint_torque_Nm",
)

CASES = {
    "paper trot": dict(file="paper_trot", path="examples/paper_quadruped.toml", over=["simulation.duration=1"]),
    "saturated trot (coupled solve)": dict(
        file="saturated",
        path="examples/paper_quadruped.toml",
        over=["simulation.duration=1", "ground.soil.tangential_limit=[-100, 100]"],
    ),
    "Coulomb trot": dict(
        file="coulomb", path="examples/paper_quadruped.toml", over=["simulation.duration=1", "ground.soil.friction=0.5"]
    ),
    "looptune fall, torque limits": dict(
        file="looptune", path="examples/paper_quadruped_looptune.toml", over=["simulation.duration=1"]
    ),
    "implicitfast": dict(
        file="implicitfast",
        path="examples/paper_quadruped.toml",
        over=["simulation.duration=0.5", "simulation.integrator=implicitfast"],
    ),
    "CPG walk to trot": dict(file="cpg_walk_trot", path="examples/cpg_walk_trot.toml", over=["simulation.duration=6"]),
    "slope with a Coulomb bound": dict(
        file="slope",
        path="examples/paper_quadruped.toml",
        over=["simulation.duration=1", "ground.terrain.type='slope'", "ground.soil.friction=0.5"],
    ),
    "steps (a riser met)": dict(
        file="steps",
        path="examples/paper_quadruped.toml",
        over=["simulation.duration=2", "ground.terrain.type='steps'"],
    ),
    "rough ground": dict(
        file="rough",
        path="examples/paper_quadruped.toml",
        over=["simulation.duration=1", "ground.terrain.type='rough'"],
    ),
    # what ran in the Python loop before the run core
    "CPG trot with contact feedback": dict(
        file="cpg_feedback", path=None, over=["gait.type=cpg", "gait.cpg.feedback=true", "simulation.duration=3"]
    ),
    "PID with integral and filtered derivative": dict(
        file="pid_filter",
        path="examples/paper_quadruped.toml",
        over=["simulation.duration=1", "control.hip.ki=200", "control.knee.derivative_filter=0.002"],
    ),
    "free fall without ground": dict(
        file="no_ground",
        path=None,
        over=[
            "gait.type=stand",
            "simulation.ground=false",
            "simulation.duration=0.5",
            "fall.min_height=0",
            "fall.stop_after=10",
        ],
    ),
    "clay strip (soil regions, Bekker)": dict(
        file="soft_patch", path="examples/terrain_soft_patch.toml", over=["simulation.duration=1.5"]
    ),
}


def config(name: str) -> legsim.Config:
    """The case's configuration, under the integrator the saved results were made with (discrete,
    unless the case names another)."""
    case = CASES[name]
    return legsim.load_config(
        case["path"], ["simulation.progress=false", "simulation.integrator=discrete", *case["over"]]
    )


def run_case(name: str) -> legsim.Result:
    return legsim.simulate(config(name))
