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
    for logdir, label in zip(logdirs, labels, strict=False):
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
    from sb3_skewfit.zoo.config import plain_text

    parser = argparse.ArgumentParser(
        prog="sb3_skewfit plot", description=plain_text(__doc__), formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("logdirs", nargs="+", help="one folder of runs per method")
    parser.add_argument(
        "--metric",
        default="results",
        help="'results' (mean eval reward), 'successes', or a true-state metric such as final_angle_difference",
    )
    parser.add_argument("--labels", nargs="*", default=None)
    parser.add_argument("--title", default=None)
    parser.add_argument("-o", "--output", default="learning_curves.png")
    args = parser.parse_args(argv)
    summary = plot(args.logdirs, args.metric, args.output, args.labels, args.title)
    for label, s in summary.items():
        print(f"{label}: {s['runs']} runs, final {args.metric} {s['mean'][-1]:.4f} at {s['steps'][-1]} steps")
    print(f"wrote {args.output}")


# ------------------------------------------------------------------ the oracle experiment (App. C.2)
def make_figure(results: dict):
    """Entropy curves (goals / states / buffer, ESS) per run and the last iteration's heatmaps.

    :param results: the output of :func:`run_alphas` (or ``{"runs": [run_oracle(...)]}``), with
        optional ``"names"``, one legend label per run
    :return: a matplotlib Figure
    """
    import matplotlib.pyplot as plt
    from matplotlib.colors import PowerNorm
    from matplotlib.patches import Rectangle

    runs = results["runs"]
    names = results.get("names") or [f"alpha = {run['config']['alpha']:g}" for run in runs]
    # Row 0: the curves; then one row of heatmaps (goals, buffer) per two runs.
    rows = 1 + (len(runs) + 1) // 2
    fig = plt.figure(figsize=(15, 3.8 * rows))
    grid = fig.add_gridspec(rows, 4)
    curves = [("entropy_goals", "generated goals"), ("entropy_states", "states reached"), ("entropy_buffer", "whole buffer")]
    for k, (key, title) in enumerate(curves):
        ax = fig.add_subplot(grid[0, k])
        for name, run in zip(names, runs, strict=False):
            its = [r["iteration"] for r in run["iterations"]]
            ax.plot(its, [r[key] for r in run["iterations"]], label=name)
        ax.axhline(1.0, color="k", ls="--", lw=1, label="max (uniform)")
        ax.set_ylim(0, 1.05)
        ax.set_title(f"H({title}) / log(#cells)", fontsize=10)
        ax.set_xlabel("iteration")
        if k == 0:
            ax.legend(fontsize=7)
    ax = fig.add_subplot(grid[0, 3])
    for name, run in zip(names, runs, strict=False):
        ax.plot([r["iteration"] for r in run["iterations"]], [100 * r["ess_fraction"] for r in run["iterations"]], label=name)
    ax.set_yscale("log")
    ax.set_title("ESS of the skew weights (% of buffer)", fontsize=10)
    ax.set_xlabel("iteration")

    for j, (name, run) in enumerate(zip(names, runs, strict=False)):
        low, high = run["low"], run["high"]
        extent = (low[0], high[0], low[1], high[1])
        for k, key in enumerate(("goals", "buffer")):
            ax = fig.add_subplot(grid[1 + j // 2, 2 * (j % 2) + k])
            counts = np.asarray(run["final_heatmaps"][key], dtype=float)
            ax.imshow(counts.T, origin="lower", extent=extent, cmap="viridis", norm=PowerNorm(0.4))
            for x0, y0, x1, y1 in run["walls"]:
                x0, x1 = max(x0, low[0]), min(x1, high[0])
                y0, y1 = max(y0, low[1]), min(y1, high[1])
                ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, color="white"))
            last = run["iterations"][-1]
            label = "generated goals" if key == "goals" else "buffer states"
            ax.set_title(f"{name}: {label}\nit {last['iteration']}, H = {last['entropy_' + key]:.2f}", fontsize=9)
            ax.set_xticks([])
            ax.set_yticks([])
    fig.tight_layout()
    return fig


def plot_results(results: dict, path: str) -> None:
    """:func:`make_figure` written to a PNG (missing parent folders are created).

    :param results: the output of :func:`run_alphas`
    :param path: PNG file to write
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = make_figure(results)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
