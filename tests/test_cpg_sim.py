"""CPG gaits on the default robot: they walk, with the commanded duty factor; tables; errors."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

import legsim
from legsim.cli import app
from legsim.gait_presets import PATTERN_PRESETS
from legsim.gaits.cpg import DEFAULT_DUTY, cpg_gait, phase_offsets

PATTERNS = ("walk", "trot", "pace", "bound", "gallop")
SOILS = {"paper": [], "coulomb": ["ground.soil.friction=0.5"]}


@pytest.fixture(scope="module")
def runs():
    """Every quadruped pattern with its preset, 10 s on the paper's soil and with a Coulomb bound."""
    out = {}
    for p in PATTERNS:
        for soil, sets in SOILS.items():
            c = legsim.load_config(
                None,
                [
                    "simulation.progress=false",
                    "simulation.duration=10",
                    "gait.type=cpg",
                    f"gait.cpg.pattern={p}",
                    *sets,
                ],
            )
            out[p, soil] = (c, legsim.simulate(c))
    out.update({p: out[p, "paper"] for p in PATTERNS})
    return out


@pytest.mark.parametrize("soil", SOILS)
@pytest.mark.parametrize("pattern", PATTERNS)
def test_every_pattern_walks_a_metre_in_ten_seconds_holding_its_pattern(runs, pattern, soil):
    """Issue 14's targets with each pattern's preset: at least 1 m in 10 s without falling, every
    leg's duty factor within 0.08 of the commanded one and its phase lag within 0.08 cycle, on the
    paper's soil and with a Coulomb bound (mu = 0.5)."""
    cfg, r = runs[pattern, soil]
    s = r.summary
    assert s["status"] == "ok" and not s["fell"]
    assert s["distance_m"] >= 1.0, s["distance_m"]
    assert len(s["duty_factor"]) == len(s["phase_lag"]) == 4
    commanded = cfg.gait.cpg.duty_factor
    assert commanded == PATTERN_PRESETS[pattern]["duty_factor"] == s["commanded_duty_factor"]
    assert np.abs(np.array(s["duty_factor"]) - commanded).max() <= 0.08, s["duty_factor"]
    lag = np.array(s["phase_lag"]) - phase_offsets(pattern, 4)
    assert np.abs((lag + 0.5) % 1.0 - 0.5).max() <= 0.08, s["phase_lag"]
    assert s["stride_frequency_hz"] == pytest.approx(cfg.gait.cpg.frequency, rel=0.05)


def test_the_summary_sets_the_measured_pattern_beside_the_commanded_one(runs):
    """The walk holds its pattern (lags 0, 0.5, 0.75, 0.25 within 0.02 cycle); the errors are the
    largest differences, on the cycle for the lags."""
    _, r = runs["walk"]
    s = r.summary
    beta = PATTERN_PRESETS["walk"]["duty_factor"]
    assert s["commanded_phase_lag"] == [0.0, 0.5, 0.75, 0.25] and s["commanded_duty_factor"] == beta
    assert s["phase_lag"] == pytest.approx([0.0, 0.5, 0.75, 0.25], abs=0.02)
    lag = np.array(s["phase_lag"]) - np.array(s["commanded_phase_lag"])
    assert s["phase_lag_error"] == pytest.approx(np.abs((lag + 0.5) % 1.0 - 0.5).max())
    assert s["duty_factor_error"] == pytest.approx(np.abs(np.array(s["duty_factor"]) - beta).max())
    # without a schedule, its one part is the whole run after the ramp, measured the same way
    (part,) = s["schedule_parts"]
    assert part["pattern"] == "walk" and part["start_s"] == 1.0 and part["end_s"] == pytest.approx(10.0)
    assert part["phase_lag_error"] == pytest.approx(s["phase_lag_error"], abs=0.01)


