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
import legsim.physics.contact
from legsim.cli import app
from legsim.physics.contact import MAX_ITERATIONS, SoilContact, box_qp
from legsim.physics.soil import SoilParams, coulomb_bound, step_force, touchdown_point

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


def test_with_a_saturation_a_sliding_force_keeps_the_spring_and_dampers_direction():
    """The saturated trial decides whether a foot slides; a sliding foot carries the trial before
    its saturations returned onto the cone (its direction), each component clipped to the
    saturation only where the cone reaches past it."""
    raw = np.array([[1000.0, 100.0], [1000.0, 10.0], [1000.0, 400.0]])
    saturated = np.clip(raw, -300.0, 300.0)
    t, slide = coulomb_bound(saturated, np.array([100.0, 700.0, 700.0]), 0.5, raw, (-300.0, 300.0))
    assert slide.tolist() == [True, False, True]
    np.testing.assert_allclose(t[0], 50.0 * raw[0] / np.hypot(*raw[0]), rtol=1e-15)  # on the cone, turned back
    assert t[1].tolist() == [300.0, 10.0]  # (300.17 N inside a cone of 350 N: it sticks, saturated)
    returned = 350.0 * raw[2] / np.hypot(*raw[2])  # (325.0, 130.0): x beyond the saturation
    np.testing.assert_allclose(t[2], [300.0, returned[1]], rtol=1e-15)
    # without a saturation the rule is the radial return of the trial
    np.testing.assert_allclose(coulomb_bound(raw[:1], np.array([100.0]), 0.5)[0], t[:1], rtol=1e-15)


# -- on the robot, from the saved files ------------------------------------------------


def recompute_law(r, p: SoilParams, h: float, moved=None):
    """The soil force of each recorded step, from the file: positions, applied velocities, anchors.
    ``moved`` (n - 1, L): on terrain, the feet whose soil frame moved between two steps (they start
    afresh in the new frame, :func:`legsim.physics.contact.leave_soil`)."""
    n, L = r.time.size, r.foot_pos.shape[1]
    out = np.zeros((n, L, 3))
    anchor = r.foot_pos[0, :, :2].copy()
    inside = np.zeros(L, bool)
    for i in range(n):
        if moved is not None and i > 0:
            inside = inside & ~moved[i - 1]
        sf = step_force(r.foot_pos[i], r.foot_step_vel[i], anchor, inside, p, h)
        out[i] = sf.force
        # the stored point: what the file says the step used (checked against the rule below)
        anchor, inside = sf.next_anchor, sf.ends_inside
    return out


def momentum_residual(result, cfg) -> np.ndarray:
    """(n - 1, 3) N s: each interval's change of the centre of mass's momentum (MuJoCo's kinematics of
    the saved states) less the soil's and gravity's impulse over it (the saved mean forces)."""
    robot = legsim.build_model(cfg)
    m, d = robot.model, mujoco.MjData(robot.model)
    momentum = []
    for s in result.state:
        mujoco.mj_setState(m, d, s, mujoco.mjtState.mjSTATE_INTEGRATION)
        mujoco.mj_forward(m, d)
        mujoco.mj_subtreeVel(m, d)
        momentum.append(robot.total_mass * d.subtree_linvel[0].copy())
    h = cfg.simulation.record_interval
    gravity = [0, 0, robot.total_mass * cfg.simulation.gravity]
    return np.diff(momentum, axis=0) - h * (result.foot_force[:-1].sum(axis=1) - gravity)


def free_body_balance(result, cfg) -> np.ndarray:
    """(n - 1, 3) N s: the discrete momentum balance MuJoCo integrates, from the saved states and
    forces of a run recorded at every step: the free joint's translation rows of
    ``M(q_k) (v_k+1 - v_k) - h (sum of foot_force[k] - qfrc_bias(q_k, v_k))``, MuJoCo's mass
    matrix and bias (gravity, Coriolis) of the saved state. Zero to rounding when every external
    force that acted is in the file; unlike :func:`momentum_residual` it has no kinematic
    remainder (the centre of mass's velocity at a new configuration), which grows with how much
    the velocities change in a step (a fast touchdown)."""
    robot = legsim.build_model(cfg)
    m, d = robot.model, mujoco.MjData(robot.model)
    mass = np.zeros((m.nv, m.nv))
    rows, vel, bias = [], [], []
    for s in result.state:
        mujoco.mj_setState(m, d, s, mujoco.mjtState.mjSTATE_INTEGRATION)
        mujoco.mj_forward(m, d)
        mujoco.mj_fullM(m, d, mass)
        rows.append(mass[0:3].copy())
        vel.append(d.qvel.copy())
        bias.append(d.qfrc_bias[0:3].copy())
    rows, vel, bias = np.array(rows), np.array(vel), np.array(bias)
    h = cfg.simulation.timestep
    change = np.einsum("kij,kj->ki", rows[:-1], vel[1:] - vel[:-1])
    return change - h * (result.foot_force[:-1].sum(axis=1) - bias[:-1])


def assert_the_files_show_the_law(directory):
    """A run saved in ``directory`` with one sample per step: every step's soil force is the law
    recomputed from its files (or zero for a foot held free above the surface at a touchdown).
    Returns (result, resolved config, (n, L) where the force is the law)."""
    r = legsim.Result.load(directory)
    cfg = legsim.load_config(directory / "config.toml")
    f = r.foot_force_step
    expected = recompute_law(r, legsim.SoilParams.from_config(cfg.ground.soil), cfg.simulation.timestep)
    obeys = (np.abs(f - expected) <= 1e-6 * np.abs(expected).max()).all(axis=2)
    held_free = (np.abs(f).max(axis=2) == 0) & (r.foot_pos[..., 2] >= 0)
    assert np.all(obeys | held_free)
    return r, cfg, obeys


