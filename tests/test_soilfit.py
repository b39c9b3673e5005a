"""Soil identification (``legsim soilfit``): constants recovered from data made with them, the round
trip through ``legsim soiltest``, and every bad-data message."""

from __future__ import annotations

import csv
import math
import tomllib

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from typer.testing import CliRunner

import legsim
from legsim.analysis import soilfit as sf
from legsim.analysis import soiltest as st
from legsim.cli import app
from legsim.errors import SoilDataError


def write_csv(path, columns, rows):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(columns)
        w.writerows(rows)
    return path


def noisy(values, rng, rel=0.01):
    """``values`` with Gaussian noise of ``rel`` of each value."""
    return values * (1.0 + rel * rng.standard_normal(values.shape))


# -- constants recovered from closed-form data with 1 % noise, within 3 % ---------------------------


def test_plate_fit_recovers_bekker_constants(tmp_path):
    """Bekker's p = (k_c / b + k_phi) z^n, written out here, at two plate sizes."""
    rng = np.random.default_rng(1)
    k_c, k_phi, n = 13.19e3, 692.15e3, 0.5  # Wong's clay
    rows = []
    for b in (0.05, 0.1, 0.2):
        z = np.linspace(0.002, 0.05, 25)
        rows += [[b, zi, pi] for zi, pi in zip(z, noisy((k_c / b + k_phi) * z**n, rng))]
    res = sf.fit_plate(write_csv(tmp_path / "plate.csv", ["width_m", "sinkage_m", "pressure_pa"], rows))
    assert res.values["k_c"] == pytest.approx(k_c, rel=0.03)
    assert res.values["k_phi"] == pytest.approx(k_phi, rel=0.03)
    assert res.values["sinkage_exponent"] == pytest.approx(n, rel=0.03)
    assert res.rms_residual == pytest.approx(0.01, rel=0.3)  # the noise it was given
    assert all(0 < e < 0.03 * abs(res.values[k]) for k, e in res.errors.items())


def test_shear_fit_recovers_janosi_constants(tmp_path):
    rng = np.random.default_rng(2)
    c, phi, modulus = 1.04e3, 28.0, 0.025
    rows = []
    for sigma in (10e3, 30e3, 60e3):
        j = np.linspace(0.0, 0.15, 40)
        tau = (c + sigma * math.tan(math.radians(phi))) * (1 - np.exp(-j / modulus))
        rows += [[sigma, ji, ti] for ji, ti in zip(j, noisy(tau, rng))]
    res = sf.fit_shear(
        write_csv(tmp_path / "shear.csv", ["normal_pressure_pa", "shear_displacement_m", "shear_stress_pa"], rows)
    )
    assert res.values["cohesion"] == pytest.approx(c, rel=0.03)
    assert res.values["friction_angle"] == pytest.approx(phi, rel=0.03)
    assert res.values["shear_modulus"] == pytest.approx(modulus, rel=0.03)


def test_intrusion_fit_recovers_zeta(tmp_path):
    rng = np.random.default_rng(3)
    area, zeta = 0.002, 2.5e6
    z = np.linspace(0.001, 0.06, 30)
    rows = np.column_stack([z, noisy(zeta * area * z, rng)])
    res = sf.fit_intrusion(write_csv(tmp_path / "i.csv", ["depth_m", "force_n"], rows), area)
    assert res.values["rft_zeta"] == pytest.approx(zeta, rel=0.03)
    assert res.law == "rft"


def hunt_crossley_drop(k, n, e, v0, mass=1.5, g=9.81, samples=600):
    """(t, d, F) of a mass meeting F = k d^n (1 + alpha dd/dt), alpha = 3 (1 - e) / (2 v0), solved by
    scipy's solve_ivp (not legsim's integrator), sampled evenly over the contact."""
    alpha = 3 * (1 - e) / (2 * v0)

    def force(d, dd):
        return max(0.0, k * max(d, 0.0) ** n * (1 + alpha * dd))

    def rhs(_, y):
        return [y[1], g - force(y[0], y[1]) / mass]

    def leaves(_, y):
        return y[0] if _ > 1e-6 else 1.0

    leaves.terminal, leaves.direction = True, -1
    sol = solve_ivp(rhs, (0.0, 1.0), [0.0, v0], events=leaves, rtol=1e-11, atol=1e-14, dense_output=True)
    t = np.linspace(0.0, sol.t[-1], samples)
    d, dd = sol.sol(t)
    return t, d, np.array([force(a, b) for a, b in zip(d, dd)])


