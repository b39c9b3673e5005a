"""Cost of a legsim step against the reference floor, and of the CLI around it, measured in one run.

The reference floor is the same robot with bodies, joints and PD actuators only (no
soil actuators, no ground: ``simulation.ground = false``), stepped by
``mujoco.rollout`` under ``implicitfast`` with the controls held: what MuJoCo itself
costs for this robot. legsim's step is ``legsim.simulate`` on the paper trot at its
default settings (the engine: the soil law and its active set, the PD feed-forward, the
recording and the checks), timed in process. Each figure is the best of ``--rounds``
rounds, and the two sides of every ratio alternate round by round (this machine's speed
drifts over minutes, which would otherwise move one side of a ratio and not the other).

Prints ``name=value`` lines:

* ``us_per_step_floor``, ``us_per_step_legsim`` and their ``ratio``;
* ``us_per_step_own_model``: legsim's own model (soil actuators, ground, the discrete
  integrator) replayed by ``mujoco.rollout`` with the controls that acted (checked to
  reproduce legsim's trajectory), i.e. what the physics legsim simulates costs in MuJoCo,
  and ``ratio_own_model`` (legsim over it); ``us_per_step_own_fast``: the same replay on
  the ``auto`` integrator's implicitfast twin (what MuJoCo alone costs for the steps auto
  takes), ``own_fast_over_floor`` (that over the floor: the part of the ratio MuJoCo itself
  takes) and ``ratio_own_fast`` (legsim over it: legsim's own share);
* ``resteps_per_step`` of the contact's active set;
* ``rtf``: simulated over wall time of ``legsim.simulate`` on the 7 s trot;
* ``cli_overhead_s``: ``legsim run`` from process start to files written, minus the
  in-process simulate time (the two alternating);
* ``import_ratio``: importing ``legsim.cli`` against importing ``mujoco`` alone (each in a
  fresh interpreter, the interpreter's own start subtracted);
* ``legs16_over_legs4``: the per-step cost of 16 legs (chain body) over 4 legs, both
  trotting by CPG, and ``legs16_warnings``, MuJoCo's warnings in that run;
* ``online_ratio``: the CPG trot with contact feedback (an online gait, stepped inside the
  engine) over the same CPG trot offline, per step;
* ``gym_ratio``: physics steps per second of the Gymnasium environment (residual actions of
  zero on the CPG trot: the same run as ``legsim.simulate``'s, bit for bit) over
  ``legsim.simulate``'s on that run.

Only public API is used.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np
from mujoco import rollout

import legsim

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "paper_quadruped.toml"
STATE = mujoco.mjtState.mjSTATE_INTEGRATION
FULL = mujoco.mjtState.mjSTATE_FULLPHYSICS


def rollout_cost(m: mujoco.MjModel, x0: np.ndarray, controls: np.ndarray) -> float:
    """Seconds per step of one ``mujoco.rollout`` of ``controls`` (1, n, nu) from x0 (1, nstate)."""
    data = mujoco.MjData(m)
    t0 = time.perf_counter()
    rollout.rollout(m, data, x0, controls)
    return (time.perf_counter() - t0) / controls.shape[1]


def initial(m: mujoco.MjModel, d: mujoco.MjData) -> np.ndarray:
    x0 = np.zeros((1, mujoco.mj_stateSize(m, FULL)))
    mujoco.mj_getState(m, d, x0[0], FULL)
    return x0


def floor_inputs(cfg, n_steps: int):
    """The reference floor's model, initial state and held controls."""
    bare = legsim.load_config(
        EXAMPLE, ["simulation.progress=false", "simulation.ground=false", "simulation.integrator=implicitfast"]
    )
    robot = legsim.build_model(bare)
    m = robot.model
    d = mujoco.MjData(m)
    d.qpos[3:7] = [1, 0, 0, 0]
    mujoco.mj_forward(m, d)
    hold = np.zeros(m.nu)
    hold[: robot.n_joints] = robot.gains.kp * d.qpos[robot.joint_qpos]  # hold the posture
    return m, initial(m, d), np.tile(hold, (1, n_steps, 1))


