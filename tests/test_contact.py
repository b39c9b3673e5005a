"""Soil contact you can publish: the law over each step, checked from the saved files.

Every check here recomputes something from the result's own files (states, forces,
anchors, velocities) with closed forms or MuJoCo's rigid-body model, not by calling
the code's contact kernel.
"""

import math

import mujoco
import numpy as np
import pytest
from typer.testing import CliRunner

import legsim
from legsim.cli import app
from legsim.soil import SoilParams, coulomb_bound, step_force, touchdown_point

STATE = mujoco.mjtState.mjSTATE_INTEGRATION
P = SoilParams(kx=1.2e6, bx=2.0e6, ky=1.2e6, by=2.0e6, m=0.9)


# -- the law over a step (pure) ---------------------------------------------------------

def test_touchdown_point_is_the_surface_crossing_of_the_step():
    pos = np.array([[0.0, 0.0, 1e-3]])
    vel = np.array([[0.5, 0.2, -2.0]])
    h = 1e-3
    sf = step_force(pos, vel, np.zeros((1, 2)), np.array([False]), P, h)
    # straight path from z = 1 mm to z = -1 mm: the crossing is half way
    np.testing.assert_allclose(sf.anchor[0], [0.25e-3, 0.1e-3], rtol=1e-12)
    np.testing.assert_allclose(touchdown_point(pos, pos + h * vel)[0], [0.25e-3, 0.1e-3], rtol=1e-12)
    # the spring is stretched only by the travel after the crossing
    end = pos[0] + h * vel[0]
    np.testing.assert_allclose(sf.force[0, :2], -P.kx * (end[:2] - sf.anchor[0]) - P.bx * vel[0, :2], rtol=1e-12)
    assert sf.force[0, 2] == pytest.approx(-P.ky * end[2], rel=1e-12)  # d = 0 at the start: no damping


def test_step_law_is_equations_1_and_2_at_the_end_of_the_step():
    pos = np.array([[0.1, 0.0, -2e-4]])
    vel = np.array([[0.01, -0.02, -0.03]])
    anchor = np.array([[0.099, 0.001]])
    h = 5e-4
    sf = step_force(pos, vel, anchor, np.array([True]), P, h)
    e = pos[0] + h * vel[0]
    assert sf.force[0, 0] == pytest.approx(-P.kx * (e[0] - 0.099) - P.bx * vel[0, 0], rel=1e-12)
    assert sf.force[0, 1] == pytest.approx(-P.kx * (e[1] - 0.001) - P.bx * vel[0, 1], rel=1e-12)
    assert sf.force[0, 2] == pytest.approx(-P.ky * e[2] - P.by * 2e-4**P.m * vel[0, 2], rel=1e-12)
    assert sf.damping[0, 2] == pytest.approx(P.by * 2e-4**P.m, rel=1e-12)


def test_a_lifting_foot_is_not_pulled_and_the_limits_hold():
    p = SoilParams(kx=1e6, bx=1e6, ky=1e6, by=1e7, m=1.0, t_limit=(-50.0, 40.0), n_limit=(0.0, 300.0))
    pos = np.array([[0, 0, -1e-4], [0, 0, -1e-3], [0, 0, -1e-4]])
    vel = np.array([[0.1, -0.1, 0.5], [0, 0, -1.0], [0, 0, 0.0]])
    sf = step_force(pos, vel, np.zeros((3, 2)), np.ones(3, bool), p, 1e-3)
    assert sf.force[0].tolist() == [-50.0, 40.0, 0.0]  # fast lift-off: no pull, tangential clipped
    assert sf.force[1, 2] == 300.0
    assert 0 < sf.force[2, 2] < 300


def test_coulomb_bound_projects_onto_the_cone_and_drags_the_anchor():
    t, slide = coulomb_bound(np.array([[30.0, 40.0], [3.0, 4.0]]), np.array([100.0, 100.0]), 0.2)
    np.testing.assert_allclose(t[0], [12.0, 16.0])
    assert slide.tolist() == [True, False] and t[1].tolist() == [3.0, 4.0]
    p = SoilParams(kx=1e6, bx=0.0, ky=1e6, by=0.0, m=1.0, friction=0.5)
    sf = step_force(np.array([[0.01, 0, -1e-4]]), np.zeros((1, 3)), np.zeros((1, 2)), np.array([True]), p, 1e-3)
    assert sf.sliding[0] and sf.force[0, 0] == pytest.approx(-0.5 * 100.0)
    # the anchor is dragged so that the spring alone is on the cone
    assert -p.kx * (0.01 - sf.next_anchor[0, 0]) == pytest.approx(-50.0)


