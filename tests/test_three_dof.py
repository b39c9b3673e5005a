"""Three-joint legs on the built-in robots: hip abduction about +x, hip flexion, knee."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

import legsim
from legsim.gaits.cpg import cpg_gait
from legsim.robots.kinematics import LegGeometry, forward_3d, inverse_3d, joint_rates_3d, leg_joint_names

GEOM = LegGeometry(0.2, 0.2, "forward")


def config(*overrides):
    return legsim.load_config(None, ["simulation.progress=false", "robot.legs.dof=3", *overrides])


def test_three_joint_legs_add_joints_but_no_mass():
    two = legsim.build_model(legsim.load_config(None))
    three = legsim.build_model(config())
    assert three.total_mass == pytest.approx(two.total_mass, abs=1e-12)
    assert three.joint_names == leg_joint_names(4, 3) and three.dof == 3
    assert three.model.nv == two.model.nv + 4


def test_the_model_is_the_closed_form_kinematics():
    """MuJoCo's foot position relative to the hip, in the trunk's frame, is forward_3d."""
    robot = legsim.build_model(config("robot.body.layout=rigid"))
    m = robot.model
    d = mujoco.MjData(m)
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = rng.uniform(-1.0, 1.0, robot.n_joints)
        d.qpos[robot.joint_qpos] = q
        mujoco.mj_kinematics(m, d)
        R = d.xmat[robot.block_bodies[0]].reshape(3, 3)
        for leg in range(4):
            hip = d.xanchor[m.joint(f"hip_{leg + 1}").id]
            rel = (d.site_xpos[robot.foot_sites[leg]] - hip) @ R
            np.testing.assert_allclose(rel, forward_3d(GEOM, *q[3 * leg : 3 * leg + 3]), atol=1e-12)


def test_inverse_and_rates_invert_the_forward_kinematics():
    rng = np.random.default_rng(1)
    # feet below the hip (the inverse turns the leg's plane so that the foot is under the hip)
    a, h, k = rng.uniform(-0.5, 0.5, 50), rng.uniform(-0.6, 0.6, 50), rng.uniform(-1.5, -0.1, 50)
    x, y, z = forward_3d(GEOM, a, h, k)
    np.testing.assert_allclose(np.array(inverse_3d(GEOM, x, y, z)), np.array([a, h, k]), atol=1e-10)
    v = rng.normal(size=(3, 50))
    dq = np.array(joint_rates_3d(GEOM, a, h, k, *v))
    eps = 1e-7
    p1 = np.array(forward_3d(GEOM, a + eps * dq[0], h + eps * dq[1], k + eps * dq[2]))
    np.testing.assert_allclose((p1 - np.array([x, y, z])) / eps, v, atol=1e-5)


def test_cpg_foot_output_puts_each_foot_at_its_3d_target():
    cfg = config("gait.type=cpg", "gait.cpg.stance_width=0.03")
    gait = cpg_gait(cfg)
    t = np.arange(0, 3, cfg.simulation.timestep)
    q, dq = gait.reference(t)
    for leg in range(4):
        x, y, z = forward_3d(GEOM, *q[:, 3 * leg : 3 * leg + 3].T)
        np.testing.assert_allclose(y, 0.03 if leg % 2 == 0 else -0.03, atol=1e-12)  # outward
        assert (z < -0.2).all()
    # the rates are the angles' derivative
    np.testing.assert_allclose(np.gradient(q, t, axis=0)[5:-5], dq[5:-5], atol=0.01 * np.abs(dq).max())


def test_a_three_joint_robot_trots_with_its_feet_outward():
    cfg = config("gait.type=cpg", "gait.cpg.stance_width=0.03", "simulation.duration=6")
    r = legsim.simulate(cfg)
    s = r.summary
    assert s["status"] == "ok" and not s["fell"] and s["distance_m"] > 0.8
    assert s["phase_lag_error"] < 0.08
    # in stance the feet stand 3 cm outward of their hips, measured from the saved positions
    feet, hips, on = r.signals["foot_pos"], r.signals["hip_pos"], r.signals["contact"]
    late = r.signals["time"] > 2.0
    for leg in range(4):
        side = 1.0 if leg % 2 == 0 else -1.0
        lateral = side * (feet[:, leg, 1] - hips[:, leg, 1])[late & on[:, leg]]
        assert abs(lateral.mean() - 0.03) < 0.006


def test_joint_output_and_gaits_hold_the_abduction():
    for gait in ("stand", "trot"):
        g = legsim.make_gait(config(f"gait.type={gait}", "gait.posture.abduction=0.1"), leg_joint_names(4, 3))
        q, dq = g.reference(np.linspace(0, 2, 50))
        np.testing.assert_array_equal(q[:, 0::3], 0.1)
        np.testing.assert_array_equal(dq[:, 0::3], 0.0)
    g = cpg_gait(config("gait.type=cpg", "gait.cpg.output=joint", "gait.posture.abduction=-0.05"))
    q, _ = g.reference(np.linspace(0, 2, 50))
    np.testing.assert_array_equal(q[:, 0::3], -0.05)


def test_gait_tables_take_abduction_columns(tmp_path):
    f = tmp_path / "g.csv"
    f.write_text("time,abd_1,hip_1,knee_1\n0,0.1,0.5,-1.0\n1,0.2,0.6,-1.1\n")
    cfg = config(
        "gait.type=table",
        f'gait.table.file="{f}"',
        'gait.table.copy_legs={leg_2 = "leg_1", leg_3 = "leg_1", leg_4 = "leg_1"}',
    )
    g = legsim.make_gait(cfg, leg_joint_names(4, 3))
    q, _ = g.reference(np.array([0.5]))
    np.testing.assert_allclose(q[0], [0.15, 0.55, -1.05] * 4)


def test_a_lateral_target_needs_three_joint_legs():
    with pytest.raises(legsim.ConfigError, match="stance_width.*three-joint legs"):
        cpg_gait(legsim.load_config(None, ["gait.type=cpg", "gait.cpg.stance_width=0.02"]))
