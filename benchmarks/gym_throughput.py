"""Gymnasium environment throughput: one environment, and the vector variant on the engine's threads.

    python benchmarks/gym_throughput.py

Prints ``name=value`` lines: environment steps per second (each 0.02 s of physics, 40 engine
steps of the paper's quadruped, holding the posture with small random target changes) for one
:class:`legsim.gym.QuadrupedEnv`, for a :class:`legsim.gym.QuadrupedVectorEnv` of 4 on 1 thread
and on 2 threads (all measured in this run), and the speedups.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from legsim.gym import QuadrupedEnv, QuadrupedVectorEnv  # noqa: E402

STEPS = 400


def single() -> float:
    env = QuadrupedEnv(normalize_actions=False, episode_time=1e9)
    obs, _ = env.reset(seed=0)
    hold = obs[: env.robot.n_joints].copy()
    rng = np.random.default_rng(0)
    env.step(hold)  # (compilation and caches warm)
    t0 = time.perf_counter()
    for _ in range(STEPS):
        env.step(hold + rng.uniform(-0.05, 0.05, hold.size))
    return STEPS / (time.perf_counter() - t0)


def vector(threads: int, n: int = 4) -> float:
    env = QuadrupedVectorEnv(normalize_actions=False, num_envs=n, threads=threads, episode_time=1e9)
    obs, _ = env.reset(seed=0)
    hold = obs[:, : env.envs[0].robot.n_joints].copy()
    rng = np.random.default_rng(0)
    env.step(hold)
    t0 = time.perf_counter()
    for _ in range(STEPS // n):
        env.step(hold + rng.uniform(-0.05, 0.05, hold.shape))
    rate = (STEPS // n) * n / (time.perf_counter() - t0)
    env.close()
    return rate


def main() -> None:
    one = single()
    v1, v2 = vector(1), vector(2)
    print(f"gym_env_steps_per_s={one:.0f}")
    print(f"gym_physics_steps_per_s={one * 40:.0f}")
    print(f"gym_vector4_1thread_env_steps_per_s={v1:.0f}")
    print(f"gym_vector4_2threads_env_steps_per_s={v2:.0f}")
    print(f"gym_vector_thread_speedup={v2 / v1:.2f}")


if __name__ == "__main__":
    main()
