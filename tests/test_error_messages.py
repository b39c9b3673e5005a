"""The error messages of the new tools name the value at fault and the fix."""

import numpy as np
import pytest
from conftest import requires_rendering
from typer.testing import CliRunner

import legsim
from legsim.cli import app


def test_gait_table_errors(tmp_path):
    r = CliRunner().invoke(app, ["gait", "trot", "--cycles", "0", "--out", str(tmp_path / "t.csv")])
    assert r.exit_code == 2 and "cycles must be >= 1, got 0" in r.output
    with pytest.raises(legsim.GaitTableError, match=r"t\.txt: write a table as \.csv or \.npz"):
        legsim.write_table(tmp_path / "t.txt", ["hip_1"], np.zeros(2), np.zeros((2, 1)))


def test_sweep_input_errors(tmp_path):
    from legsim.studies.sweep import load_results, parse_param, sample_points

    with pytest.raises(legsim.ConfigError, match="--method 'sobol': choose grid, random or lhs"):
        sample_points([parse_param("a=1,2")], "sobol")
    with pytest.raises(legsim.ConfigError, match="a sweep needs at least one --param"):
        sample_points([], "grid")
    with pytest.raises(legsim.LegsimError, match="no results.parquet; run `legsim sweep"):
        load_results(tmp_path)


def test_sweep_plot_unknown_axis(tmp_path):
    from legsim.studies.sweep import parse_param, run_sweep

    cfg = legsim.load_config(None, ["simulation.progress=false", "simulation.duration=0.2"])
    with legsim.make_executor(1) as ex:
        run_sweep(cfg, [parse_param("gait.trot.frequency=1.8,2.2")], tmp_path, executor=ex, progress=False)
    r = CliRunner().invoke(app, ["sweep-plot", str(tmp_path), "--metric", "distance_m", "--x", "gait.trot.duty_factor"])
    assert (
        r.exit_code == 2 and "'gait.trot.duty_factor' is not a swept parameter; swept: gait.trot.frequency" in r.output
    )


def test_optimize_errors(tmp_path):
    from legsim.studies.optimize import optimize, parse_objective
    from legsim.studies.sweep import parse_param

    cfg = legsim.load_config(None, ["simulation.progress=false", "simulation.duration=0.2"])
    with pytest.raises(legsim.ConfigError, match="--sampler 'grid': choose tpe or cmaes"):
        optimize(
            cfg,
            [parse_param("gait.trot.frequency=1.5:2.5")],
            parse_objective("maximize distance_m", cfg),
            trials=1,
            out=tmp_path,
            sampler="grid",
        )
    r = CliRunner().invoke(
        app,
        [
            "optimize",
            "examples/paper_quadruped.toml",
            "--param",
            "gait.trot.frequency=1.5:2.5",
            "--objective",
            "maximize distance_m",
            "--constraint",
            "distance_m > 100",
            "--trials",
            "1",
            "--workers",
            "1",
            "--set",
            "simulation.duration=0.2",
            "--out",
            str(tmp_path / "o"),
        ],
    )
    assert r.exit_code == 4 and "no feasible trial yet: relax a constraint or widen the ranges" in r.output
    assert "(not counted: constraint 'distance_m > 100' not met)" in r.output  # the trial's own line says why


@requires_rendering
def test_video_errors(tmp_path):
    from legsim.seeing.video import write_video

    cfg = legsim.load_config(None, ["simulation.progress=false", "simulation.duration=0.1"])
    r = legsim.simulate(cfg)
    with pytest.raises(legsim.LegsimError, match="an mp4 needs an even width and height, got 161 x 120"):
        write_video(r, tmp_path / "v.mp4", width=161, height=120, progress=False)
    r.state = None
    with pytest.raises(legsim.LegsimError, match="this result has no recorded states"):
        write_video(r, tmp_path / "v.gif", progress=False)


@pytest.mark.parametrize(
    "field",
    [
        "gait.trot.frequency",
        "simulation.duration",
        "ground.soil.normal_stiffness",
        "control.knee.kd",
        "robot.body.density",
        "simulation.gravity",
    ],
)
@pytest.mark.parametrize("value", ["inf", "nan", "-inf"])
def test_non_finite_numbers_are_refused_naming_the_field(field, value):
    with pytest.raises(legsim.ConfigError, match=field.replace(".", r"\.")):
        legsim.load_config("examples/paper_quadruped.toml", [f"{field}={value}"])


def test_infinite_bounds_stay_allowed_where_they_mean_no_limit():
    cfg = legsim.load_config(
        "examples/paper_quadruped.toml",
        [
            "control.hip.torque_limit=inf",
            "control.joints.knee_1.torque_limit=inf",
            "ground.soil.tangential_limit=[-inf, 100]",
            "ground.soil.normal_limit=[0, inf]",
        ],
    )
    assert cfg.ground.soil.tangential_limit == (-np.inf, 100.0)
    with pytest.raises(legsim.ConfigError, match="tangential_limit"):
        legsim.load_config("examples/paper_quadruped.toml", ["ground.soil.tangential_limit=[nan, 100]"])


def test_a_duration_that_is_not_whole_record_intervals_is_refused_with_the_nearest_ones(tmp_path):
    r = CliRunner().invoke(
        app,
        [
            "run",
            "examples/paper_quadruped.toml",
            "--out",
            str(tmp_path),
            "--set",
            "simulation.duration=1",
            "--set",
            "simulation.record_interval=0.3",
        ],
    )
    assert r.exit_code == 2 and "Traceback" not in r.output
    assert "use duration = 0.9 or 1.2" in r.output


