"""Shared fixtures: small configurations built inline."""

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import pytest

import legsim

# Tests that need system packages (EGL / OSMesa, Chromium, Xvfb) skip when these are
# missing, with the command that installs them; CI (.ci/run) installs them and sets
# LEGSIM_REQUIRE_ALL=1, which turns every such skip into a failure.
REQUIRE_ALL = os.environ.get("LEGSIM_REQUIRE_ALL") == "1"


def _can_render() -> bool:
    try:
        import mujoco

        m = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='1'/></worldbody></mujoco>")
        with mujoco.Renderer(m, 16, 16) as r:
            r.update_scene(mujoco.MjData(m))
            r.render()
        return True
    except Exception:
        return False


def _optional(available: bool, what: str, install: str):
    return pytest.mark.skipif(not available and not REQUIRE_ALL, reason=f"needs {what}: {install}")


requires_rendering = _optional(
    _can_render(), "OpenGL offscreen rendering (EGL or OSMesa)", "apt-get install -y libegl1 libgl1-mesa-dri libosmesa6"
)
requires_chromium = _optional(bool(shutil.which("chromium")), "Debian's Chromium", "apt-get install -y chromium")
requires_xvfb = _optional(bool(shutil.which("xvfb-run")), "Xvfb", "apt-get install -y xvfb xauth")


def _can_mount() -> bool:
    """A tmpfs can be mounted here (root, and a kernel and container that allow it)."""
    if not hasattr(os, "geteuid") or os.geteuid() != 0 or not shutil.which("mount"):
        return False
    with tempfile.TemporaryDirectory() as d:
        if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", d], capture_output=True).returncode:
            return False
        subprocess.run(["umount", d], capture_output=True)
    return True


#: (not made a failure by LEGSIM_REQUIRE_ALL: whether a container may mount is the host's choice)
requires_mount = pytest.mark.skipif(
    not _can_mount(), reason="needs to mount a small tmpfs (root, and a container that allows mount)"
)


@pytest.fixture
def small_disk(tmp_path):
    """A 3 MB tmpfs mounted at a temporary directory: ``(path, resize)``, ``resize("50m")`` remounts it
    larger; unmounted at the end."""
    where = tmp_path / "disk"
    where.mkdir()
    subprocess.run(["mount", "-t", "tmpfs", "-o", "size=3m", "tmpfs", str(where)], check=True)

    def resize(size: str) -> None:
        subprocess.run(["mount", "-o", f"remount,size={size}", str(where)], check=True)

    try:
        yield where, resize
    finally:
        subprocess.run(["umount", "-l", str(where)], capture_output=True)


@pytest.fixture
def make_config():
    """Build a Config from the defaults (the paper robot) plus overrides."""

    def make(*overrides: str, path=None) -> legsim.Config:
        return legsim.load_config(path, ["simulation.progress=false", *overrides])

    return make


#: the slow tier (tests/slow_tests.txt): node ids, parameters left out
SLOW = {
    line.strip()
    for line in (Path(__file__).parent / "slow_tests.txt").read_text().splitlines()
    if line.strip() and not line.startswith("#")
}


def pytest_collection_modifyitems(config, items):
    """Mark the slow tier ``slow`` (``make test-fast`` runs ``-m "not slow"``)."""
    for item in items:
        if item.nodeid.split("[")[0] in SLOW:
            item.add_marker(pytest.mark.slow)
