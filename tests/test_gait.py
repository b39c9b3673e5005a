"""Gait tables (CSV, npz, mat), conventions, errors, and the built-in trot."""

import math

import numpy as np
import pytest
from scipy.io import savemat

import legsim
from legsim.gaits.builtin import TrotGait
from legsim.gaits.registry import make_gait
from legsim.gaits.tables import load_joint_tables

JOINTS = ("hip_1", "knee_1", "hip_2", "knee_2", "hip_3", "knee_3", "hip_4", "knee_4")


def write_csv(path, header, rows):
    path.write_text(",".join(header) + "\n" + "\n".join(",".join(str(v) for v in r) for r in rows) + "\n")
    return path


def table_cfg(make_config, file, *extra):
    return make_config("gait.type=table", f'gait.table.file="{file}"', *extra)


def full_rows(n=5):
    t = np.linspace(0, 1, n)
    return t, np.stack([t] + [0.1 * (k + 1) * np.sin(2 * np.pi * t) for k in range(8)], axis=1)


def test_csv_npz_and_mat_give_the_same_references(tmp_path, make_config):
    t, data = full_rows()
    csv = write_csv(tmp_path / "g.csv", ("time",) + JOINTS, data.tolist())
    np.savez(tmp_path / "g.npz", time=t, **{j: data[:, k + 1] for k, j in enumerate(JOINTS)})
    # the paper's form: one [time, angle] matrix per joint
    savemat(tmp_path / "g.mat", {j: np.stack([t, data[:, k + 1]], axis=1) for k, j in enumerate(JOINTS)})
    ts = np.linspace(0, 1.2, 37)
    refs = []
    for f in (csv, tmp_path / "g.npz", tmp_path / "g.mat"):
        g = make_gait(table_cfg(make_config, f), JOINTS)
        refs.append(g.reference(ts))
    for q, dq in refs[1:]:
        np.testing.assert_allclose(q, refs[0][0], rtol=0, atol=1e-15)
        np.testing.assert_allclose(dq, refs[0][1], rtol=0, atol=1e-12)
    q, dq = refs[0]
    np.testing.assert_allclose(q[:, 0], np.interp(ts, t, data[:, 1]))
    assert np.all(q[ts > 1, 0] == data[-1, 1])  # held after the end
    assert np.all(dq[ts > 1, 0] == 0.0)
    # linear interpolation: the rate is the slope of the segment
    assert 0 < ts[5] < t[1]
    assert dq[5, 0] == pytest.approx((data[1, 1] - data[0, 1]) / (t[1] - t[0]))


def test_degrees_paper_convention_copy_and_repeat(tmp_path, make_config):
    # leg 1 and leg 2 only, in degrees and the paper's convention
    rows = [[0.0, -60, -40, -120, 40], [0.5, -100, -60, -80, 60], [1.0, -60, -40, -120, 40]]
    f = write_csv(tmp_path / "p.csv", ("time", "hip_1", "knee_1", "hip_2", "knee_2"), rows)
    cfg = table_cfg(
        make_config,
        f,
        'gait.table.units="deg"',
        'gait.table.convention="paper"',
        'gait.table.copy_legs={leg_4="leg_1", leg_3="leg_2"}',
        "gait.table.repeat=true",
    )
    g = make_gait(cfg, JOINTS)
    q, _ = g.reference(np.array([0.0, 0.5, 1.25, 2.5]))
    assert q[0, 0] == pytest.approx(math.radians(-60) + math.pi / 2)  # hip from the vertical
    assert q[0, 1] == pytest.approx(math.radians(-40))  # knee unchanged
    np.testing.assert_array_equal(q[:, 6:8], q[:, 0:2])  # leg 4 = leg 1
    np.testing.assert_array_equal(q[:, 4:6], q[:, 2:4])  # leg 3 = leg 2
    np.testing.assert_allclose(q[3], q[1])  # period 1 s: 2.5 s is 0.5 s
    assert q[2, 0] == pytest.approx(math.radians(-80) + math.pi / 2)