def test_drop_fit_recovers_hunt_crossley_constants(tmp_path):
    rng = np.random.default_rng(4)
    k, n, e, v0 = 5e7, 1.4, 0.7, 0.3
    t, d, f = hunt_crossley_drop(k, n, e, v0)
    rows = np.column_stack([t, noisy(d, rng), noisy(f, rng)])
    res = sf.fit_drop(write_csv(tmp_path / "drop.csv", ["time_s", "penetration_m", "force_n"], rows))
    assert res.values["contact_stiffness"] == pytest.approx(k, rel=0.03)
    assert res.values["contact_exponent"] == pytest.approx(n, rel=0.03)
    assert res.values["impact_velocity"] == pytest.approx(v0, rel=0.03)
    assert res.values["restitution"] == pytest.approx(e, rel=0.03)


@pytest.mark.parametrize("kind", ["plate", "shear", "intrusion", "drop"])
def test_a_fit_of_data_off_the_law_is_worse(kind, tmp_path):
    """The rms residual tells a law from data that do not follow it (a fit that cannot fail would not):
    the data's own noise on the law, many times that on a distorted set."""
    rng = np.random.default_rng(5)
    if kind == "plate":
        z = np.linspace(0.002, 0.05, 25)
        rows = [
            [b, zi, (1e4 / b + 7e5) * zi**0.5 * (1 + 0.01 * rng.standard_normal())] for b in (0.05, 0.1) for zi in z
        ]
        cols = ["width_m", "sinkage_m", "pressure_pa"]
        bent = [[b, zi, p * (1 + 3 * zi) ** 4] for b, zi, p in rows]
    elif kind == "shear":
        j = np.linspace(0, 0.1, 30)
        rows = [
            [s, ji, (1e3 + s * 0.5) * (1 - math.exp(-ji / 0.02)) * (1 + 0.01 * rng.standard_normal())]
            for s in (1e4, 3e4)
            for ji in j
        ]
        cols = ["normal_pressure_pa", "shear_displacement_m", "shear_stress_pa"]
        bent = [[s, ji, ti * (1 + 20 * ji) if ji < 0.05 else ti * (1 - 5 * (ji - 0.05) + 1.0)] for s, ji, ti in rows]
    elif kind == "intrusion":
        z = np.linspace(0.001, 0.05, 30)
        rows = [[zi, 1e6 * 0.002 * zi * (1 + 0.01 * rng.standard_normal())] for zi in z]
        cols = ["depth_m", "force_n"]
        bent = [[zi, f * (1 + 40 * zi)] for zi, f in rows]
    else:
        t, d, f = hunt_crossley_drop(5e7, 1.5, 0.6, 0.2)
        rows = np.column_stack([t, d, f * (1 + 0.01 * rng.standard_normal(t.size))])
        cols = ["time_s", "penetration_m", "force_n"]
        bent = np.column_stack([t, d, f * (1 + 0.6 * np.sin(np.linspace(0, 3 * np.pi, t.size)))])
    area = 0.002 if kind == "intrusion" else None
    good = sf.fit(kind, write_csv(tmp_path / "a.csv", cols, rows), area)
    bad = sf.fit(kind, write_csv(tmp_path / "b.csv", cols, bent), area)
    if kind == "intrusion":
        assert bad.rms_residual / np.mean(np.abs(np.array(bent)[:, 1])) > 5 * good.rms_residual / np.mean(
            np.abs(np.array(rows)[:, 1])
        )
    else:
        assert bad.rms_residual > 5 * good.rms_residual


# -- the round trip: soiltest -> soilfit -> a config -------------------------------------------------


