"""The contact reflexes (legsim.physics.reflex): each rule of the law on its own, the term
replayed from a run's saved files, a foot over a trench finding its floor, a foot blocked by a
riser lifted over it, and bad input.

With the term off (the default) every run is unchanged bit for bit: the core's saved results
(tests/test_engine.py, tests/data/core_reference) are those of runs without it."""

import numpy as np
import pytest

import legsim
from legsim.errors import ConfigError
from legsim.gaits.registry import make_gait
from legsim.physics.feedback import move_foot
from legsim.physics.reflex import (
    EARLY,
    FACE_COS,
    LATE,
    MAX_LIFT,
    MAX_REACH,
    NO_EVENT,
    REACH_RATE,
    REFLEX_COLUMNS,
    REFLEX_GAINS,
    RELAX_RATE,
    RF_BACK,
    RF_EVENT,
    RF_LIFT,
    RF_TOUCHED,
    STUMBLE,
    STUMBLE_BACK,
    STUMBLE_LIFT,
    STUMBLE_RATE,
    STUMBLE_TIME,
    planned_height,
    reflex_extension,
    reflex_leg,
)
from legsim.robots.kinematics import LegGeometry, forward, leg_joint_names

REFLEX = "control.feedback.reflex.enabled=true"
POSTURE = "control.feedback.posture.enabled=true"
DT = 0.001


def gains(reach_rate=0.25, max_reach=0.04, relax_rate=0.1, lift=0.03, hold=0.1, back=0.02, rate=0.0, max_lift=0.1):
    g = np.zeros(REFLEX_GAINS)
    g[REACH_RATE], g[MAX_REACH], g[RELAX_RATE] = reach_rate, max_reach, relax_rate
    g[STUMBLE_LIFT], g[STUMBLE_TIME], g[STUMBLE_BACK] = lift, hold, back
    g[STUMBLE_RATE], g[MAX_LIFT], g[FACE_COS] = rate, max_lift, 0.5
    return g


def steps(s, phases, g=None, face=False):
    """Step one leg's state through (stance, contact, z, dz) tuples (on a ``face`` or a tread);
    the extensions after each."""
    g = gains() if g is None else g
    out = []
    for stance, contact, z, dz in phases:
        reflex_leg(s, stance, contact, face, z, dz, g, DT)
        out.append(reflex_extension(s))
    return np.array(out)


def test_a_late_foot_reaches_at_its_rate_up_to_its_bound_then_relaxes_on_the_ground():
    s = np.zeros(REFLEX_COLUMNS)
    ext = steps(s, [(True, False, -0.3, 0.0)] * 100)
    np.testing.assert_allclose(ext[:10], 0.25 * DT * np.arange(1, 11), rtol=1e-12)
    assert ext[-1] == pytest.approx(0.25 * DT * 100, rel=1e-12) and s[RF_EVENT] == LATE
    ext = steps(s, [(True, False, -0.3, 0.0)] * 200)
    assert ext[-1] == 0.04  # the bound
    ext = steps(s, [(True, True, -0.3, 0.0)] * 10)  # touched: back towards the planned path
    assert s[RF_TOUCHED] == 1.0
    np.testing.assert_allclose(ext, 0.04 - 0.1 * DT * np.arange(1, 11), rtol=1e-12)
    ext = steps(s, [(True, False, -0.3, 0.0)] * 10)  # unloading later in the stance does not reach again
    assert ext[-1] < ext[0]


def test_an_early_touchdown_holds_the_foot_where_it_touched():
    s = np.zeros(REFLEX_COLUMNS)
    steps(s, [(False, False, -0.30, 0.1)] * 5)  # a swing: free, rising
    z = -0.30 - 0.001 * np.arange(1, 21)  # descending 1 mm per step, touching at the first
    ext = steps(s, [(False, True, zk, -10.0) for zk in z])
    assert s[RF_EVENT] == EARLY
    np.testing.assert_allclose(z - ext, z[0], atol=1e-15)  # commanded height z - extension stays put
    held = ext[-1]
    ext = steps(s, [(True, True, z[-1], 0.0)] * 10)  # the stance goes on from there, relaxing
    np.testing.assert_allclose(ext, held + 0.1 * DT * np.arange(1, 11), rtol=1e-12)
    assert s[RF_EVENT] == NO_EVENT  # (a new phase)