def test_recorded_references_are_the_cpg_output(runs):
    cfg, r = runs["walk"]
    q, _ = cpg_gait(cfg).reference(r.time)
    np.testing.assert_allclose(r.joint_ref, q, rtol=0, atol=1e-9)  # sample times are sums of steps
    # the run starts in the CPG's posture: references at t = 0 equal the joint angles
    np.testing.assert_allclose(r.joint_angle[0], r.joint_ref[0], atol=1e-12)


def test_summary_json_has_gait_statistics(runs, tmp_path):
    _, r = runs["trot"]
    r.save(tmp_path)
    s = json.loads((tmp_path / "summary.json").read_text())
    assert isinstance(s["duty_factor"], list) and len(s["duty_factor"]) == 4
    assert s["stride_frequency_hz"] > 0


@pytest.fixture(scope="module")
def transitions():
    cfg = legsim.load_config("examples/cpg_transitions.toml", ["simulation.progress=false"])
    return cfg, legsim.simulate(cfg)


def test_walk_trot_bound_at_rising_speed_each_part_holding_its_pattern(transitions):
    cfg, r = transitions
    s = r.summary
    assert s["status"] == "ok" and not s["fell"]
    parts = s["schedule_parts"]
    assert [p["pattern"] for p in parts] == ["walk", "trot", "bound"]
    assert [p["start_s"] for p in parts] == [1.0, 6.0, 11.0]  # 2 s after each switch (the ramp's end first)
    for p in parts:
        assert p["duty_factor_error"] <= 0.08 and p["phase_lag_error"] <= 0.08, p
    speeds = [p["mean_speed_mps"] for p in parts]
    assert speeds[0] < speeds[1] < speeds[2], speeds
    # each entry took its pattern's preset, fields given in the file winning
    trot, bound = cfg.gait.cpg.schedule
    assert (
        trot.body_height == PATTERN_PRESETS["trot"]["body_height"]
        and trot.frequency == PATTERN_PRESETS["trot"]["frequency"]
    )
    assert (
        bound.frequency == 3.5
        and bound.step_length == 0.05
        and bound.front_rise == PATTERN_PRESETS["bound"]["front_rise"]
    )


def test_transitions_are_continuous(transitions):  # (the "transitions are continuous")
    """No jump in the references at a switch or while the foot path blends, and the recorded
    reference rates are the time derivative of the reference angles there too."""
    _, r = transitions
    q, t = r.joint_ref, r.time
    jumps = np.abs(np.diff(q, axis=0)).max(axis=1)
    typical = np.percentile(jumps[(t[1:] > 2.0) & (t[1:] < 3.5)], 99)
    for switch in (4.0, 9.0):
        near = (t[1:] > switch - 0.1) & (t[1:] < switch + 1.1)  # the switch and the 1 s blend
        assert jumps[near].max() < 2.5 * typical, (switch, jumps[near].max(), typical)
    cfg = legsim.load_config("examples/cpg_transitions.toml", ["simulation.progress=false"])
    gait = cpg_gait(cfg)
    h = gait.timestep
    for switch in (4.0, 9.0):
        tt = np.array([switch + 0.5, switch + 0.5 + h, switch + 0.5 - h])
        qq, rate = gait.reference(tt)
        numeric = (qq[1] - qq[2]) / (2 * h)
        np.testing.assert_allclose(rate[0], numeric, rtol=0, atol=2e-3 * max(1.0, np.abs(numeric).max()))


def test_contact_feedback_entrains_the_trot(make_config):
    r = legsim.simulate(make_config("gait.type=cpg", "gait.cpg.feedback=true"))
    assert r.status == "ok" and r.summary["distance_m"] > 1.0
    assert np.abs(np.array(r.summary["duty_factor"]) - DEFAULT_DUTY["trot"]).max() < 0.1
    # with feedback the references depend on the contacts: they differ from the open-loop CPG
    cfg = make_config("gait.type=cpg")
    assert np.abs(r.joint_ref - cpg_gait(cfg).reference(r.time)[0]).max() > 1e-3


