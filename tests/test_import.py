"""Robots from files (MJCF, URDF): the shipped quadruped both ways, the mapping's checks, the
file's servos, legs of other forms (numeric inverse kinematics) and everything downstream."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest
from conftest import requires_rendering
from typer.testing import CliRunner

import legsim
from legsim.cli import app
from legsim.robots.kinematics import LegGeometry, forward_3d, inverse_3d
from legsim.robots.numeric_legs import NumericLegs

ROOT = Path(__file__).resolve().parents[1]
MJCF = ROOT / "examples" / "mjcf_quadruped.toml"
URDF = ROOT / "examples" / "urdf_quadruped.toml"
XML = ROOT / "examples" / "robots" / "quadruped3.xml"


def load(path, *overrides):
    return legsim.load_config(path, ["simulation.progress=false", *overrides])


def variant(tmp_path: Path, name: str, *replacements: tuple[str, str]) -> Path:
    """A copy of the shipped MJCF robot with text replaced (each replacement must occur)."""
    text = XML.read_text()
    for old, new in replacements:
        assert old in text, old
        text = text.replace(old, new)
    out = tmp_path / name
    out.write_text(text)
    return out


def test_both_files_give_the_same_robot_masses_and_inertias():
    a, b = (legsim.build_model(load(p)) for p in (MJCF, URDF))
    assert a.body_masses == b.body_masses
    # the file's values: trunk 30 kg, per leg a 0.3 kg hip link and two 0.7 kg segments
    assert a.body_masses["trunk"] == 30.0 and a.body_masses["fl_shank"] == 0.7
    assert a.total_mass == pytest.approx(30.0 + 4 * 1.7, abs=1e-12)
    np.testing.assert_array_equal(a.model.body_inertia, b.model.body_inertia)
    np.testing.assert_array_equal(a.model.body_ipos, b.model.body_ipos)
    # legsim's names for the mapped joints, the file's kept beside them
    assert a.joint_names[:3] == ("abd_1", "hip_1", "knee_1") and a.dof == 3
    assert a.joint_map["knee_4"] == "rr_knee" and b.joint_map["abd_2"] == "fr_abduction"
    # legsim's ground replaced the file's floor; the file's servos gave the gains
    assert a.removed["ground_geoms"] == ["floor"] and len(a.removed["actuators"]) == 12
    np.testing.assert_array_equal(a.gains.kp, 600.0)
    np.testing.assert_array_equal(a.gains.torque_limit, 100.0)
    # URDF's effort became joint force limits, which would clip the soil's force: removed
    assert len(b.removed["joint_actuatorfrcrange"]) == 12
    assert not b.model.jnt_actfrclimited.any()
    assert a.geometry == b.geometry == LegGeometry(0.2, 0.2, "forward")


def test_both_files_trot_the_same_on_the_paper_soil():
    results = [legsim.simulate(load(p, "simulation.duration=4")) for p in (MJCF, URDF)]
    for r in results:
        assert r.status == "ok" and not r.summary["fell"]
        assert r.summary["distance_m"] > 0.5
        assert r.summary["phase_lag_error"] < 0.08 and r.summary["duty_factor_error"] < 0.08  # the trot's pattern
    a, b = results
    np.testing.assert_allclose(a.signals["base_pos"], b.signals["base_pos"], atol=1e-9)
    np.testing.assert_allclose(a.signals["foot_force"], b.signals["foot_force"], atol=1e-6)


def test_the_soil_acts_at_the_mapped_foot_point():
    """The foot site legsim adds is the file's site (MJCF) and the body point with its offset (URDF)."""
    for path in (MJCF, URDF):
        robot = legsim.build_model(load(path))
        d = mujoco.MjData(robot.model)
        d.qpos[robot.joint_qpos] = np.linspace(-0.4, 0.4, robot.n_joints)
        mujoco.mj_kinematics(robot.model, d)
        shank = robot.model.body("fl_shank").id
        expected = d.xpos[shank] + d.xmat[shank].reshape(3, 3) @ np.array([0, 0, -0.2])
        np.testing.assert_allclose(d.site_xpos[robot.foot_sites[0]], expected, atol=1e-12)


def test_file_servo_gains_are_read_and_other_actuators_refused(tmp_path):
    f = variant(
        tmp_path,
        "kp.xml",
        (
            '<position name="fl_knee_servo" joint="fl_knee" kp="600" kv="15"',
            '<position name="fl_knee_servo" joint="fl_knee" kp="450" kv="9"',
        ),
    )
    robot = legsim.build_model(load(MJCF, f'robot.file="{f}"'))
    k = robot.joint_names.index("knee_1")
    assert robot.gains.kp[k] == 450.0 and robot.gains.kd[k] == 9.0
    assert robot.gains.kp[k + 3] == 600.0
    motor = variant(
        tmp_path,
        "motor.xml",
        (
            '<position name="fl_knee_servo" joint="fl_knee" kp="600" kv="15" forcerange="-100 100"/>',
            '<motor name="fl_knee_motor" joint="fl_knee"/>',
        ),
    )
    with pytest.raises(legsim.ModelError, match="fl_knee_motor.*not a position servo"):
        legsim.build_model(load(MJCF, f'robot.file="{motor}"'))
    # with legsim's actuators the file's are ignored and control.* gives the gains
    robot = legsim.build_model(
        load(MJCF, f'robot.file="{motor}"', 'robot.mapping.actuators="legsim"', "control.knee.kp=321")
    )
    assert robot.gains.kp[k] == 321.0


