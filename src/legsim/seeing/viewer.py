"""Live view: the simulation running in MuJoCo's interactive viewer, on a desktop.

:func:`view` runs a configuration with :meth:`legsim.physics.simulation.Simulation.run`,
handing the viewer the simulation's own ``MjData`` every 10 ms of simulated time and
pacing the loop to real time (``speed`` times real time). Closing the window stops
the run; the result up to then is returned.
"""

from __future__ import annotations

import os
import sys
import threading
import time
from typing import Any

from legsim.errors import LegsimError

__all__ = ["NoDisplay", "has_display", "view"]


class NoDisplay(LegsimError, RuntimeError):
    """No screen to open the viewer on."""


def has_display() -> bool:
    """Whether a window can be opened (X11 or Wayland display, or macOS / Windows)."""
    if sys.platform in ("darwin", "win32"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def view(config, speed: float = 1.0):
    """Run ``config`` live in MuJoCo's viewer; returns the :class:`legsim.result.Result`.

    Raises:
        NoDisplay: no display is available, with what to do instead.
    """
    if not has_display():
        raise NoDisplay(
            "no display: `legsim view` opens a window and needs a desktop (DISPLAY or WAYLAND_DISPLAY is not "
            "set). On a headless machine use `legsim run CONFIG --video` for a video, or `legsim report DIR` "
            "for an HTML page with a 3D replay; over ssh, connect with `ssh -X`"
        )
    import mujoco.viewer

    from legsim.physics.simulation import Simulation

    sim = Simulation(config)
    state: dict[str, Any] = {"viewer": None, "t0": None, "threads": ()}

    def hook(d):
        v = state["viewer"]
        if v is None:
            before = set(threading.enumerate())
            v = state["viewer"] = mujoco.viewer.launch_passive(sim.robot.model, d)
            state["threads"] = tuple(set(threading.enumerate()) - before)
            v.cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
            v.cam.fixedcamid = sim.robot.model.camera("track").id
            state["t0"] = time.perf_counter() - d.time / speed
        if not v.is_running():
            return False
        v.sync()
        lag = state["t0"] + d.time / speed - time.perf_counter()
        if lag > 0:
            time.sleep(lag)
        return True

    try:
        return sim.run(hook)
    finally:
        v = state["viewer"]
        if v is not None:
            v.close()
            # `close` only asks the viewer's (daemon) thread to stop; it may still be rendering or compiling
            # shaders (seconds on a cold Mesa cache). Exiting the interpreter under it segfaults, so wait.
            for thread in state["threads"]:
                thread.join(timeout=60.0)
