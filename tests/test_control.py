"""The PID law, gain resolution, and the MuJoCo actuators that implement it."""

import mujoco
import numpy as np
import pytest

import legsim
from legsim.physics.control import JointController, pid_torque
from legsim.robots.actuators import JointGains, resolve_gains


def gains(n=2, **kw):
    base = dict(kp=100.0, kd=5.0, ki=0.0, torque_limit=np.inf, derivative_filter=0.0)
    base.update(kw)
    return JointGains(**{k: np.full(n, float(v)) for k, v in base.items()})


def test_pd_law_and_saturation():
    g = gains(kp=100.0, kd=5.0, torque_limit=20.0)
    tau = pid_torque(
        np.array([0.1, 1.0]), np.array([0.5, 0.0]), np.array([0.0, 0.0]), np.array([0.1, 0.0]), np.zeros(2), g
    )
    assert tau[0] == pytest.approx(100 * 0.1 + 5 * (0.5 - 0.1))
    assert tau[1] == 20.0  # 100 N m asked, limited


def test_integral_term():
    g = gains(kp=0.0, kd=0.0, ki=3.0)
    assert pid_torque(np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2), np.array([0.5, -1.0]), g).tolist() == [
        1.5,
        -3.0,
    ]


def test_gains_per_type_and_per_joint(make_config):
    cfg = make_config("control.joints.knee_3.kp=42", "control.hip.kd=7")
    g = resolve_gains(cfg.control, ["hip_1", "knee_1", "hip_3", "knee_3"])
    assert g.kp.tolist() == [600.0, 600.0, 600.0, 42.0]
    assert g.kd.tolist() == [7.0, 15.0, 7.0, 15.0]


def test_unknown_joint_override_is_named(make_config):
    cfg = make_config("control.joints.knee_9.kp=1")
    with pytest.raises(legsim.ConfigError, match="control.joints: unknown joint 'knee_9'; choose from: hip_1"):
        legsim.build_model(cfg)


@pytest.mark.parametrize("filtered", [False, True])
def test_mujoco_actuators_apply_the_pid_law(make_config, filtered):
    extra = ["control.hip.derivative_filter=0.01"] if filtered else []
    cfg = make_config("control.hip.torque_limit=30", "control.knee.ki=50", *extra)
    robot = legsim.build_model(cfg)
    m, d = robot.model, mujoco.MjData(robot.model)
    rng = np.random.default_rng(1)
    d.qpos[robot.joint_qpos] = rng.uniform(-0.5, 0.5, robot.n_joints)
    d.qvel[robot.joint_dof] = rng.uniform(-2, 2, robot.n_joints)
    ctl = JointController(robot.gains, m.opt.timestep)
    ctl.integral = rng.uniform(-0.1, 0.1, robot.n_joints)
    integral = ctl.integral.copy()
    q_ref, dq_ref = rng.uniform(-0.5, 0.5, robot.n_joints), rng.uniform(-1, 1, robot.n_joints)
    q, dq = d.qpos[robot.joint_qpos].copy(), d.qvel[robot.joint_dof].copy()
    d.ctrl[: robot.n_joints] = ctl.feedforward(q_ref, dq_ref, q, dq)
    mujoco.mj_forward(m, d)
    expected = pid_torque(q_ref, dq_ref, q, dq, integral, robot.gains, derivative=ctl.derivative if filtered else None)
    if filtered:  # knees are unfiltered: their derivative is the raw one
        raw = dq_ref - dq
        is_hip = np.array([n.startswith("hip") for n in robot.joint_names])
        expected = pid_torque(
            q_ref, dq_ref, q, dq, integral, robot.gains, derivative=np.where(is_hip, ctl.derivative, raw)
        )
    np.testing.assert_allclose(d.actuator_force[: robot.n_joints], expected, rtol=1e-12, atol=1e-9)
    assert np.abs(d.actuator_force[0 : robot.n_joints : 2]).max() <= 30.0


def test_derivative_filter_is_first_order_lowpass():
    g = gains(n=1, kp=0.0, kd=1.0, derivative_filter=0.1)
    ctl = JointController(g, 0.01)
    for _ in range(10):  # step input of error rate 1 rad/s
        ctl.feedforward(np.zeros(1), np.ones(1), np.zeros(1), np.zeros(1))
    alpha = 0.01 / 0.11
    assert ctl.derivative[0] == pytest.approx(1 - (1 - alpha) ** 10, rel=1e-12)
