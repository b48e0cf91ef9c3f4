"""Benchmark: the oracle Four Rooms experiment of App. C.2 with the appendix budget.

1000 goals per iteration, 1000 VAE batches of 256 per iteration (C.2), IWAE with N = 10 (C.1),
for alpha in {-1, -0.5, 0}; optionally alpha = -1 again with the weight-truncation stabiliser
(a named deviation from the paper, which has no clipping). Prints a markdown table of the
normalised entropies (generated goals / reached states / whole buffer) per iteration for each
run, and writes the JSON and PNG to benchmarks/results/.

    python benchmarks/paper/bench_oracle.py --iterations 50 --jobs 2 --stabilised-ratio 100

Runs are independent processes (``--jobs``), one torch thread each.
"""

from __future__ import annotations

import argparse
import dataclasses
import multiprocessing
import os
import platform
import sys
import time
from dataclasses import dataclass, field

from sb3_skewfit.oracle import OracleConfig, run_oracle, write_results
from sb3_skewfit.zoo.plotting import plot_results


@dataclass
class BenchConfig:
    """Arguments of the benchmark."""

    alphas: list[float] = field(default_factory=lambda: [-1.0, -0.5, 0.0])
    """skew exponents run with the paper's settings (no stabiliser)"""
    iterations: int = 50
    """oracle iterations per run"""
    seed: int = 0
    """seed shared by all runs (same initial states and initial VAE)"""
    stabilised_ratio: float | None = None
    """if set, also run alpha = -1 with max_weight_ratio = this value (deviation from the paper)"""
    extra_seeds: list[int] = field(default_factory=list)
    """further seeds for alpha = -1 without the stabiliser (seed sensitivity)"""
    jobs: int = 1
    """runs in parallel (processes, one torch thread each)"""
    output_dir: str = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "results")
    """where oracle_four_rooms.json / .png go"""
    table_every: int = 5
    """print every n-th iteration in the table (and the last one)"""


def run_named(item: tuple[str, OracleConfig]) -> tuple[str, dict]:
    name, config = item
    return name, run_oracle(config)


def main(argv: list[str] | None = None) -> None:
    defaults = BenchConfig()
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--alphas", type=float, nargs="+", default=defaults.alphas)
    parser.add_argument("--iterations", type=int, default=defaults.iterations)
    parser.add_argument("--seed", type=int, default=defaults.seed)
    parser.add_argument("--stabilised-ratio", type=float, default=defaults.stabilised_ratio)
    parser.add_argument("--extra-seeds", type=int, nargs="*", default=defaults.extra_seeds)
    parser.add_argument("--jobs", type=int, default=defaults.jobs)
    parser.add_argument("--output-dir", default=defaults.output_dir)
    parser.add_argument("--table-every", type=int, default=defaults.table_every)
    bench = BenchConfig(**vars(parser.parse_args(argv)))

    # C.2 budget; everything else is OracleConfig's default (App. C.1 / C.2 values).
    base = OracleConfig(
        iterations=bench.iterations, goals_per_iteration=1000, vae_batches=1000, batch_size=256, seed=bench.seed, threads=1
    )
    runs = [(f"alpha={a:g}", dataclasses.replace(base, alpha=a)) for a in bench.alphas]
    runs += [(f"alpha=-1 seed={s}", dataclasses.replace(base, alpha=-1.0, seed=s)) for s in bench.extra_seeds]
    if bench.stabilised_ratio is not None:
        runs.append(
            (
                f"alpha=-1 truncated@{bench.stabilised_ratio:g}/N",
                dataclasses.replace(base, alpha=-1.0, max_weight_ratio=bench.stabilised_ratio),
            )
        )

    start = time.perf_counter()
    if bench.jobs > 1:
        with multiprocessing.get_context("spawn").Pool(bench.jobs) as pool:
            done = dict(pool.map(run_named, runs, chunksize=1))
    else:
        done = dict(map(run_named, runs))
    total = time.perf_counter() - start

    results = {
        "runs": [done[name] for name, _ in runs],
        "names": [name for name, _ in runs],
        "total_seconds": total,
        "machine": f"{platform.processor() or platform.machine()}, " f"{os.cpu_count()} CPUs",
        "command": " ".join(["python", *sys.argv]),
    }
    os.makedirs(bench.output_dir, exist_ok=True)
    json_path = os.path.join(bench.output_dir, "oracle_four_rooms.json")
    png_path = os.path.join(bench.output_dir, "oracle_four_rooms.png")
    write_results(results, json_path)
    plot_results(results, png_path)

    for name, run in zip(results["names"], results["runs"], strict=False):
        its = run["iterations"]
        print(
            f"\n### {name}  (max entropy 1.0 = {run['max_entropy_nats']:.3f} nats; "
            f"{sum(r['seconds'] for r in its):.0f} s, {sum(r['seconds'] for r in its) / len(its):.1f} s/iteration)\n"
        )
        print("| iteration | goals | states | buffer | skewed | ESS % | VAE KL | s |")
        print("|---|---|---|---|---|---|---|---|")
        for r in its:
            if r["iteration"] % bench.table_every == 0 or r["iteration"] == len(its) - 1:
                print(
                    f"| {r['iteration']} | {r['entropy_goals']:.3f} | {r['entropy_states']:.3f} | "
                    f"{r['entropy_buffer']:.3f} | {r['entropy_skewed']:.3f} | {100 * r['ess_fraction']:.1f} | "
                    f"{r['vae_kl']:.2f} | {r['seconds']:.1f} |"
                )
        first = next((r["iteration"] for r in its if r["entropy_states"] >= 0.9), None)
        print(
            f"\nfirst iteration with H(states) >= 0.9: {first}; "
            f"max H(goals) {max(r['entropy_goals'] for r in its):.3f}, "
            f"final H(buffer) {its[-1]['entropy_buffer']:.3f}"
        )
    print(f"\ntotal wall time {total:.0f} s; wrote {json_path} and {png_path}")


if __name__ == "__main__":
    main()