def test_a_blocked_swing_foot_lifts_holds_then_lowers_and_a_liftoff_is_no_stumble():
    s = np.zeros(REFLEX_COLUMNS)
    steps(s, [(True, True, -0.3, 0.0)] * 3)
    ext = steps(s, [(False, True, -0.3, 0.1)] * 20)  # swing starts with the foot still in the soil
    assert s[RF_EVENT] == NO_EVENT and ext[-1] == 0.0
    steps(s, [(False, False, -0.29, 0.1)] * 3)  # free
    ext = steps(s, [(False, True, -0.28, 0.1)])  # blocked while the path rises: a stumble
    assert s[RF_EVENT] == STUMBLE and s[RF_LIFT] == 0.03 and ext[-1] == -0.03 and s[RF_BACK] == 0.02
    ext = steps(s, [(False, False, -0.27, 0.1)] * 99)  # held for 0.1 s (100 steps with the stumble's)
    np.testing.assert_allclose(ext, -0.03)
    ext = steps(s, [(False, False, -0.27, 0.1)] * 12)  # then lowered at the relax rate
    lowering = np.flatnonzero(ext > -0.03)
    assert lowering[0] <= 1
    np.testing.assert_allclose(np.diff(ext[lowering[0] :]), 0.1 * DT, rtol=1e-9)
    assert s[RF_BACK] == pytest.approx(0.02 - 0.1 * DT * (12 - lowering[0]), rel=1e-9)  # the retraction with it


def test_a_face_met_on_the_way_down_is_a_stumble_and_the_lift_grows_while_blocked():
    s = np.zeros(REFLEX_COLUMNS)
    g = gains(rate=0.5, max_lift=0.05)
    steps(s, [(False, False, -0.29, -0.1)] * 3, g)  # a swing, free, descending
    ext = steps(s, [(False, True, -0.30, -0.1)], g, face=True)  # a riser's face: no touchdown
    assert s[RF_EVENT] == STUMBLE and s[RF_TOUCHED] == 0.0 and ext[-1] == -0.03
    ext = steps(s, [(False, True, -0.30, -0.1)] * 10, g, face=True)  # still blocked: 0.5 m/s more
    np.testing.assert_allclose(ext, -0.03 - 0.5 * DT * np.arange(1, 11), rtol=1e-12)
    ext = steps(s, [(False, True, -0.30, -0.1)] * 100, g, face=True)
    assert ext[-1] == -0.05  # the largest lift
    s = np.zeros(REFLEX_COLUMNS)
    steps(s, [(False, False, -0.29, -0.1)] * 3, g)
    steps(s, [(False, True, -0.30, -0.1)], g)  # a tread: the early touchdown, as before
    assert s[RF_EVENT] == EARLY and s[RF_LIFT] == 0.0


def test_a_swing_without_touchdown_relaxes_its_reach():
    s = np.zeros(REFLEX_COLUMNS)
    steps(s, [(True, False, -0.3, 0.0)] * 40)  # 10 mm reached
    ext = steps(s, [(False, False, -0.29, 0.1)] * 150)
    np.testing.assert_allclose(ext[:5], 0.01 - 0.1 * DT * np.arange(1, 6), rtol=1e-9)
    assert ext[-1] == 0.0


def test_a_foot_moves_back_and_down_by_the_legs_kinematics():
    geom = LegGeometry(0.2, 0.2, "forward")
    for hip, knee, back, down in [(0.5, -0.9, 0.02, -0.03), (0.1, -0.8, -0.01, 0.02), (0.3, -1.2, 0.0, 0.0)]:
        h2, k2 = move_foot(0.2, 0.2, -1.0, hip, knee, back, down)
        x0, z0 = forward(geom, hip, knee)
        x1, z1 = forward(geom, h2, k2)
        assert x1 == pytest.approx(x0 - back, abs=1e-12) and z1 == pytest.approx(z0 - down, abs=1e-12)


def test_the_planned_height_is_the_legs_kinematics():
    geom = LegGeometry(0.2, 0.2, "forward")
    h, k, dh, dk, eps = 0.4, -0.7, 1.3, -2.1, 1e-7
    z, dz = planned_height(0.2, 0.2, h, k, dh, dk)
    assert z == pytest.approx(forward(geom, h, k)[1], abs=1e-15)
    numeric = (forward(geom, h + dh * eps, k + dk * eps)[1] - forward(geom, h - dh * eps, k - dk * eps)[1]) / (2 * eps)
    assert dz == pytest.approx(numeric, rel=1e-6)