def test_sensors_on_renamed_joints_and_clashing_names_compile(tmp_path):
    f = variant(
        tmp_path,
        "sensor.xml",
        ("  <actuator>", '  <sensor><jointpos name="knee_sensor" joint="fl_knee"/></sensor>\n  <actuator>'),
        ('<joint name="rr_knee"', '<joint name="hip_1"'),
        ('joint="rr_knee"', 'joint="hip_1"'),
    )
    legs = (
        "[{joints = ['fl_abduction', 'fl_hip_flexion', 'fl_knee'], foot = 'fl_foot'},"
        "{joints = ['fr_abduction', 'fr_hip_flexion', 'fr_knee'], foot = 'fr_foot'},"
        "{joints = ['rl_abduction', 'rl_hip_flexion', 'rl_knee'], foot = 'rl_foot'},"
        "{joints = ['rr_abduction', 'rr_hip_flexion', 'hip_1'], foot = 'rr_foot'}]"
    )
    robot = legsim.build_model(
        load(MJCF, f'robot.file="{f}"', f"robot.mapping.legs={legs}", 'robot.mapping.actuators="legsim"')
    )
    m = robot.model
    assert robot.joint_map["knee_4"] == "hip_1" and robot.joint_map["hip_1"] == "fl_hip_flexion"
    assert m.sensor_objid[0] == m.joint("knee_1").id


@pytest.mark.parametrize(
    "xml_change, toml_change, message",
    [
        (None, ('foot = "fl_foot"', 'foot = "fl_toe"'), "no site, body or geom 'fl_toe'.*sites are: fl_foot"),
        (None, ('"fr_hip_flexion"', '"fr_hip"'), "no joint 'fr_hip' in the file"),
        (
            None,
            ('["fl_abduction", "fl_hip_flexion", "fl_knee"]', '["fl_knee", "fl_hip_flexion", "fl_abduction"]'),
            "not below 'fl_knee'",
        ),
        (None, ('foot = "fl_foot"', 'foot = "fr_foot"'), "'fr_foot' is not below the leg's last joint"),
        (('<freejoint name="root"/>', ""), None, "no free joint"),
        (None, ('base = "trunk"', 'base = "fl_hip"'), "robot.mapping.base = 'fl_hip', but its free joint is not in"),
        (
            (
                "  </worldbody>",
                '    <body name="box" pos="2 0 0.1"><freejoint/><geom size="0.1"/></body>\n  </worldbody>',
            ),
            ('base = "trunk"', 'base = "box"'),
            "joint 'fl_abduction' is not on the trunk 'box''s tree",
        ),
        (
            (
                "  </worldbody>",
                '    <body name="box" pos="2 0 0.1"><freejoint/><geom size="0.1"/></body>\n  </worldbody>',
            ),
            ('base = "trunk"', "# (no base)"),
            "2 free bodies \\('trunk', 'box'\\); name the robot's trunk with robot.mapping.base",
        ),
        (
            ('<freejoint name="root"/>', ""),
            ('base = "trunk"', 'base = "fl_hip"'),
            "no free joint, so it could not walk: set robot.mapping.floating_base = true",
        ),
        (
            ('<freejoint name="root"/>', ""),
            ('base = "trunk"', 'base = "fl_hip"\nfloating_base = true'),
            "the trunk 'fl_hip' is not a child of the world body",
        ),
        (
            ('<joint name="fl_knee" axis="0 -1 0"', '<joint name="fl_knee" type="slide" axis="0 0 1"'),
            None,
            "joint 'fl_knee' is not a hinge",
        ),
        (
            (
                "  </worldbody>",
                '    <body name="door" pos="3 0 0.5"><joint name="door_hinge"/><geom size="0.05"/></body>\n'
                "  </worldbody>",
            ),
            ('"fl_abduction", "fl_hip_flexion", "fl_knee"', '"door_hinge", "fl_hip_flexion", "fl_knee"'),
            "joint 'door_hinge' is not on the trunk 'trunk'",
        ),
        (("<worldbody>", "<worldbody><body><body></worldbody>"), None, "MuJoCo could not read"),
        (
            (
                '    <body name="trunk" pos="0 0 0.5">',
                '    <body name="door" pos="3 0 0.5"><joint name="door_hinge"/>'
                '<geom size="0.05"/></body>\n    <body name="trunk" pos="0 0 0.5">',
            ),
            None,
            "the trunk 'trunk' must be the first body with joints",
        ),
        (
            ('<position name="fl_knee_servo" joint="fl_knee" kp="600" kv="15" forcerange="-100 100"/>', ""),
            None,
            "joint 'fl_knee' has 0 actuators in the file",
        ),
    ],
)
def test_bad_robot_files_and_mappings_name_what_is_wrong(tmp_path, xml_change, toml_change, message):
    f = variant(tmp_path, "bad.xml", *([xml_change] if xml_change else []))
    text = MJCF.read_text().replace('file = "robots/quadruped3.xml"', f'file = "{f}"')
    if toml_change:
        assert toml_change[0] in text
        text = text.replace(*toml_change, 1)
    cfg_file = tmp_path / "bad.toml"
    cfg_file.write_text(text)
    with pytest.raises(legsim.ModelError, match=message):
        legsim.build_model(load(cfg_file))
    r = CliRunner().invoke(app, ["run", str(cfg_file), "--out", str(tmp_path / "out")])
    assert r.exit_code == 2 and "Traceback" not in r.output
    assert "error" in r.output and not (tmp_path / "out" / "summary.json").exists()