def test_out_of_reach_stops_before_the_run(make_config):
    cfg = make_config("gait.type=cpg", "gait.cpg.step_length=0.2", "gait.cpg.body_height=0.39", "gait.cpg.front_rise=0")
    with pytest.raises(legsim.OutOfReach) as e:
        legsim.simulate(cfg)
    assert 1 <= e.value.leg <= 4 and 0 < e.value.time < 2
    assert "lower gait.cpg.body_height or gait.cpg.step_length" in str(e.value)


def test_gait_command_writes_a_table_that_replays(tmp_path, make_config):
    out = tmp_path / "trot.csv"
    res = CliRunner().invoke(
        app, ["gait", "trot", "--frequency", "1.5", "--duty", "0.7", "--cycles", "3", "--out", str(out)]
    )
    assert res.exit_code == 0, res.output
    assert "wrote" in res.output and 'gait.type = "table"' in res.output
    cfg_cpg = make_config("gait.type=cpg", "gait.cpg.frequency=1.5", "gait.cpg.duty_factor=0.7")
    cfg_tab = make_config("gait.type=table", f'gait.table.file="{out}"')
    t = np.arange(0, 2.0, 0.002)
    q_cpg = cpg_gait(cfg_cpg).reference(t)[0]
    q_tab = legsim.make_gait(cfg_tab, legsim.build_model(cfg_tab).joint_names).reference(t)[0]
    np.testing.assert_allclose(q_tab, q_cpg, rtol=0, atol=1e-12)
    assert (
        legsim.simulate(
            cfg_tab.model_copy(update={"simulation": cfg_tab.simulation.model_copy(update={"duration": 2.0})})
        ).status
        == "ok"
    )


def test_steady_table_is_one_periodic_stride(tmp_path):
    cfg = legsim.load_config(None, ["gait.cpg.pattern=walk"])
    t, q, names = legsim.cpg_table(cfg, cycles=2, steady=True)
    assert names[:2] == ("hip_1", "knee_1") and t[0] == 0
    assert t[-1] == pytest.approx(2 / cfg.gait.cpg.frequency, rel=0.03)
    np.testing.assert_allclose(q[-1], q[0], atol=2e-3)  # ends where it starts: repeatable
    res = CliRunner().invoke(app, ["gait", "walk", "--steady", "--out", str(tmp_path / "w.npz")])
    assert res.exit_code == 0 and "repeat = true" in res.output
    assert set(np.load(tmp_path / "w.npz").files) == {"time", *names}


def test_gait_command_errors(tmp_path):
    res = CliRunner().invoke(app, ["gait", "amble", "--out", str(tmp_path / "x.csv")])
    assert res.exit_code == 2 and "valid patterns: walk, trot, pace, bound, gallop, tripod, wave, ripple" in res.output
    res = CliRunner().invoke(app, ["gait", "trot", "--duty", "1.2", "--out", str(tmp_path / "x.csv")])
    assert res.exit_code == 2 and "gait.cpg.duty_factor" in res.output


@pytest.mark.parametrize("legs,pattern", [(6, "tripod"), (6, "wave"), (6, "ripple"), (8, "ripple")])
def test_more_legs_walk_a_metre_in_ten_seconds(make_config, legs, pattern):
    cfg = make_config(
        "robot.body.layout=chain",
        f"robot.legs.n_legs={legs}",
        f"robot.body.n_blocks={legs // 2}",
        "gait.type=cpg",
        f"gait.cpg.pattern={pattern}",
        "simulation.duration=10",
    )
    s = legsim.simulate(cfg).summary
    assert s["status"] == "ok" and not s["fell"] and s["distance_m"] > 1.0 and len(s["duty_factor"]) == legs
    if pattern == "ripple" and legs == 6:  # it holds its pattern
        assert s["phase_lag_error"] < 0.05 and s["duty_factor_error"] < 0.05


