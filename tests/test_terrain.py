"""Terrain: the surface against MuJoCo's own geometry and closed forms, the soil law in the local
frame recomputed from the saved files, equilibrium and sliding on a slope, steps, bad input."""

import math
from pathlib import Path
from types import SimpleNamespace

import mujoco
import numpy as np
import pytest
from conftest import requires_rendering
from hypothesis import given, settings
from hypothesis import strategies as st
from test_contact import assert_status_follows_the_unresolved_impulse, assert_the_coulomb_law, recompute_law
from typer.testing import CliRunner

import legsim
from legsim.cli import app
from legsim.physics.soil import step_force
from legsim.robots.model import build_model
from legsim.robots.terrain import frame_quat


def terrain(*over):
    return legsim.load_config(None, ["simulation.progress=false", *over])


def test_the_feet_surface_is_the_surface_mujoco_collides_with():
    """Heights under random points equal a vertical ray cast on the compiled model's geoms."""
    for over in (
        ["ground.terrain.type='rough'", "ground.terrain.amplitude=0.02"],
        ["ground.terrain.type='slope'", "ground.terrain.slope_deg=-12", "ground.terrain.direction_deg=30"],
        ["ground.terrain.type='steps'"],
    ):
        robot = build_model(terrain(*over))
        m = robot.model
        d = mujoco.MjData(m)
        d.qpos[0] = -100.0  # the robot out of the way
        mujoco.mj_forward(m, d)
        rng = np.random.default_rng(0)
        for x, y in rng.uniform([-1, -1], [5, 1], size=(200, 2)):
            if (
                robot.terrain.kind == 2
                and np.min(np.abs(robot.terrain.prm[1 : 1 + int(robot.terrain.prm[0])] - x)) < 1e-6
            ):
                continue
            geom = np.array([-1], dtype=np.int32)
            dist = mujoco.mj_ray(m, d, np.array([x, y, 2.0]), np.array([0.0, 0.0, -1.0]), None, 1, -1, geom)
            assert abs((2.0 - dist) - robot.terrain.height(x, y)) < 1e-9, (over, x, y)


def test_slope_and_steps_in_closed_form():
    t = build_model(
        terrain("ground.terrain.type='slope'", "ground.terrain.slope_deg=10", "ground.terrain.direction_deg=90")
    ).terrain
    assert t.height(3.0, 2.0) == pytest.approx(2.0 * math.tan(math.radians(10)))
    np.testing.assert_allclose(
        t.normal(1.0, 1.0), [0, -math.sin(math.radians(10)), math.cos(math.radians(10))], atol=1e-12
    )
    s = build_model(
        terrain(
            "ground.terrain.type='steps'",
            "ground.terrain.n_steps=2",
            "ground.terrain.step_width=0.3",
            "ground.terrain.steps_start=0.5",
            "ground.terrain.landing=0.4",
            "ground.terrain.step_height=0.05",
        )
    ).terrain
    x = np.array([0.4, 0.6, 0.9, 1.3, 1.5, 1.8, 2.0])
    np.testing.assert_allclose(s.height(x, 0.0), [0, 0.05, 0.10, 0.10, 0.05, 0, 0])


def test_a_foot_below_a_tread_gets_the_face_that_reaches_its_height():
    """Steps rising 3 cm at x = 0.4 and 0.7 m: a foot that crossed a riser at its height gets that
    riser's face; a foot below a tread near the next riser, whose face starts above it, gets the
    tread (it is inside the block under the tread), not that riser (which would let it sink
    through the tread unseen)."""
    from legsim.robots.terrain import STEPS, place_frames

    t = build_model(
        terrain(
            "ground.terrain.type='steps'",
            "ground.terrain.n_steps=2",
            "ground.terrain.step_width=0.3",
            "ground.terrain.steps_start=0.4",
            "ground.terrain.step_height=0.03",
        )
    ).terrain
    assert t.kind == STEPS
    feet = {
        "past riser 2 at its height": (0.703, 0.045),
        "below tread 1, near riser 2": (0.699, 0.022),
        "below tread 1, near riser 1": (0.405, 0.010),
    }
    site_xpos = np.array([[x, 0.0, z] for x, z in feet.values()])
    pos, quat = np.zeros((3, 3)), np.zeros((3, 4))
    place_frames(t.kind, t.prm, t.grid, site_xpos, np.arange(3), np.ones(3, dtype=bool), pos, quat)
    zaxis = []
    for q in quat:  # each frame's normal: the third column of its rotation
        mat = np.zeros(9)
        mujoco.mju_quat2Mat(mat, q)
        zaxis.append(mat.reshape(3, 3)[:, 2])
    np.testing.assert_allclose(zaxis[0], [-1, 0, 0], atol=1e-12)  # riser 2's face, at the foot's height
    np.testing.assert_allclose(pos[0], [0.7, 0.0, 0.045], atol=1e-12)
    np.testing.assert_allclose(zaxis[1], [0, 0, 1], atol=1e-12)  # tread 1 (riser 2's face starts at 3 cm)
    np.testing.assert_allclose(pos[1], [0.699, 0.0, 0.03], atol=1e-12)
    np.testing.assert_allclose(zaxis[2], [-1, 0, 0], atol=1e-12)  # riser 1's face is nearer than tread 1's top
    np.testing.assert_allclose(pos[2], [0.4, 0.0, 0.010], atol=1e-12)


