"""Learning curves from rl_zoo3 run folders: ``sb3_skewfit plot LOGDIR [LOGDIR ...]``.

Each LOGDIR is a folder holding runs (``<algo>/<ENV>_<n>/`` as rl_zoo3 writes them, or any folder
below it). Per run the curve is read from ``evaluations.npz`` (SB3's EvalCallback: a metric per
evaluation); :class:`~sb3_skewfit.callbacks.GoalEvalCallback` adds the true-state metrics there
as ``final_<metric>`` arrays. Runs of one
LOGDIR are one method: the plot shows the mean over its runs (seeds) and the spread (min-max
band), one line per LOGDIR, against env steps.
"""

from __future__ import annotations

import argparse
import glob
import os

import numpy as np


def find_runs(logdir: str, filename: str) -> list[str]:
    """Files named ``filename`` anywhere below ``logdir``, sorted."""
    return sorted(glob.glob(os.path.join(logdir, "**", filename), recursive=True))


def load_curve(path: str, metric: str) -> tuple[np.ndarray, np.ndarray]:
    """(timesteps, metric per evaluation averaged over its episodes) of one run."""
    data = np.load(path)
    if metric not in data.files:
        raise ValueError(f"{path} has no metric {metric!r}: it has {sorted(data.files)}")
    values = np.asarray(data[metric], dtype=np.float64)
    values = values.reshape(len(values), -1).mean(axis=1)
    return np.asarray(data["timesteps"]), values


def aggregate(curves: list[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Mean, min and max over runs at the evaluation steps they share."""
    n = min(len(t) for t, _ in curves)
    steps = curves[0][0][:n]
    values = np.stack([v[:n] for _, v in curves])
    return steps, values.mean(0), values.min(0), values.max(0)


def plot(logdirs: list[str], metric: str, output: str, labels: list[str] | None = None, title: str | None = None) -> dict:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    filename = "evaluations.npz"
    labels = labels or [os.path.basename(os.path.normpath(d)) for d in logdirs]
    if len(labels) != len(logdirs):
        raise ValueError(f"--labels: got {len(labels)} labels for {len(logdirs)} log folders")
    summary = {}
    fig, ax = plt.subplots(figsize=(6, 4))
    for logdir, label in zip(logdirs, labels):
        if not os.path.isdir(logdir):
            raise FileNotFoundError(f"log folder {logdir} does not exist")
        paths = find_runs(logdir, filename)
        if not paths:
            raise FileNotFoundError(f"no {filename} below {logdir}: train with --eval-freq > 0")
        steps, mean, low, high = aggregate([load_curve(p, metric) for p in paths])
        ax.plot(steps, mean, label=f"{label} ({len(paths)} runs)")
        ax.fill_between(steps, low, high, alpha=0.2)
        summary[label] = {"runs": len(paths), "steps": steps.tolist(), "mean": mean.tolist()}
    ax.set_xlabel("env steps")
    ax.set_ylabel(metric.replace("_", " "))
    ax.set_title(title or metric)
    ax.legend()
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(output)), exist_ok=True)
    fig.savefig(output, dpi=120)
    plt.close(fig)
    return summary


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="sb3_skewfit plot", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("logdirs", nargs="+", help="one folder of runs per method")
    parser.add_argument("--metric", default="results",
                        help="'results' (mean eval reward), 'successes', or a true-state metric such as final_angle_difference")
    parser.add_argument("--labels", nargs="*", default=None)
    parser.add_argument("--title", default=None)
    parser.add_argument("-o", "--output", default="learning_curves.png")
    args = parser.parse_args(argv)
    summary = plot(args.logdirs, args.metric, args.output, args.labels, args.title)
    for label, s in summary.items():
        print(f"{label}: {s['runs']} runs, final {args.metric} {s['mean'][-1]:.4f} at {s['steps'][-1]} steps")
    print(f"wrote {args.output}")
