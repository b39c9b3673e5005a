"""Hostile inputs, generated: every config field, --set value and gait table either works or
is refused with legsim's own error (a message, exit 2), never another exception."""

import typing

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pydantic import BaseModel
from typer.testing import CliRunner

import legsim
from legsim.cli import app
from legsim.config import Config

# derandomize: the same 150 examples on every run, so that CI cannot fail on a draw another run
# did not make (set derandomize=False locally to explore further)
FUZZ = settings(
    max_examples=150, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture]
)


def leaf_paths(model: type[BaseModel], prefix: str = "") -> list[str]:
    """Every scalar field path of the configuration (sections walked, dicts and tables left out)."""
    out = []
    for name, field in model.model_fields.items():
        path = f"{prefix}{name}"
        ann = field.annotation
        sub = [a for a in typing.get_args(ann) if isinstance(a, type) and issubclass(a, BaseModel)]
        if isinstance(ann, type) and issubclass(ann, BaseModel):
            out += leaf_paths(ann, path + ".")
        elif sub:
            out += leaf_paths(sub[0], path + ".")
        elif typing.get_origin(ann) is not dict:
            out.append(path)
    return out


PATHS = [p for p in leaf_paths(Config) if p != "base_dir"]
VALUES = st.one_of(
    st.sampled_from(
        [
            "inf",
            "-inf",
            "nan",
            "1e300",
            "-1e300",
            "0",
            "-1",
            "1e-300",
            "true",
            '"x"',
            "[]",
            "[1, 2, 3]",
            "[nan, 1]",
            "{}",
            '"../../etc/passwd"',
            "1e9",
            "-0.0",
        ]
    ),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-(10**12), 10**12).map(str),
    st.text(max_size=8).map(lambda s: '"' + s.replace("\\", "").replace('"', "") + '"'),
)


@FUZZ
@given(path=st.sampled_from(PATHS), value=VALUES)
def test_any_set_value_loads_or_is_a_config_error(path, value):
    try:
        cfg = legsim.load_config("examples/paper_quadruped.toml", [f"{path}={value}"])
    except legsim.ConfigError as e:
        assert path.split(".")[0] in str(e) or "override" in str(e) or "invalid" in str(e)
        return
    try:
        legsim.build_model(cfg)
    except (legsim.ConfigError, legsim.ModelError):
        pass


@settings(max_examples=25, deadline=None)
@given(
    path=st.sampled_from([p for p in PATHS if p.startswith(("gait.", "ground.", "control.", "robot."))]),
    value=st.sampled_from(["1e300", "1e-300", "0", "1e9", "1e-9", "-1"]),
)
def test_extreme_finite_values_never_run_to_a_wrong_ok(path, value):
    """Loaded and run for 50 ms: a status legsim knows, and "ok" only with finite signals."""
    try:
        cfg = legsim.load_config(
            "examples/paper_quadruped.toml",
            [f"{path}={value}", "simulation.duration=0.05", "simulation.progress=false"],
        )
        r = legsim.simulate(cfg)
    except legsim.LegsimError:
        return
    assert r.status in tuple(legsim.result.Status)
    if r.status in ("ok", "fell"):
        for name in ("com_pos", "joint_angle", "foot_force", "joint_torque"):
            assert np.isfinite(r.signals[name]).all(), (path, value, name)


ROW = st.lists(
    st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr), st.text(max_size=4)), min_size=0, max_size=5
).map(",".join)