def assert_status_follows_the_unresolved_impulse(r):
    """Where the contact missed the law by more than UNRESOLVED_SHARE of the weight's impulse, the run says so."""
    from legsim.physics.simulation import UNRESOLVED_SHARE

    s = r.summary
    limit = UNRESOLVED_SHARE * s["total_mass_kg"] * 9.81 * s["duration_s"]
    if s["contact_unresolved_impulse_Ns"] > limit:  # (a run that also diverged says both)
        assert r.status in ("unresolved", "diverged") and "could not match the law" in s["error"]
    else:
        assert r.status in ("ok", "fell"), s["error"]


@pytest.mark.parametrize(
    "m,limits",
    [
        (0.5, ()),
        (0.9, ("ground.soil.tangential_limit=[-100, 100]",)),
        (1.5, ("ground.soil.normal_limit=[0, 400]", "ground.soil.tangential_limit=[-60, 80]")),
    ],
)
def test_saturations_hold_on_the_force_that_acted_and_it_is_the_law(make_config, m, limits):
    cfg = make_config(
        "simulation.duration=2", "simulation.record_interval=0.0005", f"ground.soil.normal_exponent={m}", *limits
    )
    sim = legsim.Simulation(cfg)
    r = sim.run()
    assert_status_follows_the_unresolved_impulse(r)
    p, h = sim.soil, cfg.simulation.timestep
    lo, hi = p.n_limit
    tlo, thi = p.t_limit
    for f in (r.foot_force_step, r.foot_force):
        assert f[..., 2].min() >= lo and f[..., 2].max() <= hi
        assert f[..., :2].min() >= tlo and f[..., :2].max() <= thi
    # the law recomputed from the file: every foot at every step either obeys it, or is a foot
    # above the soil held free for the step (no consistent contact flag, see legsim.physics.contact)
    expected = recompute_law(r, p, h)
    scale = np.abs(expected).max()
    close = np.abs(r.foot_force_step - expected) <= 1e-6 * scale
    obeys = close.all(axis=2)
    held_free = (np.abs(r.foot_force_step).max(axis=2) == 0) & (r.foot_pos[..., 2] >= 0)
    assert np.all(obeys | held_free)
    assert np.array_equal(~r.soil_exact, ~obeys.all(axis=1))
    assert r.soil_exact.mean() > 0.9, r.summary["contact_inexact_steps"]
    assert r.summary["contact_unresolved_impulse_Ns"] == 0.0
    np.testing.assert_allclose(
        r.soil_damping[..., 2][r.contact], (p.by * np.maximum(0, -r.foot_pos[..., 2]) ** p.m)[r.contact], rtol=1e-12
    )


def test_every_touchdown_starts_at_the_surface_with_the_spring_unstretched(make_config):
    cfg = make_config("simulation.duration=2", "simulation.record_interval=0.0005")
    r = legsim.simulate(cfg)
    h = cfg.simulation.timestep
    end = r.foot_pos + h * r.foot_step_vel
    first = r.contact[1:] & ~r.contact[:-1]  # the first step of each contact
    i, leg = np.nonzero(first)
    i = i + 1
    assert i.size > 20
    # the surface is crossed in this step's path, or in the previous one's (a foot held free
    # for a step, see legsim.physics.contact, that ended inside)
    here = r.foot_pos[i, leg, 2] > 0
    k = np.where(here, i, i - 1)
    start, stop = r.foot_pos[k, leg], end[k, leg]
    assert np.all(start[:, 2] > 0) and np.all(stop[:, 2] < 0)
    frac = start[:, 2] / (start[:, 2] - stop[:, 2])
    crossing = start[:, :2] + frac[:, None] * (stop[:, :2] - start[:, :2])
    np.testing.assert_allclose(r.soil_anchor[i, leg], crossing, rtol=0, atol=1e-12)
    start, stop = r.foot_pos[i, leg], end[i, leg]
    # over the touchdown step the spring is stretched at most by the travel since the crossing
    stretch = np.linalg.norm(stop[:, :2] - r.soil_anchor[i, leg], axis=1)
    travel = np.linalg.norm(stop[:, :2] - r.foot_pos[k, leg, :2], axis=1)
    assert np.all(stretch <= travel + 1e-12)
    assert np.median(stretch) < 1e-4  # m (the old one-step-late anchor: 375 N / K_x = 3e-4 m)


def mechanical_energy(r, sim):
    """Kinetic + gravity + spine springs (MuJoCo) + soil springs + PD springs, J, at every sample
    (:func:`legsim.analysis.validation.mechanical_energy`)."""
    from legsim.analysis.validation import mechanical_energy as energy

    return energy(r, sim.config, sim.robot)


def test_a_passive_drop_never_gains_energy(make_config):
    """Dropped from 2 cm onto the damped soil, joints held by PD springs: no step raises the energy."""
    cfg = make_config(
        "gait.type=stand",
        "simulation.initial_clearance=0.02",
        "simulation.duration=0.4",
        "simulation.record_interval=0.0005",
    )
    sim = legsim.Simulation(cfg)
    r = sim.run()
    e = mechanical_energy(r, sim)
    assert r.contact.any(axis=0).all()  # every foot landed
    rise = np.diff(e)
    assert rise.max() <= 1e-9 * e[0], rise.max()
    assert e[-1] < e[0] - 1.0  # the impact dissipated energy


