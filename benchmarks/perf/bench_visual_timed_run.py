"""One visual task at the paper's settings for a wall-clock budget on one device: env steps/s and the learning curve.

Runs ``sb3_skewfit train --algo sac --env ENV [--variant V] --device DEVICE`` with the bundled entry
(Tables 2-3: SAC [400, 300], batch 1024, 2 updates per env step, C.3's 10K random steps before
training, C.5's VAE schedule), evaluated on the env's presampled goal images every ``--eval-freq``
steps, for ``-n`` env steps or until ``--minutes`` have passed: at the deadline it stops the run
with SIGINT, and the CLI saves it as at the end of training. Then it reads the run's files and
reports

- the env steps reached, and the env steps/s before training starts (random actions) and once it
  has started (SAC and VAE updates and refreshes included), from the episodes' end times in the
  run's monitor file; the episodes during which an evaluation ran are left out;
- the learning curve: at every evaluation, the mean over its episodes of each true-state final
  metric (door: ``final_angle_difference``; pusher: ``final_puck_distance``; pickup:
  ``final_object_distance``; and the hand's) and the success rate.

For the steps/s to be the device's, nothing else should run beside it. ``--tiny`` shrinks the entry
(networks [16, 16], batch 32, 1 update per step, a 2K buffer, 150 random steps, 4 evaluation goal
images, a VAE trained 3 batches every 100 steps): a run of seconds on a CPU, which checks the
command and measures nothing.

Usage: python benchmarks/perf/bench_visual_timed_run.py --env SkewFit/VisualDoor-v0 --device cuda --minutes 8 \\
           [--variant rig] [--seed 0] [--out FILE [--append]]
       python benchmarks/perf/bench_visual_timed_run.py --env SkewFit/VisualPusher-v0 --device cpu --tiny -n 300 \\
           --eval-freq 100
"""

from __future__ import annotations

import argparse
import glob
import json
import os
import re
import signal
import subprocess
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # benchmarks/: _report, _timing
from _report import add_output_args, command_line, emit, machine

ENVS = ("SkewFit/VisualDoor-v0", "SkewFit/VisualPusher-v0", "SkewFit/VisualPickup-v0")

# -params and flags that shrink a visual entry to a run of seconds (those of the tests' pixel runs).
TINY_ARGS = [
    "--eval-env-kwargs",
    "eval_goals:True",
    "n_eval_goals:4",
    "-params",
    "policy_kwargs:dict(net_arch=[16,16])",
    "learning_starts:150",
    "batch_size:32",
    "gradient_steps:1",
    "buffer_size:2000",
    "callback:[{'sb3_skewfit.callbacks.VAETrainingCallback': dict(schedule=[dict(until=None, every=100, batches=3)], "
    "batch_size=16, start_step=100, model_class='conv', log_images=0)}]",
]


def train_command(args: argparse.Namespace, log_folder: str) -> list[str]:
    cmd = [sys.executable, "-m", "sb3_skewfit.cli", "train", "--algo", "sac", "--env", args.env]
    cmd += ["-n", str(args.n_timesteps), "--seed", str(args.seed), "-f", log_folder, "--device", args.device]
    cmd += ["--eval-freq", str(args.eval_freq), "--eval-episodes", str(args.eval_episodes), "--final-eval-episodes", "0"]
    cmd += ["--num-threads", str(args.num_threads), "--no-progress", "--verbose", "1", "--log-interval", "10"]
    if args.variant:
        cmd += ["--variant", args.variant]
    if args.tiny:
        cmd += TINY_ARGS
    if args.params:
        cmd += ["-params", *args.params]
    return cmd


def run_until(cmd: list[str], log_path: str, seconds: float) -> tuple[float, int, bool]:
    """Run ``cmd`` (output to ``log_path``) until it ends or ``seconds`` have passed, then SIGINT it:
    (wall seconds, exit status, whether the deadline stopped it)."""
    start = time.time()
    with open(log_path, "w") as log:
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)
        stopped = False
        try:
            proc.wait(timeout=seconds)
        except subprocess.TimeoutExpired:
            stopped = True
            proc.send_signal(signal.SIGINT)  # the CLI saves the run, then exits 130
            try:
                proc.wait(timeout=180)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
    return time.time() - start, proc.returncode, stopped


def learning_starts(run_dir: str) -> int:
    """``learning_starts`` of the run's saved rl_zoo3 config (``<run>/<env>/config.yml``)."""
    for path in glob.glob(os.path.join(run_dir, "*", "config.yml")):
        with open(path) as f:
            found = re.search(r"- learning_starts\n\s*- (\d+)|learning_starts: (\d+)", f.read())
        if found:
            return int(found.group(1) or found.group(2))
    raise RuntimeError(f"no learning_starts in the config.yml of {run_dir}")


def step_rates(run_dir: str, starts: int, eval_freq: int) -> dict[str, float | int | None]:
    """Env steps and env steps/s before and after ``starts`` steps, from the monitor's episodes;
    an episode during which an evaluation ran (one that ends at or just after a multiple of
    ``eval_freq``) is left out of the rates."""
    monitors = glob.glob(os.path.join(run_dir, "*.monitor.csv"))
    rows = np.loadtxt(monitors[0], delimiter=",", skiprows=2, ndmin=2) if monitors else np.zeros((0, 3))
    lengths, ends = rows[:, 1], rows[:, 2]
    last_step = np.cumsum(lengths)
    first_step = last_step - lengths
    seconds = np.diff(ends, prepend=0.0)
    evaluated = np.floor(last_step / eval_freq) > np.floor(np.maximum(first_step - 1, 0) / eval_freq)
    if len(evaluated) > 1:
        evaluated[1:] |= evaluated[:-1]  # an evaluation at an episode's last step delays the next one
    out: dict[str, float | int | None] = {"env_steps": int(last_step[-1]) if len(last_step) else 0}
    for name, phase in (("random", last_step <= starts), ("training", first_step >= starts)):
        kept = phase & ~evaluated
        if name == "random":
            kept[:1] = False  # the first episode also holds the start of the process
        out[f"env_steps_per_s_{name}"] = float(lengths[kept].sum() / seconds[kept].sum()) if kept.sum() else None
    return out


