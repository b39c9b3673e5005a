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
from legsim.processes import in_spawned_process

__all__ = [
    "VideoError",
    "FrameRenderer",
    "robot_groups",
    "frame_times",
    "render_frames",
    "render_workers",
    "write_video",
    "save_picture",
    "footprints",
    "CHUNK_FRAMES",
    "VIDEO_RECORD",
    "record_video",
    "run_video",
]

#: the file in a run directory naming the run's video (written by ``legsim video``)
VIDEO_RECORD = "video.json"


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
    z: float  # height of the ground under the footprint, m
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
            z = float((signals["foot_pos"][sl, leg, 2] + signals["foot_penetration"][sl, leg]).mean())
            out.append(
                Footprint(
                    leg,
                    float(t[s]),
                    float(t[s + n - 1]),
                    float(xy[0]),
                    float(xy[1]),
                    z,
                    signals["foot_penetration"][sl, leg],
                    t[sl],
                )
            )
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
    mujoco.mjv_initGeom(
        g,
        kind,
        np.asarray(size, float),
        np.asarray(pos, float),
        np.eye(3).ravel() if mat is None else mat,
        np.asarray(rgba, np.float32),
    )
    scene.ngeom += 1


def _add_arrow(scene, start, end, rgba, width=0.008) -> None:
    import mujoco

    if scene.ngeom >= scene.maxgeom or np.linalg.norm(end - start) < 1e-4:
        return
    g = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(
        g, mujoco.mjtGeom.mjGEOM_ARROW, np.zeros(3), np.zeros(3), np.eye(3).ravel(), np.asarray(rgba, np.float32)
    )
    mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_ARROW, width, np.asarray(start, float), np.asarray(end, float))
    scene.ngeom += 1


def _overlay(img: np.ndarray, lines: list[str]) -> np.ndarray:
    """The text ``lines`` at the frame's top left, white on a dark translucent panel (readable on the
    light sky as on the ground)."""
    from PIL import Image, ImageDraw

    im = Image.fromarray(img).convert("RGBA")
    panel = Image.new("RGBA", im.size, (0, 0, 0, 0))
    draw = ImageDraw.Draw(panel)
    width = max(int(draw.textlength(line)) for line in lines) if lines else 0
    draw.rectangle((2, 2, 14 + width, 8 + 14 * len(lines)), fill=(0, 0, 0, 150))
    y = 6
    for line in lines:
        draw.text((8, y), line, fill=(255, 255, 255, 255))
        y += 14
    return np.asarray(Image.alpha_composite(im, panel).convert("RGB"))


def robot_groups(model) -> list[int]:
    """The geom groups a video draws by default: MuJoCo's visible ones (0-2) and every group the
    robot's geoms use (an imported robot's collision geoms in group 3, as a Menagerie file without
    its meshes has them)."""
    used = {int(g) for g, body in zip(model.geom_group, model.geom_bodyid) if body != 0}
    return sorted({0, 1, 2} | used)