def own_model_inputs(cfg):
    """legsim's own model, its t = 0 state and the controls that acted at every step (from a run)."""
    dt = cfg.simulation.timestep
    every = legsim.load_config(EXAMPLE, ["simulation.progress=false", f"simulation.record_interval={dt}"])
    sim = legsim.Simulation(every)
    m = sim.robot.model
    states = sim.run().state
    d = mujoco.MjData(m)
    controls = np.zeros((states.shape[0] - 1, m.nu))
    for i, x in enumerate(states[:-1]):
        mujoco.mj_setState(m, d, x, STATE)
        mujoco.mj_getState(m, d, controls[i], mujoco.mjtState.mjSTATE_CTRL)
    mujoco.mj_setState(m, d, states[0], STATE)
    x0 = initial(m, d)
    replay, _ = rollout.rollout(m, mujoco.MjData(m), x0, controls[None])
    gap = float(np.abs(replay[0, -1, 1 : 1 + m.nq] - states[-1, 1 : 1 + m.nq]).max())
    return m, x0, controls[None], gap


def fast_model(m: mujoco.MjModel) -> mujoco.MjModel:
    """The auto integrator's implicitfast twin of ``m`` (its stiffnesses folded into the dampers)."""
    from legsim.physics.auto_integrator import fast_twin

    return fast_twin(m)[0]


def import_cost(module: str, rounds: int) -> float:
    """Best seconds to import ``module`` in a fresh interpreter, the interpreter's start subtracted."""
    code = f"import time; t = time.perf_counter(); import {module}; print(time.perf_counter() - t)"
    best = np.inf
    for _ in range(rounds):
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
        best = min(best, float(out))
    return best


def cli_wall():
    """A round of ``legsim run`` on the paper trot: () -> (wall seconds, process start to files written, None)."""

    def one() -> tuple[float, None]:
        with tempfile.TemporaryDirectory() as out:
            t0 = time.perf_counter()
            subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "legsim.cli",
                    "run",
                    str(EXAMPLE),
                    "--out",
                    out,
                    "--set",
                    "simulation.progress=false",
                ],
                check=True,
                capture_output=True,
            )
            return time.perf_counter() - t0, None

    return one


def in_process(cfg):
    """A round of ``legsim.simulate(cfg)``: () -> (wall seconds, summary)."""

    def one() -> tuple[float, dict]:
        t0 = time.perf_counter()
        r = legsim.simulate(cfg)
        return time.perf_counter() - t0, r.summary

    return one


def per_step(over: list[str]):
    """A round of ``legsim.simulate`` on the paper trot with ``over``: () -> (seconds per step, summary)."""
    cfg = legsim.load_config(EXAMPLE, ["simulation.progress=false", *over])

    def one() -> tuple[float, dict]:
        t0 = time.perf_counter()
        r = legsim.simulate(cfg)
        return (time.perf_counter() - t0) / r.summary["steps"], r.summary

    return one


def alternating(rounds: int, *runs) -> list[tuple[float, dict | None]]:
    """Best (seconds, summary) of each of ``runs`` over ``rounds`` rounds, one call of each per
    round: the machine's speed, which drifts over minutes here, moves every figure of a ratio alike."""
    best: list[tuple[float, dict | None]] = [(np.inf, None)] * len(runs)
    for _ in range(rounds):
        for i, run in enumerate(runs):
            t, summary = run()
            if t < best[i][0]:
                best[i] = (t, summary)
    return best


def gym_cost(seconds: float):
    """A round of a Gymnasium episode of zero residuals on the CPG trot: () -> (seconds per physics step, None)."""
    from legsim.gym import QuadrupedEnv

    env = QuadrupedEnv(
        EXAMPLE, ["gait.type=cpg"], action="residual", reset_noise=0.0, episode_time=seconds, normalize_actions=False
    )
    zero = np.zeros(env.robot.n_joints)

    def one() -> tuple[float, None]:
        env.reset(seed=0)
        t0 = time.perf_counter()
        steps = 0
        done = False
        while not done:
            _, _, terminated, truncated, _ = env.step(zero)
            steps += env.substeps
            done = terminated or truncated
        return (time.perf_counter() - t0) / steps, None

    return one