def replay(cfg, time, contact, face):
    """The reflexes re-implemented with numpy from the documented law: the gait's references at
    the steps (k dt), the feet in the soil at each step's start and whether their soil frame is
    a face (from the saved states)."""
    p, dt = cfg.control.feedback.reflex, cfg.simulation.timestep
    legs = cfg.robot.legs
    q, dq = make_gait(cfg, leg_joint_names(legs.n_legs, legs.dof)).reference(np.arange(len(time)) * dt)
    hip, knee, rate = q[:, 0::2], q[:, 1::2], dq[:, 0::2]
    z = -legs.upper_length * np.cos(hip) - legs.lower_length * np.cos(hip + knee)
    dz = legs.upper_length * np.sin(hip) * rate + legs.lower_length * np.sin(hip + knee) * (rate + dq[:, 1::2])
    n, n_legs = contact.shape
    out = {k: np.zeros((n, n_legs)) for k in ("stance", "reach", "lift", "back", "event")}
    toward = lambda x, step: max(x - step, 0.0) if x > 0 else min(x + step, 0.0)  # noqa: E731
    for i in range(n_legs):
        was, free, touched, reach, lift, back, timer, z_touch, event = False, False, False, 0.0, 0.0, 0.0, 0.0, 0.0, 0
        for k in range(n):
            stance, c = rate[k, i] <= 0.0, contact[k, i]
            if stance != was:
                event, was = 0, stance
                if not stance:
                    free = touched = False
            if stance:
                touched = touched or c
                if touched:
                    reach = toward(reach, p.relax_rate * dt)
                else:
                    reach, event = min(reach + p.reach_rate * dt, p.max_reach), LATE
            else:
                if not c:
                    free = True
                elif free and dz[k, i] < 0.0 and not face[k, i]:
                    if not touched:
                        touched, z_touch, event = True, z[k, i] - reach + lift, EARLY
                elif free:
                    lift = min(max(lift + p.stumble_rate * dt, p.stumble_lift), max(p.max_lift, p.stumble_lift))
                    back, timer, event = p.stumble_back, p.stumble_time, STUMBLE
                if touched:
                    reach = min(max(z[k, i] + lift - z_touch, -p.max_reach), p.max_reach)
                else:
                    reach = toward(reach, p.relax_rate * dt)
            if timer > 0.0:
                timer = max(timer - dt, 0.0)
            else:
                lift, back = toward(lift, p.relax_rate * dt), toward(back, p.relax_rate * dt)
            out["stance"][k, i], out["reach"][k, i], out["event"][k, i] = stance, reach, event
            out["lift"][k, i], out["back"][k, i] = lift, back
    return out, q


@pytest.mark.parametrize(
    "example, duration, extra",
    [
        ("terrain_rough", 1.5, []),
        (
            "terrain_steps",
            3.0,
            ["control.feedback.reflex.face_angle_deg=45", "control.feedback.reflex.stumble_rate=0.4"],
        ),
    ],
)
def test_the_term_replayed_from_the_saved_files(tmp_path, example, duration, extra):
    """From result.npz alone, sampled at every step on rough ground with both terms on (and on
    the steps with the face rule and a growing lift): the phases, reaches, lifts, retractions and
    events are the law's of the gait's references, of the feet in the soil (their penetration in
    the saved states) and of their soil frames' normals; the references the gait's moved by the
    posture and reflex extensions and the retractions through numpy's kinematics."""
    cfg = legsim.load_config(
        f"examples/{example}.toml",
        [
            "simulation.progress=false",
            f"simulation.duration={duration}",
            "simulation.record_interval=0.0005",
            POSTURE,
            REFLEX,
            *extra,
        ],
    )
    legsim.simulate(cfg).save(tmp_path)
    r = legsim.Result.load(tmp_path)
    assert r.status == "ok"
    s = r.signals
    if extra:  # the face rule had faces to act on: feet in a riser's face while their plan swings
        face, contact = faces_and_contacts(r)
        assert (face & contact & ~s["reflex_stance"]).any()
    q = assert_reflex_from_files(r)
    assert {LATE, EARLY, STUMBLE} <= set(np.unique(s["reflex_event"]))  # (every rule acted)
    geom = LegGeometry.from_config(r.config().robot.legs)
    x0, z0 = forward(geom, q[:, 0::2], q[:, 1::2])
    x1, z1 = forward(geom, s["joint_ref"][:, 0::2], s["joint_ref"][:, 1::2])
    extension = s["posture_extension"] + s["reflex_reach"] - s["reflex_lift"]
    np.testing.assert_allclose(x1, x0 - s["reflex_retraction"], atol=1e-12)
    np.testing.assert_allclose(z1, z0 - extension, atol=1e-12)


