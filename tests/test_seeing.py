"""Seeing a run: the video (offscreen MuJoCo), the report page in a real headless browser, the live view."""

import os
import re
import shutil
import subprocess
import sys

import imageio.v2 as imageio
import numpy as np
import pytest
from conftest import requires_chromium, requires_rendering, requires_xvfb
from typer.testing import CliRunner

import legsim
from legsim.cli import app
from legsim.seeing.video import footprints, frame_times, write_video

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"


def read_frames(path, limit=10000):
    """Decoded frames of a video file (bounded: a broken file cannot loop forever)."""
    with imageio.get_reader(path) as reader:
        return [np.asarray(f)[..., :3] for _, f in zip(range(limit), reader)]


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    cfg = legsim.load_config("examples/paper_quadruped.toml", ["simulation.progress=false", "simulation.duration=1.5"])
    r = legsim.simulate(cfg)
    r.save(out)
    return out, r


def test_frame_times():
    assert frame_times(1.0, 10, 1.0) == pytest.approx(np.arange(11) / 10)
    assert frame_times(1.0, 10, 2.0) == pytest.approx(np.arange(6) / 5)  # twice as fast: half the frames
    with pytest.raises(legsim.LegsimError, match="fps and speed must be > 0"):
        frame_times(1.0, 0, 1.0)


def test_footprints_follow_the_stances(short_run):
    _, r = short_run
    fps = footprints(r.signals)
    assert {f.leg for f in fps} == {0, 1, 2, 3}
    for f in fps:
        assert f.end >= f.start and f.depth.max() <= r.foot_penetration.max() + 1e-12


@requires_rendering
@pytest.mark.parametrize("suffix", [".mp4", ".gif"])
def test_video_has_the_expected_frames_and_they_change(short_run, tmp_path, suffix):
    _, r = short_run
    path = write_video(r, tmp_path / f"clip{suffix}", fps=8, speed=1.0, width=160, height=120, progress=False)
    frames = read_frames(path)
    expected = len(frame_times(r.time[-1] - r.time[0], 8, 1.0))
    assert len(frames) == expected == 13
    assert frames[0].shape == (120, 160, 3)
    diffs = [np.abs(a.astype(int) - b.astype(int)).mean() for a, b in zip(frames, frames[1:])]
    assert min(diffs) > 0.05  # the robot moves and the time overlay changes on every frame
    assert frames[0].std() > 10  # an image, not a blank


@requires_rendering
def test_video_command_and_run_with_video(short_run, tmp_path):
    out, _ = short_run
    res = CliRunner().invoke(
        app,
        [
            "video",
            str(out),
            "--out",
            str(tmp_path / "v.mp4"),
            "--fps",
            "5",
            "--width",
            "160",
            "--height",
            "120",
            "--speed",
            "3",
        ],
    )
    assert res.exit_code == 0, res.output
    assert len(read_frames(tmp_path / "v.mp4")) == len(frame_times(1.5, 5, 3))
    res = CliRunner().invoke(app, ["video", str(out), "--out", str(tmp_path / "v.avi")])
    assert res.exit_code == 2 and "as .mp4 or .gif" in res.output
    res = CliRunner().invoke(
        app,
        [
            "run",
            "examples/paper_quadruped.toml",
            "--set",
            "simulation.duration=0.3",
            "--video",
            "--out",
            str(tmp_path / "withvideo"),
        ],
    )
    assert res.exit_code == 0, res.output
    assert (tmp_path / "withvideo" / "video.mp4").stat().st_size > 1000