def block_on_soil(mass: float, h: float):
    """A point mass on three slide joints with the soil actuators legsim's model uses (one foot)."""
    spec = mujoco.MjSpec()
    spec.option.timestep = h
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_DISCRETE
    spec.option.tolerance = 1e-11
    world = spec.worldbody
    world.add_site(name="world_origin")
    body = world.add_body(name="block", pos=[0, 0, 0])
    for k, axis in enumerate(([1, 0, 0], [0, 1, 0], [0, 0, 1])):
        body.add_joint(name=f"slide_{k}", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=axis)
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.01, 0, 0], mass=mass, contype=0, conaffinity=0)
    body.add_site(name="foot")
    for kind in ("spring", "damper"):
        for k in range(3):
            gear = np.zeros(6)
            gear[k] = 1.0
            act = spec.add_actuator(
                name=f"{kind}_{k}", target="foot", refsite="world_origin", trntype=mujoco.mjtTrn.mjTRN_SITE
            )
            act.gear = gear
            gp = np.zeros(10)
            if kind == "spring":
                gp[0] = 1.0
            else:
                act.gaintype = mujoco.mjtGain.mjGAIN_AFFINE
                gp[2] = -1.0
            act.gainprm = gp
    return spec.compile()


def push_block(p: SoilParams, mass: float, push: float, seconds: float, h: float = 5e-4):
    """Step the block with the contact kernel; returns (time, x, force (n, 3)) after it settles."""
    m = block_on_soil(mass, h)
    d = mujoco.MjData(m)
    d.qpos[2] = -mass * 9.81 / p.ky  # settled depth
    mujoco.mj_forward(m, d)
    soil = SoilContact(m, d, 0, 1, p, position_weight=1.0, implicit=True)
    saved = np.zeros(mujoco.mj_stateSize(m, STATE))
    t, x, f, slip = [], [], [], []
    for _ in range(int(seconds / h)):
        mujoco.mj_step1(m, d)
        soil.begin()
        d.qfrc_applied[0] = push if d.time >= 0.1 else 0.0
        mujoco.mj_getState(m, d, saved, STATE)
        mujoco.mj_step2(m, d)
        for _ in range(MAX_ITERATIONS):
            if soil.retry(soil.applied_velocity()):
                break
            mujoco.mj_setState(m, d, saved, STATE)
            mujoco.mj_step1(m, d)
            soil.rewrite()
            mujoco.mj_step2(m, d)
        soil.accept(soil.applied_velocity())
        t.append(d.time)
        x.append(d.qpos[0])
        f.append(list(soil.force))
        slip.append(soil.slip[0])
    return np.array(t), np.array(x), np.array(f), np.array(slip)


@pytest.mark.parametrize("damping", [2e6, 1e3])
def test_coulomb_bound_slides_when_and_only_when_the_push_exceeds_mu_f_n(damping):
    mu, mass = 0.5, 10.0
    p = SoilParams(kx=1.2e6, bx=damping, ky=1.2e6, by=2e6, m=0.9, friction=mu)
    weight = mass * 9.81
    for ratio in (0.95, 1.05):
        push = ratio * mu * weight
        t, x, f, slip = push_block(p, mass, push, 0.6)
        late = t > 0.3
        acc = np.polyfit(t[late], x[late], 2)[0] * 2
        tangential = np.hypot(f[:, 0], f[:, 1])
        assert np.all(tangential <= mu * f[:, 2] * (1 + 1e-6) + 1e-5)  # never outside the cone
        if ratio < 1:
            # stuck once the push's transient has passed: the spring (and its damper) hold it
            assert slip[late][-1] == slip[late][0]
            assert np.ptp(x[late]) <= push / p.kx
        else:
            # on the cone: a = (P - mu m g) / m
            assert acc == pytest.approx((ratio - 1) * mu * 9.81, rel=0.01)
            np.testing.assert_allclose(tangential[late], mu * f[late, 2], rtol=2e-3)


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


def test_the_acted_torques_and_forces_close_the_equations_of_motion(make_config, tmp_path):
    """M(q_k) (v_k+1 - v_k)/h + c = J^T F_soil + tau_joint + spine springs at the end of the step, at every
    step of a saved run (legsim.analysis.validation.check_equations_of_motion, which legsim validate runs)."""
    from legsim.analysis.validation import check_equations_of_motion

    cfg = make_config("simulation.duration=1", "simulation.record_interval=0.0005")
    legsim.simulate(cfg).save(tmp_path / "run")
    case = check_equations_of_motion(tmp_path / "run")
    assert case.passed and case.measured < 1e-4  # N or N m, against forces of 1e2-1e3


@pytest.mark.parametrize("k", ["1e7", "1e8", "1e9"])
def test_stiff_soils_are_refused_with_a_status_and_exit_code_of_their_own(make_config, tmp_path, k):
    for dt in ("0.0005", "0.001"):
        cfg = make_config(
            f"ground.soil.normal_stiffness={k}", "gait.type=stand", "simulation.duration=1", f"simulation.timestep={dt}"
        )
        r = legsim.simulate(cfg)
        assert r.status == "unresolved"
        assert "ground.soil.normal_stiffness" in r.summary["error"]
        assert f"simulation.timestep = {dt} s" in r.summary["error"]
    res = CliRunner().invoke(
        app,
        ["run", "examples/paper_quadruped.toml", "--out", str(tmp_path), "--set", f"ground.soil.normal_stiffness={k}"],
    )
    assert res.exit_code == 5, res.output
    assert "too stiff" in res.output


