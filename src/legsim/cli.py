"""Command line: a thin layer over the public API (``legsim --help``)."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated, Optional

import typer

from legsim.errors import LegsimError, SimulationDiverged
from legsim.result import Status

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    help="legsim: multi-legged walking robots with a soil-mechanics foot-ground model, on MuJoCo.",
)


def _version(value: bool) -> None:
    if value:
        import importlib.metadata

        from legsim._version import __version__

        try:
            mujoco_version = importlib.metadata.version("mujoco")
        except importlib.metadata.PackageNotFoundError:
            mujoco_version = "not installed"
        typer.echo(f"legsim {__version__} (MuJoCo {mujoco_version})")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[
        Optional[bool],
        typer.Option("--version", callback=_version, is_eager=True, help="print legsim's and MuJoCo's versions"),
    ] = None,
) -> None:
    """legsim: multi-legged walking robots with a soil-mechanics foot-ground model, on MuJoCo."""


SetOption = Annotated[
    Optional[list[str]],
    typer.Option("--set", "-s", help="override a field: path.to.field=value (repeatable)"),
]


def load_config(path, overrides=()):
    """:func:`legsim.config.load_config`, imported when a command needs it (pydantic is not cheap)."""
    from legsim.config import load_config as load

    return load(path, overrides)


def _fail(err: Exception, code: int = 2) -> None:
    typer.echo(f"error: {err}", err=True)
    raise typer.Exit(code)


@app.command()
def run(
    config: Annotated[Path, typer.Argument(help="TOML configuration file")],
    set_: SetOption = None,
    out: Annotated[Path, typer.Option("--out", "-o", help="directory for the results")] = Path("out/run"),
    video: Annotated[bool, typer.Option("--video", help="also render DIR/video.mp4 at the end")] = False,
) -> None:
    """Simulate a configuration; write result.npz, summary.json and config.toml."""
    from legsim.physics.simulation import simulate
    from legsim.rundir import RunDirectory

    target = RunDirectory(out)
    try:
        cfg = load_config(config, set_ or [])
        target.check()  # before simulating
        with target:  # a second writer to the same directory fails now, not after its run
            result = simulate(cfg)
            target.commit(result.save)
    except LegsimError as err:
        _fail(err)
    s = result.summary
    what = (
        f"fell at t = {s['fell_at_s']:.2f} s, ran {s['duration_s']:.2f} s simulated"
        if s["fell"]
        else f"{s['status']} after {s['duration_s']:.2f} s simulated"
    )
    typer.echo(f"{cfg.name}: {what} ({s['wall_time_s']:.2f} s wall, {s['real_time_factor']:.2g}x real time)")
    typer.echo(
        f"  distance {s['distance_m']:.3f} m, mean speed {s['mean_forward_speed_mps']:.3f} m/s, "
        f"min body height {s['min_body_height_m']:.3f} m, max penetration "
        f"{s['max_penetration_m'] * 1e3:.3f} mm, peak torque {s['peak_joint_torque_Nm']:.1f} N m"
    )
    duty = ", ".join("-" if d is None else f"{d:.2f}" for d in s["duty_factor"])
    lag = ", ".join("-" if x is None else f"{x:.2f}" for x in s.get("phase_lag") or [])
    typer.echo(
        f"  duty factor per leg {duty}, stride frequency {s['stride_frequency_hz']:.2f} Hz, "
        f"phase lag after leg 1 {lag} cycle"
    )
    if s["fell"]:
        typer.echo(
            f"  fell {s['fall_direction']} at t = {s['fell_at_s']:.2f} s, after {s['distance_to_fall_m']:.3f} m; "
            "the run went on for fall.stop_after (its figures above include that)"
        )
    typer.echo(f"  results in {out}/")
    if video:
        from legsim.seeing.video import write_video

        try:
            path = write_video(result, out / "video.mp4")
        except LegsimError as err:
            _fail(err)
        typer.echo(f"  video {path}")
    if result.error is not None:
        typer.echo(f"error: {result.error}", err=True)
        raise typer.Exit(3)
    if result.status == Status.UNRESOLVED:
        typer.echo(f"error: {s['error']}", err=True)
        raise typer.Exit(5)
    if result.status == Status.ERROR:  # (a run that ended without an exception but is not a result)
        typer.echo(f"error: {s['error']}", err=True)
        raise typer.Exit(3)


@app.command()
def model(
    config: Annotated[Path, typer.Argument(help="TOML configuration file")],
    set_: SetOption = None,
    as_json: Annotated[bool, typer.Option("--json", help="print the summary as JSON")] = False,
    mjcf: Annotated[Optional[Path], typer.Option("--mjcf", help="write the model as MJCF XML")] = None,
) -> None:
    """Build the robot and describe it (masses, sizes), or export it as MJCF."""
    from legsim.robots.model import build_model, model_summary

    try:
        robot = build_model(load_config(config, set_ or []))
    except LegsimError as err:
        _fail(err)
    summary = model_summary(robot)
    if mjcf is not None:
        mjcf.parent.mkdir(parents=True, exist_ok=True)
        mjcf.write_text(robot.spec.to_xml())
        if not as_json:
            typer.echo(f"wrote {mjcf}")
    if as_json:
        typer.echo(json.dumps(summary, indent=2))
    elif mjcf is None:
        typer.echo(
            f"total mass {summary['total_mass_kg']:.4f} kg, nq={summary['nq']}, nv={summary['nv']}, nu={summary['nu']}"
        )
        for name, mass in summary["body_mass_kg"].items():
            typer.echo(f"  {name:14s} {mass:8.4f} kg")


@app.command()
def plot(
    directory: Annotated[Path, typer.Argument(help="a result directory written by `legsim run`")],
    fmt: Annotated[str, typer.Option("--format", "-f", help="png, svg or pdf")] = "png",
    out: Annotated[Optional[Path], typer.Option("--out", "-o", help="where to write (default DIR/plots)")] = None,
) -> None:
    """Draw the figures of a run: tracking, torques, forces, soil, trajectory, attitude, spine, gait."""
    from legsim.seeing.plots import plot_all, save_figures

    result = _load_result(directory)
    try:
        paths = save_figures(plot_all(result), out or directory / "plots", fmt)
    except LegsimError as err:
        _fail(err)
    for p in paths:
        typer.echo(f"wrote {p}")


@app.command()
def gait(
    pattern: Annotated[str, typer.Argument(help="walk, trot, pace, bound or gallop")],
    out: Annotated[Path, typer.Option("--out", "-o", help="table to write, .csv or .npz")],
    frequency: Annotated[Optional[float], typer.Option("--frequency", help="stride frequency, Hz")] = None,
    duty: Annotated[Optional[float], typer.Option("--duty", help="duty factor, 0..1")] = None,
    cycles: Annotated[int, typer.Option("--cycles", help="number of strides")] = 4,
    dt: Annotated[Optional[float], typer.Option("--dt", help="sample spacing, s (default record_interval)")] = None,
    steady: Annotated[
        bool, typer.Option("--steady", help="whole strides of the settled gait, to replay with repeat = true")
    ] = False,
    config: Annotated[Optional[Path], typer.Option("--config", "-c", help="robot and [gait.cpg] settings")] = None,
    set_: SetOption = None,
) -> None:
    """Write the joint tables of a CPG gait, to inspect, edit and replay with gait.type = "table"."""
    from legsim.gaits.cpg import cpg_table
    from legsim.gaits.tables import write_table

    overrides = [*(set_ or []), f'gait.cpg.pattern="{pattern}"']
    if frequency is not None:
        overrides.append(f"gait.cpg.frequency={frequency}")
    if duty is not None:
        overrides.append(f"gait.cpg.duty_factor={duty}")
    try:
        cfg = load_config(config, overrides)
        t, q, names = cpg_table(cfg, cycles, dt, steady)
        c = cfg.gait.cpg
        comment = (
            f"legsim gait {pattern}: {cycles} stride{'s' if cycles != 1 else ''} at {c.frequency} Hz, "
            f"{'settled' if steady else 'from t = 0 (ramp included)'}\n"
            "angles in rad, legsim convention (hip from the downward vertical, + = foot forward)"
        )
        path = write_table(out, names, t, q, comment)
    except LegsimError as err:
        _fail(err)
    typer.echo(f"wrote {path}: {t.size} rows, {t[-1]:.3f} s, columns time, {', '.join(names)}")
    repeat = " and gait.table.repeat = true" if steady else ""
    typer.echo(f'  replay it with gait.type = "table", gait.table.file = "{path.resolve()}"{repeat}')
    typer.echo(
        "  (table paths in a configuration are relative to that configuration file's directory; this one is absolute)"
    )


@app.command("video")
def video_cmd(
    directory: Annotated[Path, typer.Argument(help="a result directory written by `legsim run`")],
    out: Annotated[
        Optional[Path], typer.Option("--out", "-o", help="FILE.mp4 or FILE.gif (default DIR/video.mp4)")
    ] = None,
    fps: Annotated[float, typer.Option("--fps", min=1.0, max=240.0, help="frames per second")] = 30.0,
    speed: Annotated[
        float, typer.Option("--speed", min=1e-3, max=1e3, help="simulated seconds per second of video")
    ] = 1.0,
    width: Annotated[int, typer.Option("--width", min=16, max=7680, help="pixels")] = 640,
    height: Annotated[int, typer.Option("--height", min=16, max=4320, help="pixels")] = 480,
    groups: Annotated[
        Optional[str],
        typer.Option(
            "--groups", help="geom groups to draw, e.g. 0,1,2,3 (default: 0-2 and every group the robot's geoms use)"
        ),
    ] = None,
) -> None:
    """Render a run from its recorded states: tracking camera, force arrows, footprints by soil depth."""
    from legsim.rundir import check_output_file
    from legsim.seeing.video import record_video, write_video

    result = _load_result(directory)
    try:
        shown = None
        if groups is not None:
            try:
                shown = [int(g) for g in groups.split(",") if g.strip()]
            except ValueError:
                raise LegsimError(
                    f"--groups {groups!r}: give geom group numbers 0-5 separated by commas, e.g. 0,1,2,3"
                ) from None
        check_output_file(out or directory / "video.mp4")
        path = write_video(result, out or directory / "video.mp4", fps, speed, width, height, groups=shown)
        record_video(directory, path)  # (so that `legsim report` embeds this one)
    except LegsimError as err:
        _fail(err)
    except OSError as err:
        _fail(LegsimError(f"could not write the video: {err}"))
    typer.echo(f"wrote {path}")


@app.command()
def view(
    config: Annotated[Path, typer.Argument(help="TOML configuration file")],
    speed: Annotated[float, typer.Option("--speed", help="times real time")] = 1.0,
    set_: SetOption = None,
) -> None:
    """Run the simulation live in MuJoCo's interactive viewer (needs a display)."""
    from legsim.seeing.viewer import view as live

    try:
        result = live(load_config(config, set_ or []), speed)
    except LegsimError as err:
        _fail(err)
    typer.echo(f"{result.status} after {result.summary['duration_s']:.2f} s simulated")