@requires_rendering
@requires_chromium
def test_report_page_in_headless_chromium(short_run, tmp_path):
    from playwright.sync_api import sync_playwright

    out, _ = short_run
    res = CliRunner().invoke(app, ["report", str(out), "--out", str(tmp_path / "report.html")])
    assert res.exit_code == 0, res.output
    page_html = (tmp_path / "report.html").read_text()
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", page_html)  # nothing from the network
    assert "data:video/mp4;base64," in page_html and page_html.count("data:image/png;base64,") == 8
    assert "[ground.soil]" in page_html and "energy per distance" in page_html
    with sync_playwright() as p:
        browser = p.chromium.launch(
            executable_path=CHROMIUM,
            args=[
                "--no-sandbox",
                "--disable-gpu",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--no-first-run",
            ],
        )
        try:
            page = browser.new_page()
            problems = []
            page.on("console", lambda m: problems.append(m.text) if m.type in ("error", "warning") else None)
            page.on("pageerror", lambda e: problems.append(str(e)))
            page.on("request", lambda r: problems.append("request " + r.url) if r.url.startswith("http") else None)
            page.goto((tmp_path / "report.html").as_uri())
            s0 = page.evaluate("window.legsimReplay.state()")
            assert s0["frame"] == 0 and not s0["playing"] and page.evaluate("window.legsimReplay.frames") == 46
            before = page.locator("#view").screenshot()
            page.click("#play")
            page.wait_for_function("window.legsimReplay.state().frame >= 10", timeout=10000)
            page.click("#play")
            s1 = page.evaluate("window.legsimReplay.state()")
            assert not s1["playing"] and s1["time"] > 0.3  # the replay advanced while playing
            page.fill("#slider", "40")
            s2 = page.evaluate("window.legsimReplay.state()")
            assert s2["frame"] == 40 and page.inner_text("#time") == f"t = {s2['time']:.2f} s"
            assert s2["base"][0] > s0["base"][0] + 0.05  # the slider moved the robot forward
            after = page.locator("#view").screenshot()
            assert after != before
            page.uncheck("#forces")
            assert page.locator("#view").screenshot() != after  # the arrows toggle off
            assert problems == []
        finally:
            browser.close()


def test_view_without_a_display_says_what_to_do():
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    r = subprocess.run(
        [sys.executable, "-m", "legsim.cli", "view", "examples/paper_quadruped.toml"],
        capture_output=True,
        text=True,
        env=env,
    )
    assert r.returncode == 2
    assert "no display" in r.stderr and "legsim run CONFIG --video" in r.stderr


@requires_xvfb
def test_view_runs_live_on_a_virtual_display():
    # Mesa's shader cache off, as on a fresh machine: the viewer thread is then still compiling shaders when
    # the run ends, and an interpreter exiting under it segfaults (CI, stop 29) unless `view` waits for it.
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"} | {"MESA_SHADER_CACHE_DISABLE": "true"}
    r = subprocess.run(
        [
            "xvfb-run",
            "-a",
            "-s",
            "-screen 0 1024x768x24",
            sys.executable,
            "-m",
            "legsim.cli",
            "view",
            "examples/paper_quadruped.toml",
            "--set",
            "simulation.duration=0.5",
            "--speed",
            "4",
        ],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
    )
    assert r.returncode == 0, r.stderr
    assert "ok after 0.50 s simulated" in r.stdout


@requires_rendering
@pytest.mark.parametrize("backend", ["egl", "osmesa"])
def test_both_headless_backends_render(short_run, tmp_path, backend):
    import ctypes.util

    from conftest import REQUIRE_ALL

    if backend == "osmesa" and not ctypes.util.find_library("OSMesa") and not REQUIRE_ALL:
        pytest.skip("needs OSMesa: apt-get install -y libosmesa6")
    out, _ = short_run
    env = dict(os.environ, MUJOCO_GL=backend)
    for inherited in ("DISPLAY", "PYOPENGL_PLATFORM"):  # MuJoCo sets PyOpenGL's platform for this process
        env.pop(inherited, None)
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "legsim.cli",
            "video",
            str(out),
            "--out",
            str(tmp_path / "c.gif"),
            "--fps",
            "2",
            "--width",
            "96",
            "--height",
            "64",
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    frames = read_frames(tmp_path / "c.gif")
    assert len(frames) == 4 and frames[0].std() > 10


@requires_rendering
def test_frames_rendered_in_parallel_are_the_sequential_frames(short_run):
    """The same frames, in order. Mesa's software rasteriser leaves the last bits of a few pixels to
    its threads (one per core in the sequential renderer, one in each worker): in one of two full
    suite runs here a frame differed that way, so at most 0.1 % of a frame's pixels may differ, by a
    few grey levels; a frame out of place or drawn at another time changes far more."""
    from legsim.seeing.video import CHUNK_FRAMES, render_frames

    _, r = short_run
    one = list(render_frames(r, fps=16, width=160, height=120, progress=False, workers=1))
    two = list(render_frames(r, fps=16, width=160, height=120, progress=False, workers=2))
    assert len(one) == len(two) == len(frame_times(1.5, 16, 1.0)) > 2 * CHUNK_FRAMES
    for k, (a, b) in enumerate(zip(one, two)):
        diff = np.abs(a.astype(int) - b.astype(int)).max(axis=2)
        assert (diff > 0).mean() <= 1e-3 and diff.max() <= 8, (k, int((diff > 0).sum()), int(diff.max()))
    # a frame drawn at the next frame's time is not the same frame by that measure
    shifted = np.abs(one[CHUNK_FRAMES].astype(int) - one[CHUNK_FRAMES + 1].astype(int)).max(axis=2)
    assert (shifted > 0).mean() > 1e-3