@FUZZ
@given(
    header=st.lists(st.sampled_from(["time", "hip_1", "knee_1", "hip_2", "x", ""]), min_size=0, max_size=5),
    rows=st.lists(ROW, max_size=5),
)
def test_any_gait_table_works_or_is_a_gait_table_error(tmp_path_factory, header, rows):
    f = tmp_path_factory.mktemp("table") / "t.csv"
    f.write_text("\n".join([",".join(header), *rows]) + "\n")
    cfg = legsim.load_config(
        "examples/paper_quadruped.toml", ["gait.type=table", f'gait.table.file="{f}"', "gait.table.copy_legs={}"]
    )
    names = tuple(f"{j}_{i}" for i in range(1, 5) for j in ("hip", "knee"))
    try:
        gait = legsim.make_gait(cfg, names)
        q, dq = gait.reference(np.linspace(0, 1, 5))
        assert np.isfinite(q).all() and np.isfinite(dq).all()
    except (legsim.GaitTableError, legsim.ConfigError):
        pass


HOSTILE = [
    (["run", "examples/paper_quadruped.toml", "--set", "simulation.duration=inf"], "finite"),
    (["run", "examples/paper_quadruped.toml", "--set", "gait.trot.frequency=inf"], "finite"),
    (["run", "examples/paper_quadruped.toml", "--set", "simulation.timestep=1e-300"], "timestep"),
    (
        [
            "run",
            "examples/paper_quadruped.toml",
            "--set",
            "simulation.record_interval=0.3",
            "--set",
            "simulation.duration=1",
        ],
        "whole number of record_interval",
    ),
    (["run", "tests"], "tests is a directory"),
    (["run", "BINARY"], "not a text file"),
    (
        ["sweep", "examples/paper_quadruped.toml", "--param", "gait.trot.frequency=1:2:1000000000"],
        "more than a study may have",
    ),
    (
        [
            "optimize",
            "examples/paper_quadruped.toml",
            "--param",
            "gait.trot.frequency=1:2",
            "--objective",
            "maximize status",
        ],
        "status is not a number",
    ),
    (["metrics", "tests"], "no result.npz"),
    (["sweep", "examples/paper_quadruped.toml", "--param", "gait.trot.frequency=1,2", "--workers", "-3"], "--workers"),
    (
        [
            "sweep",
            "examples/paper_quadruped.toml",
            "--param",
            "gait.trot.frequency=1,2",
            "--param",
            "gait.trot.frequency=3,4",
        ],
        "given 2 times",
    ),
    (
        [
            "optimize",
            "examples/paper_quadruped.toml",
            "--param",
            "gait.trot.frequency=1:2",
            "--objective",
            "minimize distance_m",
            "--storage",
            "bogus://x",
        ],
        "cannot open the study",
    ),
    (["run", "examples/paper_quadruped.toml", "--set", "nosuch.field=1"], "unknown field"),
    (["run", "examples/paper_quadruped.toml", "--set", "gait.trot.frequency"], "must look like path.to.field=value"),
    (["inverse", "examples/paper_quadruped.toml", "--mode", "bogus"], "choose simulated or fixed-base"),
    (["video", "tests"], "no result.npz"),
    (["video", "RUN", "--out", "/proc/legsim.mp4"], "cannot write under /proc"),
    (["video", "RUN", "--width", "161", "--height", "120"], "even width and height"),
    (["video", "RUN", "--width", "0"], "--width"),
    (["metrics", "CORRUPT"], "the result files are damaged"),
    (["metrics", "EMPTY"], "the result files are damaged"),
    (["report", "NOSUMMARY"], "summary.json is missing"),
    (["plot", "BADSUMMARY"], "the result files are damaged"),
    (["run", "examples/paper_quadruped.toml", "--out", "AFILE"], "this is a file, not a directory"),
    (["run", "examples/paper_quadruped.toml", "--out", "/proc/legsim"], "cannot write under /proc"),
    (["inverse", "examples/paper_quadruped.toml", "--out", "AFILE"], "this is a file, not a directory"),
    (["tune", "examples/paper_quadruped_looptune.toml", "--out", "tests"], "this is a directory"),
    (
        ["sweep", "examples/paper_quadruped.toml", "--param", "gait.trot.frequency=1,2", "--out", "AFILE"],
        "this is a file, not a directory",
    ),
    (
        [
            "optimize",
            "examples/paper_quadruped.toml",
            "--param",
            "gait.trot.frequency=1:2",
            "--objective",
            "maximize distance_m",
            "--out",
            "AFILE",
        ],
        "this is a file, not a directory",
    ),
    (
        [
            "optimize",
            "examples/paper_quadruped.toml",
            "--param",
            "gait.trot.frequency=1:2",
            "--objective",
            "maximize distance_m",
            "--trials",
            "0",
        ],
        "--trials",
    ),
    (
        [
            "optimize",
            "examples/paper_quadruped.toml",
            "--param",
            "gait.trot.frequency=1:2",
            "--objective",
            "maximize distance_m",
            "--constraint",
            "fell ==== 0",
        ],
        "is not a value",
    ),
    (["sweep", "examples/paper_quadruped.toml", "--param", "gait.trot.frequency=1:2:0"], "whole number >= 1"),
    (["sweep", "examples/paper_quadruped.toml", "--param", "gait.trot.frequency=a:b"], "not numbers separated"),
    (
        ["sweep", "examples/paper_quadruped.toml", "--param", "gait.trot.frequency=1:2", "--method", "random"],
        "needs --samples",
    ),
    (
        [
            "sweep",
            "examples/paper_quadruped.toml",
            "--param",
            "gait.trot.frequency=1,2",
            "--scheduler",
            "tcp://127.0.0.1:1",
        ],
        "cannot reach the Dask scheduler",
    ),
    (["run", "LATIN1"], "not a text file (not UTF-8)"),
    (["run", "TOMLERR"], "not valid TOML"),
]


