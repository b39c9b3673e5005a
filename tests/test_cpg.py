"""The oscillator network: equations, limit cycle, phase locking, schedule, feedback, integrator."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

import legsim
from legsim.gaits.cpg import (
    Oscillators,
    coupling_matrix,
    cpg_gait,
    feedback_drive,
    heun_step,
    hopf_rhs,
    phase_offsets,
)


def run_network(z, osc, seconds, dt=1e-3):
    out = [z]
    for _ in range(int(round(seconds / dt))):
        z = heun_step(z, dt, osc)
        out.append(z)
    return np.array(out)


def stance_onsets(traj, leg, dt=1e-3):
    """Times (s) where leg's oscillator enters stance: y crosses 0 upward with x > 0."""
    y, x = traj[:, leg, 1], traj[:, leg, 0]
    i = np.flatnonzero((y[:-1] < 0) & (y[1:] >= 0) & (x[1:] > 0))
    return (i + (-y[i]) / (y[i + 1] - y[i])) * dt


def test_rhs_is_the_righetti_ijspeert_equation():
    osc = Oscillators(1.5, 0.7, np.zeros((2, 2)), mu=1.2, alpha=8.0, b=30.0)
    x, y = 0.4, -0.9
    r2 = x * x + y * y
    w_st, w_sw = math.pi * 1.5 / 0.7, math.pi * 1.5 / 0.3
    omega = w_st / (math.exp(-30 * y) + 1) + w_sw / (math.exp(30 * y) + 1)
    dz = hopf_rhs(np.array([[x, y]]), osc)[0]
    assert dz[0] == pytest.approx(8.0 * (1.2 - r2) * x - omega * y, rel=1e-14)
    assert dz[1] == pytest.approx(8.0 * (1.2 - r2) * y + omega * x, rel=1e-14)
    assert osc.omega_stance == pytest.approx(w_st) and osc.omega_swing == pytest.approx(w_sw)


@pytest.mark.parametrize("beta", [0.5, 0.75])
def test_single_oscillator_reaches_its_limit_cycle(beta):
    f, mu = 1.7, 0.64
    osc = Oscillators(f, beta, np.zeros((2, 2)), mu=mu)
    traj = run_network(np.array([[0.05, 0.02]]), osc, 12.0)
    r = np.hypot(traj[-2000:, 0, 0], traj[-2000:, 0, 1])
    assert r == pytest.approx(math.sqrt(mu), abs=2e-3)
    # the exact period of the limit cycle: the integral of dtheta / omega(sqrt(mu) sin theta)
    omega = lambda th: (
        osc.omega_stance / (math.exp(-osc.b * math.sqrt(mu) * math.sin(th)) + 1)  # noqa: E731
        + osc.omega_swing / (math.exp(osc.b * math.sqrt(mu) * math.sin(th)) + 1)
    )
    t_stance = quad(lambda th: 1 / omega(th), 0, math.pi, limit=200)[0]
    period = t_stance + quad(lambda th: 1 / omega(th), math.pi, 2 * math.pi, limit=200)[0]
    on = stance_onsets(traj, 0)
    assert np.diff(on[-5:]).mean() == pytest.approx(period, rel=1e-4)
    # the smooth stance/swing switch (b = 50) costs about 1 % of f and beta
    assert 1 / period == pytest.approx(f, rel=0.012)
    assert t_stance / period == pytest.approx(beta, abs=0.006)
    n = int(round(4 * period / 1e-3))
    assert (traj[-n:, 0, 1] > 0).mean() == pytest.approx(t_stance / period, abs=2e-3)


@pytest.mark.parametrize("pattern", ["walk", "trot", "pace", "bound", "gallop"])
def test_random_initial_phases_lock_to_the_pattern(pattern, make_config):
    phi = phase_offsets(pattern, 4)
    for seed in range(3):
        cfg = make_config(
            "gait.type=cpg", f"gait.cpg.pattern={pattern}", "gait.cpg.initial_phases=random", f"gait.cpg.seed={seed}"
        )
        st = cpg_gait(cfg).stepper(1e-3)
        start = st.state
        traj = []
        for _ in range(12000):
            traj.append(st.state)
            st.step()
        traj = np.array(traj)
        assert np.ptp(np.arctan2(start[:, 1], start[:, 0])) > 1.0  # really scattered at the start
        ref = stance_onsets(traj, 0)
        t0, period = ref[-3], ref[-2] - ref[-3]
        for leg in range(4):
            on = stance_onsets(traj, leg)
            lag = ((on[on >= t0][0] - t0) / period) % 1.0
            assert min(abs(lag - phi[leg]), 1 - abs(lag - phi[leg])) < 0.01, (pattern, seed, leg, lag)


