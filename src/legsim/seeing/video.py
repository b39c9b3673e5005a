"""Video of a run from its recorded states: MuJoCo's offscreen renderer, no re-simulation.

Each frame is the recorded state nearest its time (``speed`` simulated seconds per
second of video, ``fps`` frames per second), seen by the model's ``track`` camera
(it follows the robot's centre of mass). Drawn on top of the robot:

* ground reaction force arrows at the feet (green, drawn 5 cm outboard of the foot
  so that the leg does not hide them; an arrow as long as ``arrow_length`` m is the
  robot's weight);
* footprints on the ground, one per stance: shaded from yellow (no penetration) to
  dark red (the run's largest soil penetration) by the foot's depth in the soil, the
  current stance opaque, past ones faded: the soil deformation of the paper's
  "Ground" block made visible;
* the time and a legend, drawn into the image.

Headless machines render with EGL or OSMesa (``MUJOCO_GL=egl`` or ``osmesa``; legsim
picks ``egl`` when no display is set and ``MUJOCO_GL`` is not). MP4 is written with
the ffmpeg binary that ships in the ``imageio-ffmpeg`` wheel, GIF with Pillow.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from legsim.errors import LegsimError

__all__ = ["VideoError", "frame_times", "render_frames", "write_video", "footprints"]


class VideoError(LegsimError, RuntimeError):
    """The video cannot be rendered or written (no OpenGL, unknown format, no states)."""


def frame_times(duration: float, fps: float, speed: float) -> np.ndarray:
    """Simulated times of the frames, s: ``k * speed / fps`` for k = 0 .. floor(duration * fps / speed)."""
    if fps <= 0 or speed <= 0:
        raise VideoError(f"fps and speed must be > 0, got fps = {fps}, speed = {speed}")
    n = int(np.floor(duration * fps / speed + 1e-9)) + 1
    return np.arange(n) * speed / fps


@dataclass(frozen=True)
class Footprint:
    leg: int
    start: float  # s
    end: float  # s
    x: float
    y: float
    depth: np.ndarray  # penetration over the stance, m
    times: np.ndarray


def footprints(signals: dict) -> list[Footprint]:
    """One footprint per stance (contact run) of every foot, at the foot's mean position."""
    from legsim.analysis.metrics import runs

    t = signals["time"]
    out = []
    for leg in range(signals["contact"].shape[1]):
        starts, lengths, values = runs(signals["contact"][:, leg])
        for s, n, v in zip(starts, lengths, values):
            if not v:
                continue
            sl = slice(s, s + n)
            xy = signals["foot_pos"][sl, leg, :2].mean(axis=0)
            out.append(Footprint(leg, float(t[s]), float(t[s + n - 1]), float(xy[0]), float(xy[1]),
                                 signals["foot_penetration"][sl, leg], t[sl]))
    return out


def _depth_color(frac: float, alpha: float) -> np.ndarray:
    frac = float(np.clip(frac, 0.0, 1.0))
    yellow, red = np.array([1.0, 0.85, 0.2]), np.array([0.55, 0.0, 0.0])
    return np.append(yellow + frac * (red - yellow), alpha).astype(np.float32)


def _add_geom(scene, kind, size, pos, rgba, mat=None) -> None:
    import mujoco

    if scene.ngeom >= scene.maxgeom:
        return
    g = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(g, kind, np.asarray(size, float), np.asarray(pos, float),
                        np.eye(3).ravel() if mat is None else mat, np.asarray(rgba, np.float32))
    scene.ngeom += 1


def _add_arrow(scene, start, end, rgba, width=0.008) -> None:
    import mujoco

    if scene.ngeom >= scene.maxgeom or np.linalg.norm(end - start) < 1e-4:
        return
    g = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_ARROW, np.zeros(3), np.zeros(3), np.eye(3).ravel(),
                        np.asarray(rgba, np.float32))
    mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_ARROW, width, np.asarray(start, float), np.asarray(end, float))
    scene.ngeom += 1


def _overlay(img: np.ndarray, lines: list[str]) -> np.ndarray:
    from PIL import Image, ImageDraw

    im = Image.fromarray(img)
    draw = ImageDraw.Draw(im)
    y = 6
    for line in lines:
        draw.text((9, y + 1), line, fill=(0, 0, 0))
        draw.text((8, y), line, fill=(255, 255, 255))
        y += 14
    return np.asarray(im)