def test_pchip_interpolation_matches_scipy(tmp_path, make_config):
    from scipy.interpolate import PchipInterpolator

    t, data = full_rows(9)
    f = write_csv(tmp_path / "g.csv", ("time",) + JOINTS, data.tolist())
    g = make_gait(table_cfg(make_config, f, 'gait.table.interpolation="pchip"'), JOINTS)
    ts = np.linspace(0, 1, 23)
    q, dq = g.reference(ts)
    p = PchipInterpolator(t, data[:, 3])
    np.testing.assert_allclose(q[:, 2], p(ts))
    np.testing.assert_allclose(dq[:, 2], p.derivative()(ts))


@pytest.mark.parametrize(
    "header, rows, message",
    [
        (
            ("time",) + JOINTS,
            [[0] + [0] * 8, [0.5] + [0] * 8, [0.4] + [0] * 8],
            "column 'hip_1', row 3: time 0.4 s is not after the previous row's 0.5 s; time must increase strictly",
        ),
        (
            ("time",) + JOINTS,
            [[0] + [0] * 8, [1, 0, 0, "nan", 0, 0, 0, 0, 0]],
            "column 'hip_2', row 2: value nan is not a finite number",
        ),
        (
            ("time",) + JOINTS[:-1],
            [[0] + [0] * 7],
            "missing column 'knee_4' (have: hip_1, hip_2, hip_3, hip_4, knee_1, knee_2, knee_3); add it or copy its leg",
        ),
        (
            ("time",) + JOINTS,
            [[0] + [0] * 8, [1, 0, 0, 0, 0, 0, 95, 0, 0]],
            "column 'knee_3', row 2: 95.0 rad is more than a full turn; if the table is in degrees set gait.table.units = \"deg\"",
        ),
        (("time", "hip_5"), [[0, 0]], "unknown column 'hip_5'; valid columns: time, hip_1, knee_1"),
        (
            ("time",) + JOINTS,
            [[0] + [0] * 8, [1, 0, 0, "x", 0, 0, 0, 0, 0]],
            "column 'hip_2', row 2: 'x' is not a number",
        ),
    ],
)
def test_bad_tables_name_file_column_and_row(tmp_path, make_config, header, rows, message):
    f = write_csv(tmp_path / "bad.csv", header, rows)
    with pytest.raises(legsim.GaitTableError) as e:
        make_gait(table_cfg(make_config, f), JOINTS)
    assert str(f) in str(e.value)
    assert message in str(e.value)


def test_missing_file_and_format(tmp_path, make_config):
    with pytest.raises(legsim.GaitTableError, match="gait table file not found"):
        make_gait(table_cfg(make_config, tmp_path / "none.csv"), JOINTS)
    (tmp_path / "g.xlsx").write_text("")
    with pytest.raises(legsim.GaitTableError, match="unknown table format '.xlsx'; use .csv, .npz or .mat"):
        make_gait(table_cfg(make_config, tmp_path / "g.xlsx"), JOINTS)


def test_relative_table_path_resolves_from_the_config_file(tmp_path):
    t, data = full_rows()
    write_csv(tmp_path / "g.csv", ("time",) + JOINTS, data.tolist())
    (tmp_path / "c.toml").write_text('[gait]\ntype = "table"\n[gait.table]\nfile = "g.csv"\n')
    cfg = legsim.load_config(tmp_path / "c.toml")
    assert set(load_joint_tables(cfg.gait.table, JOINTS, tmp_path)) == set(JOINTS)
    make_gait(cfg, JOINTS)


def trot(**kw):
    p = dict(
        hip0=0.5,
        knee0=-1.0,
        knee_sign=-1.0,
        frequency=2.0,
        duty_factor=0.65,
        hip_amplitude=0.13,
        knee_lift=0.2,
        ramp_time=1.0,
    )
    p.update(kw)
    return TrotGait(JOINTS, **p)