def test_a_foot_that_leaves_its_face_or_tread_moves_to_the_surface_it_is_at():
    """Steps rising 3 cm at x = 0.4 and 0.7 m. A foot in riser 1's face stays there while its
    height is on the face (0-3 cm); above the face's top edge its frame is tread 1's plane. In
    the corner at the face's foot it takes the surface it is deeper in: the ground's plane, or
    riser 1's face for a foot in the ground pushed deeper into the block under tread 1. Over
    the ground a foot keeps its frame."""
    from legsim.robots.terrain import STEPS, refit_frame

    t = build_model(
        terrain(
            "ground.terrain.type='steps'",
            "ground.terrain.n_steps=2",
            "ground.terrain.step_width=0.3",
            "ground.terrain.steps_start=0.4",
            "ground.terrain.step_height=0.03",
        )
    ).terrain
    assert t.kind == STEPS
    face, tread = np.zeros(4), np.zeros(4)
    frame_quat(-1.0, 0.0, 0.0, face)
    frame_quat(0.0, 0.0, 1.0, tread)

    def refit(foot, origin, quat):
        pos, q = np.array(origin, float), quat.copy()
        return refit_frame(t.kind, t.prm, t.grid, np.array(foot, float), pos, q), pos, q

    moved, pos, q = refit((0.401, 0.1, 0.02), (0.4, 0.0, 0.01), face)
    assert not moved and np.array_equal(q, face) and pos[0] == 0.4
    moved, pos, q = refit((0.401, 0.1, 0.0301), (0.4, 0.0, 0.01), face)  # over the top edge
    assert moved
    np.testing.assert_allclose(pos, [0.401, 0.1, 0.03], atol=1e-15)
    np.testing.assert_allclose(q, tread, atol=1e-15)
    moved, pos, q = refit((0.4004, 0.1, -0.0005), (0.4, 0.0, 0.01), face)  # deeper in the ground than the face
    assert moved
    np.testing.assert_allclose(pos, [0.4004, 0.1, 0.0], atol=1e-15)
    np.testing.assert_allclose(q, tread, atol=1e-15)
    moved, pos, q = refit((0.4006, 0.1, -0.0005), (0.4, 0.0, 0.01), face)  # deeper in the face: it stays
    assert not moved
    moved, pos, q = refit((0.402, 0.1, -0.0002), (0.35, 0.0, 0.0), tread)  # deeper into the block under tread 1
    assert moved
    np.testing.assert_allclose(pos, [0.4, 0.1, 0.0], atol=1e-15)
    np.testing.assert_allclose(q, face, atol=1e-15)
    for foot in ((0.398, 0.1, -0.0002), (0.45, 0.1, 0.031), (0.4001, 0.1, -0.0002)):  # over the ground; above
        # tread 1; in the corner, deeper in the ground than in the riser
        moved, pos, q = refit(foot, (0.35, 0.0, 0.0), tread)
        assert not moved and np.array_equal(q, tread)
    flat = build_model(terrain()).terrain
    assert not refit_frame(flat.kind, flat.prm, flat.grid, np.array([0.4, 0, -0.01]), np.zeros(3), face.copy())


def test_a_sliding_foots_frame_follows_a_height_field_beyond_the_tolerance():
    """On rough ground a frame put on the field at one point is the field's tangent plane there.
    A foot a millimetre away keeps it while the field under it is within the tolerance of that
    plane; far enough that the field leaves the plane by more, the frame moves onto the field
    under the foot: origin at the field's height there, z axis its normal. Slopes and steps are
    planes: no frame follows them."""
    from legsim.robots.terrain import GRID, SURFACE_TOLERANCE, follow_surface, surface

    t = build_model(terrain("ground.terrain.type='rough'", "ground.terrain.amplitude=0.04")).terrain
    assert t.kind == GRID
    x0, y0 = 0.3, 0.05
    z0, nx, ny, nz = surface(t.kind, t.prm, t.grid, x0, y0)
    quat = np.zeros(4)
    frame_quat(nx, ny, nz, quat)

    def off(x):  # the field under (x, y0) off the plane, along its normal, m
        z = surface(t.kind, t.prm, t.grid, x, y0)[0]
        return nx * (x - x0) + nz * (z - z0)

    near = x0 + 1e-3
    assert abs(off(near)) <= SURFACE_TOLERANCE
    pos, q = np.array([x0, y0, z0]), quat.copy()
    assert not follow_surface(t.kind, t.prm, t.grid, np.array([near, y0, z0]), pos, q, SURFACE_TOLERANCE)
    assert np.array_equal(pos, [x0, y0, z0]) and np.array_equal(q, quat)
    far = next(x for x in x0 + np.arange(1, 400) * 1e-3 if abs(off(x)) > SURFACE_TOLERANCE)
    assert follow_surface(t.kind, t.prm, t.grid, np.array([far, y0, z0 - 1e-3]), pos, q, SURFACE_TOLERANCE)
    z1, mx, my, mz = surface(t.kind, t.prm, t.grid, far, y0)
    expected = np.zeros(4)
    frame_quat(mx, my, mz, expected)
    np.testing.assert_allclose(pos, [far, y0, z1], atol=1e-15)
    np.testing.assert_allclose(q, expected, atol=1e-15)
    for plane in (terrain("ground.terrain.type='slope'", "ground.terrain.slope_deg=10"), terrain()):
        pt = build_model(plane).terrain
        assert not follow_surface(pt.kind, pt.prm, pt.grid, np.array([far, y0, -1.0]), np.zeros(3), quat.copy(), 0.0)


def recompute_law_with_refits(lr, origin, axes, p, h, carried=False):
    """:func:`test_contact.recompute_law` in the feet's saved frames, with a contact that starts
    afresh where a foot's frame moved while it was in the soil (a refit on steps), or with
    ``carried`` (a sliding foot's frame following a height field) one that stays, its anchor the
    same world point in the new frame. Returns the (n, L, 3) forces and how many such moves the
    files show."""
    n, L = lr.time.size, lr.foot_pos.shape[1]
    out, refits = np.zeros((n, L, 3)), 0
    anchor, inside = lr.foot_pos[0, :, :2].copy(), np.zeros(L, bool)
    for i in range(n):
        if i:
            moved = (np.abs(origin[i] - origin[i - 1]).sum(1) > 0) | (np.abs(axes[i] - axes[i - 1]).sum((1, 2)) > 0)
            refits += int((moved & inside).sum())
            if carried:
                for leg in np.flatnonzero(moved & inside):
                    world = origin[i - 1, leg] + axes[i - 1, leg, :, :2] @ anchor[leg]
                    anchor[leg] = (axes[i, leg].T @ (world - origin[i, leg]))[:2]
            else:
                inside = inside & ~moved
        sf = step_force(lr.foot_pos[i], lr.foot_step_vel[i], anchor, inside, p, h)
        out[i], anchor, inside = sf.force, sf.next_anchor, sf.ends_inside
    return out, refits


