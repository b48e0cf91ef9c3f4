"""The paper-setting Visual Door run (Tables 2-3: batch 1024, 2 updates per step, 10K steps before
training) for as long as a time budget allows, on CUDA where there is one; writes its curve.

It runs ``sb3_skewfit train --algo sac --env SkewFit/VisualDoor-v0 [--variant rig]`` (the bundled
entry) with evaluations on the presampled goal images every ``--eval-freq`` steps, stops it with
SIGINT at the deadline (rl_zoo3 then saves the model as at the end of training), and reports the
final angle difference per evaluation, env steps reached and env steps/s once training started.
Nothing else runs beside it, so the steps/s is the device's.

Usage: python benchmarks/bench_visual_door_gpu.py --minutes 8 --device cuda [--variant rig] [--seed 0]
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--minutes", type=float, default=8.0, help="wall-clock budget of the training")
    parser.add_argument("--device", default="cuda", help="torch device of the policy (the VAE follows CUDA when present)")
    parser.add_argument("--variant", default=None, help="None: RIG + Skew-Fit; 'rig': RIG")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--steps", type=int, default=60_000, help="-n of the run (the deadline usually comes first)")
    parser.add_argument("--eval-freq", type=int, default=2500)
    parser.add_argument("--eval-episodes", type=int, default=20)
    parser.add_argument("--out", default="benchmarks/results/visual_door_gpu")
    parser.add_argument("--params", nargs="*", default=[], help="extra -params overrides (name the deviation)")
    parser.add_argument("--learning-starts", type=int, default=10_000, help="the entry's learning_starts (C.3: 10K)")
    args = parser.parse_args()

    name = args.variant or "skewfit"
    log_dir = os.path.join(args.out, f"{name}_seed{args.seed}")
    os.makedirs(log_dir, exist_ok=True)
    cmd = [
        sys.executable,
        "-m",
        "sb3_skewfit.cli",
        "train",
        "--algo",
        "sac",
        "--env",
        "SkewFit/VisualDoor-v0",
        "-n",
        str(args.steps),
        "--seed",
        str(args.seed),
        "-f",
        log_dir,
        "--device",
        args.device,
        "--eval-freq",
        str(args.eval_freq),
        "--eval-episodes",
        str(args.eval_episodes),
        "--final-eval-episodes",
        "0",
        "--no-progress",
        "--verbose",
        "1",
        "--log-interval",
        "10",
    ]
    if args.variant:
        cmd += ["--variant", args.variant]
    if args.params:
        cmd += ["-params", *args.params]
    start = time.time()
    with open(os.path.join(log_dir, "train.log"), "w") as log:
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)
        try:
            proc.wait(timeout=args.minutes * 60)
        except subprocess.TimeoutExpired:
            proc.send_signal(signal.SIGINT)  # the zoo saves the model on KeyboardInterrupt
            try:
                proc.wait(timeout=120)
            except subprocess.TimeoutExpired:
                proc.kill()
    wall = time.time() - start
    runs = sorted(d for d in os.listdir(os.path.join(log_dir, "sac")) if d.startswith("SkewFit-VisualDoor-v0_"))
    run_dir = os.path.join(log_dir, "sac", runs[-1])
    curve = np.load(os.path.join(run_dir, "evaluations.npz"))
    steps = [int(s) for s in curve["timesteps"]]
    angle = [float(np.mean(v)) for v in curve["final_angle_difference"]]
    monitor = np.loadtxt(os.path.join(run_dir, "0.monitor.csv"), delimiter=",", skiprows=2, ndmin=2)
    reached = int(monitor[:, 1].sum()) if monitor.size else 0
    times = monitor[:, 2] if monitor.size else np.zeros(0)
    lengths = np.cumsum(monitor[:, 1]) if monitor.size else np.zeros(0)
    after = lengths > args.learning_starts  # steps/s once the networks train
    rate = float((lengths[after][-1] - lengths[after][0]) / (times[after][-1] - times[after][0])) if after.sum() > 1 else None
    result = {
        "command": " ".join(cmd),
        "device": args.device,
        "wall_s": wall,
        "env_steps": reached,
        "env_steps_per_s_training": rate,
        "curve_steps": steps,
        "final_angle_difference": angle,
    }
    with open(os.path.join(args.out, f"{name}_seed{args.seed}.json"), "w") as f:
        json.dump(result, f, indent=1)
    print(json.dumps({k: v for k, v in result.items() if k != "command"}, indent=1))


if __name__ == "__main__":
    main()