@app.command()
def report(
    directory: Annotated[Path, typer.Argument(help="a result directory written by `legsim run`")],
    out: Annotated[Optional[Path], typer.Option("--out", "-o", help="HTML file (default DIR/report.html)")] = None,
    video: Annotated[bool, typer.Option("--video/--no-video", help="embed the video (rendered if missing)")] = True,
) -> None:
    """One self-contained HTML page: summary, config, plots, video and an interactive 3D replay."""
    from legsim.seeing.report import build_report

    _load_result(directory)
    try:
        path = build_report(directory, out, video)
    except LegsimError as err:
        _fail(err)
    typer.echo(f"wrote {path} ({path.stat().st_size / 1e6:.1f} MB): open it in a browser, no network needed")


def _load_result(directory: Path):
    from legsim.result import Result

    if not (directory / "result.npz").exists():
        _fail(LegsimError(f"{directory}: no result.npz here; run `legsim run CONFIG --out {directory}` first"))
    try:
        return Result.load(directory)
    except LegsimError as err:
        _fail(err)


@app.command()
def metrics(
    directories: Annotated[list[Path], typer.Argument(help="result directories written by `legsim run`")],
    as_json: Annotated[bool, typer.Option("--json", help="print the metrics as JSON")] = False,
) -> None:
    """Locomotion metrics of one or more runs, side by side (formulas: README, Metrics)."""
    from legsim.analysis.metrics import METRICS, metrics_of_result
    from legsim.result import format_value as _fmt

    results = {str(d): metrics_of_result(_load_result(d)) for d in directories}
    if as_json:
        from legsim.result import json_ready

        typer.echo(json.dumps(json_ready(results), indent=2))
        return
    names = list(results)
    width = max(12, *(len(n) for n in names))
    rows = [("status", "")] + [(k, METRICS[k][0]) for k in METRICS] + [("stride_frequency_hz", "Hz")]
    typer.echo(f"{'metric':32s} {'unit':5s} " + " ".join(f"{n:>{width}s}" for n in names))
    for key, unit in rows:
        typer.echo(f"{key:32s} {unit:5s} " + " ".join(f"{_fmt(results[n].get(key)):>{width}s}" for n in names))
    for key, unit in (("duty_factor", "-"), ("slip_m", "m"), ("hip_trajectory_error_m", "m")):
        for n in names:
            vals = results[n].get(key) or []
            typer.echo(f"{key:32s} {unit:5s} {n}: " + ", ".join(_fmt(v) for v in vals))
    for key, unit in (
        ("joint_peak_torque_Nm", "N m"),
        ("joint_rms_torque_Nm", "N m"),
        ("joint_peak_power_W", "W"),
        ("joint_rms_power_W", "W"),
    ):
        for n in names:
            vals = results[n].get(key) or {}
            typer.echo(f"{key:32s} {unit:5s} {n}: " + ", ".join(f"{j} {_fmt(v)}" for j, v in vals.items()))