def render_frames(result, fps: float = 30.0, speed: float = 1.0, width: int = 640, height: int = 480,
                  arrow_length: float = 0.5, progress: bool = True):
    """Yield the RGB frames (height, width, 3) uint8 of a :class:`legsim.result.Result`.

    Raises:
        VideoError: the result has no recorded states, or OpenGL is unavailable.
    """
    import mujoco

    from legsim.robots.model import build_model

    if result.state is None or len(result.state) == 0:
        raise VideoError("this result has no recorded states (result.npz without 'state'); rerun it")
    robot = build_model(result.config())
    m = robot.model
    m.vis.global_.offwidth = max(m.vis.global_.offwidth, width)
    m.vis.global_.offheight = max(m.vis.global_.offheight, height)
    try:
        renderer = mujoco.Renderer(m, height, width)
    except Exception as e:
        raise VideoError(
            f"cannot create an OpenGL context for rendering ({type(e).__name__}: {e}). On a headless machine "
            "install EGL or OSMesa (apt-get install -y libegl1 libgl1-mesa-dri libosmesa6) and set "
            "MUJOCO_GL=egl or MUJOCO_GL=osmesa before starting Python"
        ) from None
    sig = result.signals
    t_rec = sig["time"]
    times = frame_times(float(t_rec[-1] - t_rec[0]), fps, speed) + t_rec[0]
    weight = result.summary.get("total_mass_kg", 40.0) * 9.81
    scale = arrow_length / weight
    prints = footprints(sig)
    max_depth = max(float(sig["foot_penetration"].max()), 1e-9)
    d = mujoco.MjData(m)
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    bar = None
    if progress and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=len(times), unit="frame", file=sys.stderr, leave=False)
    try:
        for t in times:
            i = min(int(np.searchsorted(t_rec, t - 1e-9)), len(t_rec) - 1)
            mujoco.mj_setState(m, d, result.state[i], spec)
            mujoco.mj_forward(m, d)
            renderer.update_scene(d, camera="track")
            scene = renderer.scene
            for fp in prints:
                if fp.start > t:
                    continue
                current = fp.end >= t
                if current:
                    depth = float(np.interp(t, fp.times, fp.depth))
                else:
                    depth = float(fp.depth.max())
                _add_geom(scene, mujoco.mjtGeom.mjGEOM_CYLINDER, [0.03, 0.0008, 0],
                          [fp.x, fp.y, 0.0009 if current else 0.0006],
                          _depth_color(depth / max_depth, 1.0 if current else 0.45))
            centre_y = sig["com_pos"][i, 1]
            for leg in range(robot.n_legs):
                f = sig["foot_force"][i, leg]
                if sig["contact"][i, leg]:
                    # drawn 5 cm outboard of the foot, so that the leg does not hide it
                    p = sig["foot_pos"][i, leg] + [0, 0.05 * np.sign(sig["foot_pos"][i, leg, 1] - centre_y), 0]
                    _add_arrow(scene, p, p + f * scale, [0.1, 0.85, 0.2, 1.0], width=0.012)
            img = renderer.render()
            lines = [f"t = {t:5.2f} s" + (f"  (x{speed:g})" if speed != 1 else ""),
                     f"arrows: ground force ({arrow_length:g} m = weight)",
                     f"footprints: soil penetration 0 (yellow) .. {max_depth * 1e3:.2f} mm (red)"]
            yield _overlay(img, lines)
            if bar is not None:
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
        renderer.close()


def write_video(result, out: str | Path, fps: float = 30.0, speed: float = 1.0, width: int = 640,
                height: int = 480, progress: bool = True) -> Path:
    """Render a result to ``out`` (.mp4 or .gif); returns the path.

    Raises:
        VideoError: unknown format, or rendering is not possible.
    """
    import imageio.v2 as imageio

    out = Path(out)
    suffix = out.suffix.lower()
    if suffix not in (".mp4", ".gif"):
        raise VideoError(f"{out}: write a video as .mp4 or .gif")
    if suffix == ".mp4" and (width % 2 or height % 2):
        raise VideoError(f"an mp4 needs an even width and height, got {width} x {height}")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.stem}.{os.getpid()}.tmp{suffix}")  # renamed onto out once complete
    if suffix == ".mp4":
        writer = imageio.get_writer(tmp, fps=fps, codec="libx264", quality=7, macro_block_size=2,
                                    ffmpeg_log_level="error")
    else:
        writer = imageio.get_writer(tmp, mode="I", duration=1000.0 / fps, loop=0)
    done = False
    try:
        for frame in render_frames(result, fps, speed, width, height, progress=progress):
            writer.append_data(frame)
        done = True
    finally:
        writer.close()
        if done:
            os.replace(tmp, out)
        elif tmp.exists():
            tmp.unlink()
    return out