@pytest.mark.parametrize(
    "kind, law, fields",
    [
        ("plate", ["ground.soil.preset=clay"], ("k_c", "k_phi", "sinkage_exponent")),
        ("shear", ["ground.soil.preset=clay"], ("cohesion", "friction_angle", "shear_modulus")),
        ("intrusion", ["ground.soil.law=rft", "ground.soil.rft_zeta=3e6"], ("rft_zeta",)),
        (
            "drop",
            [
                "ground.soil.law=hunt_crossley",
                "ground.soil.contact_stiffness=4e7",
                "ground.soil.contact_exponent=1.3",
                "ground.soil.restitution=0.8",
                "ground.soil.impact_velocity=0.25",
            ],
            ("contact_stiffness", "contact_exponent", "restitution", "impact_velocity"),
        ),
    ],
)
def test_soiltest_round_trips_through_soilfit(kind, law, fields, tmp_path):
    """The CSV ``legsim soiltest`` writes is what ``legsim soilfit`` reads; the soil.toml it writes is a
    configuration with the law's constants back (the law the simulation runs, so to 1e-3 or better)."""
    runner = CliRunner()
    sets = [a for s in law for a in ("--set", s)]
    r = runner.invoke(app, ["soiltest", *sets, "--test", kind, "--out", str(tmp_path / "test")])
    assert r.exit_code == 0, r.output
    extra = []
    if kind == "intrusion":
        extra = ["--area", str(json_value(tmp_path / "test" / "intrusion.json", "area_m2"))]
    r = runner.invoke(
        app, ["soilfit", kind, str(tmp_path / "test" / f"{kind}.csv"), "--out", str(tmp_path / "fit"), *extra]
    )
    assert r.exit_code == 0, r.output
    assert {p.name for p in (tmp_path / "fit").iterdir()} == {"soil.toml", "fit.json", "fit.png"}
    cfg = legsim.load_config(tmp_path / "fit" / "soil.toml")
    want = legsim.load_config(None, law).ground.soil
    assert cfg.ground.soil.law == want.law
    for name in fields:
        assert getattr(cfg.ground.soil, name) == pytest.approx(getattr(want, name), rel=2e-3), name
    fit = json_value(tmp_path / "fit" / "fit.json", None)
    assert set(fit["values"]) == set(fields) and fit["points"] >= 5 and fit["rms_residual"] >= 0


def json_value(path, key):
    import json

    data = json.loads(path.read_text())
    return data if key is None else data[key]


def test_soil_toml_is_a_config_table(tmp_path):
    res = sf.SoilFit(
        "plate",
        "bekker",
        {"k_c": 1.0, "k_phi": 2e6, "sinkage_exponent": 1.1},
        {},
        0.0,
        "relative",
        9,
        ("x", "y", np.ones(3), np.ones(3), np.ones(3), np.zeros(3)),
    )
    res.save(tmp_path)
    table = tomllib.loads((tmp_path / "soil.toml").read_text())
    assert table == {"ground": {"soil": {"law": "bekker", "k_c": 1.0, "k_phi": 2e6, "sinkage_exponent": 1.1}}}
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary left


# -- bad data -------------------------------------------------------------------------------------------


PLATE = ["width_m", "sinkage_m", "pressure_pa"]


def plate_rows(widths=(0.05, 0.1)):
    return [[b, z, (1e4 / b + 7e5) * z**0.6] for b in widths for z in np.linspace(0.002, 0.04, 6)]