@pytest.mark.parametrize(
    "overrides, message",
    [
        (['robot.file="missing.xml"'], "missing.xml does not exist"),
        (['robot.source="urdf"'], "not a URDF file"),
        (["robot.mapping.legs=[]"], "legs mapped in left/right pairs"),
        (["robot.file=''"], 'robot.source = "mjcf" needs robot.file'),
        (
            [
                'robot.mapping.legs=[{joints = ["fl_abduction", "fl_hip_flexion", "fl_knee"], foot = "fl_foot"}, '
                '{joints = ["fr_hip_flexion", "fr_knee"], foot = "fr_foot"}]'
            ],
            "the same number of joints, got \\[3, 2\\]",
        ),
        (
            [
                'robot.mapping.legs=[{joints = ["fl_hip_flexion", "fl_knee"], foot = "fl_foot"}, '
                '{joints = ["fl_hip_flexion", "fr_knee"], foot = "fr_foot"}]'
            ],
            "'fl_hip_flexion' is mapped to more than one",
        ),
        (["control.joints.knee_1.kp=5"], 'actuators = "file" takes every gain from the file; remove control.joints'),
    ],
)
def test_bad_robot_configs_are_config_or_model_errors(overrides, message):
    with pytest.raises((legsim.ConfigError, legsim.ModelError), match=message):
        legsim.build_model(load(MJCF, *overrides))


def test_builtin_robot_refuses_a_mapping():
    with pytest.raises(legsim.ConfigError, match="the built-in robot takes no mapping"):
        legsim.load_config(None, ['robot.mapping.legs=[{joints = ["a", "b"], foot = "f"}]'])


def test_numeric_inverse_kinematics_agrees_with_the_closed_form():
    robot = legsim.build_model(load(MJCF))
    legs = NumericLegs(robot)
    geom = robot.geometry
    rng = np.random.default_rng(3)
    for leg in range(4):
        side = 1.0 if leg % 2 == 0 else -1.0
        legs.last[leg] = [0.0, 0.5, -1.0]
        for _ in range(5):
            x, w, z = rng.uniform(-0.08, 0.08), rng.uniform(-0.04, 0.04), rng.uniform(-0.34, -0.26)
            q, dq = legs.solve(leg, 0.0, (x, w, z), (0.1, 0.0, -0.05))
            closed = inverse_3d(geom, x, side * w, z)
            np.testing.assert_allclose(q, [float(c) for c in closed], atol=1e-8)
            # the rates move the foot at the asked velocity (finite difference of the closed form)
            h = 1e-6
            p1 = np.array(forward_3d(geom, *(np.array(q) + h * np.array(dq))))
            p0 = np.array(forward_3d(geom, *q))
            np.testing.assert_allclose((p1 - p0) / h, [0.1, 0.0, -0.05], atol=1e-5)


def test_a_leg_of_another_form_walks_on_numeric_inverse_kinematics(tmp_path):
    """Menagerie-like legs: flexion and knee axes +y, the thigh 5 cm outward of the abduction axis."""
    reps = [('axis="0 -1 0"', 'axis="0 1 0"'), ('range="-2.6 0.4"', 'range="-0.4 2.6"')]
    for n, s in (("fl", 1), ("fr", -1), ("rl", 1), ("rr", -1)):
        reps.append((f'<body name="{n}_thigh">', f'<body name="{n}_thigh" pos="0 {0.05 * s} 0">'))
    f = variant(tmp_path, "offset.xml", *reps)
    cfg = load(MJCF, f'robot.file="{f}"', "gait.posture.hip=-0.5", "gait.posture.knee=1.0", "simulation.duration=3")
    robot = legsim.build_model(cfg)
    assert robot.geometry is None
    r = legsim.simulate(cfg, robot)
    assert r.status == "ok" and r.summary["distance_m"] > 0.3
    # the references put each foot on its target: recompute the foot from the commanded angles
    legs = NumericLegs(robot)
    t = r.signals["time"]
    k = np.searchsorted(t, 2.0)
    gait = legsim.make_gait(cfg, robot)
    q, _ = gait.reference(t[k : k + 1])
    for leg in range(4):
        p, _ = legs.forward(leg, q[0, 3 * leg : 3 * leg + 3])
        assert abs(p[1] - cfg.gait.cpg.stance_width) < 1e-8  # the lateral target, outward
        assert -0.40 < p[2] < -0.2
    with pytest.raises(legsim.ConfigError, match="give gait.posture.knee"):
        legsim.simulate(load(MJCF, f'robot.file="{f}"', "simulation.duration=0.1"))


def test_downstream_tools_work_on_an_imported_robot(tmp_path):
    """run, plot, tune, inverse and a sweep over mapped parameters, from the CLI."""
    out = tmp_path / "run"
    runner = CliRunner()
    r = runner.invoke(
        app,
        ["run", str(URDF), "--out", str(out), "--set", "simulation.duration=1", "--set", "simulation.progress=false"],
    )
    assert r.exit_code == 0, r.output
    assert runner.invoke(app, ["plot", str(out)]).exit_code == 0
    assert (out / "plots" / "tracking.png").exists()
    res = legsim.Result.load(out)
    assert res.joint_names[:3] == ["abd_1", "hip_1", "knee_1"]
    # Newton's law on the saved states, minus the acted soil forces, gives the recorded torques
    inv = legsim.inverse_dynamics(load(URDF, "simulation.duration=1"))
    assert np.abs(inv.torque - inv.applied).max() < 1e-6 * np.abs(inv.applied).max()
    sweep = tmp_path / "sweep"
    r = runner.invoke(
        app,
        [
            "sweep",
            str(URDF),
            "--param",
            "control.knee.kp=400,700",
            "--param",
            "ground.soil.normal_stiffness=1e6",
            "--out",
            str(sweep),
            "--workers",
            "1",
            "--set",
            "simulation.duration=0.5",
        ],
    )
    assert r.exit_code == 0, r.output
    import pandas as pd

    df = pd.read_csv(sweep / "results.csv")
    assert len(df) == 2 and (df["status"] == "ok").all()
    assert df["distance_m"].nunique() == 2  # the gains reached the robot