def test_a_foot_sliding_over_a_height_field_follows_the_field_and_keeps_the_law():
    """The rough ground's closed-loop trot on a Coulomb-bounded soil, 3 s: the feet slide 13-18 cm
    in all. A stance's frame is the plane at touchdown; with it held for the whole stance a
    sliding foot was 8.4 mm off the field it slid on (and, on another run, 46 mm below it, where
    a new frame then gave it 6.6 kN at once and the run diverged). From the saved files: a foot
    sliding in the soil is within the tolerance (plus a step's travel) of the field under it, its
    frame moved in the soil more than ten times, and every step is the law with the anchor
    carried into each new frame (sliding feet on the cone within SLIDE_TOL in its direction,
    sticking ones exactly, normal forces exactly, none outside the cone), and the discrete momentum
    balance closes across the carried frames to 1e-9 N s. Every step is resolved:
    at 1.686 s a rear foot slid on the cone while its tangential force, pushing through the leg,
    lifted it (at no normal force it sank, the law asking 3.1 kN; at that force it was lifted out,
    the law asking none); its normal row flipped between the two until the step's tries were
    spent and the run ended ``unresolved``, before that row joined the coupled solve."""
    from legsim.physics.contact import ATOL, RTOL, SLIDE_TOL
    from legsim.robots.terrain import SURFACE_TOLERANCE, surface_many

    cfg = legsim.load_config(
        "examples/walk_rough.toml",
        [
            "simulation.progress=false",
            "simulation.duration=3.0",
            "simulation.record_interval=0.0005",
            "ground.soil.friction=0.8",
        ],
    )
    sim = legsim.Simulation(cfg)
    r = sim.run()
    assert r.status == "ok", r.summary["error"]
    assert r.summary["contact_inexact_steps"] == 0 and r.soil_exact.all()
    t = build_model(cfg).terrain
    axes, origin, p = r.signals["soil_frame_axes"], r.signals["soil_frame_origin"], r.foot_pos
    field = np.stack([p[..., 0], p[..., 1], surface_many(t.kind, t.prm, t.grid, p[..., 0], p[..., 1])[..., 0]], -1)
    off = np.abs(np.einsum("nla,nla->nl", field - origin, axes[..., :, 2]))  # the field off the frame's plane
    sliding = r.contact & r.sliding
    assert sliding.sum() > 1000 and off[sliding].max() <= 4 * SURFACE_TOLERANCE  # (8.4 mm before)
    moved = (np.abs(np.diff(origin, axis=0)).sum(-1) > 0) & r.contact[:-1] & r.contact[1:]
    assert moved.sum() > 10
    # the law from the files, each foot's anchor carried into its new frame as a world point
    expected, _ = recompute_law_with_refits(local(r), origin, axes, sim.soil, cfg.simulation.timestep, carried=True)
    n = r.time.size
    f = r.foot_force_step
    size, cap = np.hypot(f[..., 0], f[..., 1]), np.hypot(expected[..., 0], expected[..., 1])
    assert np.all(size <= 0.8 * f[..., 2] * (1 + 1e-6) + 1e-5)  # never outside the cone
    exact = r.soil_exact[:, None]
    slide = r.sliding & exact & (cap > 1e-3)
    assert np.all(size[slide] >= (1 - SLIDE_TOL) * cap[slide] - 1e-5)
    along = expected[..., :2][slide] * (size[slide] / cap[slide])[:, None]
    assert np.all(np.abs(f[..., :2][slide] - along) <= ATOL + RTOL * np.abs(along) + 1e-9)
    stick = ~r.sliding & exact
    np.testing.assert_allclose(f[stick], expected[stick], rtol=0, atol=1e-6)
    np.testing.assert_allclose(f[..., 2][r.soil_exact], expected[..., 2][r.soil_exact], rtol=0, atol=1e-6)
    # the momentum balance from the files closes across the carried frames, at every step where
    # MuJoCo has no contact of its own (from 1.7 s a knee brushes the field: not a soil force)
    from test_contact import free_body_balance

    robot = build_model(cfg)
    m, d = robot.model, mujoco.MjData(robot.model)
    own = np.zeros(n - 1, bool)
    for i, state in enumerate(r.state[:-1]):
        mujoco.mj_setState(m, d, state, mujoco.mjtState.mjSTATE_INTEGRATION)
        mujoco.mj_forward(m, d)
        own[i] = d.ncon > 0
    residual = np.abs(free_body_balance(r, cfg)).max(axis=1)
    assert (moved.any(axis=1) & ~own).sum() > 5  # carried frames inside the checked steps
    assert residual[~own].max() < 1e-9  # N s: every force that acted is saved


def test_a_foot_sliding_on_a_riser_face_never_passes_its_edges():
    """The closed-loop trot over 6 cm steps on a Coulomb-bounded soil: feet slide up and down
    the risers' faces. Until a foot left the face at its edges it slid 4 cm below the ground
    inside the face's plane and the run diverged at 1.27 s; now, from the saved files, every
    foot in a face is within one step's travel of the face's span, the run does not diverge,
    and every step is the law in the saved frames with the refits' fresh contacts (sticking
    feet exactly, sliding ones on the cone within SLIDE_TOL, none outside it; without the
    refits the recomputed law misses by kilonewtons), and the momentum balance closes."""
    from test_contact import momentum_residual

    from legsim.physics.contact import SLIDE_TOL

    cfg = legsim.load_config(
        "examples/walk_steps.toml",
        [
            "simulation.progress=false",
            "simulation.duration=2.0",
            "simulation.record_interval=0.0005",
            "ground.soil.friction=0.8",
            "ground.terrain.face_friction=0.8",  # (the faces the soil's bound, as on the treads)
            # (feet that meet the faces: the preset before the lookahead and the heading)
            "control.feedback.lookahead.enabled=false",
            "control.feedback.heading.enabled=false",
            "control.feedback.posture.lean_gain=0.741",
        ],
    )
    sim = legsim.Simulation(cfg)
    r = sim.run()
    assert r.status != "diverged", r.summary["error"]
    axes, origin = r.signals["soil_frame_axes"], r.signals["soil_frame_origin"]
    on_face = r.contact & (np.abs(axes[..., 2, 2]) < 1e-9)
    assert on_face.sum() > 20  # feet did meet the faces
    t = build_model(cfg).terrain
    k = int(t.prm[0])
    risers = t.prm[1 : 1 + k]
    z = r.foot_pos[..., 2][on_face]
    which = np.argmin(np.abs(origin[..., 0][on_face][:, None] - risers[None, :]), axis=1)
    lo = np.minimum(t.prm[1 + k + which], t.prm[2 + k + which])
    hi = np.maximum(t.prm[1 + k + which], t.prm[2 + k + which])
    travel = np.abs(r.foot_vel[..., 2][on_face]).max() * cfg.simulation.timestep
    assert z.min() >= lo.min() - travel - 1e-9 and np.all(z >= lo - travel - 1e-9) and np.all(z <= hi + travel + 1e-9)
    expected, refits = recompute_law_with_refits(local(r), origin, axes, sim.soil, cfg.simulation.timestep)
    assert refits > 3
    f = r.foot_force_step
    size, cap = np.hypot(f[..., 0], f[..., 1]), np.hypot(expected[..., 0], expected[..., 1])
    assert np.all(size <= 0.8 * f[..., 2] * (1 + 1e-6) + 1e-5)  # never outside the cone
    exact = r.soil_exact[:, None]
    slide = r.sliding & exact & (cap > 1e-3)
    assert slide.sum() > 100 and np.all(size[slide] >= (1 - SLIDE_TOL) * cap[slide] - 1e-5)
    stick = ~r.sliding & exact
    np.testing.assert_allclose(f[stick], expected[stick], rtol=0, atol=1e-6)
    np.testing.assert_allclose(f[..., 2][r.soil_exact], expected[..., 2][r.soil_exact], rtol=0, atol=1e-6)
    residual = momentum_residual(r, cfg)  # N s per 0.5 ms interval: the impacts' intervals are the largest
    assert np.quantile(np.abs(residual).max(axis=1), 0.99) < 1e-3
    assert np.abs(residual.sum(axis=0)).max() < 3e-2  # over 2 s, against 816 N s of the weight's impulse