@app.command()
def inverse(
    config: Annotated[Path, typer.Argument(help="TOML configuration file")],
    mode: Annotated[str, typer.Option("--mode", help="simulated (the simulated motion) or fixed-base")] = "simulated",
    out: Annotated[Path, typer.Option("--out", "-o", help="directory for inverse.npz, .csv, .png")] = Path(
        "out/inverse"
    ),
    set_: SetOption = None,
) -> None:
    """Joint torques and power a gait needs, from MuJoCo's inverse dynamics (actuator sizing)."""
    from legsim.analysis.inverse import inverse_dynamics

    if mode not in ("simulated", "fixed-base"):
        _fail(LegsimError(f"--mode {mode!r}: choose simulated or fixed-base"))
    try:
        cfg = load_config(config, set_ or [])
        from legsim.rundir import RunDirectory

        RunDirectory(out).check()  # before the run
        res = inverse_dynamics(cfg, mode)
    except SimulationDiverged as err:
        _fail(err, 3)
    except LegsimError as err:
        _fail(err)
    paths = res.save(out)
    typer.echo(f"inverse dynamics ({mode}), {res.time[-1]:.2f} s:")
    typer.echo(
        f"  {'joint':8s} {'peak |tau| N m':>15s} {'(one step)':>11s} {'RMS tau N m':>12s} {'peak |P| W':>11s} "
        f"{'RMS P W':>9s}"
    )
    for j, row in res.table().items():
        typer.echo(
            f"  {j:8s} {row['peak_torque_Nm']:15.2f} {row['peak_step_torque_Nm']:11.2f} "
            f"{row['rms_torque_Nm']:12.2f} {row['peak_power_W']:11.2f} {row['rms_power_W']:9.2f}"
        )
    typer.echo("  (peak |tau|: of the 2 ms block means, as the run's peak_joint_torque_Nm; one step: of single steps)")
    typer.echo("  wrote " + ", ".join(str(p) for p in paths))


