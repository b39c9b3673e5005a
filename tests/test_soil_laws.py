"""The soil-law family (ground.soil.law): each law against its equation, the compiled form against
the reference, closed forms on the robot, agreement with the paper's law where they coincide."""

import math
import re
import types

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_contact import assert_status_follows_the_unresolved_impulse, assert_the_coulomb_law
from test_terrain import recompute_law_per_foot

import legsim
from legsim.physics.contact import ATOL, RTOL, soil_row
from legsim.physics.soil import (
    SoilParams,
    bekker_normal,
    bekker_pressure,
    hunt_crossley_alpha,
    hunt_crossley_normal,
    janosi_shear,
    step_force,
    step_force_kernel,
    unloading_stiffness,
)
from legsim.soils import BEKKER, LAW_PRESETS, SOIL_PRESETS


def soil(*over, radius=0.02):
    return SoilParams.from_config(legsim.load_config(None, list(over)).ground.soil, radius)


# -- the pure laws against their equations -------------------------------------------------


def test_hunt_crossley_is_k_d_n_times_one_plus_alpha_rate():
    assert hunt_crossley_normal(2e-3, 0.0, 1e8, 1.5, 7.5) == pytest.approx(1e8 * (2e-3) ** 1.5)
    assert hunt_crossley_normal(2e-3, 0.1, 1e8, 1.5, 7.5) == pytest.approx(1e8 * (2e-3) ** 1.5 * 1.75)
    assert hunt_crossley_normal(0.0, 1.0, 1e8, 1.5, 7.5) == 0.0  # out of the soil
    assert hunt_crossley_normal(1e-3, -1.0, 1e8, 1.5, 7.5) == 0.0  # leaving fast: it never pulls
    assert hunt_crossley_alpha(0.5, 0.1) == pytest.approx(7.5)  # 3 (1 - e) / (2 v)
    assert hunt_crossley_alpha(1.0, 0.1) == 0.0  # elastic


def test_bekker_pressure_sinkage_and_its_unloading_line():
    kc, kphi, n, b = 0.99e3, 1528.43e3, 1.1, 0.02
    assert bekker_pressure(0.05, kc, kphi, n, b) == pytest.approx((kc / b + kphi) * 0.05**1.1)
    kb, area = kc / b + kphi, math.pi * b**2
    f, deepest = bekker_normal(0.05, 0.0, area, kb, n, 0.0, 5.03e8)  # first loading
    assert f == pytest.approx(area * kb * 0.05**1.1) and deepest == 0.05
    ku = unloading_stiffness(0.05, kb, n, 0.0, 5.03e8)
    assert ku == pytest.approx(5.03e8 * 0.05)  # Wong's k_0 + A_u z_max (stiffer than the curve here)
    g, deepest = bekker_normal(0.049, 0.05, area, kb, n, 0.0, 5.03e8)  # unloading 1 mm
    assert g == pytest.approx(f - area * ku * 1e-3) and deepest == 0.05
    rebound = 0.05 - kb * 0.05**1.1 / ku  # the rut's bottom: zero pressure
    assert bekker_normal(rebound - 1e-4, 0.05, area, kb, n, 0.0, 5.03e8)[0] == 0.0
    assert bekker_normal(0.06, 0.05, area, kb, n, 0.0, 5.03e8)[0] == pytest.approx(
        area * kb * 0.06**1.1
    )  # virgin again
    # the line is never softer than the curve's secant and tangent (the soil stores at most the work done)
    soft = unloading_stiffness(0.05, kb, n, 0.0, 0.0)
    assert soft == pytest.approx(n * kb * 0.05 ** (n - 1))


def test_janosi_shear_at_a_known_slip():
    tan_phi = math.tan(math.radians(28.0))
    tau_max = 1e-3 * 1.04e3 + 200.0 * tan_phi
    assert janosi_shear(0.025, 200.0, 1e-3, 1.04e3, tan_phi, 0.025) == pytest.approx(tau_max * (1 - math.exp(-1)))
    assert janosi_shear(1.0, 200.0, 1e-3, 1.04e3, tan_phi, 0.025) == pytest.approx(tau_max, rel=1e-12)
    assert janosi_shear(0.0, 200.0, 1e-3, 1.04e3, tan_phi, 0.025) == 0.0