def test_the_sample_refusal_in_the_docs_is_what_the_program_prints(make_config):
    """docs/contact.md quotes the refusal of a 1e7 N/m soil: the same words and figures as a run gives."""
    from pathlib import Path

    doc = (Path(__file__).parent.parent / "docs" / "contact.md").read_text()
    quoted = [
        line.strip() for line in doc.splitlines() if line.strip().startswith("error: ground.soil.normal_stiffness")
    ]
    r = legsim.simulate(make_config("ground.soil.normal_stiffness=1e7", "simulation.duration=0.1"))
    assert r.status == "unresolved"
    assert quoted == [f"error: {r.summary['error']}"]


def test_the_resolution_limit_refuses_the_stiffness_the_sweep_found_unresolved(make_config):
    """benchmarks/resolution_sweep.py: the paper's soil at 0.5 ms (omega h 1.001) is accepted, 1.23e6 N/m
    (omega h 1.013, peak torque 11 % off the 1/8 step) is refused."""
    ok = legsim.simulate(make_config("simulation.duration=0.05"))
    assert ok.status == "ok" and ok.summary["soil_step_resolution"] == pytest.approx(1.001, abs=5e-4)
    stiff = legsim.simulate(
        make_config(
            "simulation.duration=0.05", "ground.soil.normal_stiffness=1.23e6", "ground.soil.tangential_stiffness=1.23e6"
        )
    )
    assert stiff.status == "unresolved" and "omega * timestep = 1.01 > 1.005" in stiff.summary["error"]


def test_rft_drag_is_a_damper_not_a_stiffness_to_the_resolution_check(make_config):
    """RFT's drag, regularised below rft_speed, is a damper (N s/m): a small rft_speed is no stiff spring
    (it was refused as "tangential stiffness 2.78e7 N/m"); the check takes the elastic line only."""
    r = legsim.simulate(
        make_config(
            "ground.soil.law=rft",
            "ground.soil.rft_zeta=2e7",
            "ground.soil.rft_speed=1e-6",
            "ground.soil.normal_damping=0",
            "ground.soil.tangential_damping=0",
            "gait.type=stand",
            "simulation.duration=0.5",
        )
    )
    assert r.status == "ok", r.summary.get("error")
    params = SoilParams.from_config(legsim.load_config(None, ["ground.soil.law=rft"]).ground.soil)
    area, ku = math.pi * 0.02**2, 5e7
    assert params.stiffness(100.0) == (area * ku, 0.0)


def test_a_stiff_soil_run_anyway_does_not_drift(make_config):
    cfg = make_config(
        "ground.soil.normal_stiffness=1e8",
        "gait.type=stand",
        "simulation.duration=2",
        "simulation.resolution_check=false",
    )
    r = legsim.simulate(cfg)
    assert r.status == "ok" and r.summary["soil_step_resolution"] > 1.2
    drift = np.linalg.norm(r.com_pos[-1, :2] - r.com_pos[0, :2])
    assert drift < 5e-3  # m in 2 s (the explicit law drifted 0.33 m in 7 s)
    weight = r.summary["total_mass_kg"] * 9.81
    assert np.abs(r.foot_force[r.time > 1.5].sum(axis=1)[:, 2] - weight).max() < 1e-3 * weight


def test_energy_created_by_the_step_is_diverged_not_fell(make_config):
    """An explicit stiff spine under euler: a conservative system that gains energy."""
    cfg = make_config(
        "simulation.integrator=euler",
        "simulation.timestep=0.002",
        "simulation.record_interval=0.002",
        "robot.body.spine.stiffness=3e5",
        "robot.body.spine.damping=0",
        "gait.type=stand",
        "ground.soil.normal_stiffness=2e4",
        "ground.soil.tangential_stiffness=2e4",
    )
    r = legsim.simulate(cfg)
    assert r.status == "diverged", r.summary
    assert "the mechanical energy rose" in r.summary["error"] and "the step creates energy" in r.summary["error"]
    assert r.summary["energy_created_J"] > 0


def test_the_paper_trot_converges_in_the_time_step(make_config):
    figures = {}
    for dt in (0.0005, 0.000125):
        r = legsim.simulate(make_config("simulation.duration=2.5", f"simulation.timestep={dt}"))
        figures[dt] = r.summary
    for key in ("distance_m", "min_body_height_m"):
        assert figures[0.0005][key] == pytest.approx(figures[0.000125][key], rel=0.01), key


SIXTEEN_LEGS = (
    "robot.body.layout=chain",
    "robot.body.n_blocks=8",
    "robot.legs.n_legs=16",
    "gait.type=cpg",
    "simulation.duration=0.1",
)


def test_a_step_solve_that_does_not_converge_is_not_ok(make_config):
    """16 legs with MuJoCo's default solver budget (100 iterations): the discrete step's
    effective-metric solve runs out and MuJoCo warns at every step; the run says so."""
    cfg = make_config(*SIXTEEN_LEGS, "simulation.integrator=discrete")  # (auto steps these by implicitfast)
    robot = legsim.build_model(cfg)
    robot.model.opt.iterations = 100
    r = legsim.simulate(cfg, robot)
    assert r.summary["mujoco_warnings"].get("mjWARN_INERTIA", 0) > 0
    assert r.status == "unresolved" and "did not converge" in r.summary["error"]