def test_masses_of_a_file_can_be_set_and_swept():
    base = legsim.build_model(load(URDF))
    heavy = legsim.build_model(load(URDF, "robot.mapping.masses.trunk=45", "robot.mapping.masses.fl_shank=1.4"))
    i = base.model.body("trunk").id
    assert heavy.body_masses["trunk"] == 45.0 and heavy.body_masses["fl_shank"] == 1.4
    assert heavy.total_mass == pytest.approx(base.total_mass + 15.7, abs=1e-12)
    np.testing.assert_allclose(heavy.model.body_inertia[i], 1.5 * base.model.body_inertia[i], rtol=1e-12)
    np.testing.assert_array_equal(heavy.model.body_ipos[i], base.model.body_ipos[i])
    with pytest.raises(legsim.ModelError, match="no body 'torso'.*trunk"):
        legsim.build_model(load(URDF, "robot.mapping.masses.torso=3"))
    # a heavier trunk sinks the standing robot deeper into the paper's soil
    stand = [
        legsim.simulate(load(URDF, *o, "gait.type=stand", "gait.posture.knee=-1.0", "simulation.duration=1"))
        for o in ([], ["robot.mapping.masses.trunk=45"])
    ]
    assert stand[1].summary["max_penetration_m"] > stand[0].summary["max_penetration_m"] * 1.2


def test_tune_on_an_imported_robot():
    with pytest.raises(legsim.ConfigError, match='actuators = "file"'):
        legsim.tune_gains(load(MJCF, "simulation.duration=0.5"))
    res = legsim.tune_gains(load(URDF, "simulation.duration=1"), evaluations=2)
    assert res.best.cost <= res.before.cost
    assert len(res.plant.joint_names) == 12 and (res.plant.inertia > 0).all()


GO1 = ROOT / "tests" / "data" / "go1_like.toml"


def test_the_menagerie_go1_mapping_on_its_stand_in():
    """docs/robots.md's mapping for Menagerie's Go1, on a shipped file with the Go1's names and legs:
    an unnamed free joint, class defaults, servos without kv, a keyframe, knees bending backward,
    +y axes and an abduction offset (numeric inverse kinematics)."""
    cfg = load(GO1)
    robot = legsim.build_model(cfg)
    assert robot.geometry is None and robot.removed["keyframes"] == ["home"]
    assert robot.joint_map["hip_2"] == "FR_thigh_joint"
    servo = legsim.build_model(load(GO1, 'robot.mapping.actuators="file"'))
    np.testing.assert_array_equal(servo.gains.kp, 100.0)
    np.testing.assert_array_equal(servo.gains.kd, 0.0)
    np.testing.assert_array_equal(servo.gains.torque_limit[:3], [23.7, 23.7, 35.55])
    r = legsim.simulate(cfg, robot)
    assert r.status == "ok" and not r.summary["fell"] and r.summary["distance_m"] > 0.15


@requires_rendering
def test_video_frames_and_report_of_an_imported_robot(tmp_path):
    import imageio.v2 as imageio

    from legsim.seeing.report import replay_data
    from legsim.seeing.video import save_picture

    r = legsim.simulate(load(MJCF, "simulation.duration=1"))
    image = imageio.imread(save_picture(r, tmp_path / "p.png", t=0.5, width=160, height=120))
    rgb = image[..., :3].astype(int)
    trunk = (abs(rgb[..., 2] - rgb[..., 0]) > 60).sum()  # the blue trunk (0.3, 0.45, 0.75)
    assert trunk > 100
    data = replay_data(r, fps=10)
    assert np.allclose(data["half"][0], [0.3, 0.15, 0.075])  # the trunk's box
    assert len(data["legs"][0]) == 4
    r.save(tmp_path / "run")
    page = legsim.build_report(tmp_path / "run", video=False)
    assert page.stat().st_size > 10_000


def test_on_an_imported_robot_the_files_show_the_law_and_the_momentum_balance(tmp_path):
    """The contact guarantees on the file's robot, from the saved files alone: every step's soil
    force is equations (1)-(2) recomputed from the recorded positions and velocities, and the
    soil's impulses close the centre of mass's momentum."""
    from test_contact import assert_the_files_show_the_law, momentum_residual

    out = tmp_path / "run"
    r = CliRunner().invoke(
        app,
        [
            "run",
            str(URDF),
            "--out",
            str(out),
            "--set",
            "simulation.duration=1.5",
            "--set",
            "simulation.record_interval=0.0005",
        ],
    )
    assert r.exit_code == 0, r.output
    res, cfg, obeys = assert_the_files_show_the_law(out)
    assert obeys.sum() > 1000
    residual = momentum_residual(res, cfg)
    assert np.abs(residual).max() < 1e-3  # N s per step, against a weight impulse of 0.18 N s


def test_optimize_over_the_mass_and_gains_of_an_imported_robot(tmp_path):
    out = tmp_path / "opt"
    r = CliRunner().invoke(
        app,
        [
            "optimize",
            str(URDF),
            "--param",
            "robot.mapping.masses.trunk=20:40",
            "--param",
            "control.knee.kp=400:800",
            "--objective",
            "maximize distance_m",
            "--trials",
            "3",
            "--workers",
            "1",
            "--out",
            str(out),
            "--set",
            "simulation.duration=0.5",
            "--set",
            "simulation.progress=false",
        ],
    )
    assert r.exit_code == 0, r.output
    import pandas as pd

    trials = pd.read_csv(out / "trials.csv")
    assert len(trials) == 3 and trials.filter(like="masses.trunk").nunique().iloc[0] == 3
    best = legsim.load_config(out / "best.toml")
    assert 20 <= best.robot.mapping.masses["trunk"] <= 40
    assert legsim.build_model(best).body_masses["trunk"] == best.robot.mapping.masses["trunk"]


def test_numeric_targets_out_of_reach_are_named():
    robot = legsim.build_model(load(MJCF))
    legs = NumericLegs(robot)
    legs.last[1] = [0.0, 0.5, -1.0]
    with pytest.raises(legsim.OutOfReach, match=r"leg 2 at t = 1.5000 s.*short of it.*at most 0.4 m"):
        legs.solve(1, 1.5, (0.0, 0.0, -0.5), (0.0, 0.0, 0.0))