class FrameRenderer:
    """Renders the frames of one result in this process (one OpenGL context).

    Args:
        result: a :class:`legsim.result.Result` with recorded states.
        width, height: pixels.
        speed: simulated seconds per second of video (shown in the overlay).
        arrow_length: length of an arrow as large as the robot's weight, m.
        groups: the geom groups drawn (MuJoCo's 0-5); default :func:`robot_groups`.

    Raises:
        VideoError: the result has no recorded states, or OpenGL is unavailable.
    """

    def __init__(self, result, width: int, height: int, speed: float = 1.0, arrow_length: float = 0.5, groups=None):
        import mujoco

        from legsim.robots.model import build_model

        if result.state is None or len(result.state) == 0:
            raise VideoError("this result has no recorded states (result.npz without 'state'); rerun it")
        self.robot = build_model(result.config())
        m = self.robot.model
        m.vis.global_.offwidth = max(m.vis.global_.offwidth, width)
        m.vis.global_.offheight = max(m.vis.global_.offheight, height)
        try:
            self.renderer = mujoco.Renderer(m, height, width)
        except Exception as e:
            raise VideoError(
                f"cannot create an OpenGL context for rendering ({type(e).__name__}: {e}). On a headless machine "
                "install EGL or OSMesa (apt-get install -y libegl1 libgl1-mesa-dri libosmesa6) and set "
                "MUJOCO_GL=egl or MUJOCO_GL=osmesa before starting Python"
            ) from None
        self.result, self.speed, self.arrow_length = result, speed, arrow_length
        sig = result.signals
        self.scale = arrow_length / (result.summary.get("total_mass_kg", 40.0) * 9.81)
        self.prints = footprints(sig)
        self.max_depth = max(float(sig["foot_penetration"].max()), 1e-9)
        self.data = mujoco.MjData(m)
        self.option = mujoco.MjvOption()
        shown = robot_groups(m) if groups is None else sorted({int(g) for g in groups})
        if any(not 0 <= g < len(self.option.geomgroup) for g in shown):
            raise VideoError(f"geom groups must be 0..{len(self.option.geomgroup) - 1}, got {list(shown)}")
        self.option.geomgroup[:] = 0
        self.option.geomgroup[shown] = 1

    def frame(self, t: float) -> np.ndarray:
        """The RGB image (height, width, 3) uint8 at simulated time ``t``, s (the recorded state nearest it)."""
        import mujoco

        m, d, sig = self.robot.model, self.data, self.result.signals
        t_rec = sig["time"]
        i = min(int(np.searchsorted(t_rec, t - 1e-9)), len(t_rec) - 1)
        mujoco.mj_setState(m, d, self.result.state[i], mujoco.mjtState.mjSTATE_INTEGRATION)
        mujoco.mj_forward(m, d)
        self.renderer.update_scene(d, camera="track", scene_option=self.option)
        scene = self.renderer.scene
        for fp in self.prints:
            if fp.start > t:
                continue
            current = fp.end >= t
            depth = float(np.interp(t, fp.times, fp.depth)) if current else float(fp.depth.max())
            _add_geom(
                scene,
                mujoco.mjtGeom.mjGEOM_CYLINDER,
                [0.03, 0.0008, 0],
                [fp.x, fp.y, fp.z + (0.0009 if current else 0.0006)],
                _depth_color(depth / self.max_depth, 1.0 if current else 0.45),
            )
        centre_y = sig["com_pos"][i, 1]
        for leg in range(self.robot.n_legs):
            if sig["contact"][i, leg]:
                # drawn 5 cm outboard of the foot, so that the leg does not hide it
                p = sig["foot_pos"][i, leg] + [0, 0.05 * np.sign(sig["foot_pos"][i, leg, 1] - centre_y), 0]
                _add_arrow(scene, p, p + sig["foot_force"][i, leg] * self.scale, [0.1, 0.85, 0.2, 1.0], width=0.012)
        img = self.renderer.render()
        lines = [
            f"t = {t:5.2f} s" + (f"  (x{self.speed:g})" if self.speed != 1 else ""),
            f"arrows: ground force ({self.arrow_length:g} m = weight)",
            f"footprints: soil penetration 0 (yellow) .. {self.max_depth * 1e3:.2f} mm (red)",
        ]
        return _overlay(img, lines)

    def close(self) -> None:
        self.renderer.close()


# one renderer per pool worker process (set by the pool's initializer)
_worker_renderer: FrameRenderer | None = None


def _start_worker(result_file: str, width: int, height: int, speed: float, arrow_length: float, groups) -> None:
    global _worker_renderer
    import pickle

    with open(result_file, "rb") as f:
        result = pickle.load(f)
    # Mesa's software rasteriser (llvmpipe, what EGL/OSMesa use without a GPU) runs threads of
    # its own; with one process per core those threads would only contend (benchmarks/video.py
    # measures both). A GPU driver ignores the variable.
    os.environ.setdefault("LP_NUM_THREADS", "1")
    _worker_renderer = FrameRenderer(result, width, height, speed, arrow_length, groups)