# -- on the robot, from the saved files ------------------------------------------------

def recompute_law(r, p: SoilParams, h: float):
    """The soil force of each recorded step, from the file: positions, applied velocities, anchors."""
    n, L = r.time.size, r.foot_pos.shape[1]
    out = np.zeros((n, L, 3))
    anchor = r.foot_pos[0, :, :2].copy()
    inside = np.zeros(L, bool)
    for i in range(n):
        sf = step_force(r.foot_pos[i], r.foot_step_vel[i], anchor, inside, p, h)
        out[i] = sf.force
        # the stored point: what the file says the step used (checked against the rule below)
        anchor, inside = sf.next_anchor, sf.ends_inside
    return out


@pytest.mark.parametrize("m,limits", [
    (0.5, ()),
    (0.9, ("ground.soil.tangential_limit=[-100, 100]",)),
    (1.5, ("ground.soil.normal_limit=[0, 400]", "ground.soil.tangential_limit=[-60, 80]")),
])
def test_saturations_hold_on_the_force_that_acted_and_it_is_the_law(make_config, m, limits):
    cfg = make_config("simulation.duration=2", "simulation.record_interval=0.0005",
                      f"ground.soil.normal_exponent={m}", *limits)
    sim = legsim.Simulation(cfg)
    r = sim.run()
    assert r.status in ("ok", "fell"), r.summary["error"]
    p, h = sim.soil, cfg.simulation.timestep
    lo, hi = p.n_limit
    tlo, thi = p.t_limit
    for f in (r.foot_force_step, r.foot_force):
        assert f[..., 2].min() >= lo and f[..., 2].max() <= hi
        assert f[..., :2].min() >= tlo and f[..., :2].max() <= thi
    # the law recomputed from the file, at every exact step
    expected = recompute_law(r, p, h)
    exact = r.soil_exact
    assert exact.mean() > 0.99, r.summary["contact_inexact_steps"]
    scale = np.abs(expected).max()
    np.testing.assert_allclose(r.foot_force_step[exact], expected[exact], rtol=0, atol=1e-6 * scale)
    np.testing.assert_allclose(r.soil_damping[..., 2][r.contact],
                               (p.by * np.maximum(0, -r.foot_pos[..., 2]) ** p.m)[r.contact], rtol=1e-12)


def test_every_touchdown_starts_at_the_surface_with_the_spring_unstretched(make_config):
    cfg = make_config("simulation.duration=2", "simulation.record_interval=0.0005")
    r = legsim.simulate(cfg)
    h = cfg.simulation.timestep
    end = r.foot_pos + h * r.foot_step_vel
    fresh = r.contact[1:] & ~(end[:-1, :, 2] < 0)
    i, leg = np.nonzero(fresh)
    i = i + 1
    assert i.size > 10
    start, stop = r.foot_pos[i, leg], end[i, leg]
    above = start[:, 2] > 0
    frac = start[above, 2] / (start[above, 2] - stop[above, 2])
    crossing = start[above, :2] + frac[:, None] * (stop[above, :2] - start[above, :2])
    np.testing.assert_allclose(r.soil_anchor[i, leg][above], crossing, rtol=0, atol=1e-12)
    # over the touchdown step the spring is stretched at most by the travel after the crossing
    stretch = np.linalg.norm(stop[:, :2] - r.soil_anchor[i, leg], axis=1)
    travel = np.linalg.norm(stop[:, :2] - start[:, :2], axis=1)
    assert np.all(stretch <= travel + 1e-15)


