"""Where the Ant went: the torso positions a run stored in its replay buffer, one panel per run.

Reads the replay buffer a run saved (its final ``replay_buffer.pkl``, or with ``--step N`` the
checkpoint buffer ``rl_model_replay_buffer_N_steps.pkl``) of sweep run folders or ``sb3_skewfit
train`` experiment folders (``<log folder>/<algo>/<ENV>_<N>``, trained with
``--save-replay-buffer``), takes the achieved goal (torso x, y) of every stored transition and
draws their 2D histogram (log counts) with the +-3 m box the evaluation goals are drawn from.
Per run it reports

- ``positions``: the number of stored transitions;
- ``distance from the start``: median, 90th percentile and maximum of the torso's distance from
  the origin (where every episode starts, up to the reset noise);
- ``outside the goal box``: the share of stored positions outside +-3 m;
- ``box cells visited``: the share of the goal box's 0.25 m cells (576) holding at least one stored
  position, a coverage of the region the agent is evaluated on.

With ``--counts FILE.npz`` the histograms (0.1 m cells) are written beside the picture, the raw data
of the picture.

Usage: python benchmarks/analysis/ant_visited_positions.py --runs RUN_DIR ... [--labels A B ...]
[--step N] [--output visited.png] [--out table.md]
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # benchmarks/: _report
from _report import add_output_args, command_line, emit

GOAL_BOX = 3.0  # the evaluation goals' +-3 m box (SkewFit/AntGoal-v0's goal_range)
CELL = 0.25  # coverage cells of the goal box
FINE = 0.1  # histogram cells of the picture and of --counts


def buffer_path(run_dir: str, step: int | None) -> str:
    """The buffer file of an experiment folder, or of a sweep run folder's newest experiment that has one."""
    from sb3_skewfit.zoo.sweep.runs import experiment_folders

    name = "replay_buffer.pkl" if step is None else f"rl_model_replay_buffer_{step}_steps.pkl"
    logs = os.path.join(run_dir, "logs")
    algos = sorted(os.listdir(logs)) if os.path.isdir(logs) else []
    folders = [run_dir, *(f for algo in algos for f in experiment_folders(run_dir, algo))]
    for folder in reversed(folders):
        if os.path.isfile(os.path.join(folder, name)):
            return os.path.join(folder, name)
    what = "final replay_buffer.pkl" if step is None else f"checkpoint buffer {name}"
    raise SystemExit(f"{run_dir} has no {what}: pick a run trained with --save-replay-buffer (the sweeps save one)")


def stored_positions(path: str) -> np.ndarray:
    """The achieved goals of every transition stored in the (HER or Skew-Fit) replay buffer at ``path``."""
    from stable_baselines3.common.save_util import load_from_pkl

    buffer = load_from_pkl(path)
    achieved = getattr(buffer, "next_observations", {}).get("achieved_goal")
    if achieved is None or achieved.shape[-1] != 2:
        raise SystemExit(f"{path} holds no 2D achieved goals: pick a run of SkewFit/AntGoal-v0")
    upper = buffer.buffer_size if buffer.full else buffer.pos
    return achieved[:upper].reshape(-1, 2).astype(np.float64)


def summary(positions: np.ndarray) -> dict[str, float]:
    """The table's numbers for one run's stored positions."""
    distance = np.linalg.norm(positions, axis=1)
    inside = np.all(np.abs(positions) <= GOAL_BOX, axis=1)
    n_cells = round(2 * GOAL_BOX / CELL)
    cells = np.floor((positions[inside] + GOAL_BOX) / CELL).astype(int).clip(0, n_cells - 1)
    return {
        "median": float(np.median(distance)),
        "p90": float(np.percentile(distance, 90)),
        "max": float(distance.max()),
        "outside": float(1.0 - inside.mean()),
        "cells": np.unique(cells[:, 0] * n_cells + cells[:, 1]).size / n_cells**2,
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", nargs="+", required=True, help="sweep run folders or experiment folders")
    parser.add_argument("--labels", nargs="*", default=None, help="one panel title per run (default: the folder names)")
    parser.add_argument("--step", type=int, default=None, help="read the checkpoint buffer of this step instead")
    parser.add_argument("--output", default=None, help="write the picture here (PNG)")
    parser.add_argument("--counts", default=None, help="write the 0.1 m histograms here (.npz)")
    add_output_args(parser)
    args = parser.parse_args(argv)
    labels = args.labels or [os.path.basename(os.path.normpath(r)) for r in args.runs]
    if len(labels) != len(args.runs):
        parser.error(f"--labels names {len(labels)} panels for {len(args.runs)} --runs: give one label per run")
    paths = [buffer_path(r, args.step) for r in args.runs]
    positions = [stored_positions(p) for p in paths]
    lines = [
        f"Command: `{command_line(argv)}`",
        "",
        "| run | buffer | positions | distance from the start: median / p90 / max (m) | outside the goal box "
        "| box cells visited |",
        "|---|---|---:|---|---:|---:|",
    ]
    for label, path, pos in zip(labels, paths, positions, strict=True):
        s = summary(pos)
        lines.append(
            f"| {label} | {os.path.basename(path)} | {len(pos)} | {s['median']:.2f} / {s['p90']:.2f} / "
            f"{s['max']:.2f} | {s['outside']:.3f} | {s['cells']:.3f} |"
        )
    emit(lines, args)
    reach = max(4.0, float(np.ceil(max(np.abs(p).max() for p in positions))))
    edges = np.arange(-reach, reach + FINE / 2, FINE)
    histograms = [np.histogram2d(p[:, 0], p[:, 1], bins=[edges, edges])[0].astype(np.int64) for p in positions]
    if args.counts:
        np.savez_compressed(args.counts, edges=edges, labels=np.array(labels), counts=np.stack(histograms))
        print(f"wrote {args.counts}")
    if args.output:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from matplotlib.colors import LogNorm

        fig, axes = plt.subplots(1, len(positions), figsize=(3.6 * len(positions), 3.6), squeeze=False)
        top = max(h.max() for h in histograms)
        for ax, label, h in zip(axes[0], labels, histograms, strict=True):
            shown = np.ma.masked_equal(h.T, 0)
            image = ax.pcolormesh(edges, edges, shown, norm=LogNorm(vmin=1, vmax=top), cmap="viridis")
            ax.add_patch(plt.Rectangle((-GOAL_BOX, -GOAL_BOX), 2 * GOAL_BOX, 2 * GOAL_BOX, fill=False, color="tab:red"))
            ax.plot([0], [0], "r*", markersize=8)
            ax.set_title(label, fontsize=9)
            ax.set(xlim=(-reach, reach), ylim=(-reach, reach), aspect="equal", xlabel="x (m)")
        axes[0][0].set_ylabel("y (m)")
        fig.colorbar(image, ax=axes[0].tolist(), shrink=0.8, label="stored positions per 0.1 m cell")
        fig.savefig(args.output, dpi=90, bbox_inches="tight")
        print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