def test_the_gait_diagram_commands_an_imported_robots_stance_from_its_kinematics(tmp_path):
    """The commanded stance (the reference foot moving back, by MuJoCo's kinematics of the file's
    legs) agrees with the measured contacts, and the tracking plot has a panel for the abductions."""
    from legsim.seeing.plots import commanded_stance, tracking

    r = legsim.simulate(load(MJCF, "simulation.duration=3"))
    late = r.time > 1.5
    agree = (commanded_stance(r) == r.contact)[late].mean()
    assert agree > 0.85  # (a foot path read backwards would agree on about a quarter)
    fig = tracking(r)
    assert [ax.get_ylabel() for ax in fig.axes] == ["hip angle [rad]", "knee angle [rad]", "abduction angle [rad]"]


def test_foot_output_without_kinematics_or_a_solver_is_refused():
    from legsim.gaits.cpg import CPGGait

    cfg = load(MJCF)
    with pytest.raises(legsim.ConfigError, match="no closed-form kinematics and no numeric solver"):
        CPGGait(legsim.build_model(cfg).joint_names, cfg.gait.cpg, None, 0.5, -1.0, cfg.simulation.timestep)


def test_a_flat_trot_stance_is_refused_for_legs_without_a_closed_form():
    """gait.trot.stance = "flat" solves the knee in closed form: the Go1 stand-in's legs have none."""
    cfg = load(GO1, "gait.type='trot'", "gait.trot.stance='flat'", "simulation.duration=0.1")
    with pytest.raises(
        legsim.ConfigError,
        match=r'gait.trot.stance = "flat" needs legs with a closed-form '
        r'kinematics .*use stance = "arc" or a CPG gait',
    ):
        legsim.simulate(cfg)


# -- robot files as they come --------------------------------------------------------------------


def mapped(tmp_path, xml, *toml_changes):
    """The shipped MJCF example pointed at ``xml`` with its text changed."""
    text = MJCF.read_text().replace('file = "robots/quadruped3.xml"', f'file = "{xml}"')
    for old, new in toml_changes:
        assert old in text, old
        text = text.replace(old, new, 1)
    out = tmp_path / "robot.toml"
    out.write_text(text)
    return out


def test_a_file_without_a_floating_base_gets_one(tmp_path):
    """Most URDFs (and many MJCF files) fix their base: floating_base = true adds the free joint, and the
    robot is the shipped one (the same trot)."""
    f = variant(tmp_path, "fixed.xml", ('<freejoint name="root"/>', ""))
    with pytest.raises(legsim.ModelError, match="set robot.mapping.floating_base = true"):
        legsim.build_model(load(mapped(tmp_path, f)))
    cfg = load(mapped(tmp_path, f, ('base = "trunk"', 'base = "trunk"\nfloating_base = true')), "simulation.duration=1")
    robot = legsim.build_model(cfg)
    assert robot.model.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE and robot.model.joint(0).name == "root"
    ref = legsim.simulate(load(MJCF, "simulation.duration=1"))
    r = legsim.simulate(cfg)
    assert r.status == ref.status == "ok"
    np.testing.assert_allclose(r.com_pos, ref.com_pos, atol=1e-12)
    # without robot.mapping.base: the world's only child body
    urdf = (ROOT / "examples" / "robots" / "quadruped3.urdf").read_text()
    assert 'type="floating"' in urdf


def test_legsims_additions_take_none_of_the_files_defaults(tmp_path):
    """A default class that sets fromto on the legs' geoms (dm_control's knee class) and a main default
    that gives every actuator a filter (dm_control's <general dyntype="filter">): legsim's knee spheres,
    feet, ground and actuators are its own, and the run is the shipped robot's."""
    f = variant(
        tmp_path,
        "defaults.xml",
        (
            "<worldbody>",
            '<default><general dyntype="filter" dynprm="0.1"/><site size="0.07" group="4"/>'
            '<default class="shin"><geom type="cylinder" fromto="0 0 0 0 0 -0.2" size="0.02"/>'
            '<site size="0.09"/></default></default>\n  <worldbody>',
        ),
        ('<body name="fl_shank" pos="0 0 -0.2">', '<body name="fl_shank" pos="0 0 -0.2" childclass="shin">'),
        ('<geom name="fl_foot_geom"', '<geom class="main" name="fl_foot_geom"'),
        ('<site name="fl_foot"', '<site class="main" name="fl_foot"'),
    )
    robot = legsim.build_model(load(mapped(tmp_path, f)))
    m = robot.model
    assert (m.actuator_dyntype == mujoco.mjtDyn.mjDYN_NONE).all()
    knee = m.geom("knee_1_contact")
    assert knee.type[0] == mujoco.mjtGeom.mjGEOM_SPHERE and knee.size[0] == pytest.approx(0.02)
    assert m.site("foot_1").size[0] == pytest.approx(0.02) and m.site("foot_1").group[0] == 0
    ref = legsim.simulate(load(MJCF, "simulation.duration=1"))
    r = legsim.simulate(load(mapped(tmp_path, f), "simulation.duration=1"))
    np.testing.assert_allclose(r.com_pos, ref.com_pos, atol=1e-12)