@pytest.mark.parametrize(
    "over",
    [
        ["ground.soil.law=hunt_crossley"],
        ["ground.soil.law=hunt_crossley", "ground.soil.friction=0.5"],
        ["ground.soil.preset=dry_sand"],
        ["ground.soil.preset=clay", "ground.soil.tangential_damping=50", "ground.soil.paper_dampers=true"],
        ["ground.soil.preset=snow", "ground.soil.normal_limit=[0, 150]"],
    ],
)
def test_the_compiled_laws_are_the_reference_laws(over):
    """step_force_kernel (what the simulation runs) against step_force (from the pure functions)."""
    kernel_matches_law(soil(*over), np.random.default_rng(3), 200, rtol=1e-12, atol=1e-9)


def kernel_matches_law(p: SoilParams, rng, tries: int, rtol: float, atol: float, h: float = 5e-4) -> None:
    """``tries`` sets of four random feet (in and out of the soil, above and below their deepest
    sinkage, touching down or not): the compiled law gives the pure law's force (to ``rtol`` and
    ``atol`` N), contact, sliding, next anchor and deepest sinkage."""
    row = soil_row(p, h, 1.0)
    n = 4
    for _ in range(tries):
        pos = rng.normal(0, 0.01, (n, 3))
        pos[:, 2] = rng.uniform(-0.05, 0.003, n)
        vel = rng.normal(0, 0.2, (n, 3))
        anchor = pos[:, :2] + rng.normal(0, 0.005, (n, 2))
        was = rng.random(n) < 0.7
        deep = np.maximum(0, -pos[:, 2]) + rng.uniform(0, 0.01, n) * (rng.random(n) < 0.5)
        ref = step_force(pos, vel, anchor, was, p, h, deepest=deep)
        out = step_force_kernel(pos.ravel(), vel.ravel(), anchor.ravel(), was, np.zeros(n, bool), row, deep)
        np.testing.assert_allclose(out[0].reshape(n, 3), ref.force, rtol=rtol, atol=atol)
        np.testing.assert_array_equal(out[1], ref.contact)
        np.testing.assert_array_equal(out[4], ref.sliding)
        np.testing.assert_allclose(out[5].reshape(n, 2), ref.next_anchor, rtol=0, atol=1e-12)
        np.testing.assert_allclose(out[8], ref.deepest, rtol=0, atol=1e-15)


def test_presets_name_their_law_and_source():
    from legsim.soils import PRESET_SOURCES

    assert {name: values["law"] for name, values in SOIL_PRESETS.items()} == {
        "firm_ground": "paper",
        "dry_sand": "bekker",
        "clay": "bekker",
        "snow": "bekker",
    }
    assert set(PRESET_SOURCES) == set(SOIL_PRESETS)
    for name in ("dry_sand", "clay"):
        for key, bekker_key in (
            ("sinkage_exponent", "n"),
            ("k_c", "k_c"),
            ("k_phi", "k_phi"),
            ("cohesion", "c"),
            ("friction_angle", "phi"),
        ):
            assert LAW_PRESETS[name][key] == BEKKER[name][bekker_key]
    cfg = legsim.load_config(None, ["ground.soil.preset=clay", "ground.soil.k_phi=7e5"]).ground.soil
    assert cfg.law == "bekker" and cfg.k_phi == 7e5 and cfg.k_c == 13.19e3  # explicit constants win


# -- on the robot: closed forms and the engine's guarantees ------------------------------------


def standing(*over, duration=3.0):
    return legsim.simulate(
        legsim.load_config(
            None, ["simulation.progress=false", "gait.type=stand", f"simulation.duration={duration}", *over]
        )
    )


def test_hunt_crossley_static_sinkage_is_its_closed_form():
    """At rest each foot carries k d^n at its depth d (no rate): recomputed from the saved signals."""
    r = standing(
        "ground.soil.law=hunt_crossley", "ground.soil.contact_stiffness=1e8", "ground.soil.contact_exponent=1.5"
    )
    assert r.status == "ok" and r.contact[-1].all()
    late = r.time > 2.0
    load = r.foot_force[late][..., 2].mean(axis=0)
    depth = r.foot_penetration[late].mean(axis=0)
    np.testing.assert_allclose(load, 1e8 * depth**1.5, rtol=1e-3)
    np.testing.assert_allclose(load.sum(), r.summary["total_mass_kg"] * 9.81, rtol=2e-3)


