"""The compiled robot against closed forms: masses, inertias, layout, export."""

import json
import math

import mujoco
import numpy as np
import pytest
from typer.testing import CliRunner

import legsim
from legsim.cli import app
from legsim.robots.model import box_inertia, cylinder_inertia

EXAMPLE = "examples/paper_quadruped.toml"


def test_total_mass_is_the_papers(make_config):
    robot = legsim.build_model(make_config())
    assert robot.total_mass == pytest.approx(41.6296, abs=1e-3)
    seg = 2800 * math.pi * 0.02**2 * 0.2
    for name, mass in robot.body_masses.items():
        assert mass == pytest.approx(9.0 if name.startswith("block") else seg, rel=1e-12), name


def test_inertias_are_those_of_solid_boxes_and_cylinders(make_config):
    robot = legsim.build_model(make_config())
    m = robot.model
    block = m.body("block_1")
    np.testing.assert_allclose(np.sort(block.inertia), np.sort(box_inertia(9.0, (0.3, 0.2, 0.15))), rtol=1e-10)
    seg = m.body("upper_leg_1")
    expected = cylinder_inertia(seg.mass[0], 0.02, 0.2)
    np.testing.assert_allclose(np.sort(seg.inertia), np.sort(expected), rtol=1e-10)
    # centre of mass of a segment at its middle, 0.1 m below its joint
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    np.testing.assert_allclose(d.xipos[seg.id] - d.xpos[seg.id], [0, 0, -0.1], atol=1e-12)
    assert box_inertia(12.0, (1.0, 2.0, 3.0)).tolist() == [13.0, 10.0, 5.0]


def test_grid_topology_and_universal_joints(make_config):
    robot = legsim.build_model(make_config())
    m = robot.model
    parent = {m.body(i).name: m.body(m.body_parentid[i]).name for i in range(1, m.nbody)}
    assert parent["block_2"] == "block_1" and parent["block_3"] == "block_1" and parent["block_4"] == "block_2"
    assert parent["upper_leg_4"] == "block_4"
    assert m.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE and m.body(m.jnt_bodyid[0]).name == "block_1"
    assert robot.spine_names == (
        "spine_1_2_x",
        "spine_1_2_z",
        "spine_1_3_y",
        "spine_1_3_z",
        "spine_2_4_y",
        "spine_2_4_z",
    )
    for name in robot.spine_names:
        j = m.joint(name)
        assert j.stiffness[0] == 1000.0 and j.damping[0] == 10.0
    # legs 1 and 4 diagonal: front left and rear right
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    hips = {i: d.xpos[m.body(f"upper_leg_{i}").id] for i in range(1, 5)}
    assert hips[1][0] > hips[4][0] and hips[1][1] > hips[4][1]
    assert hips[2][0] > hips[3][0] and hips[2][1] < hips[3][1]


def test_feet_have_no_mujoco_contact_but_blocks_and_knees_do(make_config):
    m = legsim.build_model(make_config()).model
    ground = m.geom("ground")
    for i in range(m.ngeom):
        g = m.geom(i)
        collides = bool((g.contype & ground.conaffinity) or (ground.contype & g.conaffinity))
        if g.name == "ground":
            continue
        assert collides == (g.name.endswith("_box") or g.name.endswith("_contact")), g.name


@pytest.mark.parametrize("layout, legs, nspine", [("rigid", 4, 0), ("chain", 6, 6), ("chain", 4, 6)])
def test_other_layouts(make_config, layout, legs, nspine):
    robot = legsim.build_model(make_config(f'robot.body.layout="{layout}"', f"robot.legs.n_legs={legs}"))
    assert robot.n_legs == legs and len(robot.spine_names) == nspine
    assert robot.total_mass == pytest.approx(36 + legs * 2800 * math.pi * 0.02**2 * 0.4)


def test_cli_model_json_and_mjcf_loads_in_stock_mujoco(tmp_path):
    runner = CliRunner()
    res = runner.invoke(app, ["model", EXAMPLE, "--json"])
    assert res.exit_code == 0, res.output
    summary = json.loads(res.output)
    assert summary["total_mass_kg"] == pytest.approx(41.6296, abs=1e-3)
    assert (summary["nq"], summary["nv"], summary["nu"]) == (21, 20, 32)
    assert summary["body_mass_kg"]["block_3"] == pytest.approx(9.0)
    out = tmp_path / "robot.xml"
    res = runner.invoke(app, ["model", EXAMPLE, "--mjcf", str(out)])
    assert res.exit_code == 0, res.output
    m = mujoco.MjModel.from_xml_path(str(out))
    assert (m.nq, m.nv, m.nu) == (21, 20, 32)
    assert m.body_mass.sum() == pytest.approx(41.6296, abs=1e-3)