@app.command()
def tune(
    config: Annotated[Path, typer.Argument(help="TOML configuration file to start from")],
    out: Annotated[Path, typer.Option("--out", "-o", help="tuned configuration to write")] = Path("out/tuned.toml"),
    bandwidth: Annotated[float, typer.Option("--bandwidth", help="design bandwidth, Hz")] = 10.0,
    damping: Annotated[float, typer.Option("--damping", help="design damping ratio")] = 1.0,
    max_error: Annotated[float, typer.Option("--max-error", help="allowed static error under load, rad")] = 0.05,
    evaluations: Annotated[int, typer.Option("--evaluations", help="simulation budget of the refinement")] = 40,
    set_: SetOption = None,
) -> None:
    """Tune the hip and knee PD gains: a design from MuJoCo's linearisation, refined by simulation."""
    from legsim.analysis.tune import tune as run_tune
    from legsim.config import config_to_toml

    def show(ev, i):
        track = "-" if ev.tracking_rms_rad is None else f"{ev.tracking_rms_rad:.4f}"
        label = {1: "given", 2: "design"}.get(i, "refine")
        typer.echo(
            f"  {i:3d} {label:7s} kp/kd hip {ev.gains[0]:8.1f} {ev.gains[1]:6.2f}  knee {ev.gains[2]:8.1f} "
            f"{ev.gains[3]:6.2f}  {ev.status:8s} tracking {track} rad  cost {ev.cost:.3f}",
            err=True,
        )

    try:
        cfg = load_config(config, set_ or [])
        from legsim.rundir import check_output_file

        check_output_file(out)  # before the runs, not after them
        typer.echo(
            f"tuning {config}: linearising about the posture, then up to {evaluations} runs "
            f"of {cfg.simulation.duration:g} s",
            err=True,
        )
        res = run_tune(cfg, bandwidth, damping, max_error, evaluations, progress=show)
    except LegsimError as err:
        _fail(err)
    p = res.plant
    typer.echo("linearisation (per joint): inertia [kg m^2] " + ", ".join(f"{v:.4f}" for v in p.inertia))
    typer.echo("  holding torque [N m] " + ", ".join(f"{v:.1f}" for v in p.hold_torque))

    def line(label, ev):
        e = "-" if ev.energy_per_distance_Jpm is None else f"{ev.energy_per_distance_Jpm:.1f}"
        t = "-" if ev.tracking_rms_rad is None else f"{ev.tracking_rms_rad:.4f}"
        fell = f"fell at {ev.fell_at_s:.2f} s" if ev.status != Status.OK else "walks"
        typer.echo(
            f"  {label:8s} hip kp {ev.gains[0]:8.1f} kd {ev.gains[1]:6.2f}  knee kp {ev.gains[2]:8.1f} "
            f"kd {ev.gains[3]:6.2f}  tracking {t} rad  E_av {e} J/m  {ev.distance_m:.2f} m  {fell}"
        )

    typer.echo("result:")
    line("before", res.before)
    line("design", res.design)
    line("tuned", res.best)
    assert res.config is not None  # (tune_gains returns the tuned configuration)
    tuned = res.config.model_copy(update={"name": f"{cfg.name} (tuned)"})
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp")
    tmp.write_text(config_to_toml(tuned))
    tmp.replace(out)
    typer.echo(f"wrote {out}: run it with `legsim run {out}`")
    if res.best.status != Status.OK:
        typer.echo("warning: no candidate walked the whole run; try --evaluations or a different --bandwidth", err=True)
        raise typer.Exit(4)