def faces_and_contacts(r) -> tuple[np.ndarray, np.ndarray]:
    """(n, L) each, from a run's saved signals: whether a foot's soil frame is a face (its normal
    steeper than ``face_angle_deg``), and whether the foot is in the soil at the step's start:
    where the last step ended as the law took it, its start plus the step times the velocity
    the force was applied with (``foot_step_vel``), in that step's frame (at t = 0: the start)."""
    s = r.signals
    angle = r.config().control.feedback.reflex.face_angle_deg
    axes, origin = s["soil_frame_axes"], s["soil_frame_origin"]
    face = axes[:, :, 2, 2] < (np.cos(np.radians(angle)) if angle < 90 else -2.0)
    dt = r.config().simulation.timestep
    height = np.einsum("nlk,nlk->nl", s["foot_pos"] - origin, axes[..., 2]) + dt * s["foot_step_vel"][..., 2]
    contact = np.empty_like(face)
    contact[0] = s["foot_penetration"][0] > 0.0
    contact[1:] = height[:-1] < 0.0
    # where the frame moved since (a free foot's put on the surface under it, or a foot that slid
    # off a riser's face or tread refitted: legsim.physics.contact.leave_soil) the foot starts that
    # step out of the soil
    moved = (origin[1:] != origin[:-1]).any(axis=-1)
    contact[1:] &= ~moved
    return face, contact


def assert_reflex_from_files(r) -> np.ndarray:
    """The reflexes of a run saved with a sample at every step, from its files alone (the phases,
    reaches, lifts, retractions and events: :func:`replay`); returns the gait's references (n, J)."""
    s = r.signals
    face, contact = faces_and_contacts(r)
    mine, q = replay(r.config(), s["time"], contact, face)
    np.testing.assert_array_equal(s["reflex_stance"], mine["stance"].astype(bool))
    np.testing.assert_array_equal(s["reflex_event"], mine["event"].astype(int))
    np.testing.assert_allclose(s["reflex_reach"], mine["reach"], atol=1e-12)
    np.testing.assert_allclose(s["reflex_lift"], mine["lift"], atol=1e-12)
    np.testing.assert_allclose(s["reflex_retraction"], mine["back"], atol=1e-12)
    return q


def trench(tmp_path, depth=0.02):
    """Heights (NPY) of flat ground with a trench across the path, x in (0.30, 0.45) m."""
    x, y = np.arange(-1.5, 6.5 + 1e-9, 0.01), np.arange(-1.5, 1.5 + 1e-9, 0.01)
    X, _ = np.meshgrid(x, y)
    path = tmp_path / "trench.npy"
    np.save(path, np.where((X > 0.30) & (X < 0.45), -depth, 0.0))
    return [
        "ground.terrain.type='heightfield'",
        f"ground.terrain.file='{path}'",
        "ground.terrain.size=[8.0, 3.0]",
        "ground.terrain.center=[2.5, 0.0]",
    ]


def test_a_foot_over_a_trench_reaches_and_finds_its_floor(tmp_path):
    """The paper trot with posture feedback over a 2 cm trench: every stance that begins with
    its foot over the trench and off the ground ends on the trench's floor, and where the foot
    was late the reach it had at touchdown is more than 5 mm: its planned path alone would have
    left it that far above the floor."""
    r = legsim.simulate(
        legsim.load_config(
            None, ["simulation.progress=false", "simulation.duration=3", POSTURE, REFLEX, *trench(tmp_path)]
        )
    )
    assert r.status == "ok"
    g = r.signals
    stance, reached, over = g["reflex_stance"], 0, 0
    for leg in range(4):
        for s in np.flatnonzero(stance[1:, leg] & ~stance[:-1, leg]) + 1:
            if not 0.31 < g["foot_pos"][s, leg, 0] < 0.44 or g["foot_penetration"][s, leg] > 0.0:
                continue  # (not over the trench, or already on the ground)
            over += 1
            k = s + np.argmax(g["contact"][s:, leg])
            assert g["foot_pos"][k, leg, 2] < -0.019  # on the trench's floor
            late = (g["reflex_event"][s : k + 1, leg] == LATE).any()
            reached += bool(late and g["reflex_reach"][k, leg] > 0.005)
    assert over >= 2 and reached >= 1, (over, reached)


