"""Sweeps and optimisation: parameters, sampling, tables, failures, resume, executors, Dask."""

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from conftest import requires_mount
from typer.testing import CliRunner

import legsim
from legsim.cli import app
from legsim.studies.executors import LocalExecutor
from legsim.studies.sweep import TIMING_COLUMNS, flatten_summary, parse_param, point_id, run_sweep, sample_points

BASE = ["simulation.progress=false", "simulation.duration=1.0"]


def base_config():
    return legsim.load_config("examples/paper_quadruped.toml", BASE)


def test_parse_param_forms_and_errors():
    p = parse_param("body.spine.stiffness=100,1e3,10000")
    assert p.values == (100, 1000.0, 10000) and p.bounds is None
    assert parse_param("gait.trot.frequency=0.8:1.6:5").values == pytest.approx((0.8, 1.0, 1.2, 1.4, 1.6))
    assert parse_param("x=0.1:0.3").bounds == (0.1, 0.3)
    assert parse_param('robot.body.layout="grid","rigid"').values == ("grid", "rigid")
    assert parse_param("a.b=[0.1, 0.2],[0.3, 0.4]").values == ([0.1, 0.2], [0.3, 0.4])
    for bad, msg in (
        ("x", "no '='"),
        ("x=1:a", "not numbers"),
        ("x=2:1", "low < high"),
        ("x=0:1:2.5", "whole number"),
        ("x=1:2:3:4", "too many"),
    ):
        with pytest.raises(legsim.ConfigError, match=msg):
            parse_param(bad)


def test_unknown_parameter_paths_fail_before_any_run(tmp_path):
    from legsim.studies.sweep import check_path

    check_path("robot.legs.upper_length")
    check_path("control.joints.knee_3.kp")  # a per-joint override: a dict section
    check_path("gait.cpg.schedule")  # a list value
    check_path("gait.table.file")  # an optional section
    with pytest.raises(legsim.ConfigError, match="unknown field 'lenght' in robot.legs; valid fields: n_legs"):
        check_path("robot.legs.lenght")
    with pytest.raises(legsim.ConfigError, match=r"did you mean robot\.body\.spine\.stiffness\?"):
        check_path("body.spine.stiffness")
    with pytest.raises(legsim.ConfigError, match="is a section; name one of its fields"):
        check_path("robot.legs")
    r = CliRunner().invoke(
        app,
        ["sweep", "examples/paper_quadruped.toml", "--param", "gait.trott.frequency=1,2", "--out", str(tmp_path / "s")],
    )
    assert r.exit_code == 2 and "unknown field 'trott' in gait" in r.output
    assert not (tmp_path / "s" / "rows.jsonl").exists()


def test_sampling_grid_random_lhs():
    a, b = parse_param("a=1,2,3"), parse_param("b=0:1:2")
    grid = sample_points([a, b])
    assert len(grid) == 6 and grid[0] == {"a": 1, "b": 0.0} and grid[-1] == {"a": 3, "b": 1.0}
    c = parse_param("c=10:20")
    with pytest.raises(legsim.ConfigError, match="use --method random or lhs"):
        sample_points([c])
    with pytest.raises(legsim.ConfigError, match="needs --samples"):
        sample_points([c], "lhs")
    pts = sample_points([c, a], "lhs", samples=10, seed=3)
    assert pts == sample_points([c, a], "lhs", samples=10, seed=3)  # reproducible
    strata = sorted(int((p["c"] - 10) / 1.0) for p in pts)
    assert strata == list(range(10))  # Latin hypercube: one sample per tenth of the range
    rnd = sample_points([c], "random", samples=50, seed=1)
    assert all(10 <= p["c"] <= 20 for p in rnd) and len({p["c"] for p in rnd}) == 50
    assert point_id({"a": 1, "b": 2}) == point_id({"b": 2, "a": 1})
    from legsim.studies.sweep import resolve_params

    assert not resolve_params([parse_param("gait.trot.frequency=1:3")])[0].integer
    whole = sample_points(resolve_params([parse_param("robot.body.n_blocks=2:5")]), "random", samples=200, seed=0)
    assert {p["robot.body.n_blocks"] for p in whole} == {2, 3, 4, 5}
    assert all(isinstance(p["robot.body.n_blocks"], int) for p in whole)


def test_flatten_summary():
    flat = flatten_summary({"x": 1.0, "duty_factor": [0.5, 0.6], "joint_peak_torque_Nm": {"hip_1": 3.0}})
    assert flat == {"x": 1.0, "duty_factor_1": 0.5, "duty_factor_2": 0.6, "joint_peak_torque_Nm_hip_1": 3.0}


