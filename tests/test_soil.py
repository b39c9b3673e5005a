"""The soil law against the paper's equations (1) and (2)."""

import numpy as np
import pytest

from legsim.physics.soil import SoilParams, SoilState, in_contact, saturate, soil_force, soil_terms, update_anchor

P = SoilParams(kx=1.2e6, bx=2.0e6, ky=1.5e6, by=3.0e6, m=0.9)


def one(pos, vel, anchor=(0.0, 0.0), p=P):
    return soil_force(np.array([pos], float), np.array([vel], float), np.array([anchor], float), p)[0]


def test_normal_force_is_equation_2():
    y, ydot = -2e-4, -0.03
    f = one([0.0, 0.0, y], [0.0, 0.0, ydot])
    expected = -P.ky * y - P.by * (-y) ** P.m * ydot
    assert f[2] == pytest.approx(expected, rel=1e-12)
    assert f[2] > 0  # penetration pushes the foot up


def test_tangential_force_is_equation_1_about_touchdown_point_on_both_axes():
    pos, vel, anchor = [0.105, -0.02, -1e-4], [0.01, -0.002, 0.0], [0.1, -0.021]
    f = one(pos, vel, anchor)
    assert f[0] == pytest.approx(-P.kx * (0.105 - 0.1) - P.bx * 0.01, rel=1e-12)
    assert f[1] == pytest.approx(-P.kx * (-0.02 + 0.021) - P.bx * -0.002, rel=1e-12)
    # sign convention: a foot displaced and moving forward is pushed back
    assert f[0] < 0


def test_zero_out_of_contact_and_at_the_surface():
    assert np.all(one([0.3, 0.1, 1e-3], [1.0, 1.0, -1.0], [0.0, 0.0]) == 0.0)
    assert np.all(one([0.3, 0.1, 0.0], [1.0, 1.0, -1.0], [0.0, 0.0]) == 0.0)
    assert in_contact(np.array([[0, 0, -1e-9], [0, 0, 0.0]])).tolist() == [True, False]


@pytest.mark.parametrize("m", [0.0, 0.5, 1.0, 2.0])
def test_exponent_scales_the_normal_damping(m):
    p = SoilParams(kx=0, bx=0, ky=0, by=1e6, m=m, n_limit=(-np.inf, np.inf))
    y, ydot = -3e-3, 0.2
    assert one([0, 0, y], [0, 0, ydot], p=p)[2] == pytest.approx(-1e6 * (3e-3) ** m * ydot, rel=1e-12)


def test_normal_saturation_default_means_the_ground_never_pulls():
    # leaving the soil fast: the damping term would pull the foot down
    f = one([0, 0, -1e-5], [0, 0, 2.0])
    assert -P.ky * -1e-5 - P.by * (1e-5) ** P.m * 2.0 < 0
    assert f[2] == 0.0


def test_saturation_limits_each_component():
    p = SoilParams(kx=1e6, bx=0, ky=1e6, by=0, m=1, t_limit=(-50.0, 40.0), n_limit=(0.0, 300.0))
    f = one([0.01, -0.01, -0.01], [0, 0, 0], [0, 0], p)
    assert f.tolist() == [-50.0, 40.0, 300.0]
    assert saturate(np.array([[1e3, -1e3, -5.0]]), p).tolist() == [[40.0, -50.0, 0.0]]


def test_split_into_spring_and_damping_reassembles_the_law():
    rng = np.random.default_rng(0)
    pos = rng.normal(0, 1e-3, (50, 3))
    vel = rng.normal(0, 0.1, (50, 3))
    anchor = rng.normal(0, 1e-3, (50, 2))
    spring, damping = soil_terms(pos, anchor, P)
    raw = np.where(in_contact(pos)[:, None], spring - damping * vel, 0.0)
    p_free = SoilParams(P.kx, P.bx, P.ky, P.by, P.m, (-np.inf, np.inf), (-np.inf, np.inf))
    np.testing.assert_array_equal(soil_force(pos, vel, anchor, p_free), raw)
    assert np.all(damping >= 0)


def test_store_initial_state_tracks_in_the_air_and_holds_in_contact():
    anchor = np.array([[5.0, 5.0], [5.0, 5.0]])
    feet = np.array([[0.1, 0.2, 0.01], [0.3, 0.4, -0.01]])
    a = update_anchor(feet, anchor)
    assert a.tolist() == [[0.1, 0.2], [5.0, 5.0]]
    # the stored point is the last position above ground, kept through contact
    path = [[0.0, 0, 0.002], [0.01, 0, 0.001], [0.02, 0, -0.0005], [0.03, 0, -0.001], [0.04, 0, 0.001]]
    a = SoilState.initial(np.array([path[0]])).anchor
    seen = []
    for p in path:
        a = update_anchor(np.array([p]), a)
        seen.append(a[0, 0])
    assert seen == [0.0, 0.01, 0.01, 0.01, 0.04]


@pytest.mark.parametrize("friction", [None, 0.6])
def test_the_compiled_law_is_the_reference_law(friction):
    """step_force_kernel (what the simulation runs) against step_force (the definition)."""
    from legsim.physics.soil import SoilParams, step_force, step_force_kernel

    rng = np.random.default_rng(7)
    p = SoilParams(
        kx=1.2e6, bx=2e6, ky=1.2e6, by=2e6, m=0.9, t_limit=(-300.0, 250.0), n_limit=(0.0, 900.0), friction=friction
    )
    h = 5e-4
    from legsim.physics.contact import soil_row

    prm = soil_row(p, h, 1.0)
    for _ in range(50):
        n = 4
        pos = rng.normal(0, 1e-3, (n, 3))
        vel = rng.normal(0, 0.2, (n, 3))
        anchor = pos[:, :2] + rng.normal(0, 1e-4, (n, 2))
        was = rng.random(n) < 0.5
        ref = step_force(pos, vel, anchor, was, p, h)
        force, contact, used, damping, sliding, nxt = step_force_kernel(
            pos.ravel(), vel.ravel(), anchor.ravel(), was, np.zeros(n, bool), prm
        )[:6]
        np.testing.assert_allclose(force.reshape(n, 3), ref.force, rtol=1e-12, atol=1e-9)
        np.testing.assert_array_equal(contact, ref.contact)
        np.testing.assert_allclose(used.reshape(n, 2)[ref.contact], ref.anchor[ref.contact], rtol=0, atol=1e-15)
        np.testing.assert_array_equal(sliding, ref.sliding)
        np.testing.assert_allclose(nxt.reshape(n, 2), ref.next_anchor, rtol=0, atol=1e-12)