ParamOption = Annotated[
    list[str],
    typer.Option("--param", "-p", help="PATH=a,b,c | PATH=lo:hi:n | PATH=lo:hi (repeatable)"),
]
WorkersOption = Annotated[
    Optional[int], typer.Option("--workers", "-w", min=1, help="local worker processes (default: all cores)")
]
SchedulerOption = Annotated[
    Optional[str], typer.Option("--scheduler", help="Dask scheduler address, e.g. tcp://10.0.0.5:8786")
]


@app.command()
def sweep(
    config: Annotated[Path, typer.Argument(help="base TOML configuration")],
    param: ParamOption,
    method: Annotated[str, typer.Option("--method", help="grid, random or lhs")] = "grid",
    samples: Annotated[Optional[int], typer.Option("--samples", "-n", help="points for random / lhs")] = None,
    seed: Annotated[int, typer.Option("--seed", help="seed of random / lhs sampling")] = 0,
    workers: WorkersOption = None,
    scheduler: SchedulerOption = None,
    out: Annotated[Path, typer.Option("--out", "-o", help="study directory")] = Path("out/sweep"),
    save_runs: Annotated[bool, typer.Option("--save-runs", help="also keep every run's files in OUT/runs/")] = False,
    overwrite: Annotated[bool, typer.Option("--overwrite", help="replace a different study found in OUT")] = False,
    batch: Annotated[int, typer.Option("--batch", min=1, help="points per worker task, run on its threads")] = 1,
    threads: Annotated[int, typer.Option("--threads", min=1, help="simulations a worker runs at once")] = 2,
    set_: SetOption = None,
) -> None:
    """Run a parameter sweep; results.parquet / results.csv grow as runs finish (resumable)."""
    from legsim.studies.executors import make_executor
    from legsim.studies.sweep import parse_param, resolve_params, run_sweep

    try:
        cfg = load_config(config, set_ or [])
        params = resolve_params([parse_param(p) for p in param])
        with make_executor(workers, scheduler) as ex:
            typer.echo(f"sweep of {config} on {ex.describe()} into {out}/", err=True)
            df = run_sweep(
                cfg,
                params,
                out,
                method,
                samples,
                seed,
                ex,
                save_runs,
                batch=batch,
                threads=threads,
                overwrite=overwrite,
            )
    except LegsimError as err:
        _fail(err)
    counts = df["status"].value_counts().to_dict() if len(df) else {}
    typer.echo(f"{len(df)} points: " + ", ".join(f"{v} {k}" for k, v in sorted(counts.items())))
    typer.echo(f"  results in {out}/results.parquet and {out}/results.csv")


