"""End to end: the paper's two examples from the command line, files and messages."""

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

import legsim
from legsim.cli import app
from legsim.result import SUMMARY

RUNNER = CliRunner()
NPZ_KEYS = {
    "time",
    "base_pos",
    "base_quat",
    "joint_angle",
    "joint_ref",
    "joint_torque",
    "spine_angle",
    "foot_pos",
    "foot_force",
    "foot_penetration",
    "contact",
    "joint_names",
}
SUMMARY_KEYS = set(SUMMARY)


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    res = RUNNER.invoke(app, ["run", "examples/paper_quadruped.toml", "--out", str(out)])
    assert res.exit_code == 0, res.output
    return out, res.output


def test_paper_robot_trots_7_s_and_covers_a_body_length(paper_run):
    out, output = paper_run
    s = json.loads((out / "summary.json").read_text())
    assert SUMMARY_KEYS <= set(s)
    assert s["status"] == "ok" and s["fell"] is False and s["fell_at_s"] is None
    assert s["duration_s"] == pytest.approx(7.0)
    assert s["distance_m"] >= 0.6
    assert s["total_mass_kg"] == pytest.approx(41.6296, abs=1e-3)
    assert "paper quadruped, trot: ok after 7.00 s simulated" in output


def test_result_files_have_the_documented_shapes(paper_run):
    out, _ = paper_run
    with np.load(out / "result.npz") as z:
        assert NPZ_KEYS <= set(z.files)
        n = z["time"].shape[0]
        assert n == 3501  # 7 s at 2 ms, both ends
        assert z["base_pos"].shape == (n, 3) and z["base_quat"].shape == (n, 4)
        assert z["joint_angle"].shape == z["joint_ref"].shape == z["joint_torque"].shape == (n, 8)
        assert z["spine_angle"].shape == (n, 6)
        assert z["foot_pos"].shape == z["foot_force"].shape == (n, 4, 3)
        assert z["foot_penetration"].shape == z["contact"].shape == (n, 4)
        assert z["joint_names"].tolist() == ["hip_1", "knee_1", "hip_2", "knee_2", "hip_3", "knee_3", "hip_4", "knee_4"]
        # the references start at the posture: no transient (the paper's JIC blocks)
        np.testing.assert_allclose(z["joint_angle"][0], z["joint_ref"][0], atol=1e-12)
    cfg = legsim.load_config(out / "config.toml")  # the resolved config is runnable
    assert cfg.name == "paper quadruped, trot" and cfg.simulation.duration == 7.0
    r = legsim.Result.load(out)
    assert r.summary["status"] == "ok" and r.foot_force.shape == (n, 4, 3)


def test_looptune_gains_lose_control_and_collapse_rear_first(tmp_path):
    """The paper's robot "began to fall forward"; ours collapses onto its rear legs (the trunk
    tips nose-up) while its centre of mass moves forward: fall_direction is the tipping."""
    import mujoco

    res = RUNNER.invoke(app, ["run", "examples/paper_quadruped_looptune.toml", "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["status"] == "fell" and s["fell"] is True
    assert s["fell_at_s"] < 1.0  # "at the initial instants"
    assert s["fall_direction"] == "backward" and "fell backward at t = " in res.output
    # from the saved states alone: the rear blocks dropped more than the front ones by the fall
    r = legsim.Result.load(tmp_path)
    cfg = legsim.load_config(tmp_path / "config.toml")
    robot = legsim.build_model(cfg)
    d = mujoco.MjData(robot.model)
    heights = []
    for i in (0, int(np.searchsorted(r.time, s["fell_at_s"]))):
        mujoco.mj_setState(robot.model, d, r.state[i], mujoco.mjtState.mjSTATE_INTEGRATION)
        mujoco.mj_kinematics(robot.model, d)
        heights.append(d.xpos[robot.block_bodies].copy())
    x0 = heights[0][:, 0]
    drop = heights[0][:, 2] - heights[1][:, 2]
    assert drop[x0 < x0.mean()].mean() > drop[x0 > x0.mean()].mean() + 0.02
    assert r.com_pos[int(np.searchsorted(r.time, s["fell_at_s"])), 0] > r.com_pos[0, 0]  # while moving forward


def test_overrides_and_bad_config_message_without_traceback(tmp_path):
    res = RUNNER.invoke(
        app,
        [
            "run",
            "examples/paper_quadruped.toml",
            "--set",
            "gait.type=stand",
            "--set",
            "simulation.duration=0.2",
            "--out",
            str(tmp_path),
        ],
    )
    assert res.exit_code == 0, res.output
    assert legsim.load_config(tmp_path / "config.toml").gait.type == "stand"
    res = RUNNER.invoke(app, ["run", "examples/paper_quadruped.toml", "--set", "robot.legs.radius=-1"])
    assert res.exit_code == 2
    assert "error: invalid configuration" in res.output
    assert "robot.legs.radius: Input should be greater than or equal to 0.0001 (got -1)" in res.output
    assert "Traceback" not in res.output


def test_divergence_exit_code_and_files_kept(tmp_path):
    res = RUNNER.invoke(
        app,
        [
            "run",
            "examples/paper_quadruped.toml",
            "--out",
            str(tmp_path),
            "--set",
            "simulation.integrator=euler",
            "--set",
            "simulation.timestep=0.005",
            "--set",
            "simulation.record_interval=0.005",
            "--set",
            "robot.body.spine.stiffness=1e7",
            "--set",
            "ground.soil.normal_stiffness=1e4",
            "--set",
            "ground.soil.tangential_stiffness=1e4",
        ],
    )
    assert res.exit_code == 3
    assert "simulation diverged at t = " in res.output
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["status"] == "diverged" and not math.isnan(s["diverged_at_s"])


def test_config_command_prints_the_resolved_config():
    res = RUNNER.invoke(app, ["config", "examples/paper_quadruped.toml", "--set", "gait.trot.frequency=1.5"])
    assert res.exit_code == 0, res.output
    import tomllib

    data = tomllib.loads(res.output)
    assert data["gait"]["trot"]["frequency"] == 1.5
    assert data["ground"]["soil"]["normal_exponent"] == 0.9


def test_notebook_api_exports_resolve():
    import legsim

    for name in legsim.__all__:
        assert getattr(legsim, name) is not None, name
        assert name in dir(legsim), name
    assert (
        legsim.tune_gains.__module__ == "legsim.analysis.tune"
        and legsim.run_optimization.__module__ == "legsim.studies.optimize"
    )


def test_importing_the_cli_loads_neither_pydantic_nor_mujoco_nor_numba():
    """The CLI and ``import legsim`` stay cheap: heavy parts load with the first name that needs them."""
    import subprocess
    import sys

    code = "import sys, legsim.cli; print(sorted(m for m in ('pydantic', 'mujoco', 'numba') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