def test_locked_trot_keeps_frequency_duty_and_amplitude():
    """With duty factor 0.5 the coupling vanishes on the pattern; otherwise it shifts f and beta slightly."""
    for beta, tol_f, tol_d in ((0.5, 1e-3, 0.01), (0.7, 0.02, 0.03)):
        phi = phase_offsets("trot", 4)
        osc = Oscillators(2.0, beta, coupling_matrix(phi, 1.0))
        traj = run_network(cpg_gait(legsim.load_config(None, ["gait.cpg.pattern=trot"])).initial_state(), osc, 10.0)
        on = stance_onsets(traj, 0)
        assert 1 / np.diff(on[-4:]).mean() == pytest.approx(2.0, rel=tol_f)
        assert (traj[-2000:, :, 1] > 0).mean() == pytest.approx(beta, abs=tol_d)
        assert np.hypot(traj[-1, :, 0], traj[-1, :, 1]) == pytest.approx(np.ones(4), abs=0.02)


def test_coupling_vanishes_on_the_pattern():
    phi = phase_offsets("walk", 4)
    K = coupling_matrix(phi, 2.5)
    theta = 0.3 - 2 * np.pi * phi
    z = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    assert np.abs(K @ z.ravel()).max() < 1e-12
    assert np.abs(K[0:2, 0:2] + 2.5 * 3 * np.eye(2)).max() == 0


def test_pattern_library_offsets_and_errors():
    assert phase_offsets("trot", 4).tolist() == [0, 0.5, 0.5, 0]
    assert phase_offsets("pace", 4).tolist() == [0, 0.5, 0, 0.5]
    assert phase_offsets("bound", 4).tolist() == [0, 0, 0.5, 0.5]
    assert phase_offsets("walk", 4).tolist() == [0, 0.5, 0.75, 0.25]  # LF, RF, LH, RH: lateral sequence
    assert phase_offsets("trot", 6).tolist() == [0, 0.5, 0.5, 0, 0, 0.5]  # hexapod tripod
    assert phase_offsets("tripod", 6).tolist() == [0, 0.5, 0.5, 0, 0, 0.5]
    np.testing.assert_allclose(phase_offsets("wave", 6), [0, 1 / 2, 5 / 6, 1 / 3, 2 / 3, 1 / 6])
    np.testing.assert_allclose(phase_offsets("ripple", 6), [0, 1 / 2, 2 / 3, 1 / 6, 1 / 3, 5 / 6])
    np.testing.assert_allclose(phase_offsets("ripple", 4), phase_offsets("trot", 4))
    walk6 = phase_offsets("walk", 6)
    assert sorted(np.round(walk6, 6)) == sorted(np.round(np.arange(6) / 6, 6))  # a wave, 1/6 apart
    with pytest.raises(legsim.ConfigError, match="valid patterns: walk, trot, pace, bound, gallop"):
        phase_offsets("amble", 4)
    with pytest.raises(legsim.ConfigError, match="gallop.*4 legs only"):
        phase_offsets("gallop", 6)


def test_gallop_on_six_legs_names_the_field(make_config):
    cfg = make_config("robot.body.layout=chain", "robot.legs.n_legs=6", "gait.type=cpg", "gait.cpg.pattern=gallop")
    with pytest.raises(legsim.ConfigError, match=r"gait.cpg.pattern: .*gallop.*4 legs only"):
        legsim.simulate(cfg)


def test_scalar_stepper_matches_the_reference_equations(make_config):
    cfg = make_config(
        "gait.type=cpg",
        "gait.cpg.pattern=gallop",
        "gait.cpg.initial_phases=random",
        "gait.cpg.coupling=3",
        "gait.cpg.feedback=true",
    )
    gait = cpg_gait(cfg)
    osc = gait.segments[0].osc
    st = gait.stepper(1e-3)
    z = gait.initial_state()
    rng = np.random.default_rng(1)
    for _ in range(500):
        contact = rng.random(4) < 0.5
        drive = lambda zz, contact=contact: feedback_drive(zz, contact, osc, 50.0, 0.5)  # noqa: E731
        k1 = hopf_rhs(z, osc, drive(z))
        k2 = hopf_rhs(z + 1e-3 * k1, osc, drive(z + 1e-3 * k1))
        z = z + 0.5e-3 * (k1 + k2)
        st.step(contact.tolist())
        np.testing.assert_allclose(st.state, z, rtol=0, atol=1e-12)


def test_feedback_resets_and_slows_the_phase():
    osc = Oscillators(2.0, 0.6, np.zeros((2, 2)))
    late_swing = np.array([[0.6, -0.8]])
    d = feedback_drive(late_swing, np.array([True]), osc, 50.0, 0.5)
    assert d.tolist() == [[0.0, 50.0]]  # pushed towards y > 0: stance
    assert feedback_drive(late_swing, np.array([False]), osc, 50.0, 0.5).tolist() == [[0, 0]]
    early_stance = np.array([[0.8, 0.6]])
    free = hopf_rhs(early_stance, osc)
    slowed = hopf_rhs(early_stance, osc, feedback_drive(early_stance, np.array([False]), osc, 50.0, 0.5))
    # on the unit circle the radial part is zero: the rotation rate is halved
    assert np.linalg.norm(slowed) == pytest.approx(0.5 * np.linalg.norm(free), rel=1e-9)


