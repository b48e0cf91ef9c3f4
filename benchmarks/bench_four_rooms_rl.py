"""RL on Four Rooms: SAC + Skew-Fit (the bundled entry: alpha = -2, exploration and relabelling goals from p_skewed)
against the same system with alpha = 0 and against SAC + plain HER on the env's own goals.

Each run is ``sb3_skewfit train --env SkewFit/FourRooms-v0 --variant ...`` (the bundled zoo
config), saved with its replay buffer, with evaluations on the env's goals every ``--eval-freq``
steps (the learning curve, ``evaluations.npz``) and the CLI's final evaluation. The sweep is
resumable: a run whose ``<out>/runs/<method>_seed<seed>.json`` exists is skipped, so the same command after an interruption
finishes the sweep (an interrupted run starts again). After the same number of steps we measure

- coverage: the normalised entropy of the visited states (all transitions stored: the buffer is
  larger than the run) on the 20 x 20 grid, and the fraction of grid cells visited;
- evaluation: final distance to goals drawn uniformly over the free space (the env's own goals),
  deterministic policy, and the success rate at the env's threshold.

Usage: python benchmarks/bench_four_rooms_rl.py --steps 30000 --seeds 0 1 2 3 4 --jobs 2
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

METHODS = {"skewfit": None, "mle": "mle", "her": "her"}


@dataclass
class Args:
    steps: int = 30000
    """env steps per run"""
    seeds: list[int] = field(default_factory=lambda: [0, 1, 2])
    """one run per seed and method"""
    methods: list[str] = field(default_factory=lambda: list(METHODS))
    """skewfit (the bundled entry, alpha = -2), mle (alpha = 0), her (env goals, no VAE)"""
    jobs: int = 2
    """runs in parallel (one torch thread each)"""
    out: str = "benchmarks/results/four_rooms_rl"
    """folder for the runs and results.json"""
    params: list[str] = field(default_factory=list)
    """extra -params overrides passed to every run (name the deviation in RESULTS.md)"""
    eval_episodes: int = 100
    """final evaluation episodes on the env's goals (uniform over the free space)"""
    eval_freq: int = 5000
    """steps between evaluations during training (50 episodes each): the learning curve"""
    report_only: bool = False
    """print the table of the finished runs only (a sweep in progress, or interrupted)"""


def run(args: Args, method: str, seed: int) -> dict:
    """Train and measure one (method, seed), or read its result if a previous sweep finished it."""
    log_dir = os.path.join(args.out, method, f"seed{seed}")
    # Results live outside the (ignored) run folders, so they can be committed and a later sweep skips them.
    result_path = os.path.join(args.out, "runs", f"{method}_seed{seed}.json")
    if os.path.isfile(result_path):
        with open(result_path) as f:
            return json.load(f)
    if os.path.isdir(log_dir):
        shutil.rmtree(log_dir)  # an interrupted run: start it again
    start = time.time()
    run_dir = train(args, method, seed, log_dir)
    result = {"method": method, "seed": seed, "steps": args.steps, "train_time_s": time.time() - start}
    result.update(evaluate(run_dir))
    os.makedirs(os.path.dirname(result_path), exist_ok=True)
    with open(result_path + ".tmp", "w") as f:
        json.dump(result, f, indent=1)
    os.replace(result_path + ".tmp", result_path)
    print(method, {k: v for k, v in result.items() if not isinstance(v, list)}, flush=True)
    return result


def train(args: Args, method: str, seed: int, log_dir: str) -> str:
    """One training run in its own folder (rl_zoo3 numbers runs per folder: parallel runs must not share one)."""
    os.makedirs(log_dir, exist_ok=True)
    cmd = [
        sys.executable,
        "-m",
        "sb3_skewfit.cli",
        "train",
        "--algo",
        "sac",
        "--env",
        "SkewFit/FourRooms-v0",
        "-n",
        str(args.steps),
        "--seed",
        str(seed),
        "-f",
        log_dir,
        "--save-replay-buffer",
        "--eval-freq",
        str(args.eval_freq),
        "--eval-episodes",
        "50",
        "--final-eval-episodes",
        str(args.eval_episodes),
        "--num-threads",
        "1",
        "--verbose",
        "0",
        "--log-interval",
        "-2",
        "--no-progress",
    ]
    if METHODS[method]:
        cmd += ["--variant", METHODS[method]]
    if args.params:
        cmd += ["-params", *args.params]
    start = time.time()
    with open(os.path.join(log_dir, "train.log"), "w") as log:
        subprocess.run(cmd, check=True, stdout=log, stderr=subprocess.STDOUT)
    print(f"{method} seed {seed}: trained in {time.time() - start:.0f}s", flush=True)
    return os.path.join(log_dir, "sac", "SkewFit-FourRooms-v0_1")


