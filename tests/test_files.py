"""Files you can trust: a run directory holds one run, written whole or not at all."""

import errno
import json
import re

import numpy as np
import pytest
from typer.testing import CliRunner

import legsim
from legsim.cli import app
from legsim.rundir import RunDirectory

SHORT = ["--set", "simulation.duration=0.2", "--set", "simulation.progress=false"]


def run(out, *extra):
    return CliRunner().invoke(app, ["run", "examples/paper_quadruped.toml", "--out", str(out), *SHORT, *extra])


def test_a_new_run_replaces_the_directory_whole_and_drops_stale_artifacts(tmp_path):
    out = tmp_path / "run"
    assert run(out).exit_code == 0
    (out / "video.mp4").write_bytes(b"an old run's video")
    (out / "plots").mkdir()
    r = run(out, "--set", "simulation.duration=0.4")
    assert r.exit_code == 0, r.output
    assert not (out / "video.mp4").exists() and not (out / "plots").exists()
    assert json.loads((out / "summary.json").read_text())["duration_s"] == pytest.approx(0.4)
    assert sorted(p.name for p in tmp_path.iterdir() if not p.name.endswith(".lock")) == ["run"]


def test_bad_output_locations_are_refused_before_simulating(tmp_path):
    afile = tmp_path / "afile"
    afile.write_text("x")
    r = run(afile)
    assert r.exit_code == 2 and "this is a file" in r.output and "Traceback" not in r.output
    busy = tmp_path / "mine"
    busy.mkdir()
    (busy / "thesis.tex").write_text("precious")
    r = run(busy)
    assert r.exit_code == 2 and "holds other files (thesis.tex)" in r.output
    assert (busy / "thesis.tex").read_text() == "precious"
    r = run("/proc/legsim_out")
    assert r.exit_code == 2 and "cannot write" in r.output


def test_a_second_writer_to_the_same_directory_fails_with_a_message(tmp_path):
    out = tmp_path / "run"
    with RunDirectory(out):  # another process holding the directory
        r = run(out)
    assert r.exit_code == 2 and "another legsim process is writing" in r.output
    assert not out.exists()


def test_a_full_disk_leaves_the_previous_run_readable(tmp_path, monkeypatch):
    out = tmp_path / "run"
    assert run(out).exit_code == 0
    before = (out / "result.npz").read_bytes()

    def full(self, directory):
        (directory / "result.npz").write_bytes(b"PK\x03\x04 truncated")
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(legsim.Result, "save", full)
    r = run(out, "--set", "simulation.duration=0.4")
    assert r.exit_code == 2 and "No space left on device" in r.output and "untouched" in r.output
    assert (out / "result.npz").read_bytes() == before
    assert legsim.Result.load(out).summary["duration_s"] == pytest.approx(0.2)
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".run.")] == [".run.lock"]


@pytest.mark.parametrize("damage", ["truncate", "empty", "no summary"])
def test_damaged_results_are_a_message_not_a_traceback(tmp_path, damage):
    out = tmp_path / "run"
    assert run(out).exit_code == 0
    npz = out / "result.npz"
    if damage == "truncate":
        npz.write_bytes(npz.read_bytes()[: npz.stat().st_size // 2])
    elif damage == "empty":
        npz.write_bytes(b"")
    else:
        (out / "summary.json").unlink()
    with pytest.raises(legsim.OutputError, match="rerun `legsim run"):
        legsim.Result.load(out)
    r = CliRunner().invoke(app, ["metrics", str(out)])
    assert r.exit_code == 2 and "Traceback" not in r.output and "rerun `legsim run" in r.output


@pytest.mark.parametrize(
    "damage, message",
    [
        ("short", "base_pos has shape (5, 3), expected"),
        ("robot", "the signals have 4 legs, config.toml's robot 6"),
        ("nan", "com_pos has non-finite values in a run whose status is ok"),
        ("states", "recorded states for"),
    ],
)
def test_read_back_commands_check_the_files_agree(tmp_path, damage, message):
    """plot, metrics, report and video read a run back: files that do not agree (a signal cut short, a
    config of another robot, NaN in a completed run, states missing) are exit 2 naming what, not a
    silently wrong figure."""

    out = tmp_path / "run"
    assert run(out).exit_code == 0
    r = legsim.Result.load(out)
    if damage == "short":
        r.signals["base_pos"] = r.signals["base_pos"][:5]
    elif damage == "robot":
        (out / "config.toml").write_text(
            (out / "config.toml")
            .read_text()
            .replace("n_legs = 4", "n_legs = 6")
            .replace('layout = "grid"', 'layout = "chain"')
        )
    elif damage == "nan":
        r.signals["com_pos"] = r.signals["com_pos"].copy()
        r.signals["com_pos"][3, 0] = np.nan
    else:
        r.state = r.state[:-2]
    if damage != "robot":
        r.save(out)
    with pytest.raises(legsim.OutputError, match=re.escape(message)):
        legsim.Result.load(out)
    for command in ("metrics", "plot"):
        res = CliRunner().invoke(app, [command, str(out)])
        assert res.exit_code == 2 and message in res.output and "Traceback" not in res.output


def test_tune_and_inverse_check_their_output_before_running(tmp_path, monkeypatch):
    import legsim.analysis.inverse
    import legsim.analysis.tune

    def never(*args, **kwargs):
        raise AssertionError("ran before checking its output")

    with monkeypatch.context() as m:
        m.setattr(legsim.analysis.tune, "tune", never)
        m.setattr(legsim.analysis.inverse, "inverse_dynamics", never)
        r = CliRunner().invoke(app, ["tune", "examples/paper_quadruped_looptune.toml", "--out", str(tmp_path)])
        assert r.exit_code == 2 and "this is a directory" in r.output
        afile = tmp_path / "afile"
        afile.write_text("x")
        r = CliRunner().invoke(app, ["inverse", "examples/paper_quadruped.toml", "--out", str(afile)])
        assert r.exit_code == 2 and "this is a file" in r.output
    out = tmp_path / "inv"
    for _ in range(2):  # its own files do not make the directory "hold other files"
        r = CliRunner().invoke(
            app,
            [
                "inverse",
                "examples/paper_quadruped.toml",
                "--mode",
                "fixed-base",
                "--out",
                str(out),
                "--set",
                "simulation.duration=0.2",
            ],
        )
        assert r.exit_code == 0, r.output
