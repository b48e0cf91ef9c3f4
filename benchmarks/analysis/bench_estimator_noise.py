"""Where does the Monte-Carlo noise of p_skewed come from? The log q estimator for a fixed VAE.

Takes the VAE and the replay buffer a finished Four Rooms run saved (a sweep run folder,
``logs/sweeps/NAME/runs/RUN_ID`` of ``sb3_skewfit sweep sweeps/four_rooms.yml``, or any rl_zoo3 run
folder with ``vae.pt`` and ``replay_buffer.pkl``) and, on a random subset of the stored states,
estimates log q twice, independently, with each estimator setting. For each it reports

- ``tv``: total variation between p_skewed (alpha = -1, Eq. 3) under the two estimates (what the
  buffer logs as ``skew/estimator_noise_tv``): 0 = the skew is density, 1 = it is noise;
- ``noise``: mean |delta log q| between the two estimates (nats, ``skew/log_density_noise``);
- ``ess``: effective sample size of p_skewed / number of states;
- ``goal_entropy``: normalised 20 x 20 grid entropy (free cells) of states drawn from p_skewed;
- ``ms``: time per 1000 states.

Settings: IWAE (App. C.1) with N = 1, 10, 100; the 2019 code's mean of log-weights (``elbo``)
with N = 10; and the mean of k independent IWAE N = 10 estimates (a running mean over k refreshes
of a VAE that did not change).

Usage: python benchmarks/analysis/bench_estimator_noise.py --runs logs/sweeps/four_rooms/runs/RUN_ID ... [--states 4096]
"""

from __future__ import annotations

import argparse
import glob
import os
import sys
import time

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # benchmarks/: _report, _timing
from _report import add_output_args, command_line, emit

SETTINGS = [("iwae", 1, 1), ("iwae", 10, 1), ("iwae", 100, 1), ("elbo", 10, 1), ("iwae", 10, 4)]


def load_run(folder: str):
    from stable_baselines3.common.save_util import load_from_pkl

    from sb3_skewfit.vae import load_vae
    from sb3_skewfit.zoo.sweep.runs import experiment_folders

    # A sweep run folder (its newest attempt), an rl_zoo3 log folder (its newest run) or a run folder.
    if experiment_folders(folder, "sac"):
        run = experiment_folders(folder, "sac")[-1]
    elif os.path.isdir(os.path.join(folder, "sac")):
        run = sorted(glob.glob(os.path.join(folder, "sac", "*_[0-9]*")), key=lambda d: int(d.rsplit("_", 1)[1]))[-1]
    else:
        run = folder
    vae, _ = load_vae(os.path.join(run, "vae.pt"))
    buffer = load_from_pkl(os.path.join(run, "replay_buffer.pkl"))
    n = buffer.buffer_size if buffer.full else buffer.pos
    states = buffer.next_observations["achieved_goal"][:n].reshape(-1, buffer.next_observations["achieved_goal"].shape[-1])
    return vae, states


def estimate(vae, x: np.ndarray, estimator: str, n: int, repeats: int, generator: torch.Generator) -> np.ndarray:
    out = [
        vae.log_prob(x, n_samples=n, estimator=estimator, generator=generator).numpy().astype(np.float64)
        for _ in range(repeats)
    ]
    return np.mean(out, axis=0)


def measure(vae, states: np.ndarray, n_states: int, seed: int) -> list[dict]:
    import gymnasium as gym

    import sb3_skewfit  # noqa: F401  (registers the envs)
    from sb3_skewfit.skew import SIRSampler, effective_sample_size, skew_weights, total_variation

    env = gym.make("SkewFit/FourRooms-v0").unwrapped
    rng = np.random.default_rng(seed)
    x = states[rng.choice(len(states), size=min(n_states, len(states)), replace=False)]
    generator = torch.Generator().manual_seed(seed)
    rows = []
    for estimator, n, repeats in SETTINGS:
        start = time.perf_counter()
        first = estimate(vae, x, estimator, n, repeats, generator)
        ms = (time.perf_counter() - start) * 1000 / len(x) * 1000
        second = estimate(vae, x, estimator, n, repeats, generator)
        w1, w2 = skew_weights(first, -1.0), skew_weights(second, -1.0)
        drawn = x[SIRSampler(np.arange(len(x)), w1).sample(len(x), rng)]
        rows.append(
            {
                "setting": f"{estimator} N={n}" + (f", mean of {repeats}" if repeats > 1 else ""),
                "tv": total_variation(w1, w2),
                "noise": float(np.mean(np.abs(first - second))),
                "ess": effective_sample_size(w1) / len(x),
                "goal_entropy": float(env.coverage_entropy(drawn)),
                "ms": ms,
            }
        )
    return rows


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", nargs="+", required=True, help="run folders with vae.pt and replay_buffer.pkl")
    parser.add_argument("--states", type=int, default=4096, help="stored states estimated (random subset)")
    parser.add_argument("--seed", type=int, default=0)
    add_output_args(parser)
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    lines = [
        f"Command: `{command_line(argv)}`",
        "",
        "| run | estimator | stability TV | noise (nats) | ESS / states | p_skewed goal entropy | ms / 1000 states |",
        "|---|---|---|---|---|---|---|",
    ]
    for folder in args.runs:
        vae, states = load_run(folder)
        for row in measure(vae, states, args.states, args.seed):
            lines.append(
                f"| {os.path.relpath(folder)} | {row['setting']} | {row['tv']:.3f} | {row['noise']:.3f} | "
                f"{row['ess']:.3f} | {row['goal_entropy']:.3f} | {row['ms']:.0f} |"
            )
    emit(lines, args)


if __name__ == "__main__":
    main()