def evaluate(run_dir: str) -> dict:
    """Coverage of the stored states, the CLI's final evaluation and the evaluation curve of a run."""
    import gymnasium as gym
    from stable_baselines3.common.save_util import load_from_pkl

    import sb3_skewfit.envs  # noqa: F401
    from sb3_skewfit.metrics import histogram_2d

    unwrapped = gym.make("SkewFit/FourRooms-v0").unwrapped
    buffer = load_from_pkl(os.path.join(run_dir, "replay_buffer.pkl"))
    filled = buffer.buffer_size if buffer.full else buffer.pos
    visited = buffer.next_observations["achieved_goal"][:filled].reshape(-1, 2)
    mask = unwrapped.valid_cell_mask(20)
    counts = histogram_2d(visited, -10.0, 10.0, 20)
    with open(os.path.join(run_dir, "final_evaluation.json")) as f:
        final = json.load(f)
    curve = np.load(os.path.join(run_dir, "evaluations.npz"))
    return {
        "coverage_entropy": float(unwrapped.coverage_entropy(visited)),
        "cells_visited": float(((counts > 0) & mask).sum() / mask.sum()),
        "final_distance": final["final_distance"],
        "final_distance_median": final["final_distance_median"],
        "success_rate": final["success_rate"],
        "curve_steps": curve["timesteps"].tolist(),
        "curve_success": curve["successes"].mean(axis=1).tolist(),
        **{k: final[k] for k in ("successes", "desired_goals", "final_achieved_goals") if k in final},
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    defaults = Args()
    for name, value in vars(defaults).items():
        flag = "--" + name.replace("_", "-")
        if isinstance(value, list):
            parser.add_argument(flag, nargs="*", default=value, type=int if name == "seeds" else str)
        elif isinstance(value, bool):
            parser.add_argument(flag, action="store_true")
        else:
            parser.add_argument(flag, default=value, type=type(value))
    args = Args(**vars(parser.parse_args()))
    for m in args.methods:
        if m not in METHODS:
            parser.error(f"--methods: unknown method {m!r}, use {list(METHODS)}")
    os.makedirs(args.out, exist_ok=True)
    # Seed-major order: an interrupted sweep has comparable seeds of every method.
    runs = [(m, s) for s in args.seeds for m in args.methods]
    start = time.time()
    if args.report_only:
        finished = []
        for m, s in runs:
            path = os.path.join(args.out, "runs", f"{m}_seed{s}.json")
            if os.path.isfile(path):
                with open(path) as f:
                    finished.append(json.load(f))
        args.seeds = sorted({r["seed"] for r in finished})
    else:
        with ThreadPoolExecutor(args.jobs) as pool:
            finished = list(pool.map(lambda ms: run(args, *ms), runs))
    results: dict[str, list[dict]] = {m: [r for r in finished if r["method"] == m] for m in args.methods}
    if not args.report_only:
        with open(os.path.join(args.out, "results.json"), "w") as f:
            json.dump({"args": vars(args), "results": results, "wall_time_s": time.time() - start}, f, indent=2)
    print(f"\nSAC on SkewFit/FourRooms-v0, {args.steps} steps, seeds {args.seeds} (mean +- std over seeds)\n")
    print(
        "| method | success rate (final, 100 episodes) | success, mean of the last 2 evaluations | "
        "final distance | visited-state entropy | cells visited | train time (s) |"
    )
    print("|---|---|---|---|---|---|---|")
    for m, rs in results.items():
        if not rs:
            continue
        last = [float(np.mean(r["curve_success"][-2:])) for r in rs]
        cells = [f"{np.mean([r[k] for r in rs]):.3f} +- {np.std([r[k] for r in rs]):.3f}" for k in ("success_rate",)]
        cells.append(f"{np.mean(last):.3f} +- {np.std(last):.3f}")
        cells += [
            f"{np.mean([r[k] for r in rs]):.3f} +- {np.std([r[k] for r in rs]):.3f}"
            for k in ("final_distance", "coverage_entropy", "cells_visited")
        ]
        cells.append(f"{np.mean([r['train_time_s'] for r in rs]):.0f}")
        print(f"| {m} | " + " | ".join(cells) + " |")
        print("|   per seed | " + ", ".join(f"{r['seed']}: {r['success_rate']:.2f}" for r in rs) + " | | | | | |")
    if any(results.values()):
        print(f"wrote {plot(results, os.path.join(args.out, 'four_rooms_rl.png'))}")
    print(f"\nwall time {time.time() - start:.0f}s")


def plot(results: dict[str, list[dict]], path: str) -> str:
    """Success curves (mean and min-max over seeds) and, per method, where the final evaluation's
    goals were reached (green) or missed (red) over the walls, for the first seed that has them."""
    import gymnasium as gym
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import sb3_skewfit.envs  # noqa: F401

    walls = gym.make("SkewFit/FourRooms-v0").unwrapped.walls
    methods = [m for m, rs in results.items() if rs]
    fig, axes = plt.subplots(1, 1 + len(methods), figsize=(4.2 * (1 + len(methods)), 4))
    for m in methods:
        steps = np.array(results[m][0]["curve_steps"])
        curves = np.array([r["curve_success"] for r in results[m] if len(r["curve_success"]) == len(steps)])
        axes[0].plot(steps, curves.mean(0), label=f"{m} ({len(curves)} seeds)")
        axes[0].fill_between(steps, curves.min(0), curves.max(0), alpha=0.2)
    axes[0].set(xlabel="env steps", ylabel="success on the env's goals", ylim=(0, 1), title="Four Rooms, SAC")
    axes[0].legend(loc="lower right")
    for ax, m in zip(axes[1:], methods, strict=False):
        with_goals = [r for r in results[m] if "desired_goals" in r]
        for x0, y0, x1, y1 in walls:
            ax.add_patch(plt.Rectangle((x0, y0), x1 - x0, y1 - y0, color="0.3"))
        if with_goals:
            r = with_goals[0]
            goals, hit = np.array(r["desired_goals"]), np.array(r["successes"], dtype=bool)
            ax.scatter(*goals[hit].T, s=12, c="tab:green", label="reached")
            ax.scatter(*goals[~hit].T, s=12, c="tab:red", label="missed")
            ax.set_title(f"{m}, seed {r['seed']}: success {r['success_rate']:.2f}")
            ax.legend(loc="upper left", fontsize=7)
        ax.set(xlim=(-10, 10), ylim=(-10, 10), aspect="equal")
        ax.plot([-8.5], [-8.5], "b*", markersize=10)  # the start
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


if __name__ == "__main__":
    main()
