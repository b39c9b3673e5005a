"""What any process that steps MuJoCo from numba's cached kernels pays before its first step.

    python benchmarks/startup_floor.py [--rounds 5]

``cli_overhead_s`` of ``step_cost.py`` (``legsim run`` from process start to files written,
minus the simulation) has a floor that is not legsim's: the interpreter's start, importing
``mujoco``, importing numba, and numba's first call of a cached function (its typing and
lowering registries are loaded then, whatever the function). Each is measured here in fresh
interpreters, in a scratch directory (the trivial kernel's cache is written there), the best
of ``--rounds``. Prints ``python_start_s``, ``import_mujoco_s``, ``import_numba_s``,
``numba_first_cached_call_s`` (a one-line kernel loaded from its cache), and their sum
``floor_s``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: timed inside a fresh interpreter: the imports, then a cached kernel's first call
PROBE = """
import time
t0 = time.perf_counter()
import mujoco
t1 = time.perf_counter()
import numpy as np
from numba import njit
t2 = time.perf_counter()

@njit(cache=True)
def total(x):
    return x.sum()

total(np.zeros(3))
t3 = time.perf_counter()
print(t1 - t0, t2 - t1, t3 - t2)
"""


def fresh(args: list[str], cwd: Path) -> tuple[float, str]:
    """(wall time of a fresh interpreter running ``args``, its output)."""
    t = time.perf_counter()
    out = subprocess.run([sys.executable, *args], cwd=cwd, capture_output=True, text=True, check=True).stdout
    return time.perf_counter() - t, out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    rounds = parser.parse_args().rounds
    print("load: {:.2f} {:.2f} {:.2f} (1, 5, 15 min) before the run".format(*os.getloadavg()))
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        (work / "probe.py").write_text(PROBE)
        fresh(["probe.py"], work)  # the kernel compiled and cached once
        start, mujoco, numba, call = [], [], [], []
        for _ in range(rounds):
            start.append(fresh(["-c", "pass"], work)[0])
            parts = [float(x) for x in fresh(["probe.py"], work)[1].split()]
            mujoco.append(parts[0])
            numba.append(parts[1])
            call.append(parts[2])
    figures = {
        "python_start_s": min(start),
        "import_mujoco_s": min(mujoco),
        "import_numba_s": min(numba),
        "numba_first_cached_call_s": min(call),
    }
    for name, value in figures.items():
        print(f"{name}={value:.3f}")
    print(f"floor_s={sum(figures.values()):.3f}")


if __name__ == "__main__":
    main()