def test_compiler_options_pass_through_for_bad_inertias(tmp_path):
    """An inertia that breaks the triangle inequality (a Mini Cheetah's): MuJoCo refuses it, naming the
    body; [robot.compiler] balanceinertia = true lets MuJoCo fix it."""
    f = variant(
        tmp_path,
        "inertia.xml",
        (
            '<inertial pos="0 0 0" mass="0.3" fullinertia="0.000108 0.000108 0.000108 0 0 0"/>',
            '<inertial pos="0 0 0" mass="0.3" diaginertia="0.0001 0.0001 0.0005"/>',
        ),
    )
    with pytest.raises(
        legsim.ModelError, match="(?s)balanceinertia.*in legsim: set robot.compiler.balanceinertia = true"
    ):
        legsim.build_model(load(mapped(tmp_path, f)))
    toml = mapped(tmp_path, f, ("[robot.mapping]", "[robot.compiler]\nbalanceinertia = true\n\n[robot.mapping]"))
    robot = legsim.build_model(load(toml))
    inertia = robot.model.body_inertia[robot.model.body("fl_hip").id]
    assert inertia.max() <= inertia.sum() - inertia.max() + 1e-12  # valid now
    with pytest.raises(legsim.ConfigError, match="robot.compiler and robot.mapping.floating_base are for a robot file"):
        legsim.load_config(None, ["robot.compiler.balanceinertia=true"])


def test_other_free_bodies_stay_in_the_world(tmp_path):
    """dm_control's quadruped carries a ball with its own free joint: with robot.mapping.base naming the
    trunk, the ball stays a free object; the robot's mass and centre of mass are the trunk's subtree."""
    f = variant(
        tmp_path,
        "ball.xml",
        (
            "  </worldbody>",
            '    <body name="ball" pos="3 0 0.2"><freejoint name="ball_root"/>'
            '<geom name="ball" size="0.1" mass="2"/></body>\n  </worldbody>',
        ),
    )
    cfg = load(mapped(tmp_path, f), "simulation.duration=1")
    robot = legsim.build_model(cfg)
    ref_robot = legsim.build_model(load(MJCF))
    assert robot.total_mass == pytest.approx(ref_robot.total_mass, rel=1e-12)
    assert robot.model.body("ball").mass[0] == 2.0
    r = legsim.simulate(cfg)
    ref = legsim.simulate(load(MJCF, "simulation.duration=1"))
    assert r.status == "ok"
    np.testing.assert_allclose(r.com_pos, ref.com_pos, atol=1e-9)  # the ball rolls, far away


def test_an_error_about_what_legsim_added_says_so():
    from legsim.robots.model import added_note

    assert "one legsim adds to the robot" in added_note("Error: size 0 ... Element name 'knee_3_contact', id 9")
    assert "robot.compiler.boundmass" in added_note(
        "Error: mass and inertia of moving bodies must be larger than mjMINVAL\nElement name 'fl_hip', id 3"
    )
    assert added_note("Error: something else\nElement name 'fl_hip', id 3") == ""


def test_a_robot_file_whose_meshes_are_missing_says_which_field_finds_them(tmp_path):
    """A file naming a mesh that is not there (a Menagerie robot copied without its assets/): exit 2
    naming the mesh and robot.compiler.meshdir; with meshdir at the directory holding it, it builds."""
    f = variant(
        tmp_path,
        "meshed.xml",
        ("  <worldbody>", '  <asset><mesh name="shell" file="shell.obj"/></asset>\n  <worldbody>'),
        (
            '<geom name="trunk_box"',
            '<geom type="mesh" mesh="shell" contype="0" conaffinity="0"/>\n<geom name="trunk_box"',
        ),
    )
    toml = mapped(tmp_path, f)
    r = CliRunner().invoke(app, ["run", str(toml), "--set", "simulation.duration=0.01", "--out", str(tmp_path / "o")])
    assert r.exit_code == 2 and "Traceback" not in r.output, r.output
    assert "shell.obj" in r.output and "robot.compiler.meshdir" in r.output, r.output
    (tmp_path / "assets").mkdir()
    corners = [(x, y, z) for x in (-0.1, 0.1) for y in (-0.1, 0.1) for z in (-0.05, 0.05)]
    faces = ["1 3 2", "2 3 4", "5 6 7", "6 8 7", "1 2 5", "2 6 5", "3 7 4", "4 7 8", "1 5 3", "3 5 7", "2 4 6", "4 8 6"]
    obj = "".join(f"v {x} {y} {z}\n" for x, y, z in corners) + "".join(f"f {face}\n" for face in faces)
    (tmp_path / "assets" / "shell.obj").write_text(obj)  # (a closed box)
    cfg = load(toml, "robot.compiler.meshdir='assets'", "simulation.duration=0.01")
    assert legsim.simulate(cfg).status == "ok"


def test_mirrored_legs_signs_offsets_and_the_files_posture(tmp_path):
    """A leg whose knee range is mirrored (gymnasium's ant): one posture for all legs is outside it, and the
    run says so before it starts (exit 2); signs = -1 on that leg's knee makes it turn legsim's way; with
    posture = "file" legsim's 0 is the file's keyframe."""
    f = variant(
        tmp_path,
        "mirror.xml",
        ('<joint name="fl_knee" axis="0 -1 0" range="-2.6 0.4"', '<joint name="fl_knee" axis="0 1 0" range="-0.4 2.6"'),
    )
    toml = mapped(tmp_path, f)
    stand = ["gait.type=stand", "gait.posture.hip=0.2", "gait.posture.knee=-0.8", "simulation.duration=0.5"]
    with pytest.raises(
        legsim.ConfigError,
        match=r"joint knee_1 \(the file's 'fl_knee'\) at -0.8000 rad, outside its "
        r"range \[-0.4000, 2.6000\]",
    ):
        legsim.simulate(load(toml, *stand))
    r = CliRunner().invoke(
        app, ["run", str(toml), *[a for x in stand for a in ("--set", x)], "--out", str(tmp_path / "out")]
    )
    assert r.exit_code == 2 and "robot.mapping.legs[0].signs" in r.output and "Traceback" not in r.output
    signed = mapped(
        tmp_path,
        f,
        (
            'joints = ["fl_abduction", "fl_hip_flexion", "fl_knee"]',
            'joints = ["fl_abduction", "fl_hip_flexion", "fl_knee"], signs = [1, 1, -1]',
        ),
    )
    ref = legsim.simulate(load(MJCF, *stand))
    r = legsim.simulate(load(signed, *stand))
    assert r.status == ref.status == "ok"
    np.testing.assert_allclose(r.com_pos, ref.com_pos, atol=1e-9)  # the same robot as the shipped one
    m = legsim.build_model(load(signed)).model
    np.testing.assert_allclose(m.jnt_range[m.joint("knee_1").id], [-2.6, 0.4])
    # the file's posture: a keyframe that bends every knee by -0.8
    keyed = variant(
        tmp_path,
        "keyed.xml",
        (
            "</mujoco>",
            '  <keyframe><key name="stand" qpos="0 0 0.5 1 0 0 0 '
            + " ".join(["0 0 -0.8"] * 4)
            + '"/></keyframe>\n</mujoco>',
        ),
    )
    robot = legsim.build_model(load(mapped(tmp_path, keyed, ('base = "trunk"', 'base = "trunk"\nposture = "file"'))))
    j = robot.model.joint("knee_2").id
    assert robot.model.jnt_range[j] == pytest.approx([-2.6 + 0.8, 0.4 + 0.8])  # 0 is the keyframe's -0.8
    assert robot.removed["keyframes"] == ["stand"]