def test_contacts_mujoco_dropped_make_the_run_unresolved(make_config):
    """MuJoCo's CONTACTFULL / CNSTRFULL (its arena full, contacts dropped) are never an "ok" run. A model
    that small dies in MuJoCo before it warns, so the counter is raised from a hook, as MuJoCo would."""
    cfg = make_config("simulation.duration=0.2")
    for name in ("mjWARN_CONTACTFULL", "mjWARN_CNSTRFULL"):

        def hook(d, name=name):
            if d.time > 0.1:
                d.warning[int(getattr(mujoco.mjtWarning, name))].number += 1

        r = legsim.Simulation(cfg).run(hook)
        assert r.status == "unresolved" and name in r.summary["error"] and "dropped" in r.summary["error"]


def test_sixteen_legs_step_without_solver_warnings(make_config):
    r = legsim.simulate(make_config(*SIXTEEN_LEGS))
    assert r.summary["mujoco_warnings"] == {} and r.status == "ok"


def test_with_the_coulomb_bound_the_trot_obeys_the_law_from_the_file(make_config):
    """Sliding feet: the trial force returned onto the cone (within SLIDE_TOL below it); the rest exact."""
    cfg = make_config("simulation.duration=1.5", "simulation.record_interval=0.0005", "ground.soil.friction=0.5")
    sim = legsim.Simulation(cfg)
    r = sim.run()
    assert r.status == "ok", r.summary["error"]
    assert_the_coulomb_law(r, sim.soil, cfg.simulation.timestep, slides=100)


def assert_the_coulomb_law(r, p: SoilParams, h: float, slides: int = 0, moved=None, carried=None) -> None:
    """Every step of a run sampled at every step, with the Coulomb bound ``p.friction``, from its
    files: each step's law recomputed at its saved start, applied velocity and the anchor the file
    says it used. Never a force outside the cone; a sliding foot's on it (within SLIDE_TOL below,
    in the law's direction); the rest the law (a foot held free above the surface at a touchdown
    excepted, as in :func:`assert_the_files_show_the_law`); and the anchor a foot in the soil
    carries into the next step is where the law's drag left it (to SLIDE_TOL of the spring's
    stretch, the room a sliding force has below the cone). At least ``slides`` sliding steps.
    ``moved`` (n - 1, L): on terrain, the feet whose soil frame moved between two steps (a foot
    that slid off a riser's face or tread starts afresh in its new frame: its anchor is new);
    ``carried`` (n - 1, L): the feet whose frame moved with their contact carried over (a foot
    sliding on a height field: it stays in the soil, its anchor the same world point in the new
    frame, so the drag's anchor is not compared across that step)."""
    from legsim.physics.contact import ATOL, RTOL, SLIDE_TOL

    n, L = r.time.size, r.foot_pos.shape[1]
    expected, dragged, inside = np.zeros((n, L, 3)), np.zeros((n, L, 2)), np.zeros((n, L), bool)
    moved = np.zeros((n - 1, L), bool) if moved is None else moved
    carried = np.zeros((n - 1, L), bool) if carried is None else carried
    was = np.zeros(L, bool)
    for i in range(n):
        if i > 0:
            was = was & ~moved[i - 1]
        sf = step_force(r.foot_pos[i], r.foot_step_vel[i], r.soil_anchor[i], was, p, h)
        expected[i], dragged[i], inside[i] = sf.force, sf.next_anchor, sf.ends_inside
        was = sf.ends_inside
    f = r.foot_force_step
    size, cap = np.hypot(f[..., 0], f[..., 1]), np.hypot(expected[..., 0], expected[..., 1])
    assert np.all(size <= p.friction * f[..., 2] * (1 + 1e-6) + 1e-5)  # never outside the cone
    exact = r.soil_exact[:, None] & np.ones(L, bool)
    held_free = (np.abs(f).max(axis=2) == 0) & (r.foot_pos[..., 2] >= 0)
    slide = r.sliding & exact & (cap > 1e-3)  # (a foot with no normal force has none)
    assert slide.sum() >= slides
    assert np.all(size[slide] >= (1 - SLIDE_TOL) * cap[slide] - 1e-5)
    # in the law's direction: the acted force against the law's scaled to its size, to the
    # contact's tolerance (a unit vector 1e-5 off is 1e-6 N on a foot bearing 0.07 N)
    along = expected[..., :2][slide] * (size[slide] / cap[slide])[:, None]
    assert np.all(np.abs(f[..., :2][slide] - along) <= ATOL + RTOL * np.abs(along) + 1e-9)
    stick = ~r.sliding & exact
    np.testing.assert_allclose(f[stick], expected[stick], rtol=0, atol=1e-3)
    normal = exact & ~held_free
    np.testing.assert_allclose(f[..., 2][normal], expected[..., 2][normal], rtol=0, atol=1e-3)
    # the anchor a foot in the soil keeps into the next step, where that step starts it inside (a
    # foot the step's curvature lifts out, h^2 above e, touches down afresh or is free)
    stays = inside[:-1] & exact[:-1] & r.contact[1:] & (r.foot_pos[1:, :, 2] <= 0.0) & ~moved & ~carried
    stretch = np.hypot(*(r.foot_pos[:-1, :, :2] + h * r.foot_step_vel[:-1, :, :2] - dragged[:-1]).transpose(2, 0, 1))
    gap = np.hypot(*(r.soil_anchor[1:] - dragged[:-1]).transpose(2, 0, 1))
    assert np.all(gap[stays] <= SLIDE_TOL * stretch[stays] + 1e-9)


