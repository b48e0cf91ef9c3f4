"""Where a Four Rooms run's final evaluation goals were reached and missed, one panel per arm.

Reads the raw data of a sweep report (``<out>/report/runs/<run id>/result.json``: the final
evaluation's goals and per-episode successes) and draws, for one seed, each arm's 100 evaluation
goals over the walls: green reached, red missed; the star is the start.

Usage: python benchmarks/analysis/four_rooms_goal_grid.py docs/results/four_rooms --seed 0
"""

from __future__ import annotations

import argparse
import glob
import json
import os

import numpy as np


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("out", help="the sweep folder that holds report/runs/")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--output", default=None, help="default: <out>/report/goal_grid_seed<seed>.png")
    args = parser.parse_args(argv)
    import gymnasium as gym
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import sb3_skewfit.envs  # noqa: F401

    paths = sorted(glob.glob(os.path.join(args.out, "report", "runs", f"*_seed{args.seed}", "result.json")))
    results = [json.load(open(p)) for p in paths]
    results = [r for r in results if "desired_goals" in r["final"]]
    if not results:
        raise SystemExit(f"no finished run of seed {args.seed} with evaluation goals under {args.out}/report/runs")
    walls = gym.make("SkewFit/FourRooms-v0").unwrapped.walls
    fig, axes = plt.subplots(1, len(results), figsize=(3.6 * len(results), 3.8), squeeze=False)
    for ax, r in zip(axes[0], results, strict=True):
        for x0, y0, x1, y1 in walls:
            ax.add_patch(plt.Rectangle((x0, y0), x1 - x0, y1 - y0, color="0.3"))
        goals, hit = np.array(r["final"]["desired_goals"]), np.array(r["final"]["successes"], dtype=bool)
        ax.scatter(*goals[hit].T, s=10, c="tab:green", label="reached")
        ax.scatter(*goals[~hit].T, s=10, c="tab:red", label="missed")
        ax.plot([-8.5], [-8.5], "b*", markersize=10)
        variant = r["spec"]["variant"] or "default"
        ax.set_title(f"{variant}, seed {args.seed}: success {r['final']['success_rate']:.2f}", fontsize=9)
        ax.set(xlim=(-10, 10), ylim=(-10, 10), aspect="equal", xticks=[], yticks=[])
    axes[0][0].legend(loc="upper left", fontsize=7)
    fig.tight_layout()
    output = args.output or os.path.join(args.out, "report", f"goal_grid_seed{args.seed}.png")
    fig.savefig(output, dpi=90)
    print(f"wrote {output}")


if __name__ == "__main__":
    main()