@app.command()
def optimize(
    config: Annotated[Path, typer.Argument(help="base TOML configuration")],
    param: ParamOption,
    objective: Annotated[str, typer.Option("--objective", help='"minimize NAME" or "maximize NAME"')],
    constraint: Annotated[
        Optional[list[str]], typer.Option("--constraint", help='"NAME OP VALUE", e.g. "fell == false" (repeatable)')
    ] = None,
    scenario: Annotated[
        Optional[list[str]],
        typer.Option(
            "--scenario", help='"NAME=path=value;..." every trial also runs; its metrics are NAME_metric (repeatable)'
        ),
    ] = None,
    trials: Annotated[int, typer.Option("--trials", "-n", min=1, help="total trials in the study")] = 50,
    sampler: Annotated[str, typer.Option("--sampler", help="tpe or cmaes")] = "tpe",
    storage: Annotated[
        Optional[str], typer.Option("--storage", help="Optuna storage URL (default sqlite in OUT)")
    ] = None,
    study: Annotated[str, typer.Option("--study", help="study name in the storage")] = "legsim",
    seed: Annotated[int, typer.Option("--seed", help="sampler seed")] = 0,
    workers: WorkersOption = None,
    scheduler: SchedulerOption = None,
    out: Annotated[Path, typer.Option("--out", "-o", help="directory: study.db, best.toml, history.png")] = Path(
        "out/optimize"
    ),
    set_: SetOption = None,
) -> None:
    """Optimise configuration fields with Optuna; resumable; writes the best config and a history plot."""
    from legsim.studies.executors import make_executor
    from legsim.studies.optimize import optimize as run_optimize
    from legsim.studies.optimize import parse_constraint, parse_objective, parse_scenario
    from legsim.studies.sweep import parse_param, resolve_params

    def show(number, row, reason):
        value = obj.value(row)
        shown = "-" if value is None else f"{value:.5g}" if isinstance(value, float) else str(value)
        why = "" if reason is None else f"  (not counted: {reason})"
        typer.echo(f"  trial {number:4d} {row.get('status', '?'):8s} {obj.name} = {shown}{why}", err=True)

    try:
        cfg = load_config(config, set_ or [])
        params = resolve_params([parse_param(p) for p in param])
        scenarios = [parse_scenario(sc, cfg) for sc in scenario or []]
        obj = parse_objective(objective, cfg, scenarios)
        cons = [parse_constraint(c, cfg, scenarios) for c in constraint or []]
        with make_executor(workers, scheduler) as ex:
            typer.echo(
                f"optimising {obj.direction} {obj.name} over {', '.join(p.path for p in params)} on {ex.describe()}",
                err=True,
            )
            st = run_optimize(cfg, params, obj, cons, trials, out, storage, study, sampler, seed, ex, show, scenarios)
    except LegsimError as err:
        _fail(err)
    from optuna.trial import TrialState

    complete = [t for t in st.trials if t.state == TrialState.COMPLETE]
    typer.echo(f"{len(st.trials)} trials, {len(complete)} feasible")
    if complete:
        b = st.best_trial
        typer.echo(
            f"  best: trial {b.number}, {obj.name} = {b.value:.6g} with "
            + ", ".join(f"{k} = {v:.6g}" if isinstance(v, float) else f"{k} = {v}" for k, v in b.params.items())
        )
        typer.echo(
            f"  wrote {out}/best.toml (run it with `legsim run {out}/best.toml`), {out}/history.png, {out}/trials.csv"
        )
    else:
        typer.echo("  no feasible trial yet: relax a constraint or widen the ranges", err=True)
        raise typer.Exit(4)