@pytest.mark.parametrize("law", ["hunt_crossley", "bekker", "rft"])
def test_nonlinear_laws_act_exactly_in_the_engine(law):
    """The trot on each law: every step's force is the law at the velocity that resulted (the engine's
    exactness guarantee), no unresolved step, and the run stepped in parts (a hook every 10 ms that
    pushes nothing) is the run in one call bit for bit."""
    from legsim.physics.simulation import Simulation

    over = {
        "hunt_crossley": ["ground.soil.law=hunt_crossley", "ground.soil.normal_damping=0"],
        "bekker": ["ground.soil.preset=clay"],
        "rft": [
            "ground.soil.law=rft",
            "ground.soil.rft_zeta=1e7",
            "ground.soil.normal_damping=0",
            "ground.soil.tangential_damping=0",
        ],
    }[law]
    cfg = legsim.load_config(
        "examples/paper_quadruped.toml",
        ["simulation.progress=false", "simulation.duration=1.5", "simulation.record_interval=0.0005", *over],
    )
    r = legsim.simulate(cfg)
    s = r.summary
    assert s["status"] == "ok" and s["contact_unresolved_steps"] == 0 and s["contact_unresolved_impulse_Ns"] == 0.0
    p = SoilParams.from_config(cfg.ground.soil, cfg.robot.legs.foot_radius)
    from types import SimpleNamespace

    from test_terrain import recompute_law_per_foot

    lr = SimpleNamespace(
        time=r.time,
        foot_pos=r.foot_pos,
        foot_step_vel=r.foot_step_vel,
        soil_region=np.zeros(r.contact.shape, dtype=int),
    )
    expected = recompute_law_per_foot(lr, [p], cfg.simulation.timestep)
    close = np.abs(r.foot_force_step - expected) <= 1e-6 * np.abs(expected).max() + 1e-6
    held_free = (np.abs(r.foot_force_step).max(axis=2) == 0) & (r.foot_pos[..., 2] >= 0)
    assert np.all(close.all(axis=2) | held_free)  # inexact steps: only feet held free at a touchdown
    assert r.signals["soil_exact"].mean() > 0.9
    parts = Simulation(cfg).run(hook=lambda d: True)
    np.testing.assert_array_equal(parts.signals["foot_force_step"], r.signals["foot_force_step"])
    np.testing.assert_array_equal(parts.state, r.state)


def test_hunt_crossley_with_a_linear_exponent_is_the_papers_law():
    """n = 1, k = K_y, k alpha = B_y, m = 1: the same normal law; the trots agree to round-off."""
    k, alpha = 1.2e6, hunt_crossley_alpha(0.5, 0.1)
    base = ["simulation.progress=false", "simulation.duration=2.0"]
    paper = legsim.simulate(
        legsim.load_config(
            "examples/paper_quadruped.toml",
            base + ["ground.soil.normal_exponent=1", f"ground.soil.normal_damping={k * alpha}"],
        )
    )
    hc = legsim.simulate(
        legsim.load_config(
            "examples/paper_quadruped.toml",
            base
            + [
                "ground.soil.law=hunt_crossley",
                f"ground.soil.contact_stiffness={k}",
                "ground.soil.contact_exponent=1",
                "ground.soil.restitution=0.5",
                "ground.soil.impact_velocity=0.1",
                "ground.soil.normal_damping=0",
            ],
        )
    )
    assert paper.status == hc.status == "ok"
    np.testing.assert_allclose(hc.signals["com_pos"], paper.signals["com_pos"], rtol=0, atol=1e-6)
    np.testing.assert_allclose(hc.foot_force, paper.foot_force, rtol=0, atol=1e-3 * np.abs(paper.foot_force).max())


def test_bekker_with_a_linear_curve_and_no_plastic_unloading_is_the_papers_normal_spring():
    """n = 1, k_0 = A_u = 0 (unloading along the curve itself): A (k_c / b + k_phi) z is the paper's
    K_y z, and a standing robot sinks as deep on both."""
    radius = 0.02
    ky = 1.2e6
    kphi = ky / (math.pi * radius**2)
    bekker = standing(
        "ground.soil.law=bekker",
        "ground.soil.sinkage_exponent=1",
        "ground.soil.k_c=0",
        f"ground.soil.k_phi={kphi}",
        "ground.soil.unloading_k0=0",
        "ground.soil.unloading_au=0",
        "ground.soil.normal_damping=2e6",
        "ground.soil.normal_exponent=0.9",
        "ground.soil.paper_dampers=true",
    )
    paper = standing()
    assert bekker.status == paper.status == "ok"
    late = paper.time > 2.0
    depth_b, depth_p = bekker.foot_penetration[late].mean(axis=0), paper.foot_penetration[late].mean(axis=0)
    # the same spring carries the same weight: the feet's depths sum alike; each foot to 1 % (the
    # tangential laws differ, Janosi's shear against the paper's spring, and share the load a little
    # differently)
    assert depth_b.sum() == pytest.approx(depth_p.sum(), rel=1e-4)
    np.testing.assert_allclose(depth_b, depth_p, rtol=1e-2)
    p = soil(
        "ground.soil.law=bekker",
        "ground.soil.sinkage_exponent=1",
        "ground.soil.k_c=0",
        f"ground.soil.k_phi={kphi}",
        "ground.soil.unloading_k0=0",
        "ground.soil.unloading_au=0",
        radius=radius,
    )
    assert p.stiffness(100.0)[0] == pytest.approx(ky)


