"""Train a residual policy with PPO (Stable-Baselines3) on top of the CPG trot over rough ground.

The policy adds joint offsets (``action="residual"``, +-``--residual`` rad) to the references
of the open-loop CPG trot (``gait.type = "cpg"``) on ``examples/terrain_rough.toml``'s seeded
ground (1 cm RMS), with Gymnasium's usual locomotion reward (legsim.gym's ``locomotion``: speed
tracking, alive bonus, energy, orientation, fall penalty). It writes the learning curve and the
distance the trained policy walks against the CPG alone, on the same episodes::

    pip install -e '.[rl]'
    python examples/train_ppo.py --out out/ppo            # the README's figure (a benchmark, not CI)
    python examples/train_ppo.py --check                  # the setup and the CPG alone, no training

Prints ``name=value`` lines (``cpg_distance_m``, ``policy_distance_m``: means over
``--eval-episodes`` episodes of ``--episode-time`` s from the same reset noise; ``*_falls``;
``train_s``; ``env_steps_per_s``; ``sb3_check_env_warnings``, from SB3's environment checker) and writes, in ``--out``: ``curve.csv`` (timesteps,
episode return, distance, status of every training episode), ``model.zip`` and
``vecnormalize.pkl`` (the policy and its observation scaling), and the figure ``--figure``.
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from legsim.extras import MissingExtra, require
from legsim.gym import QuadrupedEnv

ROOT = Path(__file__).resolve().parent.parent
CONFIG = ROOT / "examples" / "terrain_rough.toml"
FIGURE = ROOT / "docs" / "images" / "ppo_learning_curve.png"


def make_env(args) -> QuadrupedEnv:
    """One environment: the CPG trot on the rough ground, residual actions, the locomotion reward
    (reset by whoever steps it: :func:`episode`, or Stable-Baselines3 with its seeds)."""
    return QuadrupedEnv(
        CONFIG,
        ["gait.type=cpg"],
        action="residual",
        reward="locomotion",
        episode_time=args.episode_time,
        residual_range=args.residual,
        target_speed=args.target_speed,
        reset_noise=0.02,
    )


def episode(env: QuadrupedEnv, seed: int, policy=None) -> dict:
    """One episode from ``reset(seed=seed)``: the summary of legsim's environment. ``policy``:
    observation -> normalised action (None: zero residuals, the CPG alone)."""
    obs, _ = env.reset(seed=seed)
    zero = np.zeros(env.action_space.shape, dtype=env.action_space.dtype)
    while True:
        action = zero if policy is None else policy(obs)
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            return info["summary"]


def evaluate(args, seeds, policy=None) -> list[dict]:
    env = make_env(args)
    return [episode(env, s, policy) for s in seeds]


def report(name: str, runs: list[dict]) -> None:
    distances = [r["distance_m"] for r in runs]
    print(f"{name}_distance_m={np.mean(distances):.3f}")
    print(f"{name}_distance_min_m={np.min(distances):.3f}")
    print(f"{name}_falls={sum(bool(r['fell']) for r in runs)}")


def train(args, out: Path):
    """PPO on ``args.envs`` processes; returns (model, observation normaliser, curve rows, seconds)."""
    sb3 = require("stable_baselines3", "rl", "examples/train_ppo.py")
    import torch
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.env_checker import check_env
    from stable_baselines3.common.vec_env import SubprocVecEnv, VecNormalize

    with warnings.catch_warnings(record=True) as caught:  # SB3's own checker on the env it trains
        warnings.simplefilter("always")
        check_env(make_env(args), warn=True)
    for w in caught:
        print(f"sb3_check_env_warning: {w.message}", file=sys.stderr)
    print(f"sb3_check_env_warnings={len(caught)}")
    torch.set_num_threads(1)  # (the environments take the cores)
    rows: list[tuple[int, float, float, str]] = []

    class Curve(BaseCallback):
        """Every finished training episode: its return, distance and status."""

        def __init__(self):
            super().__init__()
            self.returns = np.zeros(args.envs)

        def _on_step(self) -> bool:
            self.returns += self.locals["rewards"]
            for i, info in enumerate(self.locals["infos"]):
                if "summary" in info:
                    s = info["summary"]
                    rows.append((self.num_timesteps, float(self.returns[i]), s["distance_m"], str(s["status"])))
                    self.returns[i] = 0.0
            return True

    venv = VecNormalize(
        SubprocVecEnv([lambda: make_env(args)] * args.envs),
        norm_obs=True,
        norm_reward=True,
        clip_obs=10.0,
    )
    model = sb3.PPO(
        "MlpPolicy",
        venv,
        n_steps=args.n_steps,
        batch_size=256,
        n_epochs=5,
        learning_rate=3e-4,
        gamma=0.99,
        gae_lambda=0.95,
        clip_range=0.2,
        policy_kwargs={"net_arch": [64, 64], "log_std_init": args.log_std},
        seed=args.seed,
        device="cpu",
        verbose=0,
    )
    t0 = time.perf_counter()
    model.learn(total_timesteps=args.timesteps, callback=Curve())
    seconds = time.perf_counter() - t0
    model.save(out / "model.zip")
    venv.save(str(out / "vecnormalize.pkl"))
    venv.training = False
    return model, venv, rows, seconds


def write_curve(rows, path: Path) -> None:
    tmp = path.with_suffix(".part")
    with tmp.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["timesteps", "episode_return", "distance_m", "status"])
        w.writerows(rows)
    os.replace(tmp, path)


def draw(rows, cpg: list[dict], policy: list[dict], args, path: Path) -> None:
    """The learning curve (each episode's distance and a running mean) against the CPG alone."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps = np.array([r[0] for r in rows], dtype=float)
    dist = np.array([r[2] for r in rows])
    fig, ax = plt.subplots(figsize=(7, 3.6), dpi=110)
    ax.plot(steps, dist, ".", ms=3, color="0.6", label="training episodes")
    if len(dist) >= 10:
        k = max(10, len(dist) // 20)
        ax.plot(steps[k - 1 :], np.convolve(dist, np.ones(k) / k, "valid"), color="C0", label=f"running mean of {k}")
    ax.axhline(np.mean([r["distance_m"] for r in cpg]), color="C3", ls="--", label="CPG alone (evaluation)")
    ax.axhline(np.mean([r["distance_m"] for r in policy]), color="C2", ls="-", label="trained policy (evaluation)")
    ax.set_xlabel("environment steps (20 ms each)")
    ax.set_ylabel(f"distance in {args.episode_time:g} s, m")
    ax.set_title("PPO residual policy on the CPG trot, 1 cm RMS rough ground")
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.stem + ".part.png")
    fig.savefig(tmp)
    os.replace(tmp, path)


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=Path("out/ppo"), help="where the model and curve go")
    p.add_argument("--figure", type=Path, default=FIGURE, help="the learning-curve figure (PNG)")
    p.add_argument("--timesteps", type=int, default=300_000, help="environment steps of training")
    p.add_argument("--envs", type=int, default=2, help="environments, one process each")
    p.add_argument("--n-steps", type=int, default=1024, help="PPO's steps per environment per update")
    p.add_argument("--episode-time", type=float, default=10.0, help="episode length, s")
    p.add_argument("--residual", type=float, default=0.2, help="largest joint offset, rad")
    p.add_argument("--target-speed", type=float, default=0.35, help="the speed the reward tracks, m/s")
    p.add_argument("--log-std", type=float, default=-1.0, help="the policy's initial log standard deviation")
    p.add_argument("--eval-episodes", type=int, default=5)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--check", action="store_true", help="the setup and the CPG alone for 1 s: no training")
    args = p.parse_args(argv)
    seeds = range(1000, 1000 + args.eval_episodes)
    if args.check:
        args.episode_time = 1.0
        report("cpg", evaluate(args, seeds[:1]))
        return
    print("load: {:.2f} {:.2f} {:.2f} (1, 5, 15 min) before the run".format(*os.getloadavg()))
    args.out.mkdir(parents=True, exist_ok=True)
    try:
        model, venv, rows, seconds = train(args, args.out)
    except MissingExtra as e:  # (no Stable-Baselines3: say which extra installs it)
        print(f"error: {e}", file=sys.stderr)
        raise SystemExit(2) from None
    write_curve(rows, args.out / "curve.csv")

    def policy(obs):
        action, _ = model.predict(venv.normalize_obs(obs), deterministic=True)
        return action

    cpg, trained = evaluate(args, seeds), evaluate(args, seeds, policy)
    report("cpg", cpg)
    report("policy", trained)
    print(f"train_s={seconds:.0f}")
    print(f"env_steps_per_s={args.timesteps / seconds:.0f}")
    print(f"training_episodes={len(rows)}")
    draw(rows, cpg, trained, args, args.figure)


if __name__ == "__main__":
    main()
