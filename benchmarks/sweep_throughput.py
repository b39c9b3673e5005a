"""Sweep throughput, batching and per-run overhead, measured in one run of this script.

    python benchmarks/sweep_throughput.py

* batching: a 64-run sweep (the paper trot, 2 s, at 64 stride frequencies) on 2 local
  workers, with 8 points per worker task on 2 threads against one point per task;
  prints ``speedup`` = runs per second batched / one per task;
* workers: the 16-run sweep of the 7 s trot on 1 and on 2 workers, pools warmed up
  first; prints ``workers_speedup=T1/T2``;
* overhead: on 1 worker, ``(sweep wall time - sum of the runs' simulation times) / sum of
  simulation times``: model building, transfer to and from the worker, summary and
  table writing, per run. The simulation time of a run is its ``wall_time_s``.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

import legsim  # noqa: E402
from legsim.studies.executors import LocalExecutor  # noqa: E402
from legsim.studies.sweep import parse_param, run_sweep  # noqa: E402


def _warm() -> int:
    import legsim.physics.simulation  # noqa: F401 - import MuJoCo and legsim in the worker

    return os.getpid()


def timed_sweep(workers: int, out: Path, runs: int = 16, duration: float = 7.0, batch: int = 1, threads: int = 1):
    cfg = legsim.load_config(
        Path(__file__).resolve().parents[1] / "examples" / "paper_quadruped.toml",
        ["simulation.progress=false", f"simulation.duration={duration}"],
    )
    params = [parse_param(f"gait.trot.frequency=1.6:2.4:{runs}")]
    with LocalExecutor(workers) as ex:
        for h in [ex.submit(_warm) for _ in range(2 * workers)]:
            h.result()
        t0 = time.perf_counter()
        df = run_sweep(cfg, params, out, executor=ex, progress=False, batch=batch, threads=threads)
        wall = time.perf_counter() - t0
    assert len(df) == runs and df["status"].isin(["ok", "fell"]).all(), df["status"].tolist()
    return wall, float(df["wall_time_s"].sum()), float(df["task_time_s"].sum())


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        single, _, _ = timed_sweep(2, Path(tmp) / "b1", runs=64, duration=2.0)
        batched, _, _ = timed_sweep(2, Path(tmp) / "b8", runs=64, duration=2.0, batch=8, threads=2)
        t1, sim1, task1 = timed_sweep(1, Path(tmp) / "w1")
        t2, sim2, _ = timed_sweep(2, Path(tmp) / "w2")
    print(
        f"64 runs, 2 workers: one point per task {64 / single:.2f} runs/s, batches of 8 on 2 threads "
        f"{64 / batched:.2f} runs/s"
    )
    print(f"16 runs, 1 worker: {t1:.2f} s wall (simulation {sim1:.2f} s, worker task {task1:.2f} s)")
    print(f"16 runs, 2 workers: {t2:.2f} s wall (simulation {sim2:.2f} s)")
    overhead = (t1 - sim1) / sim1
    print(
        f"overhead per run: {(t1 - sim1) / 16 * 1e3:.1f} ms = {overhead:.3f} of its simulation time "
        f"(in the worker {(task1 - sim1) / sim1:.3f}, transfer and writing {(t1 - task1) / sim1:.3f})"
    )
    print(f"overhead={overhead:.3f}")
    print(f"workers_speedup={t1 / t2:.2f}")
    print(f"speedup={single / batched:.2f}")


if __name__ == "__main__":
    main()