class CountingExecutor(LocalExecutor):
    """A local pool that counts submissions and can 'crash' after some results."""

    def __init__(self, workers, crash_after=None):
        super().__init__(workers)
        self.submitted = 0
        self.crash_after = crash_after

    def submit(self, fn, *args):
        self.submitted += 1
        return super().submit(fn, *args)

    def as_completed(self, handles):
        for k, h in enumerate(super().as_completed(handles)):
            if self.crash_after is not None and k == self.crash_after:
                raise KeyboardInterrupt("simulated crash")
            yield h


def comparable(df):
    return df.drop(columns=[c for c in TIMING_COLUMNS if c in df.columns]).reset_index(drop=True)


def test_sweep_table_failures_resume_and_crash(tmp_path):
    cfg = base_config()
    params = [parse_param("robot.body.spine.stiffness=-1,300,3000"), parse_param("gait.trot.frequency=1.8,2.2")]
    out = tmp_path / "sweep"
    with CountingExecutor(2, crash_after=2) as ex, pytest.raises(KeyboardInterrupt):
        run_sweep(cfg, params, out, executor=ex, progress=False)
    kept = pd.read_parquet(out / "results.parquet")
    assert len(kept) == 2  # the rows finished before the crash are on disk
    assert len((out / "rows.jsonl").read_text().splitlines()) == 2  # and in the journal, at once
    with CountingExecutor(2) as ex:
        df = run_sweep(cfg, params, out, executor=ex, progress=False)
        assert ex.submitted == 4  # only the points not yet done
    assert len(df) == 6 and df["point_index"].tolist() == list(range(6))
    bad = df[df["robot.body.spine.stiffness"] == -1]
    assert (bad["status"] == "invalid").all()
    assert bad["error"].str.contains("robot.body.spine.stiffness").all()
    assert bad["error"].str.contains("greater than or equal to 0").all()
    good = df[df["robot.body.spine.stiffness"] > 0]
    assert good["status"].isin(["ok", "fell"]).all() and good["distance_m"].notna().all()
    csv = pd.read_csv(out / "results.csv")
    assert list(csv.columns[:6]) == [
        "point_index",
        "point_id",
        "robot.body.spine.stiffness",
        "gait.trot.frequency",
        "status",
        "error",
    ]
    with CountingExecutor(1) as ex:
        again = run_sweep(cfg, params, out, executor=ex, progress=False)
        assert ex.submitted == 0  # resumed: nothing left to do
    pd.testing.assert_frame_equal(comparable(again), comparable(df))
    assert json.loads((out / "sweep.json").read_text())["points"] == 6


