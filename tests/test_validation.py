"""``legsim validate``: the quick suite passes and writes its report, and every case fails on a
deliberately broken input (a wrong sign in a law, a dropped impulse, a drifting integrator, a
closed form missed): a validation that cannot fail is no validation."""

from __future__ import annotations

import csv
import json
import shutil

import numpy as np
import pytest
from typer.testing import CliRunner

import legsim
from legsim.analysis import validation as va
from legsim.cli import app


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    """The quick suite through the command line, once for the module."""
    out = tmp_path_factory.mktemp("validation")
    r = CliRunner().invoke(app, ["validate", "--quick", "--out", str(out)])
    return out, r


def test_the_quick_suite_passes_and_writes_its_report(report):
    out, r = report
    assert r.exit_code == 0, r.output
    data = json.loads((out / "validation.json").read_text())
    assert data["passed"] and data["quick"] and data["failed"] == []
    groups = {c["group"] for c in data["results"]}
    assert groups == {"conservation", "soil laws", "closed forms", "motion", "numerics", "independent library"}
    for c in data["results"]:
        assert set(c) >= {"name", "checks", "reference", "measured", "tolerance", "unit", "passed"}
        assert c["passed"] is None or c["passed"] == (c["measured"] <= c["tolerance"])
    page = (out / "validation.html").read_text()
    assert page.startswith("<!doctype html>") and "data:image/png;base64," in page and "http" not in page
    assert all(c["name"] in page for c in data["results"])
    assert (out / "runs" / "momentum_2ms" / "result.npz").exists()  # the files the checks read


def copy_run(report, name, tmp_path):
    out, _ = report
    target = tmp_path / name
    shutil.copytree(out / "runs" / name, target)
    return target


def break_result(directory, edit):
    """Load a saved run, ``edit(result)``, save it back."""
    r = legsim.Result.load(directory)
    edit(r)
    r.save(directory)
    return directory


def scale_signal(name, factor, where=None):
    def edit(r):
        a = r.signals[name].astype(float)
        if where is None:
            a *= factor
        else:
            a[where] *= factor
        r.signals[name] = a

    return edit


def test_momentum_fails_on_a_dropped_impulse(report, tmp_path):
    d = copy_run(report, "momentum_2ms", tmp_path)
    assert va.check_momentum(d).passed
    assert not va.check_momentum(break_result(d, scale_signal("foot_force", 0.9, (slice(100, 101),)))).passed


def test_equations_of_motion_fail_on_a_torque_that_did_not_act(report, tmp_path):
    d = copy_run(report, "eom", tmp_path)
    assert va.check_equations_of_motion(d).passed

    def edit(r):
        r.signals["joint_torque"] = r.joint_torque.copy()
        r.signals["joint_torque"][50, 0] += 0.01

    assert not va.check_equations_of_motion(break_result(d, edit)).passed


def grow_velocities(directory, sample, factor):
    """A drifting integrator: the velocities of one saved state grown by ``factor``."""
    r = legsim.Result.load(directory)
    m = legsim.build_model(legsim.load_config(directory / "config.toml")).model
    r.state[sample, 1 + m.nq : 1 + m.nq + m.nv] *= factor  # (the integration state: time, qpos, qvel, ...)
    r.save(directory)
    return directory


def test_energy_balance_fails_on_a_drifting_integrator(report, tmp_path):
    d = copy_run(report, "eom", tmp_path)
    assert va.check_energy_balance(d).passed
    assert not va.check_energy_balance(grow_velocities(d, 400, 1.001)).passed


def test_passive_energy_fails_on_a_drifting_integrator(report, tmp_path):
    d = copy_run(report, "passive_drop", tmp_path)
    assert va.check_passive_energy(d).passed
    assert not va.check_passive_energy(grow_velocities(d, 100, 1.001)).passed  # (falling, before the landing)


