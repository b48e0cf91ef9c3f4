"""Benchmark: the oracle experiment of App. C.2 on several wall maps, seeds and alphas.

Each (layout, seed, alpha) is one ``run_oracle`` at the C.2 budget (1000 goals and 1000 VAE
batches of 256 per iteration, IWAE with N = 10) with the package defaults otherwise. The grid is
resumable: a run whose ``<out>/runs/<layout>_seed<s>_alpha<a>.json`` exists is skipped, so the
same command after an interruption finishes it (an interrupted run starts again; one run takes
minutes). Several invocations of the same grid on one machine split its runs: a run another live
process holds (``.lock``) is skipped. The report is a markdown table of the normalised goal entropy
per run (maximum over the iterations and mean of the last 5) against the targets, and a PNG of the
curves.

    python benchmarks/paper/bench_oracle_layouts.py --seeds 0 1 2 3 4 --layouts four_rooms u_shape serpentine --jobs 2
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from sb3_skewfit.oracle import OracleConfig, run_oracle
from sb3_skewfit.zoo.sweep import RunLock

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # benchmarks/: _report, _timing
from _report import add_output_args, command_line, emit

REACH = 0.9  # target: goal entropy reached by alpha = -1
HOLD = 0.85  # and held over the last 5 iterations
LAST = 5


def run_path(out: str, layout: str, seed: int, alpha: float) -> str:
    return os.path.join(out, "runs", f"{layout}_seed{seed}_alpha{alpha:g}.json")


def run_one(out: str, layout: str, seed: int, alpha: float, iterations: int, overrides: dict) -> dict | None:
    """One oracle run, or its stored result; None if another process is running it now."""
    path = run_path(out, layout, seed, alpha)
    if os.path.isfile(path):
        with open(path) as f:
            return json.load(f)
    # Two invocations of the same grid share its runs instead of repeating them.
    os.makedirs(os.path.dirname(path), exist_ok=True)
    lock = RunLock(os.path.dirname(path), os.path.basename(path) + ".lock")
    if not lock.acquire():
        print(f"{layout} seed {seed} alpha {alpha:g}: running in another process, skipped", flush=True)
        return None
    try:
        return _run(path, layout, seed, alpha, iterations, overrides)
    finally:
        lock.release()


def _run(path: str, layout: str, seed: int, alpha: float, iterations: int, overrides: dict) -> dict:
    config = OracleConfig(
        alpha=alpha, seed=seed, iterations=iterations, env_kwargs={"walls": layout}, verbose=False, **overrides
    )
    start = time.time()
    result = run_oracle(config)
    keep = ("entropy_goals", "entropy_states", "entropy_buffer", "entropy_skewed", "ess_fraction", "vae_kl")
    record = {
        "layout": layout,
        "seed": seed,
        "alpha": alpha,
        "seconds": time.time() - start,
        "config": result["config"],
        "curves": {k: [it[k] for it in result["iterations"]] for k in keep},
        "final_heatmaps": result["final_heatmaps"],
        "walls": result["walls"],
    }
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path + ".tmp", "w") as f:
        json.dump(record, f)
    os.replace(path + ".tmp", path)
    goals = record["curves"]["entropy_goals"]
    print(
        f"{layout} seed {seed} alpha {alpha:g}: max {max(goals):.3f}, last {LAST} {np.mean(goals[-LAST:]):.3f} "
        f"({record['seconds']:.0f} s)",
        flush=True,
    )
    return record


def report(records: list[dict], layouts: list[str], alphas: list[float]) -> list[str]:
    lines = [
        "| layout | alpha | seed | max goal entropy | mean of last 5 | meets (>= 0.9, >= 0.85) |",
        "|---|---|---|---|---|---|",
    ]
    for layout in layouts:
        for alpha in alphas:
            rows = sorted((r for r in records if r["layout"] == layout and r["alpha"] == alpha), key=lambda r: r["seed"])
            for r in rows:
                goals = r["curves"]["entropy_goals"]
                top, last = max(goals), float(np.mean(goals[-LAST:]))
                meets = "yes" if top >= REACH and last >= HOLD else "no"
                lines.append(
                    f"| {layout} | {alpha:g} | {r['seed']} | {top:.3f} | {last:.3f} | "
                    f"{meets if alpha != 0 else '(baseline)'} |"
                )
            if rows:
                lasts = [float(np.mean(r["curves"]["entropy_goals"][-LAST:])) for r in rows]
                lines.append(
                    f"| {layout} | {alpha:g} | mean of {len(rows)} | | {np.mean(lasts):.3f} "
                    f"(min {min(lasts):.3f}, max {max(lasts):.3f}) | |"
                )
    return lines


def plot(records: list[dict], layouts: list[str], alphas: list[float], path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = (("entropy_goals", "generated goals"), ("entropy_states", "visited states"))
    fig, axes = plt.subplots(len(rows), len(layouts), figsize=(4.5 * len(layouts), 3.2 * len(rows)), squeeze=False)
    for (key, what), row in zip(rows, axes, strict=False):
        for ax, layout in zip(row, layouts, strict=False):
            for alpha, color in zip(alphas, ("tab:red", "tab:blue", "tab:green", "tab:gray"), strict=False):
                curves = [r["curves"][key] for r in records if r["layout"] == layout and r["alpha"] == alpha]
                if not curves:
                    continue
                n = min(len(c) for c in curves)
                data = np.array([c[:n] for c in curves])
                x = np.arange(n)
                ax.plot(x, data.mean(0), color=color, label=f"alpha = {alpha:g} ({len(curves)} seeds)")
                ax.fill_between(x, data.min(0), data.max(0), color=color, alpha=0.2)
            if key == "entropy_goals":
                ax.axhline(REACH, color="k", lw=0.8, ls="--")
            ax.set_title(f"{layout}: {what}")
            ax.set_xlabel("iteration")
            ax.set_ylim(0, 1)
        row[0].set_ylabel("normalised entropy\n(mean, min-max over seeds)")
    axes[0][0].legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    parser.add_argument("--layouts", nargs="+", default=["four_rooms", "u_shape", "serpentine"])
    parser.add_argument("--alphas", type=float, nargs="+", default=[-1.0, 0.0])
    parser.add_argument("--iterations", type=int, default=50)
    parser.add_argument("--jobs", type=int, default=2, help="runs in parallel (one torch thread each)")
    parser.add_argument("--results", default="benchmarks/results/oracle_layouts", help="folder of the runs and the PNG")
    parser.add_argument("--uniform-fraction", type=float, default=None, help="override OracleConfig.uniform_fraction")
    parser.add_argument("--report-only", action="store_true", help="report the finished runs only")
    add_output_args(parser)
    args = parser.parse_args(argv)
    overrides = {} if args.uniform_fraction is None else {"uniform_fraction": args.uniform_fraction}
    # Seed-major: a stopped grid has every layout and alpha at the first seeds.
    grid = [(layout, seed, alpha) for seed in args.seeds for layout in args.layouts for alpha in args.alphas]
    if args.report_only:
        records = [
            run_one(args.results, *g, args.iterations, overrides) for g in grid if os.path.isfile(run_path(args.results, *g))
        ]
    else:
        with ProcessPoolExecutor(max_workers=args.jobs) as pool:
            futures = [pool.submit(run_one, args.results, *g, args.iterations, overrides) for g in grid]
            records = [r for r in (f.result() for f in futures) if r is not None]
    defaults = dataclasses.asdict(OracleConfig())
    lines = [
        f"Command: `{command_line(argv)}`",
        "",
        f"Oracle defaults: uniform_fraction {overrides.get('uniform_fraction', defaults['uniform_fraction'])}, "
        f"max_weight_ratio {defaults['max_weight_ratio']}, N {defaults['n_importance_samples']}, "
        f"{defaults['vae_batches']} batches of {defaults['batch_size']} per iteration; "
        f"{len(records)} of {len(grid)} runs finished",
        "",
        *report(records, args.layouts, args.alphas),
    ]
    emit(lines, args)
    if records:
        plot(records, args.layouts, args.alphas, os.path.join(args.results, "oracle_layouts.png"))


if __name__ == "__main__":
    main()