def mechanical_energy(r, sim):
    """Kinetic + gravity + spine springs (MuJoCo) + soil springs + PD springs, J, at every sample."""
    m, robot, p = sim.robot.model, sim.robot, sim.soil
    d = mujoco.MjData(m)
    kp = robot.gains.kp
    out = []
    for i, s in enumerate(r.state):
        mujoco.mj_setState(m, d, s, STATE)
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_crb(m, d)
        mujoco.mj_energyPos(m, d)
        mujoco.mj_energyVel(m, d)
        feet = d.site_xpos[robot.foot_sites]
        inside = feet[:, 2] < 0
        soil = 0.5 * p.ky * feet[:, 2] ** 2 + 0.5 * p.kx * ((feet[:, :2] - r.soil_anchor[i]) ** 2).sum(axis=1)
        pd = 0.5 * (kp * (r.joint_angle[i] - r.joint_ref[i]) ** 2).sum()
        out.append(d.energy[0] + d.energy[1] + soil[inside].sum() + pd)
    return np.array(out)


def test_a_passive_drop_never_gains_energy(make_config):
    """Dropped from 2 cm onto the damped soil, joints held by PD springs: no step raises the energy."""
    cfg = make_config("gait.type=stand", "simulation.initial_clearance=0.02", "simulation.duration=0.4",
                      "simulation.record_interval=0.0005")
    sim = legsim.Simulation(cfg)
    r = sim.run()
    e = mechanical_energy(r, sim)
    assert r.contact.any(axis=0).all()  # every foot landed
    rise = np.diff(e)
    assert rise.max() <= 1e-9 * e[0], rise.max()
    assert e[-1] < e[0] - 1.0  # the impact dissipated energy


def test_coulomb_bound_slides_exactly_when_the_push_exceeds_mu_times_the_weight(make_config):
    mu = 0.4
    slides = {}
    for ratio in (0.9, 1.1):
        cfg = make_config("gait.type=stand", f"ground.soil.friction={mu}", "simulation.duration=0.6")
        sim = legsim.Simulation(cfg)
        weight = sim.robot.total_mass * 9.81
        block = sim.robot.block_bodies[0]

        def push(d, force=ratio * mu * weight):
            d.xfrc_applied[block, 0] = force
            return True

        r = sim.run(hook=push)
        t, x = r.time, r.com_pos[:, 0]
        late = t > 0.3
        acc = np.polyfit(t[late], x[late], 2)[0] * 2
        slides[ratio] = (r.slip[-1].sum(), acc)
        if ratio > 1:
            # on the cone all the feet together resist mu * weight: a = (P - mu W) / M
            assert acc == pytest.approx((ratio - 1) * mu * weight / sim.robot.total_mass, rel=0.03)
            tang = np.linalg.norm(r.foot_force[late, :, :2], axis=2)
            assert np.all(tang <= mu * r.foot_force[late, :, 2] * (1 + 1e-9) + 1e-9)
    assert slides[0.9][0] < 1e-5 and abs(slides[0.9][1]) < 1e-3
    assert slides[1.1][0] > 0.01


@pytest.mark.parametrize("interval", [0.001, 0.002, 0.005])
def test_impulses_from_the_file_balance_the_momentum(make_config, interval):
    """m (v_com[i+1] - v_com[i]) = interval * (sum of foot_force[i] - m g), from the saved files."""
    cfg = make_config("simulation.duration=2", f"simulation.record_interval={interval}")
    sim = legsim.Simulation(cfg)
    r = sim.run()
    m, d = sim.robot.model, mujoco.MjData(sim.robot.model)
    mass = r.summary["total_mass_kg"]
    momentum = []
    for s in r.state:
        mujoco.mj_setState(m, d, s, STATE)
        mujoco.mj_forward(m, d)
        mujoco.mj_subtreeVel(m, d)
        momentum.append(mass * d.subtree_linvel[0].copy())
    residual = np.diff(momentum, axis=0) - interval * (r.foot_force[:-1].sum(axis=1) - [0, 0, mass * 9.81])
    # what remains is kinematic: the centre-of-mass velocity is evaluated at a new configuration
    assert np.abs(residual).max() < 3e-3  # N s, per interval, any interval
    assert np.abs(residual.sum(axis=0)).max() < 1e-2  # N s over 2 s; the robot carries ~8 N s