# -- the terramechanics tests -----------------------------------------------------------------


def test_plate_sinkage_of_the_bekker_law_is_the_closed_form(tmp_path):
    """First loading follows Bekker's z = (p / (k_c / b + k_phi))^(1/n); unloading leaves a rut; reloading
    rejoins the curve at the previous peak; the files are written."""
    from legsim.analysis.soiltest import plate_sinkage

    cfg = legsim.load_config(None, ["ground.soil.preset=dry_sand"])
    t = plate_sinkage(cfg, max_pressure=80e3, points=30)
    assert sorted(set(t.column("width_m"))) == [0.02, 0.04]  # the foot's plate and one twice its size
    loading = t.rows[(t.column("branch") == 0) & (t.column("width_m") == 0.02)]
    kb = 0.99e3 / 0.02 + 1528.43e3
    np.testing.assert_allclose(loading[:, 1], (loading[:, 2] / kb) ** (1 / 1.1), rtol=1e-9)
    wide = t.rows[(t.column("branch") == 0) & (t.column("width_m") == 0.04)]
    np.testing.assert_allclose(wide[:, 1], (wide[:, 2] / (0.99e3 / 0.04 + 1528.43e3)) ** (1 / 1.1), rtol=1e-9)
    assert t.summary["sinkage_at_max_pressure_m"] == pytest.approx((80e3 / kb) ** (1 / 1.1), rel=1e-9)
    assert 0 < t.summary["rut_depth_m"] < t.summary["sinkage_at_max_pressure_m"]  # the rut stays
    reload = t.rows[(t.column("branch") == 2) & (t.column("width_m") == 0.02)]
    above = reload[:, 1] > t.summary["sinkage_at_max_pressure_m"] * 1.001
    np.testing.assert_allclose(reload[above, 1], (reload[above, 2] / kb) ** (1 / 1.1), rtol=1e-9)
    paths = t.save(tmp_path)
    assert [p.name for p in paths] == ["plate.csv", "plate.json", "plate.png"] and all(p.stat().st_size for p in paths)
    # the paper's law: a linear spring on the plate, p A = K_y z
    paper = plate_sinkage(legsim.load_config(None), max_pressure=80e3, points=10, widths=[0.02])
    first = paper.rows[paper.column("branch") == 0]
    np.testing.assert_allclose(first[:, 1], first[:, 2] * math.pi * 0.02**2 / 1.2e6, rtol=1e-9)


def test_shear_test_follows_janosi_and_the_paper_spring():
    from legsim.analysis.soiltest import shear_test

    t = shear_test(
        legsim.load_config(None, ["ground.soil.preset=clay"]), normal_pressures=[20e3, 40e3], max_displacement=0.05
    )
    np.testing.assert_allclose(t.column("shear_stress_pa"), t.column("janosi_stress_pa"), rtol=1e-9, atol=1e-6)
    assert t.summary["max_shear_stress_Pa"] == pytest.approx(
        [4.14e3 + p * math.tan(math.radians(13.0)) for p in (20e3, 40e3)], rel=1e-3
    )
    paper = shear_test(
        legsim.load_config(None, ["ground.soil.friction=0.5"]), normal_pressures=[40e3], max_displacement=1e-3
    )
    j, tau = paper.column("shear_displacement_m"), paper.column("shear_stress_pa")
    np.testing.assert_allclose(tau, np.minimum(1.2e6 * j / (math.pi * 0.02**2), 0.5 * 40e3), rtol=1e-6)