def _render_chunk(times: np.ndarray, before: float) -> np.ndarray:
    """The frames at ``times``; the frame at ``before`` (the one preceding the chunk) is rendered first
    and dropped: an image's last bit in a few pixels depends on the image the context drew before."""
    renderer = _worker_renderer
    assert renderer is not None  # (the pool's initializer made it)
    renderer.frame(before)
    return np.stack([renderer.frame(float(t)) for t in times])


#: frames rendered per task of the parallel renderer
CHUNK_FRAMES = 8


def render_workers(n_frames: int, workers: int | None = None) -> int:
    """How many processes render ``n_frames`` frames: ``workers``, or by default every core, but
    only where each process gets at least 4 tasks (a worker costs about a second to start)."""
    if workers is not None:
        if workers < 1:
            raise VideoError(f"workers must be >= 1, got {workers}")
        return workers
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return max(1, min(cores, n_frames // (4 * CHUNK_FRAMES)))


def render_frames(
    result,
    fps: float = 30.0,
    speed: float = 1.0,
    width: int = 640,
    height: int = 480,
    arrow_length: float = 0.5,
    progress: bool = True,
    workers: int | None = None,
    groups=None,
):
    """Yield the RGB frames (height, width, 3) uint8 of a :class:`legsim.result.Result`, in order.

    Frames are rendered in ``workers`` processes (default: see :func:`render_workers`), each
    with its own OpenGL context, ``CHUNK_FRAMES`` at a time; the frames are the same whatever
    the number of workers.

    Raises:
        VideoError: the result has no recorded states, or OpenGL is unavailable.
    """
    if result.state is None or len(result.state) == 0:
        raise VideoError("this result has no recorded states (result.npz without 'state'); rerun it")
    t_rec = result.signals["time"]
    times = frame_times(float(t_rec[-1] - t_rec[0]), fps, speed) + t_rec[0]
    n = render_workers(len(times), workers)
    bar = None
    if progress and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=len(times), unit="frame", file=sys.stderr, leave=False)
    try:
        if n == 1:
            renderer = FrameRenderer(result, width, height, speed, arrow_length, groups)
            try:
                renderer.frame(float(times[0]))  # (as each parallel chunk: see _render_chunk)
                for t in times:
                    yield renderer.frame(float(t))
                    if bar is not None:
                        bar.update(1)
            finally:
                renderer.close()
            return
        yield from _render_parallel(result, times, n, width, height, speed, arrow_length, bar, groups)
    finally:
        if bar is not None:
            bar.close()


def _render_parallel(result, times, n, width, height, speed, arrow_length, bar, groups):
    import pickle
    import tempfile

    if in_spawned_process():  # (re-)importing the script that started it: starting workers here never ends
        raise VideoError(
            "a spawned process tried to render a video in parallel: the script that renders "
            'must start under `if __name__ == "__main__":` (the rendering workers are spawned '
            "and import it again)"
        )
    chunks = [times[k : k + CHUNK_FRAMES] for k in range(0, len(times), CHUNK_FRAMES)]
    with tempfile.TemporaryDirectory(prefix="legsim-video-") as scratch:
        # The result goes to the workers as a file: multiprocessing writes a spawned process's
        # arguments into a pipe whose reading end it holds open itself until the write is done, so
        # a worker dying before it reads them (an unguarded script) would block that write forever
        # once they exceed the pipe's 64 KiB.
        result_file = os.path.join(scratch, "result.pickle")
        with open(result_file, "wb") as f:
            pickle.dump(result, f, protocol=pickle.HIGHEST_PROTOCOL)
        yield from _render_pool(result_file, chunks, times, n, width, height, speed, arrow_length, bar, groups)


def _render_pool(result_file, chunks, times, n, width, height, speed, arrow_length, bar, groups):
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor
    from concurrent.futures.process import BrokenProcessPool

    # spawn: a forked OpenGL context is not usable in the child
    with ProcessPoolExecutor(
        n,
        mp_context=mp.get_context("spawn"),
        initializer=_start_worker,
        initargs=(result_file, width, height, speed, arrow_length, groups),
    ) as pool:
        try:
            befores = [float(times[max(k - 1, 0)]) for k in range(0, len(times), CHUNK_FRAMES)]
            for frames in pool.map(_render_chunk, chunks, befores):
                for frame in frames:
                    yield frame
                    if bar is not None:
                        bar.update(1)
        except BrokenProcessPool:
            raise VideoError(
                "a rendering process died (its initializer failed or it was killed); "
                "render with workers=1 to see why; a script that renders must start under "
                '`if __name__ == "__main__":` (the workers are spawned)'
            ) from None


def save_picture(result, out: str | Path, t: float = 3.0, width: int = 480, height: int = 360) -> Path:
    """One frame of ``result`` as a PNG at ``out``: at ``t`` s, or 0.3 s before a fall if it fell
    before that (the frame the README's pictures show). Returns the path."""
    from PIL import Image

    fell = result.summary.get("fell_at_s")
    at = t if fell is None else max(0.0, min(t, fell - 0.3))
    renderer = FrameRenderer(result, width, height)
    try:
        Image.fromarray(renderer.frame(at)).save(out, optimize=True)
    finally:
        renderer.close()
    return Path(out)


def write_video(
    result,
    out: str | Path,
    fps: float = 30.0,
    speed: float = 1.0,
    width: int = 640,
    height: int = 480,
    progress: bool = True,
    workers: int | None = None,
    groups=None,
) -> Path:
    """Render a result to ``out`` (.mp4 or .gif) in ``workers`` processes (default: every core
    for long videos, see :func:`render_workers`), drawing the geom ``groups`` (default
    :func:`robot_groups`); returns the path.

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
        writer = imageio.get_writer(
            tmp, fps=fps, codec="libx264", quality=7, macro_block_size=2, ffmpeg_log_level="error"
        )
    else:
        writer = imageio.get_writer(tmp, mode="I", duration=1000.0 / fps, loop=0)
    done = False
    try:
        for frame in render_frames(
            result, fps, speed, width, height, progress=progress, workers=workers, groups=groups
        ):
            writer.append_data(frame)
        done = True
    finally:
        writer.close()
        if done:
            os.replace(tmp, out)
        elif tmp.exists():
            tmp.unlink()
    return out


def _run_identity(directory: Path) -> str:
    """A run's identity: the SHA-256 of its ``summary.json`` (a new run writes a new one)."""
    import hashlib

    return hashlib.sha256((directory / "summary.json").read_bytes()).hexdigest()


def record_video(directory: str | Path, video: str | Path) -> None:
    """Note in run directory ``directory`` that ``video`` (any name or place) is its run's video."""
    import json

    directory = Path(directory)
    text = json.dumps({"video": str(Path(video).resolve()), "run": _run_identity(directory)})
    tmp = directory / f".{VIDEO_RECORD}.{os.getpid()}.tmp"
    tmp.write_text(text)
    os.replace(tmp, directory / VIDEO_RECORD)


def run_video(directory: str | Path) -> Path | None:
    """The video of the run in ``directory``, or None: the one :func:`record_video` noted, if it
    still exists and was rendered from this run; else a video file in the directory (a run
    directory is replaced whole by a new run, so any video in it is its run's), ``video.mp4`` first."""
    import json

    directory = Path(directory)
    try:
        note = json.loads((directory / VIDEO_RECORD).read_text())
        path = Path(note["video"])
        if note["run"] == _run_identity(directory) and path.is_file():
            return path
    except (OSError, ValueError, KeyError, TypeError):
        pass
    found = sorted(
        (
            p
            for p in directory.iterdir()
            if p.suffix.lower() in (".mp4", ".gif") and p.is_file() and not p.name.startswith(".")
        ),
        key=lambda p: (p.name != "video.mp4", p.name),
    )
    return found[0] if found else None