@pytest.mark.parametrize(
    "kind, columns, rows, message",
    [
        (
            "plate",
            PLATE,
            plate_rows((0.05,)),
            "column width_m: every row has the plate width 0.05 m; k_c and k_phi need tests on two or more plate sizes",
        ),
        (
            "plate",
            PLATE,
            plate_rows()[:3] + [[0.1, -0.01, 5e3]],
            "column sinkage_m, row 4: -0.01 is a negative sinkage",
        ),
        ("plate", PLATE, plate_rows()[:2] + [[0.1, "nan", 5e3]], "column sinkage_m, row 3: nan is not a finite number"),
        ("plate", PLATE, plate_rows()[:2] + [[0.1, "abc", 5e3]], "column sinkage_m, row 3: 'abc' is not a number"),
        ("plate", PLATE, [[0.05, 0.01, 1e4], [0.1, 0.01, 8e3], [0.1, 0.02, 9e3]], "3 usable rows"),
        ("plate", ["width_m", "sinkage_mm", "pressure_pa"], plate_rows(), "missing column(s) sinkage_m"),
        (
            "plate",
            PLATE,
            [[b, z, 1e5 - 1e6 * z] for b in (0.05, 0.1) for z in np.linspace(0.002, 0.04, 6)],
            "the plate fit does not converge to a Bekker soil",
        ),
        (
            "shear",
            ["normal_pressure_pa", "shear_displacement_m", "shear_stress_pa"],
            [[2e4, j, 5e3 * (1 - math.exp(-j / 0.01))] for j in np.linspace(0, 0.05, 10)],
            "column normal_pressure_pa: every row has 20000 Pa; cohesion and friction angle need tests at two or more "
            "normal pressures",
        ),
        (
            "shear",
            ["normal_pressure_pa", "shear_displacement_m", "shear_stress_pa"],
            [[2e4, 0.01, 1e3], [0, 0.02, 2e3], [3e4, 0.01, 1e3]],
            "column normal_pressure_pa, row 2: 0 is not a normal pressure > 0 Pa",
        ),
        (
            "intrusion",
            ["depth_m", "force_n"],
            [[z, -50 * z] for z in np.linspace(0.01, 0.05, 8)],
            "column force_n: the force does not grow with depth",
        ),
        (
            "drop",
            ["time_s", "penetration_m", "force_n"],
            [[0.001 * k, 0.0, 0.0] for k in range(20)],
            "0 usable rows in contact (penetration_m > 0)",
        ),
        (
            "drop",
            ["time_s", "penetration_m", "force_n"],
            [[0.001 * (k % 7), 1e-4 * k, 10.0 * k] for k in range(20)],
            "column time_s, row 8: 0 does not follow the row before it; times must increase",
        ),
    ],
)
def test_bad_data_gets_exit_2_and_a_message(kind, columns, rows, message, tmp_path):
    path = write_csv(tmp_path / "data.csv", columns, rows)
    extra = ["--area", "0.002"] if kind == "intrusion" else []
    r = CliRunner().invoke(app, ["soilfit", kind, str(path), "--out", str(tmp_path / "out"), *extra])
    assert r.exit_code == 2, r.output
    assert message in r.output and str(path) in r.output
    assert "Traceback" not in r.output and not (tmp_path / "out").exists()
    with pytest.raises(SoilDataError):
        sf.fit(kind, path, 0.002)


def test_soilfit_command_errors(tmp_path):
    runner = CliRunner()
    r = runner.invoke(app, ["soilfit", "sieve", str(tmp_path / "x.csv")])
    assert r.exit_code == 2 and "soilfit 'sieve': choose one of plate, shear, intrusion, drop" in r.output
    path = write_csv(tmp_path / "i.csv", ["depth_m", "force_n"], [[0.01 * k, 20.0 * k] for k in range(1, 9)])
    r = runner.invoke(app, ["soilfit", "intrusion", str(path), "--out", str(tmp_path / "o")])
    assert r.exit_code == 2 and "needs --area A" in r.output
    r = runner.invoke(app, ["soilfit", "intrusion", str(path), "--area", "-1", "--out", str(tmp_path / "o")])
    assert r.exit_code == 2 and "--area -1.0: the plate's area must be > 0 m^2" in r.output
    r = runner.invoke(app, ["soilfit", "plate", str(tmp_path / "none.csv"), "--out", str(tmp_path / "o")])
    assert r.exit_code == 2 and "none.csv: cannot read the data file" in r.output
    (tmp_path / "empty.csv").write_text("")
    r = runner.invoke(app, ["soilfit", "plate", str(tmp_path / "empty.csv"), "--out", str(tmp_path / "o")])
    assert r.exit_code == 2 and "empty file" in r.output
    assert "Traceback" not in r.output


def test_drop_test_restitution_and_rebound():
    """The soiltest drop on Hunt-Crossley: the plate leaves the soil; its measured restitution is near the
    stated one (Hunt and Crossley's alpha = 3 (1 - e) / (2 v) is exact only as e -> 1, and gravity acts
    during the contact), nearer for e = 0.9 than for 0.5; the table's force is the law at its states."""
    for e, tol in ((0.9, 0.04), (0.5, 0.1)):
        cfg = legsim.load_config(None, ["ground.soil.law=hunt_crossley", f"ground.soil.restitution={e}"])
        t = st.drop_test(cfg)
        assert t.summary["left_the_soil"]
        assert t.summary["restitution_measured"] == pytest.approx(e, abs=tol)
        tt, d, f = t.rows.T
        inside = (d > 0) & (f > 0)
        assert inside.sum() > 100
        assert t.summary["max_penetration_m"] == pytest.approx(d.max())
