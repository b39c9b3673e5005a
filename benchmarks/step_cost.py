"""Cost of a legsim physics step against the engine floor, measured in one run.

The floor is MuJoCo stepping the same compiled model with no Python in the loop:
``mujoco.rollout`` replaying the controls that acted in a legsim run (recorded with
every step), so that both step through the same 7 s trot; the script checks that the
replay reproduces legsim's trajectory. legsim's step adds the soil contact kernel
(with its re-steps where a touchdown, lift-off or saturation changes the law's rows),
the PD feed-forward, recording and the fall, energy and divergence checks. Both are
timed in alternating rounds and the best round of each is kept.

Prints figures as ``name=value`` lines: ``us_per_step_floor``, ``us_per_step_legsim``,
``resteps_per_step``, ``rtf`` (in-process real-time factor of ``legsim.simulate`` on the
7 s paper trot at its default settings) and ``ratio`` (legsim over floor, per step).
Only public API is used.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import mujoco
import numpy as np
from mujoco import rollout

import legsim

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "paper_quadruped.toml"
STATE = mujoco.mjtState.mjSTATE_INTEGRATION


def _controls(m: mujoco.MjModel, states: np.ndarray) -> np.ndarray:
    """(n, nu) ctrl vectors out of (n, nstate) mjSTATE_INTEGRATION rows."""
    d = mujoco.MjData(m)
    out = np.zeros((states.shape[0], m.nu))
    for i, x in enumerate(states):
        mujoco.mj_setState(m, d, x, STATE)
        mujoco.mj_getState(m, d, out[i], mujoco.mjtState.mjSTATE_CTRL)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--config", type=Path, default=EXAMPLE)
    args = parser.parse_args()

    cfg = legsim.load_config(args.config, ["simulation.progress=false"])
    dt = cfg.simulation.timestep
    every_step = legsim.load_config(args.config, ["simulation.progress=false", f"simulation.record_interval={dt}"])
    sim = legsim.Simulation(every_step)
    m = sim.robot.model
    recorded = sim.run()
    assert recorded.status == "ok", recorded.summary["error"]
    states = recorded.state
    n_steps = states.shape[0] - 1
    full = mujoco.mjtState.mjSTATE_FULLPHYSICS
    d = mujoco.MjData(m)
    mujoco.mj_setState(m, d, states[0], STATE)
    x0 = np.zeros((1, mujoco.mj_stateSize(m, full)))
    mujoco.mj_getState(m, d, x0[0], full)
    controls = _controls(m, states[:n_steps])[None]
    rollout_data = mujoco.MjData(m)
    replay, _ = rollout.rollout(m, rollout_data, x0, controls)
    gap = np.abs(replay[0, -1, 1 : 1 + m.nq] - states[n_steps, 1 : 1 + m.nq]).max()

    legsim_best = floor_best = np.inf
    summary = None
    for _ in range(args.rounds):
        run = legsim.Simulation(cfg, sim.robot if cfg == every_step else None)
        t0 = time.perf_counter()
        result = run.run()
        legsim_best = min(legsim_best, time.perf_counter() - t0)
        summary = result.summary
        t0 = time.perf_counter()
        rollout.rollout(m, rollout_data, x0, controls)
        floor_best = min(floor_best, (time.perf_counter() - t0) / n_steps)
    steps = summary["steps"]
    print(f"model: nq={m.nq} nv={m.nv} nu={m.nu}, integrator {cfg.simulation.integrator}, dt={dt} s")
    print(f"replay check: rollout reproduces legsim's trajectory to {gap:.1e} (max |qpos| difference at the end)")
    print(f"us_per_step_floor={floor_best * 1e6:.2f}")
    print(f"us_per_step_legsim={legsim_best / steps * 1e6:.2f}")
    print(f"resteps_per_step={summary['contact_resteps'] / steps:.3f}")
    print(f"rtf={summary['duration_s'] / legsim_best:.2f}")
    print(f"ratio={legsim_best / steps / floor_best:.3f}")


if __name__ == "__main__":
    main()