def test_a_riser_face_with_its_own_friction_bounds_only_the_feet_on_it(tmp_path):
    """``ground.terrain.face_friction``: from the saved files of the walk over 6 cm steps
    (walk_steps.toml, whose faces have 0.5), every step of a foot in the soil on a riser's face
    (its frame's normal horizontal) is inside that face's cone, those that slide are on it (the
    Coulomb law's sliding branch, within SLIDE_TOL), the treads keep the paper's unbounded law
    (forces far outside the cone), and the momentum balance closes with the saved forces; without
    it (the file without its face_friction line) the same run's faces hold forces outside the
    cone."""
    from test_contact import free_body_balance

    from legsim.physics.contact import SLIDE_TOL

    text = Path("examples/walk_steps.toml").read_text()
    assert "face_friction = 0.5" in text
    bare = tmp_path / "walk_steps_soil_faces.toml"
    bare.write_text("\n".join(line for line in text.splitlines() if not line.startswith("face_friction")))
    over = [
        "simulation.progress=false",
        "simulation.duration=2.5",
        "simulation.record_interval=0.0005",
        # (feet that meet the faces: the preset before the lookahead and the heading)
        "control.feedback.lookahead.enabled=false",
        "control.feedback.heading.enabled=false",
        "control.feedback.posture.lean_gain=0.741",
    ]
    runs = {}
    for mu, path in ((None, bare), (0.5, Path("examples/walk_steps.toml"))):
        legsim.simulate(legsim.load_config(path, over)).save(tmp_path / str(mu))
        r = legsim.Result.load(tmp_path / str(mu))
        assert r.config().ground.terrain.face_friction == mu
        assert r.status == "ok", r.summary["error"]
        axes, f = r.signals["soil_frame_axes"], r.signals["foot_force_step"]
        face = r.contact & (np.abs(axes[..., 2, 2]) < 0.5)
        tread = r.contact & (np.abs(axes[..., 2, 2]) > 0.99)
        runs[mu] = (face, tread, np.hypot(f[..., 0], f[..., 1]), f[..., 2], r.signals["sliding"].astype(bool))
        if mu is not None:
            exact = r.signals["soil_exact"].astype(bool)[:, None]
            assert np.abs(free_body_balance(r, r.config())).max() < 1e-9  # N s: every force that acted is saved
    face, tread, size, normal, sliding = runs[0.5]
    assert face.sum() > 20  # feet met the faces
    assert np.all(size[face] <= 0.5 * normal[face] * (1 + 1e-6) + 1e-5)
    on = face & sliding & exact
    assert on.sum() > 5 and np.all(size[on] >= (1 - SLIDE_TOL) * 0.5 * normal[on] - 1e-5)
    assert (size[tread] > 0.5 * normal[tread] + 1.0).sum() > 50
    assert not (tread & sliding).any()  # a tread's law has no bound: nothing slides there
    face, _, size, normal, _ = runs[None]
    assert (size[face] > 0.5 * normal[face] + 1.0).any()


@pytest.mark.parametrize("normal", [(0, 0, 1), (0.3, -0.2, 0.9), (-1, 0, 0), (1, 0, 0), (0, 0.6, 0.8)])
def test_a_soil_frame_is_a_rotation_with_the_normal_as_its_z_axis(normal):
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    q = np.zeros(4)
    frame_quat(*n, q)
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, q)
    R = R.reshape(3, 3)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_allclose(R[:, 2], n, atol=1e-12)


def local(r):
    """The result seen in each foot's soil frame: foot positions in it (the law's inputs)."""
    rel = r.foot_pos - r.signals["soil_frame_origin"]
    pos = np.einsum("nlab,nla->nlb", r.signals["soil_frame_axes"], rel)
    return SimpleNamespace(time=r.time, foot_pos=pos, foot_step_vel=r.foot_step_vel)


@pytest.mark.parametrize(
    "over",
    [
        ["ground.terrain.type='slope'", "ground.terrain.slope_deg=8"],
        ["ground.terrain.type='rough'"],
        ["ground.terrain.type='slope'", "ground.terrain.slope_deg=-6", "ground.soil.tangential_limit=[-150, 150]"],
    ],
)
def test_on_terrain_every_step_is_the_law_in_the_local_frame_from_the_files(over):
    """Positions taken into each foot's frame from the saved frames: the force of every step is
    equations (1) and (2) there (or a documented held-free step), the bounds hold, and the force
    recorded in world axes is that force turned by the frame."""
    cfg = legsim.load_config(
        "examples/paper_quadruped.toml",
        ["simulation.progress=false", "simulation.duration=1.5", "simulation.record_interval=0.0005", *over],
    )
    sim = legsim.Simulation(cfg)
    r = sim.run()
    assert r.status == "ok", r.summary["error"]
    lr = local(r)
    expected = recompute_law(lr, sim.soil, cfg.simulation.timestep)
    close = np.abs(r.foot_force_step - expected) <= 1e-6 * np.abs(expected).max()
    held_free = (np.abs(r.foot_force_step).max(axis=2) == 0) & (lr.foot_pos[..., 2] >= 0)
    assert np.all(close.all(axis=2) | held_free)
    assert r.soil_exact.mean() > 0.9
    lo, hi = sim.soil.t_limit
    assert r.foot_force_step[..., :2].min() >= lo and r.foot_force_step[..., :2].max() <= hi
    # with one step per sample the interval force is the step force, in world axes
    world = np.einsum("nlab,nlb->nla", r.signals["soil_frame_axes"], r.foot_force_step)
    np.testing.assert_allclose(r.foot_force, world, rtol=0, atol=1e-9 * np.abs(world).max())
    # every touchdown on the local surface: the anchor of a foot entering is on the frame's plane
    entering = r.contact[1:] & ~r.contact[:-1]
    assert entering.sum() > 4
    depth = r.foot_penetration
    np.testing.assert_allclose(depth, np.maximum(0, -lr.foot_pos[..., 2]), atol=1e-12)