@requires_rendering
def test_the_video_draws_the_geom_groups_a_robot_uses(tmp_path):
    """A robot whose geoms are all in group 3 (a Menagerie file's collision geoms, its meshes left out):
    the video draws them by default, as the replay does; --groups chooses."""
    from legsim.seeing.video import FrameRenderer, robot_groups

    text = XML.read_text().replace("<geom name=", '<geom group="3" name=')
    f = tmp_path / "group3.xml"
    f.write_text(text)
    r = legsim.simulate(load(mapped(tmp_path, f), "simulation.duration=0.1"))
    r.save(tmp_path / "run")
    robot = legsim.build_model(r.config())
    assert 3 in robot_groups(robot.model)
    shown = FrameRenderer(r, 160, 120).frame(0.05)
    hidden = FrameRenderer(r, 160, 120, groups=[0, 1, 2]).frame(0.05)
    assert np.abs(shown.astype(int) - hidden.astype(int)).sum(axis=2).astype(bool).mean() > 0.01  # the robot drawn
    res = CliRunner().invoke(app, ["video", str(tmp_path / "run"), "--groups", "0,x", "--out", str(tmp_path / "v.mp4")])
    assert res.exit_code == 2 and "--groups '0,x'" in res.output


def test_a_legs_extra_joints_are_held_at_their_posture(tmp_path):
    """A leg with a joint more than legsim's form maps (a fourth joint, dm_control's ankle): `hold` keeps
    it at the posture with a spring; unheld it stays passive. Here the abduction of a two-joint mapping."""
    two = (
        'joints = ["fl_abduction", "fl_hip_flexion", "fl_knee"]',
        'joints = ["fl_hip_flexion", "fl_knee"], hold = ["fl_abduction"]',
    )
    changes = [two] + [
        (
            f'joints = ["{leg}_abduction", "{leg}_hip_flexion", "{leg}_knee"]',
            f'joints = ["{leg}_hip_flexion", "{leg}_knee"], hold = ["{leg}_abduction"]',
        )
        for leg in ("fr", "rl", "rr")
    ]
    toml = mapped(tmp_path, XML, *changes, ('actuators = "file"', 'actuators = "legsim"'))
    stand = [
        "gait.type=stand",
        "gait.posture.hip=0.3",
        "gait.posture.knee=-0.6",
        "simulation.duration=1.0",
        "simulation.timestep=0.0004",
    ]
    robot = legsim.build_model(load(toml, *stand))
    m = robot.model
    j = m.joint("fl_abduction").id
    assert robot.dof == 2 and m.jnt_stiffness[j] == 600.0 and m.dof_damping[m.jnt_dofadr[j]] == 15.0
    r = legsim.simulate(load(toml, *stand))
    assert r.status == "ok"
    k = r.spine_names.index("fl_abduction")
    assert np.abs(r.spine_angle[:, k]).max() < 0.02  # held at 0 under the robot's weight
    with pytest.raises(legsim.ModelError, match="hold: joint 'fl_knee' is also mapped"):
        legsim.build_model(
            load(
                mapped(
                    tmp_path,
                    XML,
                    (
                        'joints = ["fl_abduction", "fl_hip_flexion", "fl_knee"]',
                        'joints = ["fl_abduction", "fl_hip_flexion", "fl_knee"], hold = ["fl_knee"]',
                    ),
                )
            )
        )


def test_a_foot_may_be_a_geom_and_degrees_are_the_files_unit(tmp_path):
    """gymnasium's ant names its leg geoms, not their bodies: a foot may be a geom, its far end (fromto);
    the shank's geom ends where the shipped foot site is, so the run is the same. An MJCF in degrees
    (MuJoCo's default) has its ranges moved in degrees by posture = "file"."""
    geom_feet = mapped(
        tmp_path, XML, *[(f'foot = "{leg}_foot"', f'foot = "{leg}_shank_geom"') for leg in ("fl", "fr", "rl", "rr")]
    )
    ref = legsim.simulate(load(MJCF, "simulation.duration=0.5"))
    r = legsim.simulate(load(geom_feet, "simulation.duration=0.5"))
    np.testing.assert_allclose(r.com_pos, ref.com_pos, atol=1e-12)
    degrees = variant(tmp_path, "degrees.xml", ('<compiler angle="radian"', '<compiler angle="degree"'))
    robot = legsim.build_model(load(mapped(tmp_path, degrees, ('base = "trunk"', 'base = "trunk"\nposture = "file"'))))
    # the knee's range -2.6..0.4 deg, its middle -1.1 deg: legsim's 0 there, the range +-1.5 deg
    np.testing.assert_allclose(
        robot.model.jnt_range[robot.model.joint("knee_1").id], np.radians([-1.5, 1.5]), atol=1e-12
    )