def test_same_results_for_any_executor_and_worker_count(tmp_path):
    from distributed import LocalCluster

    from legsim.studies.executors import DaskExecutor

    cfg = base_config()
    params = [parse_param("gait.trot.frequency=1.6:2.4:3")]
    frames = []
    for k, workers in enumerate((1, 2)):
        with LocalExecutor(workers) as ex:
            frames.append(run_sweep(cfg, params, tmp_path / f"local{k}", executor=ex, progress=False))
    # a Dask scheduler and two workers on loopback, driven through the command line
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        addr = cluster.scheduler_address
        r = subprocess.run(
            [
                sys.executable,
                "-m",
                "legsim.cli",
                "sweep",
                "examples/paper_quadruped.toml",
                "--param",
                "gait.trot.frequency=1.6:2.4:3",
                "--scheduler",
                addr,
                "--out",
                str(tmp_path / "dask"),
                *sum((["--set", s] for s in BASE), []),
            ],
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert r.returncode == 0, r.stderr
        assert "Dask scheduler" in r.stderr and "3 points: 3 ok" in r.stdout
        with DaskExecutor(addr) as ex:
            assert ex.workers == 2
    frames.append(pd.read_parquet(tmp_path / "dask" / "results.parquet"))
    for df in frames[1:]:
        pd.testing.assert_frame_equal(comparable(df), comparable(frames[0]))
    assert (frames[0]["status"] == "ok").all()


def test_batches_give_the_single_runs_bit_for_bit_and_keep_failures_apart(tmp_path):
    """Points in batches of 3 on a worker's 2 threads: the same table as one point per task,
    an invalid point is its own row, the rest of its batch runs."""
    cfg = base_config()
    params = [parse_param("robot.body.spine.stiffness=-1,300,3000"), parse_param("gait.trot.frequency=1.8,2.2")]
    with LocalExecutor(2) as ex:
        single = run_sweep(cfg, params, tmp_path / "single", executor=ex, progress=False)
        batched = run_sweep(cfg, params, tmp_path / "batched", executor=ex, progress=False, batch=3, threads=2)
    pd.testing.assert_frame_equal(comparable(batched), comparable(single))
    assert (batched[batched["robot.body.spine.stiffness"] == -1]["status"] == "invalid").all()
    assert batched[batched["robot.body.spine.stiffness"] > 0]["status"].isin(["ok", "fell"]).all()


def test_unreachable_scheduler_is_a_clear_error(tmp_path):
    r = CliRunner().invoke(
        app,
        [
            "sweep",
            "examples/paper_quadruped.toml",
            "--param",
            "gait.trot.frequency=1,2",
            "--scheduler",
            "tcp://127.0.0.1:9",
            "--out",
            str(tmp_path),
        ],
    )
    assert r.exit_code == 2 and "cannot reach the Dask scheduler" in r.output


def test_sweep_plot_line_and_heatmap(tmp_path):
    cfg = base_config()
    with LocalExecutor(2) as ex:
        run_sweep(
            cfg,
            [parse_param("gait.trot.frequency=1.8,2.2"), parse_param("robot.body.spine.stiffness=500,2000")],
            tmp_path / "two",
            executor=ex,
            progress=False,
            save_runs=True,
        )
    runs = sorted((tmp_path / "two" / "runs").iterdir())
    assert len(runs) == 4 and all((r / "result.npz").exists() and (r / "summary.json").exists() for r in runs)
    r = CliRunner().invoke(app, ["sweep-plot", str(tmp_path / "two"), "--metric", "distance_m"])
    assert r.exit_code == 0 and (tmp_path / "two" / "distance_m.png").exists()
    r = CliRunner().invoke(
        app,
        [
            "sweep-plot",
            str(tmp_path / "two"),
            "--metric",
            "distance_m",
            "--x",
            "gait.trot.frequency",
            "--out",
            str(tmp_path / "line.png"),
        ],
    )
    assert r.exit_code == 0 and (tmp_path / "line.png").exists()
    r = CliRunner().invoke(app, ["sweep-plot", str(tmp_path / "two"), "--metric", "distanse"])
    assert r.exit_code == 2 and "metrics in this sweep: " in r.output and "distance_m" in r.output
    from legsim.studies.sweep import plot_sweep

    line = plot_sweep(tmp_path / "two", "distance_m", x="gait.trot.frequency")
    curves = [c for c in line.axes[0].lines if c.get_linestyle() == "-"]
    assert len(curves) == 2 and all(len(c.get_xdata()) == 2 for c in curves)  # one per stiffness, no zig-zag
    with LocalExecutor(2) as ex:
        run_sweep(
            cfg,
            [parse_param("gait.trot.frequency=1.8,2.2"), parse_param("robot.body.spine.stiffness=-1,2000")],
            tmp_path / "bad",
            executor=ex,
            progress=False,
        )
    heat = plot_sweep(tmp_path / "bad", "distance_m")
    image = heat.axes[0].images[0].get_array()
    assert np.ma.getmaskarray(image).sum() == 2  # the failed runs are not painted
    assert "failed" in [t.get_text() for t in heat.axes[0].get_legend().get_texts()]


def test_optimize_resumes_and_writes_the_best_config(tmp_path):
    out = tmp_path / "opt"
    args = [
        "optimize",
        "examples/paper_quadruped.toml",
        "--param",
        "gait.trot.frequency=1.4:2.6",
        "--param",
        "robot.body.spine.stiffness=200:5000",
        "--objective",
        "minimize energy_per_distance_Jpm",
        "--constraint",
        "fell == false",
        "--constraint",
        "max_penetration_m < 0.002",
        "--workers",
        "2",
        "--out",
        str(out),
        *sum((["--set", s] for s in BASE), []),
    ]
    r = CliRunner().invoke(app, [*args, "--trials", "4"])
    assert r.exit_code == 0, r.output
    assert "4 trials" in r.output
    r = CliRunner().invoke(app, [*args, "--trials", "6"])
    assert r.exit_code == 0 and "6 trials" in r.output  # resumed from the SQLite study: 2 more
    import optuna

    study = optuna.load_study(study_name="legsim", storage=f"sqlite:///{out / 'study.db'}")
    assert len(study.trials) == 6
    points = [tuple(sorted(t.params.items())) for t in study.trials]
    assert len(set(points)) == 6  # the extension repeated none of the first trials
    r = CliRunner().invoke(app, [*args, "--trials", "7", "--set", "simulation.duration=1.5"])
    assert r.exit_code == 2 and "another optimisation" in r.output and "base configuration" in r.output
    best = legsim.load_config(out / "best.toml")
    assert best.gait.trot.frequency == pytest.approx(study.best_trial.params["gait.trot.frequency"])
    assert (out / "history.png").exists() and (out / "trials.csv").exists()
    assert (
        legsim.simulate(
            best.model_copy(update={"simulation": best.simulation.model_copy(update={"progress": False})})
        ).status
        == "ok"
    )


def test_optimize_constraints_and_names(tmp_path):
    from legsim.studies.optimize import optimize, parse_constraint, parse_objective

    cfg = base_config()
    with pytest.raises(legsim.ConfigError, match="valid names: distance_m"):
        parse_objective("minimize energy", cfg)
    with pytest.raises(legsim.ConfigError, match='write "minimize NAME"'):
        parse_objective("lower energy_per_distance_Jpm", cfg)
    with pytest.raises(legsim.ConfigError, match="unknown metric 'falls'"):
        parse_constraint("falls == false", cfg)
    impossible = parse_constraint("distance_m > 100", cfg)

    class Restarts(LocalExecutor):
        restarts = 0

        def restart(self):
            Restarts.restarts += 1
            return super().restart()

    with Restarts(1) as ex:
        st = optimize(
            cfg,
            [parse_param("gait.trot.frequency=1.5:2.5")],
            parse_objective("maximize distance_m", cfg),
            [impossible],
            trials=2,
            out=tmp_path,
            executor=ex,
        )
    assert Restarts.restarts == 0  # an unmet constraint is no lost worker: the pool is kept
    from optuna.trial import TrialState

    assert all(t.state == TrialState.FAIL for t in st.trials)
    assert "constraint 'distance_m > 100' not met" in st.trials[0].user_attrs["failed_because"]
    assert not (tmp_path / "best.toml").exists()


def test_a_constraint_may_be_an_expression_of_metrics():
    """``abs(lateral_drift_m) <= 1.0`` holds by the row's values; a missing or textual metric
    fails it, and a status inside an expression or an unknown name is refused when parsed."""
    from legsim.studies.optimize import parse_constraint

    cfg = base_config()
    drift = parse_constraint("abs(lateral_drift_m) <= 1.0", cfg)
    assert drift.holds({"lateral_drift_m": -0.9}) and not drift.holds({"lateral_drift_m": -1.1})
    assert not drift.holds({}) and not drift.holds({"lateral_drift_m": "n/a"})
    ratio = parse_constraint("distance_m / duration_s >= 0.2", cfg)
    assert ratio.holds({"distance_m": 2.1, "duration_s": 10.0})
    assert not ratio.holds({"distance_m": 1.9, "duration_s": 10.0})
    with pytest.raises(legsim.ConfigError, match="status is not a number"):
        parse_constraint("abs(status) == 1", cfg)
    with pytest.raises(legsim.ConfigError, match="unknown metric 'drift'"):
        parse_constraint("abs(drift) <= 1", cfg)
    with pytest.raises(legsim.ConfigError, match="only abs"):
        parse_constraint("exp(distance_m) <= 1", cfg)


def test_a_torn_last_journal_line_is_dropped_and_its_point_rerun(tmp_path):
    cfg = base_config()
    params = [parse_param("gait.trot.frequency=1.8,2.0,2.2")]
    out = tmp_path / "sweep"
    with CountingExecutor(2) as ex:
        run_sweep(cfg, params, out, executor=ex, progress=False)
    journal = out / "rows.jsonl"
    lines = journal.read_text().splitlines()
    journal.write_text("\n".join(lines[:2]) + "\n" + lines[2][: len(lines[2]) // 2])  # what a full disk leaves
    with CountingExecutor(2) as ex:
        df = run_sweep(cfg, params, out, executor=ex, progress=False)
        assert ex.submitted == 1  # only the torn point
    assert len(df) == 3 and df["status"].eq("ok").all()
    assert all(json.loads(line) for line in journal.read_text().splitlines())


def test_a_study_is_its_definition(tmp_path):
    """Another study into the same directory is refused, naming what differs; --overwrite replaces it."""
    out = tmp_path / "sweep"
    params = [parse_param("gait.trot.frequency=1.8,2.2")]
    with CountingExecutor(2) as ex:
        run_sweep(base_config(), params, out, executor=ex, progress=False)
        longer = legsim.load_config("examples/paper_quadruped.toml", [*BASE, "simulation.duration=1.5"])
        with pytest.raises(legsim.ConfigError, match="differs in the base configuration"):
            run_sweep(longer, params, out, executor=ex, progress=False)
        with pytest.raises(legsim.ConfigError, match="differs in params"):
            run_sweep(base_config(), [parse_param("gait.trot.frequency=1.6,2.4")], out, executor=ex, progress=False)
        before = ex.submitted
        df = run_sweep(longer, params, out, executor=ex, progress=False, overwrite=True)
        assert ex.submitted - before == 2
    assert df["duration_s"].tolist() == pytest.approx([1.5, 1.5])
    r = CliRunner().invoke(
        app,
        [
            "sweep",
            "examples/paper_quadruped.toml",
            "--param",
            "gait.trot.frequency=1.8,2.2",
            "--out",
            str(out),
            "--workers",
            "1",
            *sum((["--set", s] for s in BASE), []),
        ],
    )
    assert r.exit_code == 2 and "holds another study" in r.output and "--overwrite" in r.output


def die(marker, always, fn, *args):
    """In a worker: kill the process when it is asked for the 2.0 Hz point (once, or always)."""
    import os
    from pathlib import Path

    if args[1].get("gait.trot.frequency") == 2.0 and (always or not Path(marker).exists()):
        Path(marker).write_text("died")
        os._exit(1)
    return fn(*args)


class DyingExecutor(LocalExecutor):
    def __init__(self, workers, marker, always=False):
        super().__init__(workers)
        self.marker, self.always = str(marker), always

    def submit(self, fn, *args):
        return super().submit(die, self.marker, self.always, fn, *args)


def test_a_dead_worker_loses_no_point(tmp_path):
    """A worker killed mid-study: its point and the others the broken pool held are run again
    on a fresh pool; none becomes an error row."""
    cfg = base_config()
    params = [parse_param("gait.trot.frequency=1.8,1.9,2.0,2.1,2.2")]
    with DyingExecutor(2, tmp_path / "marker") as ex:
        df = run_sweep(cfg, params, tmp_path / "sweep", executor=ex, progress=False)
    assert (tmp_path / "marker").exists()  # a worker did die
    assert len(df) == 5 and df["status"].eq("ok").all(), df[["status", "error"]]


def test_a_point_that_always_kills_its_worker_is_lost_and_rerun_on_resume(tmp_path):
    cfg = base_config()
    params = [parse_param("gait.trot.frequency=1.8,2.0")]
    out = tmp_path / "sweep"
    with DyingExecutor(1, tmp_path / "marker", always=True) as ex:
        df = run_sweep(cfg, params, out, executor=ex, progress=False)
    row = df[df["gait.trot.frequency"] == 2.0].iloc[0]
    assert row["status"] == "error" and row["lost"] and "died 3 times" in row["error"]
    assert df[df["gait.trot.frequency"] == 1.8]["status"].eq("ok").all()
    with CountingExecutor(1) as ex:
        df = run_sweep(cfg, params, out, executor=ex, progress=False)
        assert ex.submitted == 1  # only the lost point
    assert df["status"].eq("ok").all()


def test_optimize_survives_a_dead_worker(tmp_path):
    """The trial whose worker died is failed and its point queued again; the study goes on."""
    from optuna.trial import TrialState

    from legsim.studies.optimize import optimize, parse_objective

    cfg = base_config()
    params = [parse_param("gait.trot.frequency=1.8,2.0,2.2")]
    with DyingExecutor(2, tmp_path / "marker") as ex:
        study = optimize(
            cfg,
            params,
            parse_objective("maximize distance_m", cfg),
            trials=4,
            out=tmp_path / "opt",
            executor=ex,
            seed=1,
        )
    assert (tmp_path / "marker").exists()
    assert not [t for t in study.trials if t.state == TrialState.RUNNING]
    died = [t for t in study.trials if "worker died" in t.user_attrs.get("failed_because", "")]
    retried = [t for t in study.trials if t.user_attrs.get("worker_lost")]
    assert died and len(retried) >= len([t for t in died if t.params["gait.trot.frequency"] == 2.0])
    assert sum(t.state == TrialState.COMPLETE for t in study.trials) >= 4


def test_optimize_whose_workers_always_die_stops_with_a_message(tmp_path):
    """Every trial kills its worker: the study stops after a bounded number of fresh pools
    (it looped without end when the pool broke at every submission) and keeps its trials."""
    from optuna.trial import TrialState

    from legsim.studies.optimize import optimize, parse_objective
    from legsim.studies.sweep import WORKER_ATTEMPTS

    cfg = base_config()
    with (
        DyingExecutor(1, tmp_path / "marker", always=True) as ex,
        pytest.raises(legsim.LegsimError, match="the workers died .* times in a row before any trial finished"),
    ):
        optimize(
            cfg,
            [parse_param("gait.trot.frequency=2.0")],
            parse_objective("maximize distance_m", cfg),
            trials=4,
            out=tmp_path / "opt",
            executor=ex,
            seed=1,
        )
    import optuna

    study = optuna.load_study(study_name="legsim", storage=f"sqlite:///{tmp_path / 'opt' / 'study.db'}")
    assert not [t for t in study.trials if t.state == TrialState.RUNNING]
    assert 0 < len(study.trials) <= 4 * WORKER_ATTEMPTS


def test_a_script_without_the_main_guard_gets_told(tmp_path):
    script = tmp_path / "study.py"
    script.write_text(
        "import legsim\n"
        f"cfg = legsim.load_config({str(legsim.__file__).replace('src/legsim/__init__.py', 'examples/paper_quadruped.toml')!r},"
        " ['simulation.duration=0.2', 'simulation.progress=false'])\n"
        "from legsim.studies.executors import LocalExecutor\n"
        "with LocalExecutor(1) as ex:\n"
        f"    df = legsim.run_sweep(cfg, [legsim.parse_param('gait.trot.frequency=1.8,2.2')], {str(tmp_path / 'out')!r},"
        " executor=ex, progress=False)\n"
        "print(df['error'].iloc[0])\n"
    )
    r = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert 'if __name__ == "__main__"' in r.stdout, (r.stdout, r.stderr[-2000:])


def test_pool_workers_exit_when_their_parent_is_killed(tmp_path):
    import os
    import signal
    import time

    script = tmp_path / "parent.py"
    script.write_text(
        "import os, sys, time\n"
        "from legsim.studies.executors import LocalExecutor\n"
        "if __name__ == '__main__':\n"
        "    ex = LocalExecutor(1)\n"
        "    print(ex.submit(os.getpid).result(), flush=True)\n"
        "    time.sleep(600)\n"
    )
    parent = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True)
    worker = int(parent.stdout.readline())
    os.kill(parent.pid, signal.SIGKILL)
    parent.wait()
    for _ in range(100):  # the worker's watch notices within about a second
        try:
            os.kill(worker, 0)
        except ProcessLookupError:
            return
        time.sleep(0.1)
    os.kill(worker, signal.SIGKILL)
    raise AssertionError("the pool worker outlived its killed parent")


def test_a_point_dask_gave_up_on_is_tried_again(tmp_path):
    """Dask raises KilledWorker once a task's workers died ``allowed-failures`` times (0 here: at
    the first death); the sweep waits for the nanny's new worker and runs the point again."""
    import cloudpickle
    import dask
    from distributed import LocalCluster

    from legsim.studies.executors import DaskExecutor

    class DyingDask(DaskExecutor):
        def submit(self, fn, *args):
            return super().submit(die, str(tmp_path / "marker"), False, fn, *args)

    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # (the workers cannot import the tests)
    try:
        with (
            dask.config.set({"distributed.scheduler.allowed-failures": 0}),
            LocalCluster(
                n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
            ) as cluster,
            DyingDask(cluster.scheduler_address) as ex,
        ):
            df = run_sweep(
                base_config(),
                [parse_param("gait.trot.frequency=1.8,2.0")],
                tmp_path / "sweep",
                executor=ex,
                progress=False,
            )
    finally:
        cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
    assert (tmp_path / "marker").exists()  # the worker did die
    assert df["status"].eq("ok").all(), df[["status", "error"]]
    assert df.set_index("gait.trot.frequency").loc[2.0, "attempts"] == 2


def test_objective_expressions_of_metrics():
    from legsim.studies.optimize import parse_objective

    cfg = base_config()
    obj = parse_objective("maximize distance_m - 5 * duty_factor_error - max(phase_lag_error, 0.1) / 2", cfg)
    row = {"distance_m": 1.5, "duty_factor_error": 0.02, "phase_lag_error": 0.3}
    assert obj.value(row) == pytest.approx(1.5 - 0.1 - 0.15)
    assert obj.value({"distance_m": 1.0}) is None  # a metric it uses is missing: the trial fails
    assert parse_objective("minimize abs(lateral_drift_m)", cfg).value({"lateral_drift_m": -0.2}) == 0.2
    for bad, message in [
        ("maximize distance_m ** 2", "use \\+ - \\* / only"),
        ("maximize __import__('os')", "only abs"),
        ("maximize distance_m +", "not an expression"),
        ("maximize distance_m + nosuch", "unknown metric 'nosuch'"),
        ("maximize distance_m * status", "status is not a number"),
        ("maximize 'a'", "is not a number"),
        ("maximize distance_m if fell else 0", "use metric names"),
    ]:
        with pytest.raises(legsim.ConfigError, match=message):
            parse_objective(bad, cfg)


def test_scenarios_run_every_trial_on_a_variant_too(tmp_path):
    """Each trial runs its point on the base and on each scenario; the scenario's metrics join the
    row as NAME_metric (the same run as a direct simulation of the variant), the objective and the
    constraints may name them, and a variant that fails fails the trial."""
    from optuna.trial import TrialState

    from legsim.studies.optimize import optimize, parse_constraint, parse_objective, parse_scenario

    cfg = base_config()
    coulomb = parse_scenario("coulomb=ground.soil.friction=0.5", cfg)
    assert coulomb.overrides == ("ground.soil.friction=0.5",)
    obj = parse_objective("maximize min(distance_m, coulomb_distance_m)", cfg, [coulomb])
    cons = [parse_constraint("coulomb_fell == false", cfg, [coulomb])]
    with LocalExecutor(1) as ex:
        study = optimize(
            cfg,
            [parse_param("gait.trot.frequency=1.8,2.2")],
            obj,
            cons,
            trials=2,
            out=tmp_path / "opt",
            executor=ex,
            seed=0,
            scenarios=[coulomb],
        )
    done = [t for t in study.trials if t.state == TrialState.COMPLETE]
    assert len(done) == 2
    for t in done:
        f = t.params["gait.trot.frequency"]
        paper = "examples/paper_quadruped.toml"
        base = legsim.simulate(legsim.load_config(paper, [*BASE, f"gait.trot.frequency={f}"])).summary
        variant = legsim.simulate(
            legsim.load_config(paper, [*BASE, f"gait.trot.frequency={f}", "ground.soil.friction=0.5"])
        ).summary
        assert t.value == min(base["distance_m"], variant["distance_m"])
    # a step the soil cannot be resolved with: the variant is "unresolved", and so is not a result
    broken = parse_scenario("bad=simulation.timestep=0.05;simulation.record_interval=0.05", cfg)
    with LocalExecutor(1) as ex:
        study = optimize(
            cfg,
            [parse_param("gait.trot.frequency=2.0")],
            parse_objective("maximize distance_m", cfg),
            trials=1,
            out=tmp_path / "bad",
            executor=ex,
            scenarios=[broken],
        )
    assert study.trials[0].state == TrialState.FAIL
    assert "too stiff for simulation.timestep" in study.trials[0].user_attrs["failed_because"]
    for bad, message in [
        ("Coulomb=ground.soil.friction=0.5", "NAME lowercase"),
        ("x=nosuch.field=1", "unknown field"),
        ("x=", "NAME lowercase"),
    ]:
        with pytest.raises(legsim.ConfigError, match=message):
            parse_scenario(bad, cfg)
    with pytest.raises(legsim.ConfigError, match="unknown metric 'coulomb_distance_m'"):
        parse_objective("maximize coulomb_distance_m", cfg)  # no such scenario


def test_a_spawned_process_knows_it_is_one():
    """The check that refuses to start workers inside a worker: false here (where the alias
    __mp_main__, once multiprocessing is loaded, is this process's own main module), true in a
    spawned process."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    from legsim.processes import in_spawned_process

    mp.get_context("spawn")
    assert not in_spawned_process()
    with ProcessPoolExecutor(1, mp_context=mp.get_context("spawn")) as pool:
        assert pool.submit(in_spawned_process).result(timeout=120)


def test_a_study_directory_is_locked_while_a_study_runs(tmp_path):
    """A second sweep (or optimisation) into a directory a study is running in is refused at once,
    naming the process, instead of running every point twice."""
    import os

    from legsim.rundir import study_lock

    out = tmp_path / "study"
    with study_lock(out):
        r = CliRunner().invoke(
            app,
            [
                "sweep",
                "examples/paper_quadruped.toml",
                "--param",
                "robot.body.spine.stiffness=1000,2000",
                "--set",
                "simulation.duration=0.05",
                "--out",
                str(out),
            ],
        )
        assert r.exit_code == 2, r.output
        assert f"another legsim study is running in this directory now (process {os.getpid()})" in r.output
        assert not (out / "rows.jsonl").exists()
    r = CliRunner().invoke(
        app,
        [
            "sweep",
            "examples/paper_quadruped.toml",
            "--param",
            "robot.body.spine.stiffness=1000,2000",
            "--set",
            "simulation.duration=0.05",
            "--workers",
            "1",
            "--out",
            str(out),
        ],
    )
    assert r.exit_code == 0, r.output  # released: the study runs


def test_workers_are_capped_at_the_cores():
    """--workers 64 on a 2-core machine starts 2 processes at most, and says so."""
    import os

    cores = len(os.sched_getaffinity(0))
    with LocalExecutor(64) as ex:
        assert ex.workers == cores and "64 asked for: one per core" in ex.describe()


@requires_mount
def test_a_full_disk_stops_a_sweep_with_every_finished_point_kept(small_disk):
    """A real 3 MB tmpfs: a sweep saving its runs there stops with exit 2 when the disk fills,
    naming the reason and how to resume; every journal row is whole and its run directory complete;
    the point whose files did not fit is not a row. With room, the same command resumes and ends
    with every point ok. A sweep started on a disk already full is exit 2 too, with nothing run."""
    disk, resize = small_disk
    example = str(Path(__file__).resolve().parents[1] / "examples" / "paper_quadruped.toml")
    values = ",".join(f"{f:.1f}" for f in np.arange(1.6, 2.55, 0.1))
    cmd = [
        sys.executable,
        "-m",
        "legsim.cli",
        "sweep",
        example,
        "--param",
        f"gait.trot.frequency={values}",
        "--set",
        "simulation.duration=1.0",
        "--save-runs",
        "--workers",
        "1",
        "--out",
        str(disk / "sw"),
    ]
    first = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert first.returncode == 2, first.stderr
    assert "No space left on device" in first.stderr and "rerun the same command to resume" in first.stderr
    assert "Traceback" not in first.stderr
    rows = [json.loads(line) for line in (disk / "sw" / "rows.jsonl").read_text().splitlines()]
    assert 1 <= len(rows) < 10 and all(r["status"] == "ok" for r in rows)
    for r in rows:
        legsim.Result.load(disk / "sw" / "runs" / r["point_id"])  # whole
    resize("50m")
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr
    df = pd.read_csv(disk / "sw" / "results.csv")
    assert len(df) == 10 and df["status"].eq("ok").all()
    full = disk / "filler"
    with pytest.raises(OSError), full.open("wb") as f:  # fill what is left
        while True:
            f.write(b"\0" * 65536)
            f.flush()
    cmd[-1] = str(disk / "sw2")
    late = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert late.returncode == 2 and "Traceback" not in late.stderr, late.stderr
    assert "No space left on device" in late.stderr


@pytest.mark.parametrize(
    "where, message",
    [
        ("journal", "rows.jsonl: No space left on device: the study stopped; 0 finished points are in the journal"),
        ("tables", "results.parquet: No space left on device: the results table was not rewritten"),
    ],
)
def test_a_journal_or_table_the_disk_refuses_stops_the_study_with_its_reason(tmp_path, monkeypatch, where, message):
    """The two other writes a sweep makes as it goes: a journal line (fsync'd) and the results
    tables. A refusal of either is an OutputError naming the file and the reason (exit 2 from the
    CLI), never a traceback or an error row."""
    import errno

    import legsim.studies.sweep as sweep

    def refuse(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    if where == "journal":
        monkeypatch.setattr(sweep.os, "fsync", refuse)
    else:
        monkeypatch.setattr(sweep, "atomic_path", refuse)
    with LocalExecutor(1) as ex, pytest.raises(legsim.OutputError, match=re.escape(message)):
        run_sweep(
            base_config(), [parse_param("gait.trot.frequency=1.8,2.0")], tmp_path / "sweep", executor=ex, progress=False
        )


STUDY_SCRIPTS = sorted((Path(__file__).resolve().parents[1] / "examples").glob("*.sh"))


@pytest.mark.parametrize("script", STUDY_SCRIPTS, ids=lambda p: p.name)
def test_every_study_script_shipped_runs_as_written(tmp_path, script):
    """Each study behind a preset (examples/*.sh) still runs as written, one trial of 0.2 s: its
    base file, fields, ranges, scenarios, objective and constraints are accepted (exit 0, or 4
    when that short trial is infeasible) and the trial is in trials.csv."""
    import os

    args = ["trot"] if script.name == "gait_presets.sh" else []
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"}
    out = tmp_path / "study"
    res = subprocess.run(
        ["sh", str(script), *args, "1", str(out), "--set", "simulation.duration=0.2"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert res.returncode in (0, 4), res.stdout + res.stderr
    assert "1 trials" in res.stdout, res.stdout + res.stderr
    assert len(pd.read_csv(out / "trials.csv")) == 1
