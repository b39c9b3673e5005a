"""The auto integrator: implicitfast with folded stiffnesses where MuJoCo has no constraint, discrete
elsewhere; the same run as discrete's to round-off, the falls' figures to 0.1 %."""

import mujoco
import numpy as np
import pytest

import legsim
from legsim.physics.auto_integrator import fast_twin, folded_damping


def both(path, *over):
    """(discrete run, auto run) of a configuration."""
    runs = [
        legsim.simulate(legsim.load_config(path, ["simulation.progress=false", f"simulation.integrator={i}", *over]))
        for i in ("discrete", "auto")
    ]
    return runs[0], runs[1]


def test_the_twin_folds_each_stiffness_into_its_damper():
    cfg = legsim.load_config("examples/paper_quadruped.toml", ["simulation.integrator=auto"])
    m = legsim.build_model(cfg).model
    fast, why = fast_twin(m)
    h = m.opt.timestep
    assert why is None and fast.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_DISCRETE
    spine = m.jnt_stiffness > 0
    assert spine.any()
    dofs = m.jnt_dofadr[spine]
    np.testing.assert_array_equal(fast.dof_damping[dofs], m.dof_damping[dofs] + h * m.jnt_stiffness[spine])
    pd = m.actuator_biasprm[:, 1] != 0
    assert pd.sum() == legsim.build_model(cfg).n_joints
    np.testing.assert_array_equal(
        -fast.actuator_biasprm[pd, 2], folded_damping(-m.actuator_biasprm[pd, 2], -m.actuator_biasprm[pd, 1], h)
    )
    others = ~pd  # the soil actuators are left as they are
    np.testing.assert_array_equal(fast.actuator_biasprm[others], m.actuator_biasprm[others])


def test_a_tendon_stiffness_keeps_every_step_discrete():
    m = mujoco.MjModel.from_xml_string("""<mujoco><worldbody><body><joint name="a"/><geom size=".1"/></body>
        </worldbody><tendon><fixed stiffness="10"><joint joint="a" coef="1"/></fixed></tendon></mujoco>""")
    assert fast_twin(m) == (None, "tendon stiffness")


def test_auto_is_the_discrete_trot_to_round_off():
    """The trot touches nothing but the soil: every step implicitfast, and the same run (positions
    to 1e-9 m; forces to the contact's tolerance times the stiffness)."""
    a, b = both("examples/paper_quadruped.toml", "simulation.duration=3")
    assert b.summary["integrator_steps"] == {"implicitfast": a.summary["steps"] + 4, "discrete": 0}
    assert a.summary["integrator_steps"] == {"discrete": a.summary["steps"] + 4}
    np.testing.assert_allclose(b.state[:, 1:8], a.state[:, 1:8], rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.foot_force, a.foot_force, rtol=0, atol=1e-4)
    np.testing.assert_allclose(b.joint_torque, a.joint_torque, rtol=0, atol=1e-5)
    for key in ("distance_m", "peak_joint_torque_Nm", "min_body_height_m", "energy_per_distance_Jpm"):
        assert b.summary[key] == pytest.approx(a.summary[key], rel=1e-8), key


@pytest.mark.parametrize(
    "path, over",
    [
        ("examples/paper_quadruped_looptune.toml", ["simulation.duration=1.5"]),
        ("examples/terrain_rough.toml", ["simulation.duration=4"]),
        ("examples/terrain_steps.toml", ["simulation.duration=6"]),
    ],
)
def test_falls_under_auto_match_discrete(path, over):
    """A fall onto knees and blocks switches to discrete at the first contact: stable, and the fall
    and the walk to it as discrete's to 0.1 %."""
    a, b = both(path, *over)
    assert a.status == b.status == "fell"
    steps = b.summary["integrator_steps"]
    assert steps["implicitfast"] > 0 and steps["discrete"] > 0  # both were used
    assert b.summary["mujoco_warnings"] == {} and b.summary["energy_created_J"] <= 1e-6
    for key in ("fell_at_s", "distance_to_fall_m", "energy_per_distance_to_fall_Jpm", "peak_joint_torque_Nm"):
        assert b.summary[key] == pytest.approx(a.summary[key], rel=1e-3), key


def test_auto_on_an_imported_robot():
    a, b = both("examples/mjcf_quadruped.toml", "simulation.duration=2")
    assert b.status == a.status == "ok" and b.summary["integrator_steps"]["implicitfast"] > 0
    np.testing.assert_allclose(b.state[:, 1:8], a.state[:, 1:8], rtol=0, atol=1e-8)


def test_the_engine_reads_mujocos_constraint_count():
    """The auto integrator's switch reads mjData.nefc through a view: it is MuJoCo's count."""
    from legsim.physics.native import constraint_count

    m = mujoco.MjModel.from_xml_string("""<mujoco><worldbody><geom type="plane" size="1 1 .1"/>
        <body pos="0 0 .3"><freejoint/><geom type="sphere" size=".1"/></body></worldbody></mujoco>""")
    d = mujoco.MjData(m)
    view = constraint_count(d)
    mujoco.mj_forward(m, d)
    assert view[0] == d.nefc == 0
    d.qpos[2] = 0.09  # the sphere 1 cm into the plane: a contact
    mujoco.mj_forward(m, d)
    assert view[0] == d.nefc > 0