@pytest.mark.parametrize(
    "hold, message",
    [("door_hinge", "joint 'door_hinge' is not on that leg"), ("fl_foot", "no hinge joint 'fl_foot' in the file")],
)
def test_a_held_joint_must_be_a_hinge_of_its_leg(tmp_path, hold, message):
    f = variant(
        tmp_path,
        "door.xml",
        (
            "  </worldbody>",
            '    <body name="door" pos="3 0 0.5"><joint name="door_hinge"/><geom size="0.05"/></body>\n  </worldbody>',
        ),
    )
    toml = mapped(
        tmp_path,
        f,
        (
            'joints = ["fl_abduction", "fl_hip_flexion", "fl_knee"]',
            f'joints = ["fl_abduction", "fl_hip_flexion", "fl_knee"], hold = ["{hold}"]',
        ),
    )
    with pytest.raises(legsim.ModelError, match=message):
        legsim.build_model(load(toml))


def sprawled_quadruped() -> str:
    """A stand-in for dm_control's quadruped (no third-party file ships here): four sprawled legs
    turned 45 deg off the trunk's axes, each a yaw, a pitch, a knee and an ankle, the last three
    coupled by a fixed tendon held at its zero-pose length by an equality constraint."""
    legs, tendons, equalities = [], [], []
    corners = {"fl": (0.15, 0.1, 45), "fr": (0.15, -0.1, -45), "bl": (-0.15, 0.1, 135), "br": (-0.15, -0.1, -135)}
    for n, (x, y, yaw) in corners.items():
        legs.append(
            f'<body name="hip_{n}" pos="{x} {y} 0" euler="0 0 {yaw}">'
            f'<joint name="yaw_{n}" axis="0 0 1" range="-50 50"/><joint name="pitch_{n}" axis="0 1 0" range="-20 60"/>'
            '<geom type="capsule" size="0.03" fromto="0 0 0 0.12 0 0.04"/>'
            f'<body name="knee_{n}" pos="0.12 0 0.04"><joint name="knee_{n}" axis="0 1 0" range="-60 50"/>'
            '<geom type="capsule" size="0.025" fromto="0 0 0 0.1 0 -0.1"/>'
            f'<body name="ankle_{n}" pos="0.1 0 -0.1"><joint name="ankle_{n}" axis="0 1 0" range="-45 55"/>'
            '<geom type="capsule" size="0.02" fromto="0 0 0 0 0 -0.12"/>'
            f'<body name="toe_{n}" pos="0 0 -0.12"><geom type="sphere" size="0.03"/></body></body></body></body>'
        )
        tendons.append(
            f'<fixed name="coupling_{n}"><joint joint="pitch_{n}" coef=".333"/><joint joint="knee_{n}" coef=".333"/>'
            f'<joint joint="ankle_{n}" coef=".333"/></fixed>'
        )
        equalities.append(
            f'<tendon name="coupling_{n}" tendon1="coupling_{n}" solimp="0.95 0.99 0.01" solref=".005 .5"/>'
        )
    return (
        '<mujoco model="sprawled"><default><joint type="hinge" damping="2" limited="true"/><geom density="500"/>'
        '</default><worldbody><body name="torso" pos="0 0 0.3"><freejoint name="root"/>'
        f'<geom type="box" size="0.2 0.12 0.04"/>{"".join(legs)}</body></worldbody>'
        f"<tendon>{''.join(tendons)}</tendon><equality>{''.join(equalities)}</equality></mujoco>"
    )


def test_a_sprawled_quadruped_trots_on_its_yaw_with_the_ankle_its_coupling_sets(tmp_path):
    """dm_control's quadruped's mapping by what its joints do (docs/robots.md): the yaw strokes (the
    hip role, its sign flipped on the left legs), the pitch lifts (the knee role), the knee held,
    the ankle passive. It trots forward, flipped signs walk it backward, and from the saved angles
    the passive ankle is where the file's coupling puts it (pitch + knee + ankle = 0)."""
    (tmp_path / "sprawled.xml").write_text(sprawled_quadruped())
    runs = {}
    for forward in (1.0, -1.0):
        legs = [
            {
                "joints": [f"yaw_{n}", f"pitch_{n}"],
                "foot": f"toe_{n}",
                "hold": [f"knee_{n}"],
                "signs": [-forward if n.endswith("l") else forward, 1.0],
            }
            for n in ("fl", "fr", "bl", "br")
        ]
        tables = {
            "robot": {"source": "mjcf", "file": "sprawled.xml", "mapping": {"base": "torso", "legs": legs}},
            "control": {role: {"kp": 300.0, "kd": 2.0} for role in ("hip", "knee")},
            "gait": {
                "type": "trot",
                "posture": {"hip": 0.0, "knee": 0.0},
                "trot": {"hip_amplitude": 0.3, "knee_lift": 0.4},
            },
            "simulation": {"duration": 2.0, "timestep": 0.00025, "progress": False},
        }
        runs[forward] = r = legsim.simulate(legsim.config_from_dict({**tables, "base_dir": str(tmp_path)}, "sprawled"))
        assert r.status == "ok", r.summary["error"]
    assert runs[1.0].summary["distance_m"] > 0.1 and runs[-1.0].summary["distance_m"] < -0.1
    runs[1.0].save(tmp_path / "run")
    r = legsim.Result.load(tmp_path / "run")
    for i, n in enumerate(("fl", "fr", "bl", "br")):
        ankle = r.spine_angle[:, r.spine_names.index(f"ankle_{n}")]
        coupling = r.joint_angle[:, 2 * i + 1] + r.spine_angle[:, r.spine_names.index(f"knee_{n}")] + ankle
        assert np.ptp(ankle) > 0.3 and np.abs(coupling).max() < 0.01