@pytest.mark.parametrize("mu", [0.3, 0.5])
def test_drawbar_pull_on_a_rigid_soil_is_mu_times_the_weight(mu):
    """The standing robot pulled at ground level on the paper's stiff soil with a Coulomb bound: its
    feet give way together at mu W (the traction of what acted, averaged over 0.5 s)."""
    from legsim.analysis.soiltest import drawbar_pull

    t = drawbar_pull(legsim.load_config(None, ["gait.type=stand", f"ground.soil.friction={mu}"]), rate=50)
    assert t.summary["status"] == "ok"
    assert t.summary["max_drawbar_pull_per_weight"] == pytest.approx(mu, rel=0.02)
    assert t.summary["gave_way"]


def test_soiltest_command(tmp_path):
    from typer.testing import CliRunner

    from legsim.cli import app

    r = CliRunner().invoke(
        app, ["soiltest", "--set", "ground.soil.preset=snow", "--test", "plate", "--out", str(tmp_path)]
    )
    assert r.exit_code == 0, r.output
    assert "bekker_sinkage_at_max_pressure_m" in r.output and (tmp_path / "plate.csv").exists()
    r = CliRunner().invoke(app, ["soiltest", "--test", "sag", "--out", str(tmp_path)])
    assert r.exit_code == 2 and "choose one of plate, shear, intrusion, drop, drawbar" in r.output


@pytest.mark.parametrize("terrain", [[], ["ground.terrain.type=slope", "ground.terrain.slope_deg=8"]])
def test_a_foot_stepping_back_into_its_footprint_finds_the_rut(terrain):
    """Stepping in place on clay (the bekker law), on flat ground and on a slope (footprints kept in
    the world, each foot's soil frame placed anew at each touchdown): from the second stance on, a
    foot landing in its own footprint carries no load until it reaches the rut's bottom, the depth
    where the unloading line of the deepest sinkage so far meets zero pressure, recomputed from the
    saved signals."""
    from legsim.soils import LAW_PRESETS

    cfg = legsim.load_config(
        None,
        [
            "simulation.progress=false",
            "simulation.duration=3",
            "gait.type=cpg",
            "gait.cpg.pattern=trot",
            "gait.cpg.step_length=0",
            "gait.cpg.foot_offset=0",
            "ground.soil.preset=clay",
            "simulation.record_interval=0.0005",
            *terrain,
        ],
    )
    r = legsim.simulate(cfg)
    assert r.status == "ok"
    c = LAW_PRESETS["clay"]
    radius = cfg.robot.legs.foot_radius
    kb = c["k_c"] / radius + c["k_phi"]
    world = r.foot_pos  # (world positions; the law's own coordinates are each foot's frame on terrain)
    normal_force = r.foot_force_step[..., 2]  # (world axes: on terrain, along each foot's frame normal)
    if "soil_frame_axes" in r.signals:
        normal_force = np.einsum("nli,nli->nl", r.foot_force_step, r.signals["soil_frame_axes"][..., :, 2])
    in_rut = fresh = 0
    for leg in range(4):
        contact, fz, pen = r.contact[:, leg], normal_force[:, leg], r.foot_penetration[:, leg]
        downs = np.flatnonzero(contact[1:] & ~contact[:-1]) + 1
        ups = np.flatnonzero(~contact[1:] & contact[:-1]) + 1
        for k in downs[1:]:
            before = ups[ups < k]
            if not before.size:
                continue
            # the first step loaded by 1 N (the reloading line's 1 N lies 9 um below the bottom; on the
            # slope the shear's projection leaves a few hundredths of a newton along the normal)
            if not (fz[k:] > 1.0).any():
                continue  # (the run ends before the foot is loaded)
            onset = k + int(np.argmax(fz[k:] > 1.0))
            step = cfg.simulation.timestep * abs(r.foot_step_vel[onset, leg, 2]) + 2e-5
            lift = world[before[-1] - 1, leg]  # where it left the soil, and where it comes down
            gap = np.linalg.norm(world[k, leg] - lift)
            if gap < 0.8 * radius:  # into its own footprint: the rut's bottom
                z_max = pen[: before[-1]].max()  # the rut only deepens: each stance reloads it first
                ku = unloading_stiffness(z_max, kb, c["sinkage_exponent"], c["unloading_k0"], c["unloading_au"])
                bottom = z_max - kb * z_max ** c["sinkage_exponent"] / ku
                # the first step with a load starts above the bottom and ends below it
                assert pen[onset] - 1e-7 <= bottom <= pen[onset] + step + 1e-7, (leg, r.time[k], pen[onset], bottom)
                in_rut += 1
            elif gap > 1.5 * radius:  # beside it: fresh soil, loaded from the surface on
                assert pen[onset] <= 1e-3, (leg, r.time[k], pen[onset])
                fresh += 1
    assert in_rut >= 4, (in_rut, fresh)