TERRAINS = st.one_of(
    st.builds(lambda a: ["ground.terrain.type='slope'", f"ground.terrain.slope_deg={a!r}"], st.floats(-15.0, 15.0)),
    st.builds(
        lambda h, x: [
            "ground.terrain.type='steps'",
            f"ground.terrain.step_height={h!r}",
            f"ground.terrain.steps_start={x!r}",
            "ground.terrain.step_width=0.1",
        ],
        st.floats(0.005, 0.04),
        st.floats(0.12, 0.3),
    ),
    st.builds(
        lambda a, seed: [
            "ground.terrain.type='rough'",
            f"ground.terrain.amplitude={a!r}",
            f"ground.terrain.seed={seed}",
        ],
        st.floats(0.002, 0.02),
        st.integers(0, 1000),
    ),
)


@settings(max_examples=12, deadline=None, derandomize=True)
@given(
    terrain=TERRAINS,
    friction=st.one_of(st.none(), st.floats(0.3, 1.2)),
    limit=st.one_of(st.none(), st.floats(20.0, 400.0)),
)
def test_on_any_terrain_each_step_is_the_law_in_its_frame_from_the_files(terrain, friction, limit):
    """Slopes, steps (the front feet at or near a riser) and rough ground drawn by Hypothesis
    (derandomized), with or without a Coulomb bound and a tangential saturation, 0.5 s of the
    paper trot sampled at every step: the status follows the impulse the contact could not match,
    every bound holds on the force that acted, and where the contact matched every step the force
    is the law in each foot's frame recomputed from the files (sliding feet: on the cone, in the
    law's direction, from the file's anchors), or a documented held-free step."""
    over = ["simulation.progress=false", "simulation.duration=0.5", "simulation.record_interval=0.0005", *terrain]
    if friction is not None:
        over.append(f"ground.soil.friction={friction!r}")
    if limit is not None:
        over.append(f"ground.soil.tangential_limit=[{-limit!r}, {limit!r}]")
    cfg = legsim.load_config("examples/paper_quadruped.toml", over)
    sim = legsim.Simulation(cfg)
    r = sim.run()
    assert_status_follows_the_unresolved_impulse(r)
    p, h, f = sim.soil, cfg.simulation.timestep, r.foot_force_step
    assert np.isfinite(f).all() and f[..., 2].min() >= 0.0
    assert p.t_limit[0] <= f[..., :2].min() and f[..., :2].max() <= p.t_limit[1]
    if friction is not None:
        assert np.all(np.hypot(f[..., 0], f[..., 1]) <= friction * f[..., 2] * (1 + 1e-6) + 1e-5)
    if r.summary["contact_unresolved_impulse_Ns"] > 0.0:
        return
    lr = local(r)
    # a foot whose frame moved between two steps (put on the surface while free, or refitted after
    # sliding off a riser's face or tread: legsim.physics.contact.leave_soil) starts afresh; on a
    # height field a sliding foot's frame follows the field with its contact carried over
    # (legsim.physics.contact.carry_contact)
    origin, axes = r.signals["soil_frame_origin"], r.signals["soil_frame_axes"]
    moved = (origin[1:] != origin[:-1]).any(axis=-1) | (axes[1:] != axes[:-1]).any(axis=(-2, -1))
    if friction is not None:
        fields = ("soil_anchor", "sliding", "soil_exact", "foot_force_step", "contact")
        grid = cfg.ground.terrain.type == "rough"
        assert_the_coulomb_law(
            SimpleNamespace(**vars(lr), **{k: getattr(r, k) for k in fields}),
            p,
            h,
            moved=None if grid else moved,
            carried=moved if grid else None,
        )
        return
    expected = recompute_law(lr, p, h, moved)
    close = np.abs(f - expected) <= 1e-6 * np.abs(expected).max()
    held_free = (np.abs(f).max(axis=2) == 0) & (lr.foot_pos[..., 2] >= 0)
    assert np.all(close.all(axis=2) | held_free)


def test_standing_on_a_slope_the_forces_balance_gravity_along_the_normal_and_the_slope():
    theta = math.radians(10)
    r = legsim.simulate(
        terrain(
            "simulation.duration=4", "gait.type='stand'", "ground.terrain.type='slope'", "ground.terrain.slope_deg=10"
        )
    )
    assert r.status == "ok"
    weight = r.summary["total_mass_kg"] * 9.81
    last = r.time > 3.0
    total = r.foot_force[last].sum(axis=1).mean(axis=0)
    np.testing.assert_allclose(total / weight, [0, 0, 1], atol=1e-4)
    normal = np.array([-math.sin(theta), 0, math.cos(theta)])
    uphill = np.array([math.cos(theta), 0, math.sin(theta)])
    assert total @ normal / weight == pytest.approx(math.cos(theta), abs=1e-4)
    assert total @ uphill / weight == pytest.approx(math.sin(theta), abs=1e-4)  # the soil holds it up the slope