@requires_rendering
def test_a_script_rendering_in_parallel_without_the_main_guard_is_told_and_does_not_hang(short_run, tmp_path):
    out, _ = short_run
    script = tmp_path / "render.py"  # no `if __name__ == "__main__":`: every spawned worker runs it again
    script.write_text(
        "import legsim\n"
        "from legsim.seeing.video import write_video\n"
        f"r = legsim.Result.load({str(out)!r})\n"
        f"write_video(r, {str(tmp_path / 'v.mp4')!r}, fps=16, width=64, height=48, progress=False, workers=2)\n"
        "print('written')\n"
    )
    r = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert r.returncode != 0 and "written" not in r.stdout
    assert "a rendering process died" in r.stderr
    assert 'if __name__ == "__main__":' in r.stderr, r.stderr[-2000:]
    assert not [p for p in tmp_path.iterdir() if ".mp4" in p.name]  # neither the video nor a partial one


def test_render_workers_default_uses_the_cores_only_for_long_videos():
    from legsim.seeing.video import render_workers

    assert render_workers(10) == 1  # a few frames: starting processes would cost more
    assert render_workers(10**6) == len(os.sched_getaffinity(0))
    assert render_workers(10, 3) == 3
    with pytest.raises(legsim.LegsimError, match="workers must be >= 1"):
        render_workers(10, 0)


@requires_rendering
def test_report_embeds_the_runs_own_video_whatever_its_name(short_run, tmp_path):
    import base64

    out, _ = short_run
    run = tmp_path / "run"
    shutil.copytree(out, run)
    for old in list(run.glob("*.mp4")) + list(run.glob("video.json")):
        old.unlink()
    clip = tmp_path / "elsewhere" / "walk.gif"
    res = CliRunner().invoke(
        app, ["video", str(run), "--out", str(clip), "--fps", "4", "--width", "64", "--height", "48"]
    )
    assert res.exit_code == 0, res.output
    res = CliRunner().invoke(app, ["report", str(run), "--out", str(tmp_path / "r.html")])
    assert res.exit_code == 0, res.output
    page = (tmp_path / "r.html").read_text()
    assert base64.b64encode(clip.read_bytes()).decode() in page
    assert not (run / "video.mp4").exists()  # reused, not rendered again
    # a note left by another run (its summary differs) is not this run's video: a video in DIR is used
    (run / "summary.json").write_text((run / "summary.json").read_text().replace("{", '{"x": 1, ', 1))
    own = run / "mine.mp4"
    own.write_bytes(b"\x00\x00\x00\x18ftypmp42 not a real video but this run's file")
    from legsim.seeing.video import run_video

    assert run_video(run) == own


def test_the_report_replay_draws_the_footprints_with_their_depth(short_run):
    """The soil's deformation in the report: one footprint per stance, its deepest penetration."""
    from legsim.analysis.metrics import runs
    from legsim.seeing.report import replay_data

    _, r = short_run
    data = replay_data(r)
    stances = sum(int(v.sum()) for v in (runs(r.contact[:, leg])[2] for leg in range(4)))
    assert len(data["prints"]) == stances > 4
    deepest = max(p[3] for p in data["prints"])
    assert deepest == pytest.approx(r.foot_penetration.max(), rel=1e-3)


@requires_rendering
def test_save_picture_writes_one_frame(short_run, tmp_path):
    from legsim.seeing.video import save_picture

    _, r = short_run
    path = save_picture(r, tmp_path / "p.png", t=1.0, width=160, height=120)
    image = imageio.imread(path)
    assert image.shape[:2] == (120, 160) and image.std() > 10