# -- resistive force theory --------------------------------------------------------------------


def test_rft_generic_coefficients_and_the_plate_law():
    """Li, Zhang and Goldman's generic form is normalised to a horizontal plate pressed straight down;
    on the foot's plate the law is zeta alpha z A, by the motion's direction."""
    from legsim.physics.soil import rft_alpha, rft_plate

    assert rft_alpha(0.0, math.pi / 2) == pytest.approx((0.0, 1.0), abs=1e-12)  # straight down: alpha_z = 1
    assert rft_alpha(0.0, 0.0) == pytest.approx((0.136, 0.375), abs=1e-12)  # dragged sideways
    area, zeta, z = math.pi * 0.02**2, 2e6, 0.03
    down = rft_plate(z, 0.0, (0.0, 0.0, -0.5), area, zeta, 5e7, 1e-3)[0]
    assert down == pytest.approx([0.0, 0.0, area * zeta * z], rel=1e-5)
    side = rft_plate(z, 0.0, (0.5, 0.0, 0.0), area, zeta, 5e7, 1e-3)[0]
    # (the bias v_r / |v| = 0.002 towards pressing down adds 0.625 * 0.002 to alpha_z)
    assert side == pytest.approx([-0.136 * area * zeta * z, 0.0, (0.375 + 0.625 * 0.002) * area * zeta * z], rel=1e-5)
    rest = rft_plate(z, 0.0, (0.0, 0.0, 0.0), area, zeta, 5e7, 1e-3)[0]  # at rest: yields as pressed down
    assert rest == pytest.approx([0.0, 0.0, area * zeta * z])
    below = rft_plate(z - 1e-3, z, (0.0, 0.0, 0.1), area, zeta, 5e7, 1e-3)  # unloading, elastic
    assert below[0][2] == pytest.approx(area * (zeta * z - 5e7 * 1e-3)) and below[1] == z


def test_rft_in_the_engine_plate_test_and_static_sinkage():
    """The compiled RFT against the reference, the plate test against z = p / zeta, and the standing
    robot: each foot's load is A zeta z at rest (first loading) or on its unloading line."""
    from legsim.analysis.soiltest import intrusion_test, plate_sinkage, shear_test

    rng = np.random.default_rng(5)
    p = soil("ground.soil.law=rft")
    row = soil_row(p, 5e-4, 1.0)
    for _ in range(200):
        pos = rng.normal(0, 0.01, (4, 3))
        pos[:, 2] = rng.uniform(-0.05, 0.003, 4)
        vel = rng.normal(0, 0.2, (4, 3)) * (rng.random((4, 1)) < 0.7)
        was = rng.random(4) < 0.7
        deep = np.maximum(0, -pos[:, 2]) + rng.uniform(0, 0.01, 4) * (rng.random(4) < 0.5)
        ref = step_force(pos, vel, pos[:, :2], was, p, 5e-4, deepest=deep)
        out = step_force_kernel(pos.ravel(), vel.ravel(), pos[:, :2].ravel(), was, np.zeros(4, bool), row, deep)
        np.testing.assert_allclose(out[0].reshape(4, 3), ref.force, rtol=1e-12, atol=1e-9)
    cfg = legsim.load_config(None, ["ground.soil.law=rft", "ground.soil.rft_zeta=2e6"])
    t = plate_sinkage(cfg, max_pressure=60e3, points=20)
    first = t.rows[t.column("branch") == 0]
    np.testing.assert_allclose(first[:, 1], first[:, 2] / 2e6, rtol=1e-9)
    pressed = intrusion_test(cfg, max_pressure=60e3)
    np.testing.assert_allclose(
        pressed.column("force_n"), 2e6 * math.pi * 0.02**2 * pressed.column("depth_m"), rtol=1e-9
    )
    drag = shear_test(cfg, normal_pressures=[40e3], max_displacement=0.01)
    assert drag.summary["max_shear_stress_Pa"] == pytest.approx(
        [0.136 * 40e3], rel=1e-3
    )  # zeta alpha_x z, z = p / zeta
    r = standing("ground.soil.law=rft", "ground.soil.rft_zeta=2e7")
    assert r.status == "ok" and r.contact[-1].all()
    late = r.time > 2.0
    load, z = r.foot_force[late][..., 2].mean(axis=0), r.foot_penetration[late].mean(axis=0)
    z_max, area = r.foot_penetration.max(axis=0), math.pi * 0.02**2
    line = area * (2e7 * z_max - 5e7 * (z_max - z))
    np.testing.assert_allclose(load, np.where(z >= z_max * 0.999, area * 2e7 * z, line), rtol=2e-2)