class FailingGait:
    """A CPG whose foot target leaves the workspace at 0.5 s: online (its stepper fails) or
    offline (its references fail too, so the run falls back to the stepper)."""

    settle_time = 0.0

    def __init__(self, real, online: bool):
        self.real, self.online, self.joint_names = real, online, real.joint_names

    def reference(self, t):
        if not self.online and np.max(t) >= 0.5:
            raise legsim.OutOfReach(2, 0.5, (0.3, -0.4), 0.0, 0.4)
        return self.real.reference(t)

    def stepper(self, dt):
        inner = self.real.stepper(dt)

        class Stepper:
            def step(self, contact=None):
                if inner.time >= 0.5:
                    raise legsim.OutOfReach(2, inner.time, (0.3, -0.4), 0.0, 0.4)
                return inner.step(contact)

        return Stepper()


def test_a_gait_failing_mid_run_stops_it_and_keeps_the_data(make_config, tmp_path):
    """An online gait whose target leaves the workspace at t = 0.5 s: status "error", data kept."""
    sim = legsim.Simulation(make_config("gait.type=cpg", "simulation.duration=2"))
    sim.gait = FailingGait(sim.gait, online=True)
    r = sim.run()
    assert r.status == "error" and isinstance(r.error, legsim.OutOfReach)
    assert "leg 2 at t = 0.5000 s" in r.summary["error"] and r.summary["diverged_at_s"] is None
    assert r.time[-1] == pytest.approx(0.5, abs=0.003) and np.isfinite(r.com_pos).all()
    r.save(tmp_path)
    assert json.loads((tmp_path / "summary.json").read_text())["status"] == "error"


def test_offline_references_out_of_reach_fall_back_to_the_stepper(make_config):
    """An offline gait whose references leave the workspace at 0.5 s: the run core steps it with
    the gait's stepper, one step at a time, up to the step that asks for the target (status "error")."""
    sim = legsim.Simulation(make_config("gait.type=cpg", "simulation.duration=2"))
    sim.gait = FailingGait(sim.gait, online=False)
    r = sim.run()
    assert r.status == "error" and r.time[-1] == pytest.approx(0.5, abs=0.003)


def test_the_resolved_configuration_holds_the_commanded_duty_factor(tmp_path):
    """Left out, the duty factor is the pattern's, written in the run's config.toml; a pattern set
    with --set or --param takes its own; a schedule entry keeps gait.cpg's if given, else its pattern's."""
    import tomllib

    from legsim.config import apply_overrides, config_to_toml

    cfg = legsim.load_config("examples/cpg_walk_trot.toml", ["simulation.progress=false"])
    assert (
        cfg.gait.cpg.duty_factor == DEFAULT_DUTY["walk"]
        and cfg.gait.cpg.schedule[0].duty_factor == DEFAULT_DUTY["trot"]
    )
    text = config_to_toml(cfg)
    assert tomllib.loads(text)["gait"]["cpg"]["duty_factor"] == DEFAULT_DUTY["walk"]
    point = apply_overrides(tomllib.loads(text), ["gait.cpg.pattern=pace"])  # a sweep point on the resolved config
    assert legsim.config.config_from_dict(point, "point").gait.cpg.duty_factor == DEFAULT_DUTY["pace"]
    given = legsim.load_config("examples/cpg_walk_trot.toml", ["gait.cpg.duty_factor=0.65"])
    assert given.gait.cpg.schedule[0].duty_factor == 0.65
    both = legsim.load_config(None, ["gait.cpg.duty_factor=0.5", "gait.cpg.pattern=walk"])
    assert both.gait.cpg.duty_factor == 0.5  # a field set beside the pattern wins, in either order