def test_the_acted_torques_and_forces_close_the_equations_of_motion(make_config):
    """M(q_k) (v_k+1 - v_k)/h + c = J^T F_soil + tau_joint + spine springs at the end of the step."""
    cfg = make_config("simulation.duration=1", "simulation.record_interval=0.0005")
    sim = legsim.Simulation(cfg)
    r = sim.run()
    robot, m = sim.robot, sim.robot.model
    d = mujoco.MjData(m)
    h = m.opt.timestep
    jac = np.zeros((3, m.nv))
    spine = [m.joint(n).id for n in robot.spine_names]
    worst = 0.0
    for i in range(0, r.time.size - 1, 7):
        mujoco.mj_setState(m, d, r.state[i + 1], STATE)
        q1, v1 = d.qpos.copy(), d.qvel.copy()
        mujoco.mj_setState(m, d, r.state[i], STATE)
        mujoco.mj_forward(m, d)
        ma = np.zeros(m.nv)
        mujoco.mj_mulM(m, d, ma, (v1 - d.qvel) / h)
        f = np.zeros(m.nv)
        for leg, site in enumerate(robot.foot_sites):
            mujoco.mj_jacSite(m, d, jac, None, site)
            f += jac.T @ r.foot_force[i, leg]
        f[robot.joint_dof] += r.joint_torque[i]
        for j in spine:
            a, qa = m.jnt_dofadr[j], m.jnt_qposadr[j]
            f[a] += -m.jnt_stiffness[j] * q1[qa] - m.dof_damping[a] * v1[a]
        worst = max(worst, np.abs(ma + d.qfrc_bias - f).max())
    assert worst < 1e-4  # N or N m, against forces of 1e2-1e3


@pytest.mark.parametrize("k", ["1e7", "1e8", "1e9"])
def test_stiff_soils_are_refused_with_a_status_and_exit_code_of_their_own(make_config, tmp_path, k):
    cfg = make_config(f"ground.soil.normal_stiffness={k}", "gait.type=stand", "simulation.duration=1")
    r = legsim.simulate(cfg)
    assert r.status == "unresolved"
    assert "ground.soil.normal_stiffness" in r.summary["error"] and "simulation.timestep = 0.0005 s" in r.summary["error"]
    res = CliRunner().invoke(app, ["run", "examples/paper_quadruped.toml", "--out", str(tmp_path),
                                   "--set", f"ground.soil.normal_stiffness={k}"])
    assert res.exit_code == 5, res.output
    assert "too stiff" in res.output


def test_a_stiff_soil_run_anyway_does_not_drift(make_config):
    cfg = make_config("ground.soil.normal_stiffness=1e8", "gait.type=stand", "simulation.duration=2",
                      "simulation.resolution_check=false")
    r = legsim.simulate(cfg)
    assert r.status == "ok" and r.summary["soil_step_resolution"] > 1.2
    drift = np.linalg.norm(r.com_pos[-1, :2] - r.com_pos[0, :2])
    assert drift < 1e-3
    weight = r.summary["total_mass_kg"] * 9.81
    assert np.abs(r.foot_force[r.time > 1.5].sum(axis=1)[:, 2] - weight).max() < 1e-3 * weight


def test_energy_created_by_the_step_is_diverged_not_fell(make_config):
    """An explicit stiff spine under euler: a conservative system that gains energy."""
    cfg = make_config("simulation.integrator=euler", "simulation.timestep=0.002", "simulation.record_interval=0.002",
                      "robot.body.spine.stiffness=3e5", "robot.body.spine.damping=0", "gait.type=stand",
                      "ground.soil.normal_stiffness=2e4", "ground.soil.tangential_stiffness=2e4")
    r = legsim.simulate(cfg)
    assert r.status == "diverged", r.summary
    assert "energy" in r.summary["error"] or "velocities" in r.summary["error"]
    assert r.summary["energy_created_J"] > 0


def test_the_paper_trot_converges_in_the_time_step(make_config):
    figures = {}
    for dt in (0.0005, 0.000125):
        r = legsim.simulate(make_config("simulation.duration=2.5", f"simulation.timestep={dt}"))
        figures[dt] = r.summary
    for key in ("distance_m", "min_body_height_m"):
        assert figures[0.0005][key] == pytest.approx(figures[0.000125][key], rel=0.01), key