def test_simulate_refuses_a_robot_built_from_another_configuration(make_config):
    cfg = make_config("simulation.duration=0.05")
    robot = legsim.build_model(make_config("robot.legs.upper_length=0.25"))
    with pytest.raises(legsim.ConfigError, match="built from another configuration"):
        legsim.simulate(cfg, robot)
    same = legsim.build_model(make_config("ground.soil.normal_stiffness=1e5", "simulation.record_interval=0.001"))
    assert legsim.simulate(cfg, same).status == "ok"  # soil and recording are not part of the model


@pytest.mark.parametrize("seed", [1, 2, 3, 4])
def test_random_soils_keep_every_bound_on_the_force_that_acted(make_config, seed):
    """Random constants, exponents, limits, friction and record intervals: never a force outside the law's bounds."""
    rng = np.random.default_rng(seed)
    over = [
        f"ground.soil.normal_stiffness={10 ** rng.uniform(4.5, 6.0)}",
        f"ground.soil.tangential_stiffness={10 ** rng.uniform(4.0, 6.0)}",
        f"ground.soil.normal_damping={10 ** rng.uniform(3, 6.5)}",
        f"ground.soil.tangential_damping={10 ** rng.uniform(2, 6.5)}",
        f"ground.soil.normal_exponent={rng.uniform(0, 2)}",
        f"ground.soil.tangential_limit=[{-rng.uniform(20, 300)}, {rng.uniform(20, 300)}]",
        f"ground.soil.normal_limit=[0, {rng.uniform(150, 600)}]",
        f"simulation.record_interval={rng.choice([0.0005, 0.001, 0.002])}",
        "simulation.duration=0.4",
    ]
    if seed % 2:
        over.append(f"ground.soil.friction={rng.uniform(0.2, 1.2)}")
    cfg = make_config(*over)
    r = legsim.simulate(cfg)
    assert_status_follows_the_unresolved_impulse(r)
    p = SoilParams.from_config(cfg.ground.soil)
    for f in (r.foot_force_step, r.foot_force):
        assert p.n_limit[0] <= f[..., 2].min() and f[..., 2].max() <= p.n_limit[1]
        assert p.t_limit[0] <= f[..., :2].min() and f[..., :2].max() <= p.t_limit[1]
        if p.friction is not None:
            assert np.all(np.hypot(f[..., 0], f[..., 1]) <= p.friction * f[..., 2] * (1 + 1e-6) + 1e-5)


def test_the_saturated_trot_is_the_law_from_the_saved_files(tmp_path):
    """Tangential limits of +-100 N: saturations coupled through the legs (a row saturated at
    -100 N asks for +100 N and back) are settled by the box solve; the files show the law."""
    res = CliRunner().invoke(
        app,
        [
            "run",
            "examples/paper_quadruped.toml",
            "--out",
            str(tmp_path),
            "--set",
            "ground.soil.tangential_limit=[-100, 100]",
            "--set",
            "simulation.duration=3",
            "--set",
            "simulation.record_interval=0.0005",
        ],
    )
    assert res.exit_code == 0, res.output
    r, _, _ = assert_the_files_show_the_law(tmp_path)
    assert r.summary["contact_unresolved_impulse_Ns"] == 0.0
    f = r.foot_force_step
    assert (np.abs(f[..., :2]) == 100.0).sum() > 100  # the saturation is active, and exactly at its bound
    assert np.abs(f[..., :2]).max() == 100.0


def test_cycling_rows_kept_at_their_bound_make_the_run_unresolved(make_config, monkeypatch):
    """Without the box solve (the last resort), rows kept at a bound miss the law: never "ok"."""
    monkeypatch.setattr(legsim.physics.contact, "MAX_COUPLED_SOLVES", 0)
    r = legsim.simulate(make_config("ground.soil.tangential_limit=[-100, 100]", "simulation.duration=3"))
    assert r.summary["contact_unresolved_impulse_Ns"] > 0.0
    assert r.status == "unresolved"
    assert "could not match the law with its saturations" in r.summary["error"]


def test_box_qp_meets_its_optimality_conditions():
    rng = np.random.default_rng(3)
    for n in (1, 2, 5, 9):
        a = rng.normal(size=(n, n))
        hess = a @ a.T + 1e-3 * np.eye(n)
        c = rng.normal(size=n) * 3
        lo, hi = -np.ones(n), np.where(rng.random(n) < 0.3, np.inf, 1.0)
        f = box_qp(hess, c, lo, hi)
        grad = hess @ f - c
        assert np.all(f >= lo) and np.all(f <= hi)
        inner = (f > lo + 1e-9) & (f < hi - 1e-9)
        np.testing.assert_allclose(grad[inner], 0.0, atol=1e-9)
        assert np.all(grad[f <= lo + 1e-9] >= -1e-9) and np.all(grad[f >= hi - 1e-9] <= 1e-9)
    assert box_qp(np.array([[2.0]]), np.array([6.0]), np.array([-1.0]), np.array([1.0]))[0] == 1.0
    assert box_qp(np.array([[2.0]]), np.array([1.0]), np.array([-1.0]), np.array([1.0]))[0] == pytest.approx(
        0.5, rel=1e-14
    )
    assert box_qp(np.array([[-1.0]]), np.array([1.0]), np.array([-1.0]), np.array([1.0])) is None