def test_soiltest_of_a_soil_that_carries_nothing_says_so(tmp_path):
    from typer.testing import CliRunner

    from legsim.cli import app

    r = CliRunner().invoke(
        app,
        [
            "soiltest",
            "--set",
            "ground.soil.law=bekker",
            "--set",
            "ground.soil.k_c=0",
            "--set",
            "ground.soil.k_phi=0",
            "--test",
            "plate",
            "--out",
            str(tmp_path / "x"),
        ],
    )
    assert r.exit_code == 2 and "plate test: the soil does not carry this pressure at any depth" in r.output
    assert "Traceback" not in r.output and not (tmp_path / "x").exists()


def test_a_law_switched_on_a_paper_file_does_not_carry_the_papers_dampers(tmp_path):
    """The paper example writes the paper's dampers (2e6): switching its law to rft or hunt_crossley is
    refused naming them (a damper of 2e6 made RFT's run all damper), unless paper_dampers = true asks for
    them; presets set their own (0), and the paper's law keeps its own."""
    from typer.testing import CliRunner

    from legsim.cli import app

    for law, fields in (
        ("rft", "normal_damping = 2e+06 and tangential_damping = 2e+06 are"),
        ("hunt_crossley", "normal_damping = 2e+06 is"),
    ):
        with pytest.raises(
            legsim.ConfigError, match=re.escape(f"{fields} the paper law's damping, not the {law} law's")
        ):
            legsim.load_config("examples/paper_quadruped.toml", [f"ground.soil.law={law}"])
        r = CliRunner().invoke(
            app,
            ["run", "examples/paper_quadruped.toml", "--set", f"ground.soil.law={law}", "--out", str(tmp_path / law)],
        )
        assert r.exit_code == 2 and "paper_dampers = true" in r.output and "Traceback" not in r.output
        ok = legsim.load_config(
            "examples/paper_quadruped.toml", [f"ground.soil.law={law}", "ground.soil.paper_dampers=true"]
        )
        assert ok.ground.soil.normal_damping == 2e6
    assert (
        legsim.load_config("examples/paper_quadruped.toml", ["ground.soil.preset=clay"]).ground.soil.normal_damping == 0
    )
    assert legsim.load_config(None, ["ground.soil.law=rft"]).ground.soil.tangential_damping == 0


@pytest.mark.parametrize("limit", ["[inf, inf]", "[-inf, -inf]", "[5, 5]", "[10, 0]"])
def test_a_saturation_with_no_room_is_refused_not_a_crash(limit):
    """MuJoCo's box solve aborts the process on bounds that are not low < high: refused first."""
    for field in ("normal_limit", "tangential_limit"):
        with pytest.raises(legsim.ConfigError, match=f"ground.soil.{field}"):
            legsim.load_config(None, [f"ground.soil.{field}={limit}"])


# -- the compiled laws against the reference over the fields' ranges (Hypothesis) -------------


def log_uniform(lo, hi):
    """Floats spread evenly in log scale over [lo, hi]."""
    return st.floats(math.log10(lo), math.log10(hi)).map(lambda e: 10.0**e)


