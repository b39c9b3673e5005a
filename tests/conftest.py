"""Shared fixtures: small configurations built inline."""

import os
import shutil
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


requires_rendering = _optional(_can_render(), "OpenGL offscreen rendering (EGL or OSMesa)",
                               "apt-get install -y libegl1 libgl1-mesa-dri libosmesa6")
requires_chromium = _optional(bool(shutil.which("chromium")), "Debian's Chromium", "apt-get install -y chromium")
requires_xvfb = _optional(bool(shutil.which("xvfb-run")), "Xvfb", "apt-get install -y xvfb xauth")


@pytest.fixture
def make_config():
    """Build a Config from the defaults (the paper robot) plus overrides."""

    def make(*overrides: str, path=None) -> legsim.Config:
        return legsim.load_config(path, ["simulation.progress=false", *overrides])

    return make


#: the slow tier (tests/slow_tests.txt): node ids, parameters left out
SLOW = {line.strip() for line in (Path(__file__).parent / "slow_tests.txt").read_text().splitlines()
        if line.strip() and not line.startswith("#")}


def pytest_collection_modifyitems(config, items):
    """Mark the slow tier ``slow`` (``make test-fast`` runs ``-m "not slow"``)."""
    for item in items:
        if item.nodeid.split("[")[0] in SLOW:
            item.add_marker(pytest.mark.slow)