def test_trot_starts_at_the_posture_at_rest():
    q, dq = trot().reference(np.zeros(1))
    assert q[0, 0::2].tolist() == [0.5] * 4 and q[0, 1::2].tolist() == [-1.0] * 4
    assert np.all(dq == 0)


def test_trot_rates_are_the_derivative_and_references_are_continuous():
    g = trot()
    t = np.arange(0, 3, 1e-5)
    q, dq = g.reference(t)
    fd = np.gradient(q, t, axis=0)
    np.testing.assert_allclose(dq[1:-1], fd[1:-1], atol=2e-3)
    assert np.abs(np.diff(q, axis=0)).max() < 1e-3  # no jumps


def test_trot_pairs_diagonal_legs_and_duty_factor():
    g = trot(ramp_time=0.0)
    t = np.linspace(0, 5, 50001)
    q, _ = g.reference(t)
    np.testing.assert_array_equal(q[:, 0:2], q[:, 6:8])  # legs 1 and 4 together
    np.testing.assert_array_equal(q[:, 2:4], q[:, 4:6])  # legs 2 and 3 together
    swing = q[:, 1] < -1.0 - 1e-12  # knee flexed beyond the posture = swing
    assert 1 - swing.mean() == pytest.approx(0.65, abs=1e-3)


def planned_depth(q, upper=0.2, lower=0.2):
    """(n, L) the planned feet's depth below their hips, m, from hip and knee references (rad)."""
    from legsim.robots.kinematics import LegGeometry, forward

    return -forward(LegGeometry(upper, lower), q[:, 0::2], q[:, 1::2])[1]


def test_the_arc_stance_rises_at_the_strokes_ends_and_the_flat_one_does_not():
    """In stance the arc trot's foot rises (u cos a + l cos(a + k)) A^2 / 2 at the stroke's ends (to
    second order: 2.96 mm on the paper's legs); the flat one keeps the posture's depth to 1e-12 m,
    is continuous with rates that are its derivative, and swings as high as the arc's."""
    t = np.arange(0, 3, 1e-5)
    stance_of = lambda q: np.gradient(q[:, 0], t) <= 0  # noqa: E731 (leg 1's hip moving back)
    arc, flat = trot(ramp_time=0.0), trot(ramp_time=0.0, flat_stance=True, upper=0.2, lower=0.2)
    (qa, _), (qf, dqf) = arc.reference(t), flat.reference(t)
    z0 = 0.2 * math.cos(0.5) + 0.2 * math.cos(-0.5)
    za, zf = planned_depth(qa)[:, 0], planned_depth(qf)[:, 0]
    st = stance_of(qa)
    rise = 0.5 * (0.2 * math.cos(0.5) + 0.2 * math.cos(-0.5)) * 0.13**2
    assert z0 - za[st].min() == pytest.approx(rise, rel=0.01)  # the arc's ends, 2.96 mm up
    np.testing.assert_allclose(zf[stance_of(qf)], z0, atol=1e-12)
    np.testing.assert_allclose(dqf[1:-1], np.gradient(qf, t, axis=0)[1:-1], atol=2e-3)
    assert np.abs(np.diff(qf, axis=0)).max() < 1e-3
    np.testing.assert_array_equal(qf[:, 0::2], qa[:, 0::2])  # the same hips
    assert (z0 - zf).max() == pytest.approx((z0 - za).max(), rel=0.05)  # the swing's lift kept