def test_a_foot_blocked_by_a_riser_is_lifted_over_it():
    """Three 3 cm steps, both terms on: a front foot stumbling before a riser (within 4 cm: the
    foot's radius is 2 cm) is lifted (the lift acted) and lands on the tread beyond it within
    0.3 s (in the soil there with its frame a tread's, not the next riser's face)."""
    r = legsim.simulate(
        legsim.load_config(
            "examples/terrain_steps.toml", ["simulation.progress=false", "simulation.duration=3", POSTURE, REFLEX]
        )
    )
    g, cfg = r.signals, r.config().ground.terrain
    risers = cfg.steps_start + cfg.step_width * np.arange(cfg.n_steps)
    t = g["time"]
    over = 0
    for leg in (0, 1):
        stumbles = (
            np.flatnonzero((g["reflex_event"][1:, leg] == STUMBLE) & (g["reflex_event"][:-1, leg] != STUMBLE)) + 1
        )
        for s in stumbles:
            x = g["foot_pos"][s, leg, 0]
            ahead = risers[(risers > x - 0.005) & (risers < x + 0.04)]
            if not ahead.size:
                continue
            assert g["reflex_lift"][s, leg] > 0.02
            tread_contact = g["contact"][:, leg] & (g["soil_frame_axes"][:, leg, 2, 2] > 0.99)
            later = (t > t[s]) & (t < t[s] + 0.3) & tread_contact & (g["foot_pos"][:, leg, 0] > ahead[0])
            over += bool(later.any())
            if later.any():
                k = np.argmax(later)
                tread = cfg.step_height * (1 + np.flatnonzero(risers == ahead[0])[0])
                assert g["foot_pos"][k, leg, 2] > tread - 0.005
    assert over >= 1


def test_the_reflexes_are_refused_where_they_cannot_act():
    from pathlib import Path

    from legsim.gym import QuadrupedEnv

    example = Path(__file__).resolve().parents[1] / "examples" / "mjcf_quadruped.toml"
    with pytest.raises(ConfigError, match="control.feedback.reflex.enabled = true needs legsim's own legs"):
        legsim.simulate(legsim.load_config(example, ["simulation.progress=false", "simulation.duration=0.01", REFLEX]))
    with pytest.raises(ConfigError, match="control.feedback.reflex.enabled = true offsets joint references"):
        QuadrupedEnv(None, [REFLEX], action="torque", normalize_actions=False).reset(seed=0)


def test_a_reflex_run_draws_its_figure_and_the_gait_diagram_its_phases():
    from legsim.seeing.plots import FIGURES, commanded_stance

    r = legsim.simulate(legsim.load_config(None, ["simulation.progress=false", "simulation.duration=0.6", REFLEX]))
    figures = r.plot()
    assert set(figures) == set(FIGURES)
    axes = figures["feedback"].axes
    assert [ax.get_ylabel() for ax in axes] == ["reflex reach\n[mm]", "stumble lift\n[mm]"]
    assert axes[0].get_lines()[0].get_ydata() == pytest.approx(1e3 * r.signals["reflex_reach"][:, 0])
    np.testing.assert_array_equal(commanded_stance(r), r.signals["reflex_stance"])
    assert "posture_extension" not in r.signals


# -- both feedback terms over their fields' ranges (Hypothesis) ----------------------------

from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


def log_uniform(lo: float, hi: float):
    """Floats spread evenly in log scale over [lo, hi], or 0."""
    return st.one_of(st.just(0.0), st.floats(np.log10(lo), np.log10(hi)).map(lambda e: 10.0**e))