LAW_FIELDS = st.one_of(
    st.fixed_dictionaries(
        {
            "law": st.just("paper"),
            "tangential_stiffness": log_uniform(1e3, 1e8),
            "normal_stiffness": log_uniform(1e3, 1e8),
            "tangential_damping": log_uniform(1.0, 1e7),
            "normal_damping": log_uniform(1.0, 1e7),
            "normal_exponent": st.floats(0.2, 2.0),
        }
    ),
    st.fixed_dictionaries(
        {
            "law": st.just("hunt_crossley"),
            "contact_stiffness": log_uniform(1e3, 1e10),
            "contact_exponent": st.floats(1.0, 2.0),
            "restitution": st.floats(0.05, 1.0),
            "impact_velocity": log_uniform(0.01, 5.0),
            "friction": st.floats(0.1, 1.5),
        }
    ),
    st.fixed_dictionaries(
        {
            "law": st.just("bekker"),
            "k_c": log_uniform(1.0, 1e5),
            "k_phi": log_uniform(1e3, 1e8),
            "sinkage_exponent": st.floats(0.2, 1.8),
            "cohesion": st.floats(0.0, 2e4),
            "friction_angle": st.floats(0.0, 50.0),
            "shear_modulus": log_uniform(1e-3, 0.1),
            "unloading_k0": log_uniform(1.0, 1e9),
            "unloading_au": log_uniform(1.0, 1e10),
        }
    ),
    st.fixed_dictionaries(
        {
            "law": st.just("rft"),
            "rft_zeta": log_uniform(1e4, 1e7),
            "rft_speed": log_uniform(1e-4, 1e-2),
            "friction": st.floats(0.1, 1.5),
        }
    ),
)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(fields=LAW_FIELDS, seed=st.integers(0, 2**31 - 1))
def test_the_compiled_laws_are_the_reference_laws_over_the_fields_ranges(fields, seed):
    """For every law, constants drawn over several decades of their valid ranges (Hypothesis,
    derandomized: the same draws on every run) and random feet (in and out of the soil, above and
    below their deepest sinkage): the compiled law the engine runs gives the pure law's force,
    contact, sliding, next anchor and deepest sinkage."""
    over = [f"ground.soil.{k}={v!r}" if not isinstance(v, str) else f"ground.soil.{k}='{v}'" for k, v in fields.items()]
    if fields["law"] == "rft":
        over.append(f"ground.soil.rft_unloading={50.0 * fields['rft_zeta']!r}")
    kernel_matches_law(soil(*over), np.random.default_rng(seed), 10, rtol=1e-11, atol=1e-9)


@settings(max_examples=20, deadline=None, derandomize=True)
@given(fields=LAW_FIELDS, dt=st.sampled_from([0.00025, 0.0005]))
def test_every_law_acts_as_its_law_in_the_engine_over_the_fields_ranges(fields, dt):
    """Each law's constants drawn over decades of their ranges (Hypothesis, derandomized), 0.3 s of
    the trot sampled at every step on the compiled engine: a soil too stiff for the step is refused
    naming the step; otherwise the status follows the impulse the contact could not match, the
    normal force never pulls, a Coulomb bound is never exceeded, and where the contact matched
    every step, each foot-step's force is the pure law recomputed from the saved positions and
    applied velocities (sliding feet: on the cone, in the law's direction, from the file's anchors)."""
    over = [f"ground.soil.{k}={v!r}" if not isinstance(v, str) else f"ground.soil.{k}='{v}'" for k, v in fields.items()]
    if fields["law"] == "rft":
        over.append(f"ground.soil.rft_unloading={50.0 * fields['rft_zeta']!r}")
    if fields["law"] != "paper":  # (the paper law's dampers are not these laws' own)
        over.append("ground.soil.normal_damping=0")
    if fields["law"] in ("bekker", "rft"):
        over.append("ground.soil.tangential_damping=0")
    common = ["simulation.progress=false", "simulation.duration=0.3", f"simulation.timestep={dt}"]
    cfg = legsim.load_config(None, [*common, f"simulation.record_interval={dt}", *over])
    r = legsim.simulate(cfg)
    if r.status == "unresolved" and "too stiff" in r.summary["error"]:
        assert f"simulation.timestep = {dt} s" in r.summary["error"]
        return
    assert_status_follows_the_unresolved_impulse(r)
    f = r.foot_force_step
    assert np.isfinite(f).all() and f[..., 2].min() >= 0.0
    p = SoilParams.from_config(cfg.ground.soil, cfg.robot.legs.foot_radius)
    coulomb = p.friction is not None and p.law in ("paper", "hunt_crossley")
    if coulomb:
        assert np.all(np.hypot(f[..., 0], f[..., 1]) <= p.friction * f[..., 2] * (1 + 1e-6) + 1e-5)
    if r.summary["contact_unresolved_impulse_Ns"] > 0.0:
        return
    if coulomb:
        assert_the_coulomb_law(r, p, dt)
        return
    lr = types.SimpleNamespace(time=r.time, foot_pos=r.foot_pos, foot_step_vel=r.foot_step_vel)
    expected = recompute_law_per_foot(lr, [p], dt)
    close = np.abs(f - expected) <= ATOL + RTOL * np.abs(expected) + 1e-9  # (the contact's stated tolerance)
    held_free = (np.abs(f).max(axis=2) == 0) & (r.foot_pos[..., 2] >= 0)
    assert np.all(close.all(axis=2) | held_free)
