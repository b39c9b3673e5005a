"""Cost of a legsim physics step against the engine floor, measured in one run.

The floor is MuJoCo stepping the same compiled model with no Python in the loop:
``mujoco.rollout`` replaying, held over each step, the controls legsim computed in
a first run, so that both step through the same 7 s trot (checked: the replay
reproduces legsim's trajectory). legsim's step adds the soil kernel,
the PD feed-forward, recording and the fall / divergence checks. Both are timed
in alternating rounds and the best round of each is kept, so that load from other
processes on a shared machine hurts both alike.

Prints the real-time factor of the paper's 7 s trot, then ``ratio=X`` on the last
line (target: at most 1.5).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import mujoco
import numpy as np
from mujoco import rollout

import legsim
from legsim.simulation import Simulation, initial_state

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "paper_quadruped.toml"


def _controls(m: mujoco.MjModel, states: np.ndarray) -> np.ndarray:
    """(n, nu) ctrl vectors out of (n, nstate) mjSTATE_INTEGRATION rows."""
    d = mujoco.MjData(m)
    out = np.zeros((states.shape[0], m.nu))
    for i, x in enumerate(states):
        mujoco.mj_setState(m, d, x, mujoco.mjtState.mjSTATE_INTEGRATION)
        mujoco.mj_getState(m, d, out[i], mujoco.mjtState.mjSTATE_CTRL)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--config", type=Path, default=EXAMPLE)
    args = parser.parse_args()

    cfg = legsim.load_config(args.config, ["simulation.progress=false"])
    sim = Simulation(cfg)
    m = sim.robot.model
    dt = m.opt.timestep
    n_steps = int(round(cfg.simulation.duration / dt))
    every = int(round(cfg.simulation.record_interval / dt))
    spec = mujoco.mjtState.mjSTATE_INTEGRATION

    # The controls legsim computes during the run, recorded every step: the floor
    # replays them with no Python in the loop, so both step through the same motion.
    d = initial_state(sim.robot, sim.gait, cfg.simulation.initial_clearance)
    full = mujoco.mjtState.mjSTATE_FULLPHYSICS
    x0 = np.zeros((1, mujoco.mj_stateSize(m, full)))
    mujoco.mj_getState(m, d, x0[0], full)
    every_step = np.zeros((n_steps + 1, mujoco.mj_stateSize(m, spec)))
    outcome = sim._loop(d, n_steps, 1, every_step, np.zeros((n_steps + 1, sim.robot.n_joints)))
    assert outcome.error is None and outcome.fell_at is None, outcome
    controls = _controls(m, every_step[:n_steps])[None]
    rollout_data = mujoco.MjData(m)
    replay, _ = rollout.rollout(m, rollout_data, x0, controls)
    final_qpos = replay[0, -1, 1 : 1 + m.nq]
    gap = np.abs(final_qpos - every_step[n_steps, 1 : 1 + m.nq]).max()

    legsim_best = floor_best = np.inf
    for _ in range(args.rounds):
        d = initial_state(sim.robot, sim.gait, cfg.simulation.initial_clearance)
        states = np.zeros((n_steps // every + 1, mujoco.mj_stateSize(m, spec)))
        refs = np.zeros((n_steps // every + 1, sim.robot.n_joints))
        t0 = time.perf_counter()
        sim._loop(d, n_steps, every, states, refs)
        legsim_best = min(legsim_best, (time.perf_counter() - t0) / n_steps)

        t0 = time.perf_counter()
        rollout.rollout(m, rollout_data, x0, controls)
        floor_best = min(floor_best, (time.perf_counter() - t0) / n_steps)

    t0 = time.perf_counter()
    result = legsim.simulate(cfg)
    wall = time.perf_counter() - t0

    # the same loop driven by the CPG (walk, foot paths through IK, oscillators every step)
    cpg_cfg = legsim.load_config(None, ["simulation.progress=false", "gait.type=cpg", "gait.cpg.pattern=walk"])
    cpg = legsim.Simulation(cpg_cfg)
    cpg_best = np.inf
    for _ in range(args.rounds):
        d = initial_state(cpg.robot, cpg.gait, 0.0)
        states = np.zeros((n_steps // every + 1, mujoco.mj_stateSize(m, spec)))
        refs = np.zeros((n_steps // every + 1, cpg.robot.n_joints))
        t0 = time.perf_counter()
        cpg._loop(d, n_steps, every, states, refs)
        cpg_best = min(cpg_best, (time.perf_counter() - t0) / n_steps)
    print(f"model: nq={m.nq} nv={m.nv} nu={m.nu}, integrator {cfg.simulation.integrator}, dt={dt} s")
    print(f"engine floor (mujoco.rollout, controls held): {floor_best * 1e6:.2f} us/step")
    print(f"legsim step (soil kernel, PD, recording, checks): {legsim_best * 1e6:.2f} us/step")
    print(
        f"7 s trot end to end (build, run, signals): {wall:.3f} s wall, "
        f"real_time_factor={cfg.simulation.duration / wall:.1f} (status {result.status})"
    )
    print(f"legsim step with the CPG walk (oscillators + IK every step): {cpg_best * 1e6:.2f} us/step")
    print(f"replay check: rollout reproduces legsim's trajectory to {gap:.1e} (max |qpos| difference at 7 s)")
    print(f"ratio={legsim_best / floor_best:.3f}")


if __name__ == "__main__":
    main()