@app.command()
def soiltest(
    config: Annotated[Optional[Path], typer.Argument(help="TOML configuration file (default: the defaults)")] = None,
    test: Annotated[
        str,
        typer.Option(
            "--test",
            "-t",
            help="plate (pressure-sinkage), shear, intrusion (a plate "
            "pressed down), drop (a plate dropped on the soil), or "
            "drawbar (the robot pulled until it slips)",
        ),
    ] = "plate",
    set_: SetOption = None,
    out: Annotated[Path, typer.Option("--out", "-o", help="directory for TEST.csv, TEST.json, TEST.png")] = Path(
        "out/soiltest"
    ),
    max_pressure: Annotated[float, typer.Option(help="plate, intrusion: the loading's peak, Pa", min=1e-9)] = 100e3,
    width: Annotated[
        Optional[list[float]],
        typer.Option(
            "--width",
            help="plate: a plate's b (a disc's radius), m (repeatable; default the foot and twice it)",
            min=1e-9,
        ),
    ] = None,
    normal_pressure: Annotated[
        Optional[list[float]],
        typer.Option(
            "--normal-pressure", help="shear: a normal pressure, Pa (repeatable; default 25e3 and 50e3)", min=1e-9
        ),
    ] = None,
    max_displacement: Annotated[float, typer.Option(help="shear: largest displacement, m", min=1e-9)] = 0.1,
    mass: Annotated[float, typer.Option(help="drop: the plate's mass, kg", min=1e-9)] = 2.0,
    impact_velocity: Annotated[
        Optional[float],
        typer.Option(help="drop: speed at impact, m/s (default hunt_crossley's impact_velocity, else 0.5)", min=1e-9),
    ] = None,
    rate: Annotated[float, typer.Option(help="drawbar: growth of the load, N/s", min=1e-9)] = 20.0,
    hitch_height: Annotated[float, typer.Option(help="drawbar: height of the load's line, m")] = 0.0,
) -> None:
    """Terramechanics tests on the configuration's soil; each CSV is what `legsim soilfit` reads."""
    from legsim.analysis import soiltest as st
    from legsim.rundir import check_directory

    if test not in st.TESTS:
        _fail(LegsimError(f"--test {test!r}: choose one of {', '.join(st.TESTS)}"))
    try:
        cfg = load_config(config, set_ or [])
        check_directory(out)  # (the tests of one soil may share a directory: each writes its own files)
        if test == "plate":
            res = st.plate_sinkage(cfg, max_pressure, widths=width or None)
        elif test == "shear":
            res = st.shear_test(cfg, normal_pressure or (25e3, 50e3), max_displacement)
        elif test == "intrusion":
            res = st.intrusion_test(cfg, max_pressure)
        elif test == "drop":
            res = st.drop_test(cfg, mass, impact_velocity)
        else:
            res = st.drawbar_pull(cfg, rate, hitch_height=hitch_height)
        paths = res.save(out)
    except LegsimError as err:
        _fail(err)
    except ValueError as err:  # (a soil that carries no such pressure)
        _fail(LegsimError(f"{test} test: {err}"))
    typer.echo(f"{test} test on the {res.summary['law']} law:")
    for key, value in res.summary.items():
        if key != "law":
            typer.echo(f"  {key:36s} {value:.6g}" if isinstance(value, float) else f"  {key:36s} {value}")
    typer.echo("  wrote " + ", ".join(str(p) for p in paths))


@app.command()
def soilfit(
    kind: Annotated[
        str,
        typer.Argument(
            help="plate (Bekker k_c, k_phi, n), shear (Janosi-Hanamoto c, phi, K), "
            "intrusion (RFT zeta) or drop (Hunt-Crossley k, n, e)"
        ),
    ],
    data: Annotated[Path, typer.Argument(help="CSV of the measurements (columns: see legsim soilfit --help)")],
    out: Annotated[Path, typer.Option("--out", "-o", help="directory for soil.toml, fit.json, fit.png")] = Path(
        "out/soilfit"
    ),
    area: Annotated[Optional[float], typer.Option(help="intrusion: the plate's area, m^2")] = None,
) -> None:
    """Soil constants from measurements: a [ground.soil] table (soil.toml), fit.json and a plot.

    Columns (a header row, any order, other columns ignored): plate: width_m, sinkage_m, pressure_pa
    (two or more plate sizes; branch, if given, keeps its 0 rows); shear: normal_pressure_pa,
    shear_displacement_m, shear_stress_pa (two or more pressures); intrusion: depth_m, force_n;
    drop: time_s, penetration_m, force_n. `legsim soiltest` writes these formats.
    """
    from legsim.analysis import soilfit as sf
    from legsim.rundir import check_directory

    try:
        check_directory(out)
        res = sf.fit(kind, data, area)
        paths = res.save(out)
    except LegsimError as err:
        _fail(err)
    typer.echo(
        f"{kind} fit ({res.law} law), {res.points} points, rms residual {res.rms_residual:.4g} {res.residual_unit}:"
    )
    for key, value in res.values.items():
        se = res.errors.get(key)
        typer.echo(f"  {key:20s} {value:.6g}" + ("" if se is None else f" +- {se:.2g}"))
    for note in res.notes:
        typer.echo(f"  note: {note}")
    typer.echo("  wrote " + ", ".join(str(p) for p in paths))