def test_a_step_no_force_within_the_bounds_can_settle_is_unresolved():
    """The report of the last resort, from the run core's one status rule: if even constant forces
    inside the bounds fail in some step, the run says so (whatever else held)."""
    from legsim.physics.run import run_status

    status, message = run_status(None, {}, 3, 0, 0.0, 100.0, 1000, True, 0.5)
    assert status == "unresolved"
    assert (
        f"in 3 steps the soil contact found no force within its bounds in {MAX_ITERATIONS} active-set "
        "iterations" in message
    )
    assert run_status(None, {}, 0, 0, 0.0, 100.0, 1000, True, 0.5) == ("fell", None)


def test_a_diverged_run_whose_contact_missed_the_law_says_both():
    """Divergence outranks the contact's miss, but its message keeps it (a Hypothesis draw
    diverged after 53.6 N s off the law): the user is told which to fix first."""
    from legsim.physics.run import run_status
    from legsim.physics.simulation import SimulationDiverged

    boom = SimulationDiverged(0.5, "the energy rose by 44 J", "Try a smaller simulation.timestep.")
    status, message = run_status(boom, {}, 0, 12, 53.6, 100.0, 1000, False, 0.5)
    assert status == "diverged"
    assert message.startswith(str(boom) + " Before that, the soil contact could not match the law in 12 steps")
    assert "(53.6 N s off it in all)" in message
    assert run_status(boom, {}, 0, 12, 0.001, 100.0, 1000, False, 0.5) == ("diverged", str(boom))


def test_a_run_that_diverged_after_a_foot_left_the_height_field_is_an_error_of_the_field():
    """Off the height field MuJoCo has no ground (perturbed walks on rough ground veered off its
    side and diverged there): the status names the field, then the divergence that followed. A
    divergence before the foot left stays a divergence."""
    from legsim.physics.run import run_status
    from legsim.physics.simulation import SimulationDiverged

    boom = SimulationDiverged(8.86, "the mechanical energy rose 532 J", "Try a smaller simulation.timestep.")
    status, message = run_status(boom, {}, 0, 0, 0.0, 100.0, 1000, False, 8.86, off_grid=8.5)
    assert status == "error"
    assert message.startswith("a foot left the height field at t = 8.500 s")
    assert "enlarge ground.terrain.size" in message and message.endswith(f"After that, the {boom}")
    assert run_status(boom, {}, 0, 0, 0.0, 100.0, 1000, False, 8.86, off_grid=9.0)[0] == "diverged"
    warned = run_status(None, {"mjWARN_BADQACC": 1}, 0, 0, 0.0, 100.0, 1000, False, 8.86, off_grid=8.5)
    assert warned[0] == "error" and "After that, the simulation diverged at t = 8.8600 s" in warned[1]


def test_the_looptune_fall_and_what_follows_converge_in_the_time_step():
    """The paper's looptune robot falls on its knees: MuJoCo's soft ground contacts
    (ground.contact_timeconst) are resolved by the default step, so the fall and the
    crawl after it move by under 1 % when the step is quartered."""
    figures = {}
    for dt in (0.0005, 0.000125):
        cfg = legsim.load_config(
            "examples/paper_quadruped_looptune.toml", ["simulation.progress=false", f"simulation.timestep={dt}"]
        )
        figures[dt] = legsim.simulate(cfg).summary
    coarse, fine = figures[0.0005], figures[0.000125]
    assert coarse["status"] == fine["status"] == "fell"
    for key in (
        "fell_at_s",
        "distance_m",
        "energy_per_distance_Jpm",
        "min_body_height_m",
        "peak_joint_torque_Nm",
        "distance_to_fall_m",
        "energy_per_distance_to_fall_Jpm",
    ):
        assert coarse[key] == pytest.approx(fine[key], rel=0.01), key


# -- the active set over the fields' ranges (Hypothesis) ---------------------------------

from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


def log_uniform(lo: float, hi: float):
    """Floats spread evenly in log scale over [lo, hi]."""
    return st.floats(math.log10(lo), math.log10(hi)).map(lambda e: 10.0**e)


def limit(lo: float, hi: float):
    """A soil force interval: finite, ordered bounds in [lo, hi] N or an open side."""
    side = st.one_of(st.just(math.inf), log_uniform(lo, hi))
    return st.tuples(side, side)


PAPER_FIELDS = st.fixed_dictionaries(
    {
        "normal_stiffness": log_uniform(1e3, 3e7),
        "tangential_stiffness": log_uniform(1e3, 3e7),
        "normal_damping": log_uniform(1.0, 1e7),
        "tangential_damping": log_uniform(1.0, 1e7),
        "normal_exponent": st.floats(0.0, 2.0),
        "tangential_limit": limit(5.0, 1e4),
        "normal_limit": st.one_of(st.just(math.inf), log_uniform(50.0, 1e4)),
        "friction": st.one_of(st.none(), st.floats(0.05, 1.5)),
        "timestep": st.sampled_from([0.00025, 0.0005, 0.001]),
    }
)