def test_heun_is_second_order():
    osc = Oscillators(2.0, 0.7, coupling_matrix(phase_offsets("walk", 4), 1.0))
    z0 = np.array([[1.0, 0.0], [0.0, -1.0], [-1.0, 0.0], [0.0, 1.0]]) * 0.8

    def at(dt):
        z = z0
        for _ in range(int(round(1.0 / dt))):
            z = heun_step(z, dt, osc)
        return z

    z1, z2, z4 = at(5e-4), at(2.5e-4), at(1.25e-4)
    # Richardson: successive differences shrink by 2^order
    assert 3.6 < np.abs(z1 - z2).max() / np.abs(z2 - z4).max() < 4.4


def test_schedule_switches_pattern_with_continuous_references(make_config):
    cfg = make_config(
        "gait.type=cpg", "gait.cpg.pattern=walk", 'gait.cpg.schedule=[{time = 2.0, pattern = "trot", frequency = 2.5}]'
    )
    gait = cpg_gait(cfg)
    st = gait.stepper(1e-3)
    q = np.array([st.step()[0] for _ in range(8000)])
    assert st.pattern == "trot"
    step = np.abs(np.diff(q, axis=0)).max(axis=1)
    before, at = step[1500:1999].max(), step[1995:2010].max()
    assert at < 1.5 * before  # no jump at the switch: increments as in steady walking
    z = st.state
    theta = np.arctan2(z[:, 1], z[:, 0])
    # trot: diagonal legs (1, 4) and (2, 3) in phase after the switch
    assert abs(np.angle(np.exp(1j * (theta[0] - theta[3])))) < 0.05
    assert abs(np.angle(np.exp(1j * (theta[1] - theta[2])))) < 0.05
    assert gait.settle_time == pytest.approx(4.0)


def test_schedule_must_increase(make_config):
    with pytest.raises(legsim.ConfigError, match="schedule times must increase"):
        make_config("gait.type=cpg", 'gait.cpg.schedule=[{time=3.0, pattern="trot"}, {time=2.0, pattern="walk"}]')
    with pytest.raises(legsim.ConfigError, match=r"gait.cpg.schedule.0.pattern: unknown gait pattern 'trt'"):
        make_config('gait.cpg.schedule=[{time=3.0, pattern="trt"}]')


@settings(max_examples=40, deadline=None, derandomize=True)
@given(
    pattern=st.sampled_from(["walk", "trot", "pace", "bound", "gallop"]),
    frequency=st.floats(0.3, 5.0),
    duty=st.floats(0.3, 0.9),
    coupling=st.floats(0.0, 10.0),
    convergence=st.floats(1.0, 50.0),
    gain=st.floats(1.0, 200.0),
    slowdown=st.floats(0.1, 1.0),
    seed=st.integers(0, 2**31 - 1),
)
def test_the_compiled_stepper_is_the_reference_equations_over_the_fields_ranges(
    pattern, frequency, duty, coupling, convergence, gain, slowdown, seed
):
    """The compiled network with contact feedback (what the run core steps) against the pure
    equations, Heun on hopf_rhs with feedback_drive, for patterns, frequencies, duty factors,
    couplings, convergence rates and feedback settings drawn over their fields' ranges
    (Hypothesis, derandomized) and random contacts: the oscillators agree to 1e-11 after 300 steps."""
    cfg = legsim.load_config(
        None,
        [
            "simulation.progress=false",
            "gait.type=cpg",
            f"gait.cpg.pattern={pattern}",
            f"gait.cpg.frequency={frequency!r}",
            f"gait.cpg.duty_factor={duty!r}",
            f"gait.cpg.coupling={coupling!r}",
            f"gait.cpg.convergence={convergence!r}",
            "gait.cpg.feedback=true",
            f"gait.cpg.feedback_gain={gain!r}",
            f"gait.cpg.feedback_slowdown={slowdown!r}",
            "gait.cpg.initial_phases=random",
            f"gait.cpg.seed={seed % 1000}",
        ],
    )
    gait = cpg_gait(cfg)
    osc = gait.segments[0].osc
    dt = 1e-3
    stepper = gait.stepper(dt)
    z = gait.initial_state()
    rng = np.random.default_rng(seed)
    for _ in range(300):
        contact = rng.random(4) < 0.5
        drive = lambda zz, contact=contact: feedback_drive(zz, contact, osc, gain, slowdown)  # noqa: E731
        k1 = hopf_rhs(z, osc, drive(z))
        k2 = hopf_rhs(z + dt * k1, osc, drive(z + dt * k1))
        z = z + 0.5 * dt * (k1 + k2)
        stepper.step(contact.tolist())
    np.testing.assert_allclose(stepper.state, z, rtol=0, atol=1e-11)