@pytest.mark.parametrize("law", ["paper", "saturated", "coulomb", "hunt_crossley", "bekker_clay", "rft"])
def test_a_law_check_fails_on_a_wrong_sign(report, tmp_path, law):
    d = copy_run(report, f"law_{law}", tmp_path)
    assert va.check_soil_law(d, law).passed

    def edit(r):
        f = r.foot_force_step.copy()
        inside = np.abs(f[..., 0]) > 1.0
        k = tuple(np.argwhere(inside)[len(np.argwhere(inside)) // 2])
        f[k[0], k[1], 0] *= -1.0  # one step's tangential force with the wrong sign
        r.signals["foot_force_step"] = f

    assert not va.check_soil_law(break_result(d, edit), law).passed


def edit_csv(path, column, factor):
    rows = list(csv.reader(path.open()))
    k = rows[0].index(column)
    for row in rows[1:]:
        row[k] = repr(float(row[k]) * factor)
    with path.open("w", newline="") as f:
        csv.writer(f).writerows(rows)


@pytest.mark.parametrize(
    "name, check, file, column",
    [
        ("plate_clay", lambda d: va.check_plate(d, "clay"), "plate.csv", "pressure_pa"),
        ("shear_clay", lambda d: va.check_shear(d, "clay"), "shear.csv", "shear_stress_pa"),
        ("intrusion", va.check_intrusion, "intrusion.csv", "force_n"),
    ],
)
def test_closed_forms_fail_on_a_missed_curve(report, tmp_path, name, check, file, column):
    d = copy_run(report, name, tmp_path)
    assert check(d).passed
    edit_csv(d / file, column, 1.001)
    assert not check(d).passed


def test_restitution_fails_when_the_rebound_is_off(report, tmp_path):
    d = copy_run(report, "plate_drop", tmp_path)
    assert va.check_restitution(d).passed
    meta = json.loads((d / "drop.json").read_text())
    meta["restitution_measured"] *= 1.01
    (d / "drop.json").write_text(json.dumps(meta))
    assert not va.check_restitution(d).passed


def test_standing_weight_fails_when_the_feet_carry_less(report, tmp_path):
    d = copy_run(report, "stand", tmp_path)
    assert va.check_standing_weight(d).passed
    assert not va.check_standing_weight(break_result(d, scale_signal("foot_force", 0.99))).passed


def test_slope_fails_against_another_friction(report, tmp_path):
    d = copy_run(report, "slope_mu_0.12", tmp_path)
    assert va.check_slope(d).passed
    text = (d / "config.toml").read_text().replace("friction = 0.12", "friction = 0.13")
    (d / "config.toml").write_text(text)
    assert not va.check_slope(d).passed


def test_convergence_fails_when_the_small_step_disagrees(report, tmp_path):
    coarse, fine = copy_run(report, "convergence_default", tmp_path), copy_run(report, "convergence_fine", tmp_path)
    assert all(c.passed for c in va.check_convergence(coarse, fine))
    r = legsim.Result.load(fine)
    r.summary["distance_m"] *= 1.02
    r.save(fine)
    assert [c.name for c in va.check_convergence(coarse, fine) if not c.passed] == ["convergence_trot_distance_m"]


def test_drawbar_fails_away_from_mu_w(tmp_path):
    """(The drawbar runs in the full suite only: its check on the files it reads.)"""
    d = tmp_path / "drawbar"
    d.mkdir()
    (d / "config.toml").write_text(legsim.config_to_toml(legsim.load_config(None, ["ground.soil.friction=0.3"])))
    for ratio, ok in ((0.2995, True), (0.32, False)):
        (d / "drawbar.json").write_text(
            json.dumps({"max_drawbar_pull_per_weight": ratio, "max_drawbar_pull_N": 122.0, "gave_way": True})
        )
        assert va.check_drawbar(d).passed is ok


def test_the_resolution_case_fails_if_an_unresolved_soil_is_accepted(report, tmp_path):
    coarse, fine = copy_run(report, "convergence_default", tmp_path), copy_run(report, "convergence_fine", tmp_path)
    refused = va._run(
        tmp_path / "refused",
        ["simulation.duration=0.02", "ground.soil.normal_stiffness=1.23e6", "ground.soil.tangential_stiffness=1.23e6"],
    )
    assert va.check_resolution([(coarse, fine)], refused).passed
    r = legsim.Result.load(refused)
    r.summary["status"] = "ok"  # as if the check had let it through
    r.save(refused)
    assert not va.check_resolution([(coarse, fine)], refused).passed


def test_slope_holds_fails_when_the_robot_moves(report, tmp_path):
    d = copy_run(report, "slope_mu_0.25", tmp_path)
    assert va.check_slope(d).passed

    def edit(r):
        t = r.time
        r.signals["com_pos"] = r.com_pos.copy()
        r.signals["com_pos"][:, 0] -= 0.5 * 0.1 * t**2  # 0.1 m/s^2 down the slope

    assert not va.check_slope(break_result(d, edit)).passed


def test_pinocchio_fails_on_a_model_that_is_not_legsims(report, tmp_path, monkeypatch):
    d = copy_run(report, "pinocchio", tmp_path)
    assert va.check_pinocchio(d).passed
    real = va._pinocchio_model

    def heavier(m):
        model, dofs = real(m)
        model.inertias[3].mass *= 1.001
        return model, dofs

    monkeypatch.setattr(va, "_pinocchio_model", heavier)
    assert not va.check_pinocchio(d).passed


def test_without_pinocchio_its_case_is_skipped_not_failed(report, tmp_path, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "pinocchio", None)  # (import pinocchio now raises ImportError)
    c = va.check_pinocchio(copy_run(report, "pinocchio", tmp_path))
    assert c.passed is None and "Pinocchio is not installed" in c.detail
    assert "skipped" in va.markdown([c])


def test_validate_exits_1_when_a_case_fails(tmp_path, monkeypatch):
    def one_failing(out, quick):
        return [va._case("always_fails", "numerics", "a deliberately failing case", "none", 2.0, 1.0, "-")]

    monkeypatch.setattr(va, "CASES", {"numerics": (one_failing,)})
    r = CliRunner().invoke(app, ["validate", "--quick", "--out", str(tmp_path)])
    assert r.exit_code == 1 and "FAILED: always_fails" in r.output
    assert json.loads((tmp_path / "validation.json").read_text())["failed"] == ["always_fails"]


def test_validate_refuses_a_file_as_its_directory(tmp_path):
    (tmp_path / "f").write_text("")
    r = CliRunner().invoke(app, ["validate", "--out", str(tmp_path / "f")])
    assert r.exit_code == 2 and "this is a file, not a directory" in r.output and "Traceback" not in r.output