@settings(max_examples=25, deadline=None, derandomize=True)
@given(fields=PAPER_FIELDS)
def test_the_active_set_obeys_the_law_over_the_fields_ranges(fields, tmp_path_factory):
    """The paper law's constants, exponent, limits, friction and time step drawn over decades of
    their valid ranges (Hypothesis, derandomized), 0.3 s of the trot sampled at every step:
    a soil too stiff for the step is refused naming the field; otherwise no force that acted
    leaves its bounds, the status follows the impulse the contact could not match, and where it
    matched every step, the saved files show the law recomputed step by step."""
    lo, hi = fields["tangential_limit"]
    dt = fields["timestep"]
    over = [
        "simulation.progress=false",
        "simulation.duration=0.3",
        f"simulation.timestep={dt}",
        f"simulation.record_interval={dt}",
        f"ground.soil.tangential_limit=[{-lo}, {hi}]",
        f"ground.soil.normal_limit=[0, {fields['normal_limit']}]",
    ]
    over += [
        f"ground.soil.{k}={fields[k]!r}"
        for k in ("normal_stiffness", "tangential_stiffness", "normal_damping", "tangential_damping", "normal_exponent")
    ]
    if fields["friction"] is not None:
        over.append(f"ground.soil.friction={fields['friction']!r}")
    cfg = legsim.load_config(None, over)
    r = legsim.simulate(cfg)
    if r.status == "unresolved" and "too stiff" in r.summary["error"]:
        assert "ground.soil." in r.summary["error"] and f"simulation.timestep = {dt} s" in r.summary["error"]
        return
    assert_status_follows_the_unresolved_impulse(r)
    p = SoilParams.from_config(cfg.ground.soil)
    for f in (r.foot_force_step, r.foot_force):
        assert np.isfinite(f).all()
        assert p.n_limit[0] <= f[..., 2].min() and f[..., 2].max() <= p.n_limit[1]
        assert p.t_limit[0] <= f[..., :2].min() and f[..., :2].max() <= p.t_limit[1]
        if p.friction is not None:
            assert np.all(np.hypot(f[..., 0], f[..., 1]) <= p.friction * f[..., 2] * (1 + 1e-6) + 1e-5)
    if r.summary["contact_unresolved_impulse_Ns"] == 0.0:
        out = tmp_path_factory.mktemp("run")
        r.save(out)
        if p.friction is None:
            assert_the_files_show_the_law(out)
        else:  # (a sliding foot's force is on the cone within SLIDE_TOL, not at the law's point)
            assert_the_coulomb_law(legsim.Result.load(out), p, dt)


@settings(max_examples=100, deadline=None, derandomize=True)
@given(
    n=st.integers(1, 12),
    seed=st.integers(0, 2**31 - 1),
    decades=st.floats(0.0, 8.0),
    open_share=st.floats(0.0, 1.0),
    push=log_uniform(1e-3, 1e3),
)
def test_box_qp_meets_its_optimality_conditions_over_scales(n, seed, decades, open_share, push):
    """The last resort of the active set (MuJoCo's mju_boxQP on the unit-diagonal problem) on
    random positive definite problems whose rows differ by up to 8 decades in scale (the feet's
    mobilities against the soil's 1 / damping), some bounds open: the Karush-Kuhn-Tucker
    conditions hold in the scaled problem, and a bound hit is hit exactly."""
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(n, n))
    scale = 10.0 ** rng.uniform(-decades / 2, decades / 2, n)
    hess = scale[:, None] * (a @ a.T + 0.05 * n * np.eye(n)) * scale[None, :]
    c = rng.normal(size=n) * push * scale
    lo = np.where(rng.random(n) < open_share, -np.inf, -rng.uniform(0.01, 1.0, n) / scale)
    hi = np.where(rng.random(n) < open_share, np.inf, rng.uniform(0.01, 1.0, n) / scale)
    f = box_qp(hess, c, lo, hi)
    assert f is not None
    assert np.all(f >= lo) and np.all(f <= hi)
    grad = (hess @ f - c) / scale  # the gradient of the unit-diagonal problem, in its units
    tol = 1e-8 * (1.0 + np.abs(c / scale).max())
    at_lo, at_hi = f == lo, f == hi
    inner = ~at_lo & ~at_hi
    np.testing.assert_allclose(grad[inner], 0.0, atol=tol)
    assert np.all(grad[at_lo] >= -tol) and np.all(grad[at_hi] <= tol)


def test_the_extrapolated_first_guess_obeys_the_law_with_fewer_resteps(make_config):
    """``simulation.contact_guess = "extrapolated"``: the Coulomb trot's every step still obeys the law
    from its files (the same acceptance), with fewer re-steps than the start-of-step guess, and the
    walk's figures within the contact's tolerance of the default's (a different guess may accept a
    step a tolerance apart)."""
    over = ("simulation.duration=1.5", "simulation.record_interval=0.0005", "ground.soil.friction=0.5")
    start = legsim.simulate(make_config(*over))
    cfg = make_config(*over, "simulation.contact_guess=extrapolated")
    sim = legsim.Simulation(cfg)
    r = sim.run()
    assert r.status == "ok", r.summary["error"]
    assert_the_coulomb_law(r, sim.soil, cfg.simulation.timestep, slides=100)
    assert r.summary["contact_resteps"] < 0.8 * start.summary["contact_resteps"]
    assert r.summary["distance_m"] == pytest.approx(start.summary["distance_m"], abs=1e-3)