@pytest.mark.parametrize("mu", [0.12, 0.165, 0.19, 0.25])
def test_with_the_coulomb_bound_the_robot_slides_down_exactly_when_tan_theta_exceeds_mu(mu):
    """A standing robot on a 10 degree slope (tan = 0.1763), all feet sliding: its centre of mass
    accelerates down the slope at g (sin - mu cos) when mu < tan (0.12, 0.165), and decelerates at
    the same law when mu > tan (0.19: it slid from the drop onto the slope and is stopping); a
    bound well above tan (0.25) holds it (no foot slides)."""
    theta = math.radians(10)
    r = legsim.simulate(
        terrain(
            "simulation.duration=2",
            "gait.type='stand'",
            "ground.terrain.type='slope'",
            "ground.terrain.slope_deg=10",
            f"ground.soil.friction={mu}",
        )
    )
    assert r.status == "ok", r.summary["error"]
    t, x = r.time, r.com_pos[:, 0]
    window = (t > 1.0) & (t < 2.0)
    accel = 2 * np.polyfit(t[window], x[window], 2)[0] / math.cos(theta)  # along the slope
    if mu < 0.2:
        assert r.sliding[window].all()
        assert accel == pytest.approx(-9.81 * (math.sin(theta) - mu * math.cos(theta)), rel=0.05)
        assert (accel < 0) == (mu < math.tan(theta))
    else:
        assert abs(accel) < 0.02
        assert not r.sliding[window].any()


def test_a_foot_resting_on_a_step_edge_carries_its_share_on_the_tread():
    """The front feet 5 mm behind the edge of a 3 cm step, the rear feet on the ground: the feet
    stand on their treads (frames at their heights, normal up) and carry the weight."""
    cfg = terrain("gait.type='stand'", "simulation.duration=2")
    d = legsim.Simulation(cfg)
    front_x = float(d.run().foot_pos[0, 0, 0])
    r = legsim.simulate(
        terrain(
            "gait.type='stand'",
            "simulation.duration=2",
            "ground.terrain.type='steps'",
            "ground.terrain.n_steps=1",
            "ground.terrain.step_width=1.0",
            f"ground.terrain.steps_start={front_x - 0.005}",
        )
    )
    assert r.status == "ok"
    origin, axes = r.signals["soil_frame_origin"][-1], r.signals["soil_frame_axes"][-1]
    np.testing.assert_allclose(origin[:2, 2], 0.03)  # front feet (legs 1, 2) on the step
    np.testing.assert_allclose(origin[2:, 2], 0.0)
    np.testing.assert_allclose(axes[:, :, 2], [[0, 0, 1]] * 4, atol=1e-12)
    assert np.all(r.foot_pos[-1, :2, 0] > front_x - 0.005)  # still on the tread
    weight = r.summary["total_mass_kg"] * 9.81
    late = r.time > 1.5
    np.testing.assert_allclose(r.foot_force[late].sum(axis=1).mean(axis=0) / weight, [0, 0, 1], atol=2e-3)
    assert r.foot_force[late][:, :2, 2].mean() > 0.1 * weight


def test_a_heightfield_that_is_a_plane_gives_the_flat_run(tmp_path):
    np.save(tmp_path / "zero.npy", np.zeros((20, 40)))
    (tmp_path / "tilted.csv").write_text(
        "\n".join(
            ",".join(f"{math.tan(math.radians(5)) * x:.17g}" for x in np.linspace(-1.5, 6.5, 41)) for _ in range(21)
        )
    )
    base = ["simulation.progress=false", "simulation.duration=1.5"]
    flat = legsim.simulate(legsim.load_config("examples/paper_quadruped.toml", base))
    plane = legsim.simulate(
        legsim.load_config(
            "examples/paper_quadruped.toml",
            [*base, "ground.terrain.type='heightfield'", f"ground.terrain.file='{tmp_path / 'zero.npy'}'"],
        )
    )
    np.testing.assert_allclose(plane.com_pos, flat.com_pos, rtol=0, atol=1e-9)
    np.testing.assert_allclose(plane.foot_force, flat.foot_force, rtol=0, atol=1e-4)  # (of ~100 N)
    slope = legsim.simulate(
        legsim.load_config(
            "examples/paper_quadruped.toml", [*base, "ground.terrain.type='slope'", "ground.terrain.slope_deg=5"]
        )
    )
    field = legsim.simulate(
        legsim.load_config(
            "examples/paper_quadruped.toml",
            [
                *base,
                "ground.terrain.type='heightfield'",
                f"ground.terrain.file='{tmp_path / 'tilted.csv'}'",
                "ground.terrain.size=[8, 3]",
                "ground.terrain.center=[2.5, 0]",
            ],
        )
    )
    np.testing.assert_allclose(field.com_pos, slope.com_pos, rtol=0, atol=1e-7)


def test_flat_terrain_is_the_flat_run_bit_for_bit():
    base = ["simulation.progress=false", "simulation.duration=1"]
    a = legsim.simulate(legsim.load_config("examples/paper_quadruped.toml", base))
    b = legsim.simulate(
        legsim.load_config(
            "examples/paper_quadruped.toml", [*base, "ground.terrain.type='flat'", "ground.terrain.slope_deg=20"]
        )
    )
    assert np.array_equal(a.state, b.state)
    assert "soil_frame_origin" not in a.signals


def test_fall_and_height_are_measured_from_the_terrain():
    """On an 8 degree slope the trunk height is above the ground under the blocks, not above z = 0."""
    r = legsim.simulate(
        terrain(
            "gait.type='stand'",
            "simulation.duration=1",
            "ground.terrain.type='slope'",
            "ground.terrain.slope_deg=8",
            "ground.terrain.direction_deg=90",
        )
    )
    flat = legsim.simulate(terrain("gait.type='stand'", "simulation.duration=1"))
    assert r.status == "ok" and not r.summary["fell"]
    assert r.trunk_height[-1] == pytest.approx(flat.trunk_height[-1], abs=0.02)


def write(path, text):
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    "setup, message",
    [
        (lambda p: ("type='heightfield'\nfile='missing.png'", None), "no such file"),
        (lambda p: ("type='heightfield'\nfile='row.csv'", write(p / "row.csv", "1,2,3\n")), "at least 2 x 2"),
        (lambda p: ("type='heightfield'\nfile='nan.csv'", write(p / "nan.csv", "0,0\n0,nan\n")), "not finite"),
        (lambda p: ("type='heightfield'\nfile='bad.png'", write(p / "bad.png", "not a png")), "cannot read it"),
        (lambda p: ("type='heightfield'", None), "needs file"),
        (lambda p: ("type='heightfield'\nfile='a.txt'", write(p / "a.txt", "1")), "give a .png, .npy or .csv"),
        (
            lambda p: ("type='steps'\nstep_height=0.2\nn_steps=1\nstep_width=0.07\nlanding=0\nsteps_start=-0.09", None),
            "mm inside the terrain",
        ),
        (lambda p: ("type='slope'\nslope_deg=70", None), "slope_deg"),
        (lambda p: ("type='steps'\nface_friction=-0.5", None), "ground.terrain.face_friction"),
    ],
)
def test_bad_terrain_is_a_message_naming_it(tmp_path, setup, message):
    section, _ = setup(tmp_path)
    config = write(
        tmp_path / "t.toml", f"[simulation]\nduration = 0.2\nprogress = false\n[ground.terrain]\n{section}\n"
    )
    r = CliRunner().invoke(app, ["run", str(config), "--out", str(tmp_path / "out")])
    assert r.exit_code == 2, r.output
    assert message in r.output and "Traceback" not in r.output