@pytest.mark.parametrize("pattern", sorted(PATTERN_PRESETS))
def test_the_presets_load_and_are_written_out(pattern, tmp_path):
    """A pattern's preset applies in a file's [gait.cpg], through --set, and in a schedule entry;
    a field given beside it wins; the run's config.toml holds the values."""
    import tomllib

    from legsim.config import config_to_toml

    preset = PATTERN_PRESETS[pattern]
    assert set(preset) == {
        "frequency",
        "duty_factor",
        "step_length",
        "clearance",
        "body_height",
        "front_rise",
        "coupling",
        "foot_offset",
    }
    f = tmp_path / "c.toml"
    f.write_text(f'[gait]\ntype = "cpg"\n[gait.cpg]\npattern = "{pattern}"\nclearance = 0.061\n')
    from_file = legsim.load_config(f).gait.cpg
    from_set = legsim.load_config(None, [f"gait.cpg.pattern={pattern}"]).gait.cpg
    for key, value in preset.items():
        assert getattr(from_set, key) == value, key
        assert getattr(from_file, key) == (0.061 if key == "clearance" else value), key
    written = tomllib.loads(config_to_toml(legsim.load_config(f)))["gait"]["cpg"]
    assert {k: written[k] for k in preset} == {**preset, "clearance": 0.061}
    entry = legsim.load_config(None, [f'gait.cpg.schedule=[{{time = 3.0, pattern = "{pattern}"}}]']).gait.cpg.schedule[
        0
    ]
    assert {k: getattr(entry, k) for k in preset} == preset


def test_an_online_cpg_with_feedback_shows_the_law_and_the_momentum_balance_in_its_files(tmp_path):
    """The CPG with contact feedback runs compiled in the run core (before, in Python): from the
    saved files alone, every step's soil force is equations (1)-(2) and the impulses close the
    centre of mass's momentum; the references it recorded depend on the contacts."""
    from test_contact import assert_the_files_show_the_law, momentum_residual

    out = tmp_path / "run"
    res = CliRunner().invoke(
        app,
        [
            "run",
            "examples/paper_quadruped.toml",
            "--out",
            str(out),
            "--set",
            "gait.type=cpg",
            "--set",
            "gait.cpg.feedback=true",
            "--set",
            "simulation.duration=2",
            "--set",
            "simulation.record_interval=0.0005",
        ],
    )
    assert res.exit_code == 0, res.output
    r, cfg, obeys = assert_the_files_show_the_law(out)
    assert obeys.sum() > 1000
    residual = momentum_residual(r, cfg)
    # (as for the trot, tests/test_contact.py: what remains is the centre of mass's velocity
    # evaluated at a new configuration)
    assert np.abs(residual).max() < 3e-3  # N s per interval
    assert np.abs(residual.sum(axis=0)).max() < 1e-2  # N s over 2 s
    offline = cpg_gait(legsim.load_config("examples/paper_quadruped.toml", ["gait.type=cpg"])).reference(r.time)[0]
    assert np.abs(r.joint_ref - offline).max() > 1e-3


def test_a_compiled_cpg_target_out_of_reach_mid_run_is_the_runs_error(make_config):
    """The online CPG runs inside the engine: a foot target that leaves the workspace there stops the
    run with status "error" and OutOfReach's message (leg, time, target), the data up to it kept."""
    from legsim.gaits.cpg_kernel import PATH_HALF

    sim = legsim.Simulation(make_config("gait.type=cpg", "gait.cpg.feedback=true", "simulation.duration=2"))
    assert sim.compiled_gait
    sim.gait.tables.path[:, PATH_HALF] = 2.0  # 4 m strides: out of reach once the ramp has grown them
    r = sim.run()
    assert r.status == "error" and isinstance(r.error, legsim.OutOfReach)
    assert "out of reach" in r.summary["error"] and 0.0 < r.error.time < 2.0
    assert r.time[-1] == pytest.approx(r.error.time, abs=0.003) and np.isfinite(r.com_pos).all()