@pytest.fixture(scope="module")
def damaged_runs(tmp_path_factory):
    """A real short run, and copies of it damaged as a full disk or a careless user leaves them."""
    import shutil

    root = tmp_path_factory.mktemp("runs")
    run = root / "run"
    r = CliRunner().invoke(
        app, ["run", "examples/paper_quadruped.toml", "--set", "simulation.duration=0.1", "--out", str(run)]
    )
    assert r.exit_code == 0, r.output

    def damaged(name, how):
        d = root / name
        shutil.copytree(run, d)
        how(d)
        return d

    return {
        "RUN": run,
        "CORRUPT": damaged("corrupt", lambda d: (d / "result.npz").write_bytes((d / "result.npz").read_bytes()[:5000])),
        "EMPTY": damaged("empty", lambda d: (d / "result.npz").write_bytes(b"")),
        "NOSUMMARY": damaged("nosummary", lambda d: (d / "summary.json").unlink()),
        "BADSUMMARY": damaged("badsummary", lambda d: (d / "summary.json").write_text("{")),
    }


@pytest.mark.parametrize("args, message", HOSTILE, ids=[" ".join(a[2:4]) or a[0] for a, _ in HOSTILE])
def test_hostile_commands_exit_2_with_a_message(args, message, tmp_path, damaged_runs):
    extra = ["--out", str(tmp_path / "out")] if args[0] in ("run", "sweep", "optimize") and "--out" not in args else []
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"\x89PNG\r\n\x1a\n\x00\xff\xfe")
    (tmp_path / "afile").write_text("not a directory")
    (tmp_path / "latin1.toml").write_bytes("name = 'caf\xe9'\n".encode("latin-1"))
    (tmp_path / "tomlerr.toml").write_text("[simulation\nduration = 1\n")
    files = {
        "BINARY": binary,
        "AFILE": tmp_path / "afile",
        "LATIN1": tmp_path / "latin1.toml",
        "TOMLERR": tmp_path / "tomlerr.toml",
        **damaged_runs,
    }
    args = [str(files.get(a, a)) for a in args]
    r = CliRunner().invoke(app, [*args, *extra])
    assert r.exit_code == 2, r.output
    assert "Traceback" not in r.output and message in r.output