@requires_rendering
def test_the_terrain_appears_in_a_rendered_frame():
    from legsim.seeing.video import FrameRenderer

    images = []
    for over in (
        [],
        ["ground.terrain.type='steps'", "ground.terrain.steps_start=0.6", "ground.terrain.step_height=0.1"],
    ):
        r = legsim.simulate(terrain("gait.type='stand'", "simulation.duration=0.1", *over))
        renderer = FrameRenderer(r, 160, 120)
        images.append(renderer.frame(0.0).astype(int))
        renderer.close()
    changed = np.abs(images[0] - images[1]).max(axis=2) > 30
    assert changed.mean() > 0.02  # the steps are drawn


# -- soil regions and presets --------------------------------------------------------------


def recompute_law_per_foot(r, soils, h, ruts=True, frames=None):
    """The law recomputed from the files, each foot on the soil the file says it stood on
    (:func:`legsim.analysis.validation.law_from_files`: the Bekker law's memory, the stance's deepest
    sinkage, each foot's last footprint; ``frames``: the signals ``soil_frame_origin``,
    ``soil_frame_axes`` on terrain)."""
    from legsim.analysis.validation import law_from_files

    return law_from_files(r, soils, h, ruts, frames)


def test_the_law_switches_at_a_patch_boundary_and_each_foot_obeys_its_own_soil():
    """The trot across a strip of clay, every step recorded: each foot's force is the law with the
    constants of the soil the file says it stood on, and a foot changes soil only while out of it."""
    from legsim.physics.soil import SoilParams

    cfg = legsim.load_config(
        "examples/terrain_soft_patch.toml",
        ["simulation.progress=false", "simulation.duration=2.5", "simulation.record_interval=0.0005"],
    )
    r = legsim.simulate(cfg)
    assert r.status in ("ok", "fell"), r.summary["error"]
    region = r.signals["soil_region"]
    assert set(np.unique(region)) == {0, 1}  # feet on both soils
    soils = [SoilParams.from_config(cfg.ground.soil)] + [SoilParams.from_config(g) for g in cfg.ground.soil.regions]
    assert soils[0].law == "paper" and soils[1].law == "bekker"  # the clay preset: a region with a law of its own
    lr = SimpleNamespace(time=r.time, foot_pos=r.foot_pos, foot_step_vel=r.foot_step_vel, soil_region=region)
    expected = recompute_law_per_foot(lr, soils, cfg.simulation.timestep)
    close = np.abs(r.foot_force_step - expected) <= 1e-6 * np.abs(expected).max() + 1e-9
    held_free = (np.abs(r.foot_force_step).max(axis=2) == 0) & (r.foot_pos[..., 2] >= 0)
    assert np.all(close.all(axis=2) | held_free)
    changed = region[1:] != region[:-1]
    assert changed.any()
    assert not (changed & r.contact[:-1]).any()  # never in the middle of a stance
    # which soil: the one under the foot where it last was free (the strip is 0.4 <= x < 1.0)
    x = r.foot_pos[:-1, :, 0][changed]
    assert np.all((region[1:][changed] == 1) == ((x >= 0.4) & (x < 1.0)))


def test_a_preset_soil_sinks_the_standing_robot_as_deep_as_bekker_says():
    """Clay (Wong's Bekker constants, the bekker law): at rest each foot's load is Bekker's pressure
    times the foot's area, on the unloading line of its deepest sinkage if it was deeper before
    (``A (k_c / b + k_phi) z_max^n - A k_u (z_max - z)``), recomputed from the saved signals."""
    from legsim.physics.soil import bekker_normal
    from legsim.soils import BEKKER, LAW_PRESETS

    r = legsim.simulate(terrain("gait.type='stand'", "simulation.duration=5", 'ground.soil.preset="clay"'))
    assert r.status == "ok"
    late = r.time > 3.5
    weight = r.summary["total_mass_kg"] * 9.81
    np.testing.assert_allclose(r.foot_force[late][..., 2].sum(axis=1).mean(), weight, rtol=2e-3)
    b, radius, c = BEKKER["clay"], r.config().robot.legs.foot_radius, LAW_PRESETS["clay"]
    assert r.contact.all()  # the feet never leave the soil: the deepest sinkage is the running maximum
    z, z_max = r.foot_penetration[late].mean(axis=0), r.foot_penetration.max(axis=0)
    kb, area = b["k_c"] / radius + b["k_phi"], math.pi * radius**2
    expected = [
        bekker_normal(z[i], z_max[i], area, kb, b["n"], c["unloading_k0"], c["unloading_au"])[0] for i in range(4)
    ]
    np.testing.assert_allclose(r.foot_force[late][..., 2].mean(axis=0), expected, rtol=2e-2)
    virgin = (r.foot_force[late][..., 2].mean(axis=0) / (area * kb)) ** (1.0 / b["n"])
    assert np.all(z >= virgin * 0.995)  # never shallower than first loading would put it
    cfg = r.config().ground.soil
    assert cfg.law == "bekker" and cfg.friction_angle == 13.0 and cfg.sinkage_exponent == 0.5


def test_a_preset_set_beside_fields_leaves_them_to_the_fields():
    a = terrain('ground.soil.preset="dry_sand"', "ground.soil.sinkage_exponent=0.9").ground.soil
    b = terrain("ground.soil.sinkage_exponent=0.9", 'ground.soil.preset="dry_sand"').ground.soil
    assert a.sinkage_exponent == b.sinkage_exponent == 0.9
    assert a.k_phi == b.k_phi == 1528.43e3 and a.law == b.law == "bekker"
    assert terrain().ground.soil.normal_stiffness == 1.2e6  # the paper's constants stay the default
    assert terrain().ground.soil.law == "paper"