def test_absurd_sizes_are_refused_before_running(tmp_path):
    with pytest.raises(legsim.ConfigError, match="timestep"):
        legsim.load_config("examples/paper_quadruped.toml", ["simulation.timestep=1e-300"])
    with pytest.raises(legsim.ConfigError, match="steps is more than"):
        legsim.load_config("examples/paper_quadruped.toml", ["simulation.duration=1e7", "simulation.record_interval=1"])
    r = CliRunner().invoke(
        app,
        [
            "run",
            "examples/paper_quadruped.toml",
            "--out",
            str(tmp_path),
            "--set",
            "simulation.duration=100000",
            "--set",
            "simulation.record_interval=0.0005",
        ],
    )
    assert r.exit_code == 2 and "raise simulation.record_interval" in r.output and "Traceback" not in r.output


def test_version():
    r = CliRunner().invoke(app, ["--version"])
    assert r.exit_code == 0 and r.output.startswith(f"legsim {legsim.__version__} (MuJoCo ")


def test_study_sizes_and_objectives_are_checked_before_any_run(tmp_path):
    from legsim.studies.optimize import parse_objective
    from legsim.studies.sweep import parse_param, sample_points

    with pytest.raises(legsim.ConfigError, match="more than a study may have"):
        parse_param("gait.trot.frequency=1:2:1000000000")
    with pytest.raises(legsim.ConfigError, match="the grid has 1000000 points"):
        sample_points([parse_param("a=1:2:1000"), parse_param("b=1:2:1000")], "grid")
    with pytest.raises(legsim.ConfigError, match="status is not a number"):
        parse_objective("maximize status", legsim.load_config(None, []))


def test_inverse_dynamics_of_a_run_that_cannot_be_resolved_is_refused(tmp_path):
    r = CliRunner().invoke(
        app,
        [
            "inverse",
            "examples/paper_quadruped.toml",
            "--mode",
            "simulated",
            "--out",
            str(tmp_path),
            "--set",
            "ground.soil.normal_stiffness=1e8",
            "--set",
            "simulation.duration=0.1",
        ],
    )
    assert r.exit_code == 2 and "ended unresolved" in r.output and "Traceback" not in r.output


def test_video_sizes_are_checked(tmp_path):
    r = CliRunner().invoke(app, ["video", str(tmp_path), "--width", "0"])
    assert r.exit_code == 2 and "--width" in r.output


def test_input_files_are_regular_files_of_bounded_size(tmp_path):
    """A device, a FIFO or a huge file given as a configuration, robot or height field: a message at
    once (exit 2), never a read without end or a block."""
    import os

    from typer.testing import CliRunner

    from legsim.cli import app

    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)
    for path, message in (("/dev/zero", "is not a regular file"), (str(fifo), "is not a regular file")):
        r = CliRunner().invoke(app, ["run", path, "--out", str(tmp_path / "out")])
        assert r.exit_code == 2 and message in r.output and "Traceback" not in r.output
    big = tmp_path / "big.toml"
    with big.open("wb") as f:
        f.truncate(5 * 2**20)  # (sparse: no disk used)
    r = CliRunner().invoke(app, ["run", str(big), "--out", str(tmp_path / "out")])
    assert r.exit_code == 2 and "more than the 4 MiB legsim reads" in r.output
    deep = tmp_path / "deep.toml"
    deep.write_text("x = " + "[" * 100000 + "]" * 100000 + "\n")
    r = CliRunner().invoke(app, ["run", str(deep), "--out", str(tmp_path / "out")])
    assert r.exit_code == 2 and "Traceback" not in r.output
    with pytest.raises(legsim.ModelError, match="robot.file: .* is not a regular file"):
        legsim.build_model(legsim.load_config("examples/mjcf_quadruped.toml", [f"robot.file='{fifo}'"]))


def test_a_height_field_too_large_is_refused_from_its_header(tmp_path):
    import numpy as np

    big = tmp_path / "big.npy"
    arr = np.lib.format.open_memmap(big, mode="w+", dtype=np.float32, shape=(3000, 3000))  # 9e6 nodes
    del arr
    cfg = legsim.load_config(None, ["ground.terrain.type=heightfield", f"ground.terrain.file='{big}'"])
    with pytest.raises(legsim.ConfigError, match=r"\(3000, 3000\) heights, more than 4e\+06"):
        legsim.build_model(cfg)


@pytest.mark.parametrize(
    "overrides, message",
    [
        (["simulation.record_interval=1e300"], "record_interval (1e+300 s) must not exceed duration"),
        (["ground.terrain.type=rough", "ground.terrain.resolution=100"], "gives fewer than 3 grid nodes"),
        (["robot.body.density=1e300"], "robot.body.density"),
        (["robot.legs.density=1e300"], "robot.legs.density"),
    ],
)
def test_values_the_kernels_cannot_take_are_refused_not_a_traceback(tmp_path, overrides, message):
    sets = [a for o in overrides for a in ("--set", o)]
    r = CliRunner().invoke(app, ["run", "examples/paper_quadruped.toml", *sets, "--out", str(tmp_path / "o")])
    assert r.exit_code == 2 and message in r.output and "Traceback" not in r.output


def test_a_bad_scheduler_address_is_a_message(tmp_path):
    r = CliRunner().invoke(
        app,
        [
            "sweep",
            "examples/paper_quadruped.toml",
            "--param",
            "robot.body.spine.stiffness=1000,2000",
            "--scheduler",
            "bogus",
            "--out",
            str(tmp_path / "s"),
        ],
    )
    assert r.exit_code == 2 and "--scheduler 'bogus': not a Dask scheduler address" in r.output
    assert "Traceback" not in r.output