def main() -> None:
    print("load: {:.2f} {:.2f} {:.2f} (1, 5, 15 min) before the run".format(*os.getloadavg()))
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()

    cfg = legsim.load_config(EXAMPLE, ["simulation.progress=false"])
    legsim.simulate(cfg)  # compile / load the cached kernels once
    m_own, x_own, u_own, gap = own_model_inputs(cfg)
    n_steps = u_own.shape[1]
    m_floor, x_floor, u_floor = floor_inputs(cfg, n_steps)
    m_fast = fast_model(m_own)
    legsim_best = floor_best = own_best = fast_best = np.inf
    summary = None
    for _ in range(args.rounds):
        t0 = time.perf_counter()
        result = legsim.simulate(cfg)
        legsim_best = min(legsim_best, time.perf_counter() - t0)
        summary = result.summary
        floor_best = min(floor_best, rollout_cost(m_floor, x_floor, u_floor))
        own_best = min(own_best, rollout_cost(m_own, x_own, u_own))
        fast_best = min(fast_best, rollout_cost(m_fast, x_own, u_own))
    steps = summary["steps"]
    legsim_step = legsim_best / steps

    four = ["gait.type=cpg", "simulation.duration=1"]
    sixteen = ["robot.body.layout=chain", "robot.body.n_blocks=8", "robot.legs.n_legs=16", *four]
    (cost4, _), (cost16, s16) = alternating(args.rounds, per_step(four), per_step(sixteen))
    (offline, _), (online, _) = alternating(
        args.rounds, per_step(["gait.type=cpg"]), per_step(["gait.type=cpg", "gait.cpg.feedback=true"])
    )
    (gym_step, _), (cpg_step, _) = alternating(
        args.rounds, gym_cost(7.0), per_step(["gait.type=cpg", "simulation.record_interval=0.02"])
    )
    (cli, _), (simulate_s, _) = alternating(args.rounds, cli_wall(), in_process(cfg))
    import_legsim, import_mujoco = import_cost("legsim.cli", 5), import_cost("mujoco", 5)

    print(
        f"model: nq={m_own.nq} nv={m_own.nv} nu={m_own.nu}, integrator {cfg.simulation.integrator}, "
        f"dt={cfg.simulation.timestep} s; floor model: nu={m_floor.nu}, implicitfast, no ground"
    )
    print(f"replay check: rollout reproduces legsim's trajectory to {gap:.1e} (max |qpos| difference at the end)")
    print(f"us_per_step_floor={floor_best * 1e6:.2f}")
    print(f"us_per_step_own_model={own_best * 1e6:.2f}")
    print(f"us_per_step_legsim={legsim_step * 1e6:.2f}")
    print(f"ratio={legsim_step / floor_best:.3f}")
    print(f"ratio_own_model={legsim_step / own_best:.3f}")
    print(f"us_per_step_own_fast={fast_best * 1e6:.2f}")
    print(f"own_fast_over_floor={fast_best / floor_best:.3f}")
    print(f"ratio_own_fast={legsim_step / fast_best:.3f}")
    print(f"resteps_per_step={summary['contact_resteps'] / steps:.3f}")
    print(f"rtf={summary['duration_s'] / legsim_best:.2f}")
    print(f"cli_overhead_s={cli - simulate_s:.3f}")
    print(f"import_ratio={import_legsim / import_mujoco:.3f}")
    print(f"legs16_over_legs4={cost16 / cost4:.2f}")
    print(f"legs16_warnings={sum(s16['mujoco_warnings'].values())}")
    print(f"online_ratio={online / offline:.3f}")
    print(f"gym_ratio={cpg_step / gym_step:.3f}")


if __name__ == "__main__":
    main()
