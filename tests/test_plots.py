"""Figures of a run, drawn from a Result only."""

import pytest
from typer.testing import CliRunner

import legsim
from legsim.cli import app
from legsim.seeing.plots import FIGURES, OPTIONAL


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    cfg = legsim.load_config(None, ["simulation.progress=false", "simulation.duration=1.5"])
    out = tmp_path_factory.mktemp("run")
    legsim.simulate(cfg).save(out)
    return out


def test_every_figure_has_title_units_and_legend(short_run):
    figures = legsim.Result.load(short_run).plot()
    assert set(figures) == set(FIGURES) - set(OPTIONAL)  # (no feedback term in this run)
    check_figures(figures)


def check_figures(figures):
    for name, fig in figures.items():
        assert fig.get_suptitle(), name
        for ax in fig.axes:
            labels = ax.get_xlabel() + ax.get_ylabel()
            assert "[" in labels, (name, labels)  # units in brackets
        assert any(ax.get_legend() is not None for ax in fig.axes), name


def test_a_run_with_posture_feedback_draws_its_figure():
    r = legsim.simulate(
        legsim.load_config(
            None, ["simulation.progress=false", "simulation.duration=0.3", "control.feedback.posture.enabled=true"]
        )
    )
    figures = r.plot()
    assert set(figures) == set(FIGURES)
    check_figures({"feedback": figures["feedback"]})
    lines = figures["feedback"].axes[2].get_lines()
    assert len(lines) == 4 and lines[0].get_ydata() == pytest.approx(1e3 * r.posture_extension[:, 0])


def test_gait_diagram_bars_are_the_stance_phases(short_run):
    r = legsim.Result.load(short_run)
    from legsim.seeing.plots import commanded_stance

    ax = r.plot(["gait_diagram"])["gait_diagram"].axes[0]
    bars = ax.collections
    assert len(bars) == 8  # per leg: its stance, then the commanded stance
    dt = r.time[1] - r.time[0]
    commanded = commanded_stance(r)
    for leg in range(4):
        stance = sum(p.get_extents().width for p in bars[2 * leg].get_paths())
        assert stance == pytest.approx(r.contact[:, leg].sum() * dt, rel=1e-6)
        command = sum(p.get_extents().width for p in bars[2 * leg + 1].get_paths())
        assert command == pytest.approx(commanded[:, leg].sum() * dt, rel=1e-6)


def test_the_commanded_stance_is_the_reference_foot_moving_back_at_the_commanded_duty():
    """CPG walk and trot with foot output and their presets: the stance of the reference is the commanded one."""
    from legsim.gait_presets import PATTERN_PRESETS
    from legsim.seeing.plots import commanded_stance

    for pattern in ("walk", "trot"):
        duty = PATTERN_PRESETS[pattern]["duty_factor"]
        r = legsim.simulate(
            legsim.load_config(
                None,
                [
                    "simulation.progress=false",
                    "simulation.duration=3",
                    "gait.type='cpg'",
                    f"gait.cpg.pattern='{pattern}'",
                ],
            )
        )
        f = PATTERN_PRESETS[pattern]["frequency"]
        whole = (r.time > 1.5) & (r.time <= 1.5 + int(1.5 * f) / f)  # whole strides
        c = commanded_stance(r)[whole]
        assert c.mean(axis=0) == pytest.approx([duty] * 4, abs=0.025)


@pytest.mark.parametrize("fmt", ["png", "svg"])
def test_cli_plot_writes_files(short_run, tmp_path, fmt):
    res = CliRunner().invoke(app, ["plot", str(short_run), "--format", fmt, "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    for name in set(FIGURES) - set(OPTIONAL):
        assert (tmp_path / f"{name}.{fmt}").stat().st_size > 1000


def test_cli_plot_errors(tmp_path, short_run):
    res = CliRunner().invoke(app, ["plot", str(tmp_path)])
    assert res.exit_code == 2 and "no result.npz here" in res.output
    res = CliRunner().invoke(app, ["plot", str(short_run), "--format", "bmp"])
    assert res.exit_code == 2 and "unknown figure format 'bmp'; choose from: png, svg, pdf" in res.output
    with pytest.raises(legsim.ConfigError, match="unknown figure 'forces'; choose from: tracking"):
        legsim.Result.load(short_run).plot(["forces"])