FEEDBACK_FIELDS = st.fixed_dictionaries(
    {
        "posture.tilt_gain": log_uniform(1e-2, 1e2),
        "posture.tilt_rate_gain": log_uniform(1e-4, 1.0),
        "posture.tilt_integral_gain": log_uniform(1e-2, 1e2),
        "posture.height_gain": log_uniform(1e-2, 1e2),
        "posture.height_rate_gain": log_uniform(1e-4, 1.0),
        "posture.height_integral_gain": log_uniform(1e-2, 1e2),
        "posture.max_extension": st.floats(1e-3, 0.3),
        "posture.rate_filter": st.floats(0.0, 0.1),
        "posture.lean_gain": st.floats(0.0, 1.5),
        "reflex.reach_rate": st.floats(1e-3, 5.0),
        "reflex.max_reach": st.floats(1e-3, 0.3),
        "reflex.relax_rate": st.floats(1e-3, 5.0),
        "reflex.stumble_lift": st.floats(0.0, 0.2),
        "reflex.stumble_time": st.floats(0.0, 0.5),
        "reflex.stumble_back": st.floats(0.0, 0.2),
        "reflex.stumble_rate": st.floats(0.0, 2.0),
        "reflex.max_lift": st.floats(1e-3, 0.3),
        "reflex.face_angle_deg": st.floats(1.0, 90.0),
    }
)


@settings(max_examples=15, deadline=None, derandomize=True)
@given(fields=FEEDBACK_FIELDS, height=st.one_of(st.none(), st.floats(0.15, 0.4)))
def test_both_terms_from_the_saved_files_over_the_fields_ranges(fields, height, tmp_path_factory):
    """Every field of the posture term and the reflexes drawn over its range (Hypothesis,
    derandomized), 0.5 s on rough ground sampled at every step: the run says how it ended, and
    from its files alone each term is its law and the references are the gait's with each foot
    moved back by the lean and the retraction and down by the extensions (brought back inside
    the leg's reach along the hip-foot line where that target is out of it), numpy's kinematics."""
    over = [
        "simulation.progress=false",
        "simulation.duration=0.5",
        "simulation.record_interval=0.0005",
        POSTURE,
        REFLEX,
        *[f"control.feedback.{k}={v!r}" for k, v in fields.items()],
    ]
    if height is not None:
        over.append(f"control.feedback.posture.height={height!r}")
    r = legsim.simulate(legsim.load_config("examples/terrain_rough.toml", over))
    assert r.status in ("ok", "fell"), r.summary["error"]
    out = tmp_path_factory.mktemp("run")
    r.save(out)
    r = legsim.Result.load(out)
    from test_feedback import assert_posture_from_files

    assert_posture_from_files(r)
    q = assert_reflex_from_files(r)
    s, legs = r.signals, r.config().robot.legs
    w, x, y, zq = s["base_quat"].T
    sin_pitch = 2.0 * (x * zq - w * y)
    z_plan = -legs.upper_length * np.cos(q[:, 0::2]) - legs.lower_length * np.cos(q[:, 0::2] + q[:, 1::2])
    lean = fields["posture.lean_gain"] * -z_plan * (sin_pitch / np.sqrt(1.0 - sin_pitch**2))[:, None]
    np.testing.assert_allclose(s["posture_lean"], lean, atol=1e-12)
    geom = LegGeometry.from_config(legs)
    x0, z0 = forward(geom, q[:, 0::2], q[:, 1::2])
    x1, z1 = forward(geom, s["joint_ref"][:, 0::2], s["joint_ref"][:, 1::2])
    xt = x0 - s["posture_lean"] - s["reflex_retraction"]
    zt = z0 - (s["posture_extension"] + s["reflex_reach"] - s["reflex_lift"])
    reach = np.hypot(xt, zt)
    hi, lo = legs.upper_length + legs.lower_length, abs(legs.upper_length - legs.lower_length)
    inside = (reach <= 0.999 * hi) & (reach >= 1.001 * lo)
    np.testing.assert_allclose(x1[inside], xt[inside], atol=1e-9)
    np.testing.assert_allclose(z1[inside], zt[inside], atol=1e-9)
    clamped = np.clip(reach, 1.001 * lo, 0.999 * hi)
    np.testing.assert_allclose(np.hypot(x1, z1)[~inside], clamped[~inside], rtol=1e-9)
    np.testing.assert_allclose(np.arctan2(x1, -z1)[~inside], np.arctan2(xt, -zt)[~inside], atol=1e-9)