@app.command()
def validate(
    out: Annotated[
        Path, typer.Option("--out", "-o", help="directory for validation.html, validation.json and the runs")
    ] = Path("out/validation"),
    quick: Annotated[bool, typer.Option("--quick", help="shorter runs, no sweeps (about half a minute)")] = False,
) -> None:
    """Check the physics from the saved files of real runs: conservation, the soil laws, closed forms,
    motion, numerics and an independent rigid-body library. Exit 0 only if every case passes."""
    from legsim.analysis import validation as va
    from legsim.rundir import check_directory

    try:
        check_directory(out)
    except LegsimError as err:
        _fail(err)

    def show(c):
        verdict = {True: "pass", False: "FAIL", None: "skip"}[c.passed]
        typer.echo(f"  {verdict:4s} {c.name:48s} {c.measured:10.3g} (<= {c.tolerance:.3g} {c.unit})", err=True)

    typer.echo(f"validating legsim{' (quick)' if quick else ''}: runs into {out}/runs", err=True)
    cases = va.validate(out, quick=quick, progress=show)
    json_path, html_path = va.write_report(cases, out, quick)
    failed = [c.name for c in cases if c.passed is False]
    skipped = [c.name for c in cases if c.passed is None]
    typer.echo(
        f"{len(cases) - len(failed) - len(skipped)} of {len(cases)} cases passed"
        + (f", {len(skipped)} skipped ({', '.join(skipped)})" if skipped else "")
        + (f"; FAILED: {', '.join(failed)}" if failed else "")
    )
    typer.echo(f"  wrote {html_path}, {json_path}")
    if failed:
        raise typer.Exit(1)


@app.command("sweep-plot")
def sweep_plot(
    directory: Annotated[Path, typer.Argument(help="a study directory written by `legsim sweep`")],
    metric: Annotated[str, typer.Option("--metric", "-m", help="column to plot, e.g. distance_m")],
    x: Annotated[Optional[str], typer.Option("--x", help="swept parameter on the x axis")] = None,
    y: Annotated[Optional[str], typer.Option("--y", help="second parameter: a heatmap")] = None,
    out: Annotated[Optional[Path], typer.Option("--out", "-o", help="image file (default DIR/<metric>.png)")] = None,
) -> None:
    """A metric against one swept parameter, or a heatmap over two."""
    from legsim.studies.sweep import plot_sweep

    try:
        fig = plot_sweep(directory, metric, x, y)
    except LegsimError as err:
        _fail(err)
    path = out or directory / f"{metric}.png"
    fig.savefig(path, dpi=110)
    typer.echo(f"wrote {path}")


@app.command("config")
def show_config(
    config: Annotated[Optional[Path], typer.Argument(help="TOML configuration file (default: none)")] = None,
    set_: SetOption = None,
) -> None:
    """Print the resolved configuration (every field, defaults included) as TOML."""
    from legsim.config import config_to_toml

    try:
        typer.echo(config_to_toml(load_config(config, set_ or [])), nl=False)
    except LegsimError as err:
        _fail(err)


@app.command()
def warmup() -> None:
    """Compile (or load from the cache) every compiled kernel now, so that the first run starts at once.

    `make setup` runs it; after an upgrade or an edit of a kernel module the next run would do it.
    """
    import time

    from legsim.config import load_config as load
    from legsim.physics.simulation import simulate

    t0 = time.perf_counter()
    base = ["simulation.progress=false", "simulation.duration=0.01"]
    cases: tuple[list[str], ...] = (
        [],
        ["gait.type=cpg", "gait.cpg.feedback=true"],
        ["ground.terrain.type='slope'"],
        ["ground.soil.preset=clay"],
        ["simulation.ground=false"],
    )
    for over in cases:
        simulate(load(None, [*base, *over]))
    typer.echo(f"legsim's kernels are ready ({time.perf_counter() - t0:.1f} s)")


def main() -> None:
    """Entry point of the ``legsim`` command."""
    try:
        app()
    except LegsimError as err:  # pragma: no cover - commands catch their own
        typer.echo(f"error: {err}", err=True)
        sys.exit(2)


if __name__ == "__main__":
    main()