def curve(run_dir: str) -> list[dict[str, float]]:
    """Every evaluation: its step, each ``final_*`` metric and the success rate (means over its episodes)."""
    path = os.path.join(run_dir, "evaluations.npz")
    if not os.path.isfile(path):
        return []
    data = np.load(path)
    keys = sorted(k for k in data.files if k.startswith("final_")) + (["successes"] if "successes" in data.files else [])
    rows = []
    for i, step in enumerate(data["timesteps"]):
        row = {"step": int(step)}
        row.update({("success_rate" if k == "successes" else k): float(np.mean(data[k][i])) for k in keys})
        rows.append(row)
    return rows


def device_name(device: str) -> str:
    import torch as th

    if device.startswith("cuda") and th.cuda.is_available():
        return f"{device}: {th.cuda.get_device_name(th.device(device))}"
    return device


def fmt(x: float | None, digits: int = 1) -> str:
    return "-" if x is None else f"{x:.{digits}f}"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", default=ENVS[0], choices=ENVS)
    parser.add_argument("--variant", default=None, help="a config variant (rig, rig-fitted, hazan...); none: RIG + Skew-Fit")
    parser.add_argument("--device", default="cuda", help="torch device of the run (cuda, cuda:1, cpu)")
    parser.add_argument("--minutes", type=float, default=8.0, help="wall-clock budget of the training run")
    parser.add_argument("-n", "--n-timesteps", type=int, default=100_000, help="env steps (the budget usually ends it first)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--eval-freq", type=int, default=2500, help="env steps between evaluations")
    parser.add_argument("--eval-episodes", type=int, default=20, help="episodes per evaluation")
    parser.add_argument("--num-threads", type=int, default=1, help="torch threads of the run")
    parser.add_argument("--params", nargs="+", default=[], help="more -params of the run (name the deviation)")
    parser.add_argument("--tiny", action="store_true", help="shrink the entry to a run of seconds (checks the command)")
    parser.add_argument("--log-folder", default="logs/visual_timed_run", help="the runs' rl_zoo3 log folders go here")
    add_output_args(parser)
    args = parser.parse_args(argv)

    name = f"{args.env.split('/')[-1]}_{args.variant or 'default'}_seed{args.seed}"
    log_folder = os.path.join(args.log_folder, name)
    os.makedirs(log_folder, exist_ok=True)
    cmd = train_command(args, log_folder)
    wall, returncode, stopped = run_until(cmd, os.path.join(log_folder, "train.log"), args.minutes * 60)
    runs = sorted(glob.glob(os.path.join(log_folder, "sac", args.env.replace("/", "-") + "_*")), key=os.path.getmtime)
    if returncode not in (0, 130) or not runs:
        with open(os.path.join(log_folder, "train.log")) as f:
            sys.exit(f"the run failed (exit status {returncode}); the end of {log_folder}/train.log:\n{f.read()[-3000:]}")
    run_dir = runs[-1]
    starts = learning_starts(run_dir)
    rates = step_rates(run_dir, starts, args.eval_freq)
    evaluations = curve(run_dir)
    result = {
        "command": " ".join(cmd),
        "device": device_name(args.device),
        "run": run_dir,
        "wall_s": wall,
        "stopped_at_deadline": stopped,
        "learning_starts": starts,
        **rates,
        "evaluations": evaluations,
    }
    with open(os.path.join(log_folder, "result.json"), "w") as f:
        json.dump(result, f, indent=1)

    metrics = [k for k in (evaluations[0] if evaluations else {}) if k != "step"]
    ended = f"stopped at the {args.minutes:g}-minute deadline" if stopped else "ran its -n steps"
    lines = [
        f"# {args.env} ({args.variant or 'RIG + Skew-Fit'}), seed {args.seed}, on {result['device']}",
        "",
        f"Command: `{command_line(argv)}`" + (" (shrunk by --tiny: no measurement)" if args.tiny else ""),
        "",
        f"Machine: {machine()}.",
        "",
        f"The run {ended}: {rates['env_steps']:,} env steps (finished episodes) in {wall:.0f} s; "
        f"training from step {starts:,}.",
        "",
        "| | random steps | once training has started |",
        "|---|---:|---:|",
        f"| env steps/s, evaluations left out | {fmt(rates['env_steps_per_s_random'])} | "
        f"{fmt(rates['env_steps_per_s_training'], 2)} |",
        "",
        f"Learning curve ({args.eval_episodes} episodes per evaluation, presampled goal images, deterministic policy):",
        "",
        "| step | " + " | ".join(metrics) + " |",
        "|---:|" + "---:|" * len(metrics),
        *[f"| {e['step']:,} | " + " | ".join(f"{e[k]:.3f}" for k in metrics) + " |" for e in evaluations],
        "",
        f"Run folder: `{run_dir}`; numbers: `{os.path.join(log_folder, 'result.json')}`.",
    ]
    emit(lines, args)


if __name__ == "__main__":
    main()
