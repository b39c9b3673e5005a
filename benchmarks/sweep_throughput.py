"""Sweep throughput and per-run overhead, measured in one run of this script.

    python benchmarks/sweep_throughput.py

* throughput: the same 16-run sweep (the paper's 7 s trot at 16 stride frequencies) on 1
  and on 2 local workers, pools warmed up first; prints ``speedup=T1/T2`` (target >= 1.8
  on 2 cores).
* overhead: on 1 worker, ``(sweep wall time - sum of the runs' simulation times) / sum of
  simulation times``: model building, transfer to and from the worker, summary and
  table writing, per run (target < 0.10). The simulation time of a run is its
  ``wall_time_s`` (stepping and signal reconstruction).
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


def timed_sweep(workers: int, out: Path):
    cfg = legsim.load_config(Path(__file__).resolve().parents[1] / "examples" / "paper_quadruped.toml",
                             ["simulation.progress=false"])
    params = [parse_param("gait.trot.frequency=1.6:2.4:16")]
    with LocalExecutor(workers) as ex:
        for h in [ex.submit(_warm) for _ in range(2 * workers)]:
            h.result()
        t0 = time.perf_counter()
        df = run_sweep(cfg, params, out, executor=ex, progress=False)
        wall = time.perf_counter() - t0
    assert len(df) == 16 and df["status"].isin(["ok", "fell"]).all(), df["status"].tolist()
    return wall, float(df["wall_time_s"].sum()), float(df["task_time_s"].sum())


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        t1, sim1, task1 = timed_sweep(1, Path(tmp) / "w1")
        t2, sim2, _ = timed_sweep(2, Path(tmp) / "w2")
    print(f"16 runs, 1 worker: {t1:.2f} s wall (simulation {sim1:.2f} s, worker task {task1:.2f} s)")
    print(f"16 runs, 2 workers: {t2:.2f} s wall (simulation {sim2:.2f} s)")
    overhead = (t1 - sim1) / sim1
    print(f"overhead per run: {(t1 - sim1) / 16 * 1e3:.1f} ms = {overhead:.3f} of its simulation time "
          f"(in the worker {(task1 - sim1) / sim1:.3f}, transfer and writing {(t1 - task1) / sim1:.3f})")
    print(f"overhead={overhead:.3f}")
    print(f"speedup={t1 / t2:.2f}")


if __name__ == "__main__":
    main()
