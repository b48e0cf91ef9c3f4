"""Learning from pixels: RIG against RIG + Skew-Fit on a visual task, several seeds, same budget.

Each run is ``sb3_skewfit train --algo sac --env ENV [--variant V]`` with the bundled config
(``skewfit``: the env id entry, RIG + Skew-Fit; ``rig``; ``hazan``), evaluated every
``--eval-freq`` steps on the env's presampled goal images with the deterministic policy
(``GoalEvalCallback``: final true-state metric). Then ``sb3_skewfit plot`` draws the curves.

Usage: python benchmarks/bench_visual_learning.py --env SkewFit/VisualDoor-v0 --steps 10000 --seeds 0 1 2
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

METRIC = {
    "SkewFit/VisualDoor-v0": "final_angle_difference",
    "SkewFit/VisualPusher-v0": "final_puck_distance",
    "SkewFit/VisualPickup-v0": "final_object_distance",
}


def train(args, variant: str, seed: int) -> str:
    log_dir = os.path.join(args.out, variant, f"seed{seed}")
    os.makedirs(log_dir, exist_ok=True)
    cmd = [
        sys.executable,
        "-m",
        "sb3_skewfit.cli",
        "train",
        "--algo",
        args.algo,
        "--env",
        args.env,
        *([] if variant == "skewfit" else ["--variant", variant]),
        "-n",
        str(args.steps),
        "--seed",
        str(seed),
        "-f",
        log_dir,
        "--eval-freq",
        str(args.eval_freq),
        "--eval-episodes",
        str(args.eval_episodes),
        "--num-threads",
        "1",
        "--verbose",
        "0",
        "--log-interval",
        "-2",
    ]
    start = time.time()
    with open(os.path.join(log_dir, "train.log"), "w") as log:
        subprocess.run(cmd, check=True, stdout=log, stderr=subprocess.STDOUT)
    print(f"{variant} seed {seed}: {time.time() - start:.0f}s", flush=True)
    return log_dir


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", default="SkewFit/VisualDoor-v0", choices=sorted(METRIC))
    parser.add_argument("--algo", default="sac")
    parser.add_argument("--variants", nargs="+", default=["rig", "skewfit"], help="config variants to compare")
    parser.add_argument("--steps", type=int, default=10000)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--eval-freq", type=int, default=2500)
    parser.add_argument("--eval-episodes", type=int, default=10)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", default="benchmarks/results/visual_learning")
    args = parser.parse_args()
    start = time.time()
    runs = [(v, s) for v in args.variants for s in args.seeds]
    with ThreadPoolExecutor(args.jobs) as pool:
        list(pool.map(lambda vs: train(args, *vs), runs))
    metric = METRIC[args.env]
    from sb3_skewfit.zoo.plotting import find_runs, load_curve

    table = {}
    for v in args.variants:
        finals = []
        for path in find_runs(os.path.join(args.out, v), "evaluations.npz"):
            steps, values = load_curve(path, metric)
            finals.append((int(steps[-1]), float(values[-1])))
        table[v] = finals
    png = os.path.join(args.out, f"{args.env.split('/')[-1]}_{metric}.png")
    subprocess.run(
        [
            sys.executable,
            "-m",
            "sb3_skewfit.cli",
            "plot",
            *[os.path.join(args.out, v) for v in args.variants],
            "--metric",
            metric,
            "--title",
            f"{args.env} ({args.algo})",
            "-o",
            png,
        ],
        check=True,
    )
    with open(os.path.join(args.out, "results.json"), "w") as f:
        json.dump({"args": vars(args), "final": table, "wall_time_s": time.time() - start}, f, indent=2)
    print(f"\n{args.env}, {args.algo}, {args.steps} steps, {metric} at the last evaluation (deterministic policy)\n")
    print(f"| variant | {metric} per seed | mean |\n|---|---|---|")
    for v, finals in table.items():
        vals = [x for _, x in finals]
        print(f"| {v} | {', '.join(f'{x:.3f}' for x in vals)} | {np.mean(vals):.3f} |")
    print(f"\nwall time {time.time() - start:.0f}s; curves: {png}")


if __name__ == "__main__":
    main()
