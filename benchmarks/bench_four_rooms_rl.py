"""RL on Four Rooms: SAC + Skew-Fit (alpha = -1, exploration and relabelling goals from p_skewed)
against the same system with alpha = 0 and against SAC + plain HER on the env's own goals.

Each run is ``sb3_skewfit train --env SkewFit/FourRooms-v0 --variant ...`` (the bundled zoo
config), saved with its replay buffer. After the same number of steps we measure

- coverage: the normalised entropy of the visited states (all transitions stored: the buffer is
  larger than the run) on the 20 x 20 grid, and the fraction of grid cells visited;
- evaluation: final distance to goals drawn uniformly over the free space (the env's own goals),
  deterministic policy, and the success rate at the env's threshold.

Usage: python benchmarks/bench_four_rooms_rl.py --steps 15000 --seeds 0 1 2 --jobs 2
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

METHODS = {"skewfit": None, "mle": "mle", "her": "her"}


@dataclass
class Args:
    steps: int = 15000
    """env steps per run"""
    seeds: list[int] = field(default_factory=lambda: [0, 1, 2])
    """one run per seed and method"""
    methods: list[str] = field(default_factory=lambda: list(METHODS))
    """skewfit (alpha = -1), mle (alpha = 0), her (env goals, no VAE)"""
    jobs: int = 2
    """runs in parallel (one torch thread each)"""
    out: str = "benchmarks/results/four_rooms_rl"
    """folder for the runs and results.json"""
    params: list[str] = field(default_factory=list)
    """extra -params overrides passed to every run (name the deviation in RESULTS.md)"""
    eval_episodes: int = 200
    """evaluation episodes on uniformly drawn goals"""


def train(args: Args, method: str, seed: int) -> str:
    """One training run in its own folder (rl_zoo3 numbers runs per folder: parallel runs must not share one)."""
    log_dir = os.path.join(args.out, method, f"seed{seed}")
    os.makedirs(log_dir, exist_ok=True)
    cmd = [sys.executable, "-m", "sb3_skewfit.cli", "train", "--algo", "sac", "--env", "SkewFit/FourRooms-v0",
           "-n", str(args.steps), "--seed", str(seed), "-f", log_dir, "--save-replay-buffer", "--eval-freq", "-1",
           "--num-threads", "1", "--verbose", "0", "--log-interval", "-2"]
    if METHODS[method]:
        cmd += ["--variant", METHODS[method]]
    if args.params:
        cmd += ["-params", *args.params]
    start = time.time()
    with open(os.path.join(log_dir, "train.log"), "w") as log:
        subprocess.run(cmd, check=True, stdout=log, stderr=subprocess.STDOUT)
    print(f"{method} seed {seed}: trained in {time.time() - start:.0f}s", flush=True)
    return os.path.join(log_dir, "sac", "SkewFit-FourRooms-v0_1")


def evaluate(run_dir: str, episodes: int, seed: int) -> dict[str, float]:
    import gymnasium as gym
    from stable_baselines3 import SAC
    from stable_baselines3.common.save_util import load_from_pkl

    import sb3_skewfit.envs  # noqa: F401

    env = gym.make("SkewFit/FourRooms-v0")
    unwrapped = env.unwrapped
    buffer = load_from_pkl(os.path.join(run_dir, "replay_buffer.pkl"))
    filled = buffer.buffer_size if buffer.full else buffer.pos
    visited = buffer.next_observations["achieved_goal"][:filled].reshape(-1, 2)
    mask = unwrapped.valid_cell_mask(20)
    from sb3_skewfit.metrics import histogram_2d

    counts = histogram_2d(visited, -10.0, 10.0, 20)
    model = SAC.load(os.path.join(run_dir, "SkewFit-FourRooms-v0.zip"), env=env, buffer_size=1, device="cpu")
    distances, successes = [], []
    for ep in range(episodes):
        obs, _ = env.reset(seed=10_000 + 1000 * seed + ep)
        done = False
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
        distances.append(info["distance"])
        successes.append(info["is_success"])
    return {
        "coverage_entropy": float(unwrapped.coverage_entropy(visited)),
        "cells_visited": float(((counts > 0) & mask).sum() / mask.sum()),
        "final_distance": float(np.mean(distances)),
        "success_rate": float(np.mean(successes)),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    defaults = Args()
    for name, value in vars(defaults).items():
        flag = "--" + name.replace("_", "-")
        if isinstance(value, list):
            parser.add_argument(flag, nargs="*", default=value, type=int if name == "seeds" else str)
        else:
            parser.add_argument(flag, default=value, type=type(value))
    args = Args(**vars(parser.parse_args()))
    for m in args.methods:
        if m not in METHODS:
            parser.error(f"--methods: unknown method {m!r}, use {list(METHODS)}")
    os.makedirs(args.out, exist_ok=True)
    runs = [(m, s) for m in args.methods for s in args.seeds]
    start = time.time()
    with ThreadPoolExecutor(args.jobs) as pool:
        dirs = list(pool.map(lambda ms: train(args, *ms), runs))
    results: dict[str, list[dict[str, float]]] = {m: [] for m in args.methods}
    for (m, s), d in zip(runs, dirs):
        r = evaluate(d, args.eval_episodes, s)
        r["seed"] = s
        results[m].append(r)
        print(m, r, flush=True)
    with open(os.path.join(args.out, "results.json"), "w") as f:
        json.dump({"args": vars(args), "results": results, "wall_time_s": time.time() - start}, f, indent=2)
    print(f"\nSAC on SkewFit/FourRooms-v0, {args.steps} steps, seeds {args.seeds} (mean +- std over seeds)\n")
    print("| method | visited-state entropy (normalised) | cells visited | final distance | success rate |")
    print("|---|---|---|---|---|")
    for m, rs in results.items():
        cells = [f"{np.mean([r[k] for r in rs]):.3f} +- {np.std([r[k] for r in rs]):.3f}"
                 for k in ("coverage_entropy", "cells_visited", "final_distance", "success_rate")]
        print(f"| {m} | " + " | ".join(cells) + " |")
    print(f"\nwall time {time.time() - start:.0f}s")


if __name__ == "__main__":
    main()