def test_a_touchdown_lead_ends_the_knees_lift_early_and_zero_is_the_trot_bit_for_bit():
    """With ``touchdown_lead`` 0.1 the knee is back at its stance angle from 90 % of the swing on
    (the foot at its stance height while the hip ends its swing), its lift peaks at 45 % of the
    swing and is as high as without the lead; the rates are the derivative, the references
    continuous; the hips are the trot's; a lead of 0 is the trot without one, bit for bit."""
    t = np.arange(0, 3, 1e-5)
    plain, led = trot(ramp_time=0.0), trot(ramp_time=0.0, touchdown_lead=0.1)
    (q0, dq0), (q1, dq1) = plain.reference(t), led.reference(t)
    zero = trot(ramp_time=0.0, touchdown_lead=0.0).reference(t)
    np.testing.assert_array_equal(q0, zero[0])
    np.testing.assert_array_equal(dq0, zero[1])
    np.testing.assert_array_equal(q1[:, 0::2], q0[:, 0::2])
    u = np.mod(2.0 * t, 1.0)  # leg 1's phase (offset 0), duty 0.65
    s = (u - 0.65) / 0.35
    late = (u >= 0.65) & (s >= 0.9)
    np.testing.assert_array_equal(q1[late, 1], -1.0)
    np.testing.assert_array_equal(dq1[late, 1], 0.0)
    swing = u >= 0.65
    assert s[swing][np.argmin(q1[swing, 1])] == pytest.approx(0.45, abs=1e-3)
    assert q1[:, 1].min() == pytest.approx(q0[:, 1].min(), abs=1e-9)
    np.testing.assert_allclose(dq1[1:-1], np.gradient(q1, t, axis=0)[1:-1], atol=2e-3)
    assert np.abs(np.diff(q1, axis=0)).max() < 1e-3


def test_a_touchdown_lead_out_of_its_range_is_named():
    for bad in ("1.0", "-0.1"):
        with pytest.raises(legsim.ConfigError, match=rf"gait\.trot\.touchdown_lead: .*\(got {bad}\)"):
            legsim.load_config(None, [f"gait.trot.touchdown_lead={bad}"])


def test_a_flat_stance_is_refused_where_it_cannot_be_solved(make_config):
    with pytest.raises(legsim.ConfigError, match="needs a bent knee"):
        make_gait(make_config("gait.trot.stance='flat'", "gait.posture.hip=0.0", "gait.posture.knee=0.0"), JOINTS)
    with pytest.raises(
        legsim.ConfigError,
        match=r"the leg cannot keep the foot 0\.3\d\d m below the hip; lower "
        r"gait\.trot\.hip_amplitude",
    ):
        make_gait(make_config("gait.trot.stance='flat'", "gait.trot.hip_amplitude=0.6"), JOINTS)
    g = make_gait(make_config("gait.trot.stance='flat'"), JOINTS)
    assert g.flat_stance and (g.upper, g.lower) == (0.2, 0.2)


@pytest.mark.parametrize(
    "rows, options, message",
    [
        ("time,hip_1\n0,0,0\n", (), "row 1 has 3 values, the header has 2"),
        ("hip_1,knee_1\n0,0\n", (), "no 'time' column in the header"),
        (
            "time," + ",".join(JOINTS) + "\n0" + ",0" * 8 + "\n",
            ('gait.table.copy_legs={leg_9="leg_1"}',),
            "gait.table.copy_legs: unknown leg 'leg_9'; choose from leg_1, leg_2, leg_3, leg_4",
        ),
        (
            "time,hip_1,knee_1\n0,0,0\n",
            ('gait.table.copy_legs={leg_4="leg_2"}',),
            "gait.table.copy_legs copies leg_2 but column 'hip_2' is missing",
        ),
        (
            "time," + ",".join(JOINTS) + "\n0" + ",0" * 8 + "\n",
            ("gait.table.repeat=true",),
            "column 'hip_1': a repeated table needs at least 2 rows",
        ),
        ("time,hip_1,knee_1,hip_1\n0,0,0,1\n", (), "column 'hip_1' appears 2 times in the header"),
    ],
)
def test_more_table_errors(tmp_path, make_config, rows, options, message):
    f = tmp_path / "t.csv"
    f.write_text(rows)
    with pytest.raises(legsim.GaitTableError) as e:
        make_gait(table_cfg(make_config, f, *options), JOINTS)
    assert message in str(e.value)


