"""Video rendering speed at 640 x 480, measured in one run of this script.

    MUJOCO_GL=egl python benchmarks/video.py

Renders the first 4 s of the paper trot at 30 frames per second (121 frames) with
:func:`legsim.seeing.video.render_frames`, in one process and in one process per core.
Prints ``fps_1`` and ``fps_all`` (frames per second, wall time including the start of
the rendering processes), ``workers``, ``speedup = fps_all / fps_1`` and
``identical = 1`` if both gave the same frames bit for bit, and ``fps_1_one_thread``: one
process with Mesa's software rasteriser held to one thread (``LP_NUM_THREADS=1``, what each
rendering process of the parallel path uses).
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))
os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402

import legsim  # noqa: E402
from legsim.seeing.video import render_frames, render_workers  # noqa: E402


def timed(result, workers: int) -> tuple[float, list[np.ndarray]]:
    t0 = time.perf_counter()
    frames = list(render_frames(result, fps=30, width=640, height=480, progress=False, workers=workers))
    return len(frames) / (time.perf_counter() - t0), frames


def main() -> None:
    if "--one" in sys.argv:  # (run by the benchmark itself, with LP_NUM_THREADS=1)
        fps, _ = timed(trot(), 1)
        print(f"fps_1_one_thread={fps:.2f}")
        return
    result = trot()
    workers = render_workers(10**6)
    fps_1, one = timed(result, 1)
    fps_all, many = timed(result, workers)
    same = len(one) == len(many) and all(np.array_equal(a, b) for a, b in zip(one, many))
    print(f"frames={len(one)}")
    print(f"fps_1={fps_1:.2f}")
    print(f"workers={workers}")
    print(f"fps_all={fps_all:.2f}")
    print(f"speedup={fps_all / fps_1:.2f}")
    print(f"identical={int(same)}")
    sys.stdout.flush()
    subprocess.run([sys.executable, __file__, "--one"], env={**os.environ, "LP_NUM_THREADS": "1"}, check=True)


def trot():
    cfg = legsim.load_config(
        Path(__file__).resolve().parents[1] / "examples" / "paper_quadruped.toml",
        ["simulation.progress=false", "simulation.duration=4.0"],
    )
    return legsim.simulate(cfg)


if __name__ == "__main__":
    main()