@pytest.mark.parametrize(
    "region, message",
    [
        ("{rectangle=[1, 0, 0, 1]}", "max > min"),
        ("{polygon=[[0, 0], [1, 1], [2, 2]]}", "enclosing an area"),
        ("{rectangle=[0, 0, 1, 1], polygon=[[0, 0], [1, 0], [0, 1]]}", "either rectangle"),
        ('{rectangle=[0, 0, 1, 1], preset="mud"}', "preset"),
    ],
)
def test_bad_regions_are_refused_naming_them(region, message):
    with pytest.raises(legsim.ConfigError, match=message):
        terrain(f"ground.soil.regions=[{region}]")


def test_region_metrics_report_sinkage_and_slip_per_soil():
    r = legsim.simulate(
        legsim.load_config("examples/terrain_soft_patch.toml", ["simulation.progress=false", "simulation.duration=3"])
    )
    m = legsim.metrics_of_result(r)["soil_regions"]
    assert set(m) == {"ground", "clay strip"}
    assert m["clay strip"]["max_sinkage_m"] > 10 * m["ground"]["max_sinkage_m"]
    on_clay = r.contact & (r.signals["soil_region"] == 1)
    assert m["clay strip"]["max_sinkage_m"] == pytest.approx(r.foot_penetration[on_clay].max())


def test_the_reports_replay_carries_the_terrain():
    from legsim.seeing.report import replay_data

    r = legsim.simulate(
        legsim.load_config("examples/terrain_steps.toml", ["simulation.progress=false", "simulation.duration=0.5"])
    )
    g = replay_data(r, fps=5)["ground"]
    z = np.array(g["z"])
    assert z.max() == pytest.approx(0.09) and z.min() == 0.0  # three 3 cm steps
    x = g["x0"] + g["step"] * np.arange(z.shape[0])
    np.testing.assert_allclose(z[:, 0], build_model(r.config()).terrain.height(x, g["y0"]), atol=1e-4)


def test_inverse_dynamics_close_the_equations_of_motion_on_a_slope():
    """Newton from the saved states minus the soil forces (world axes, through the foot Jacobians)
    gives the torques that acted, on a slope as on flat ground."""
    cfg = legsim.load_config(
        "examples/terrain_slope.toml",
        ["simulation.progress=false", "simulation.duration=1", "simulation.record_interval=0.0005"],
    )
    inv = legsim.inverse_dynamics(cfg, "simulated")
    r = legsim.simulate(cfg)
    n = len(inv.torque)
    np.testing.assert_allclose(inv.torque, r.joint_torque[:n], rtol=0, atol=2e-5)


def test_a_grid_too_large_is_refused_before_it_is_built():
    with pytest.raises(legsim.ConfigError, match="resolution"):
        legsim.simulate(
            terrain("ground.terrain.type='rough'", "ground.terrain.size=[100, 100]", "ground.terrain.resolution=0.002")
        )


def test_regions_contain_their_points_and_tiles_do_not_overlap():
    from legsim.physics.regions import region_at, soil_table

    cfg = terrain(
        "ground.soil.regions=[{rectangle=[0, 0, 1, 1]}, {rectangle=[1, 0, 2, 1]}, {polygon=[[0, 2], [2, 2], [0, 4]]}]"
    ).ground.soil
    t = soil_table(cfg, 5e-4, 1.0)
    at = lambda x, y: region_at(t.start, t.xy, x, y)  # noqa: E731
    assert [at(0.5, 0.5), at(1.5, 0.5), at(1.0, 0.5), at(0.0, 0.0), at(2.0, 0.5), at(0.5, 1.0)] == [1, 2, 2, 1, 0, 0]
    assert [at(0.5, 2.5), at(1.5, 3.5), at(-0.1, 3.0)] == [3, 0, 0]  # inside the triangle, beyond its slant, left
    assert t.names == ["ground", "region 1", "region 2", "region 3"]


def test_a_png_heightfield_reads_as_a_map(tmp_path):
    from PIL import Image

    grey = np.zeros((3, 4), dtype=np.uint8)
    grey[0, :] = 255  # the image's top row: the largest y
    Image.fromarray(grey).save(tmp_path / "map.png")
    t = build_model(
        terrain(
            "ground.terrain.type='heightfield'",
            f"ground.terrain.file='{tmp_path / 'map.png'}'",
            "ground.terrain.size=[3, 2]",
            "ground.terrain.center=[0, 0]",
            "ground.terrain.height_scale=0.05",
        )
    ).terrain
    assert t.height(0.0, 1.0) == pytest.approx(0.05)  # top edge (y = +1) high
    assert t.height(0.0, -1.0) == pytest.approx(0.0)


def test_a_foot_leaving_the_height_field_ends_the_run_as_an_error(tmp_path):
    """Beyond the grid MuJoCo has no ground: a run whose feet walk off it is not ok (status error,
    exit 3, the time named)."""
    np.save(tmp_path / "small.npy", np.zeros((5, 5)))
    over = [
        "ground.terrain.type='heightfield'",
        f"ground.terrain.file='{tmp_path / 'small.npy'}'",
        "ground.terrain.size=[0.8, 1.0]",
        "ground.terrain.center=[0.1, 0]",
        "simulation.duration=3",
    ]
    r = CliRunner().invoke(
        app,
        [
            "run",
            "examples/paper_quadruped.toml",
            "--out",
            str(tmp_path / "out"),
            *sum((["--set", o] for o in over), []),
        ],
    )
    assert r.exit_code == 3, r.output
    assert "a foot left the height field at t = " in r.output and "enlarge ground.terrain.size" in r.output
    s = legsim.Result.load(tmp_path / "out").summary
    assert s["status"] == "error"
    inside = legsim.simulate(
        legsim.load_config(
            "examples/paper_quadruped.toml",
            [
                "simulation.progress=false",
                *over[:2],
                "ground.terrain.size=[8, 3]",
                "ground.terrain.center=[2.5, 0]",
                "simulation.duration=1",
            ],
        )
    )
    assert inside.status == "ok"


def test_a_heightfield_file_too_large_is_refused_naming_it(tmp_path, monkeypatch):
    import legsim.robots.terrain as terrain_module

    monkeypatch.setattr(terrain_module, "MAX_NODES", 10)
    np.save(tmp_path / "big.npy", np.zeros((4, 4)))
    with pytest.raises(legsim.ConfigError, match=r"big.npy.*\(4, 4\) heights, more than 1e\+01; resample it coarser"):
        terrain_module.heights_from_file(tmp_path / "big.npy", 1.0)