def test_npz_matrix_of_wrong_shape_is_named(tmp_path, make_config):
    np.savez(tmp_path / "g.npz", hip_1=np.zeros((3, 3)))
    with pytest.raises(legsim.GaitTableError, match=r"variable 'hip_1' has shape \(3, 3\); expected \(rows, 2\)"):
        make_gait(table_cfg(make_config, tmp_path / "g.npz"), JOINTS)
    np.savez(tmp_path / "w.npz", time=np.zeros(3), hip_1=np.zeros(2))
    with pytest.raises(legsim.GaitTableError, match="column 'hip_1' has 2 rows, 'time' has 3"):
        make_gait(table_cfg(make_config, tmp_path / "w.npz"), JOINTS)


def test_unreachable_posture_is_a_config_error(make_config):
    cfg = make_config("robot.legs.lower_length=0.05", "gait.posture.hip=1.2")
    with pytest.raises(legsim.ConfigError, match="gait.posture.hip = 1.2: the foot cannot be put under the hip"):
        make_gait(cfg, JOINTS)


def test_every_gait_type_of_the_config_has_a_builder_and_declares_its_contract():
    import typing

    from legsim.config import GaitConfig
    from legsim.gaits.registry import GAIT_BUILDERS

    types = typing.get_args(GaitConfig.model_fields["type"].annotation)
    assert set(types) == set(GAIT_BUILDERS)
    names = tuple(f"{j}_{i}" for i in range(1, 5) for j in ("hip", "knee"))
    for feedback in (False, True):
        cfg = legsim.load_config("examples/paper_quadruped.toml", ["gait.type=cpg", f"gait.cpg.feedback={feedback}"])
        for kind in ("stand", "trot", "cpg"):
            gait = make_gait(cfg.model_copy(update={"gait": cfg.gait.model_copy(update={"type": kind})}), names)
            # only contact feedback makes references depend on the run
            assert isinstance(gait.online, bool) and gait.online == (kind == "cpg" and feedback)
            assert (gait.stepper(0.0005) is None) == (kind != "cpg")


@pytest.mark.parametrize("timestep", [0.0005, 0.000125])
def test_the_trot_two_fields_away_keeps_its_commanded_footfalls_on_the_paper_example(timestep):
    """The paper example's trot with ``knee_lift`` 0.45 and ``touchdown_lead`` 0.1 (README, the
    built-in trot's footfalls), at the example's step and at the 0.125 ms its peaks converge at:
    the measured duty factors (the summary's, and each foot's share of the recorded steps in the
    soil after 2 s) within 0.08 of the commanded 0.65, and the phase lags after leg 1 within 0.08
    cycle of 0.5, 0.5, 0. The example as shipped misses the duty factors (its rear feet drag)."""

    def footfalls(*over):
        cfg = legsim.load_config("examples/paper_quadruped.toml", ["simulation.progress=false", *over])
        r = legsim.simulate(cfg)
        assert r.status == "ok"
        duty, lag = np.asarray(r.summary["duty_factor"]), np.asarray(r.summary["phase_lag"])
        off = np.abs(lag - np.array([0.0, 0.5, 0.5, 0.0])) % 1.0
        share = r.signals["contact"][r.time >= 2.0].astype(bool).mean(axis=0)
        return np.abs(duty - 0.65).max(), np.minimum(off, 1.0 - off).max(), np.abs(share - 0.65).max()

    duty, lag, share = footfalls(
        "gait.trot.knee_lift=0.45", "gait.trot.touchdown_lead=0.1", f"simulation.timestep={timestep}"
    )
    assert duty <= 0.08 and lag <= 0.08 and share <= 0.08
    if timestep == 0.0005:
        assert footfalls()[0] > 0.08
