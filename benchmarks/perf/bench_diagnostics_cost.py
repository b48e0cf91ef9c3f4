"""Cost of the diagnostics a VAE update computes besides what training needs, at a full buffer.

- ``estimator_noise_samples`` (SkewFitReplayBuffer, 1024 by default): at each skewed refresh a
  second log q estimate of that many stored states, compared with the first
  (``skew/estimator_noise_tv``, ``skew/log_density_noise``);
- ``LatentSkewFitReplayBuffer.latent_diagnostics`` (``latent/*``, at every pixel VAE update):
  distances between 500 points and up to 2000 stored encodings, three times.

Each is timed on a buffer of ``--frames`` stored transitions (pixels: the frames of
``bench_refresh.py``'s fill, rendered VisualDoor frames with noise, and an untrained ConvVAE of
latent 16; states: Four Rooms positions and the MlpVAE of sac.yml) against the refresh it belongs
to, and against the wall time of the run between two VAE updates: ``--steps-per-update`` env steps
at ``--steps-per-s`` plus the refresh itself (pixels: C.5 schedule 1's 500 steps at the 5.43 env
steps/s measured at Table 2's settings with one thread; states: sac.yml's Four Rooms schedule, 1000
steps at 45 steps/s; docs/measurements.md).

Usage: python benchmarks/perf/bench_diagnostics_cost.py [--frames 100000] [--repeats 3] [--out FILE [--append]]
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np
import torch as th

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # benchmarks/: _report, _timing
from _report import add_output_args, command_line, emit, machine
from bench_refresh import fill_buffer, real_frames


def best_of(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def state_buffer(n: int, seed: int = 0):
    """A SkewFitReplayBuffer of ``n`` Four Rooms transitions (uniform positions, episodes of 20)."""
    from gymnasium import spaces

    from sb3_skewfit.buffers import SkewFitReplayBuffer

    rng = np.random.default_rng(seed)
    box = spaces.Box(-10.0, 10.0, shape=(2,), dtype=np.float32)
    obs_space = spaces.Dict({"observation": box, "achieved_goal": box, "desired_goal": box})
    act_space = spaces.Box(-1, 1, shape=(2,), dtype=np.float32)
    buffer = SkewFitReplayBuffer(n, obs_space, act_space, env=None, device="cpu", alpha=-2.0, n_importance_samples=10)
    action = np.zeros((1, 2), dtype=np.float32)
    for t in range(n):
        p = rng.uniform(-10, 10, size=(1, 2)).astype(np.float32)
        obs = {"observation": p, "achieved_goal": p, "desired_goal": p}
        done = (t + 1) % 20 == 0
        buffer.add(obs, obs, action, np.zeros(1, dtype=np.float32), np.array([done]), [{"TimeLimit.truncated": done}])
    return buffer


def measure(kind: str, frames: int, repeats: int, rl_s: float) -> list[tuple[str, str, float, float, float]]:
    """``(kind, diagnostic, seconds, refresh seconds, run seconds between VAE updates)`` rows."""
    from sb3_skewfit.vae import ConvVAE, MlpVAE

    model: th.nn.Module
    if kind == "pixels":
        buffer = fill_buffer(frames, real_frames(200), 16, 10)
        model = ConvVAE(latent_dim=16).eval()
    else:
        buffer = state_buffer(frames)
        model = MlpVAE(input_dim=2, latent_dim=8, hidden_sizes=(400, 300), decoder_std=0.1, input_low=-10.0, input_high=10.0)
        model = model.eval()
    refresh_s = best_of(lambda: buffer.refresh(model, skew=True), 1)
    b, e = np.unravel_index(buffer.valid_slots(), buffer.ep_length.shape)
    log_q = buffer.log_density[b, e].copy()
    noise_s = best_of(lambda: buffer._estimator_noise(model, b, e, log_q), repeats)
    interval = rl_s + refresh_s
    rows = [(kind, "second log q estimate, 1024 slots", noise_s, refresh_s, interval)]
    if kind == "pixels":
        rows.append((kind, "latent diagnostics, 500 x 2000", best_of(buffer.latent_diagnostics, repeats), refresh_s, interval))
    return rows


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--frames", type=int, default=100_000, help="stored transitions (default 100000)")
    parser.add_argument("--repeats", type=int, default=3, help="timed runs of each diagnostic; the best is reported")
    parser.add_argument(
        "--steps-per-update", type=int, nargs=2, default=[500, 1000], help="env steps between VAE updates (pixels, states)"
    )
    parser.add_argument(
        "--steps-per-s",
        type=float,
        nargs=2,
        default=[5.43, 45.0],
        help="env steps/s of the run, VAE updates aside (pixels, states)",
    )
    parser.add_argument("--threads", type=int, default=1)
    add_output_args(parser)
    args = parser.parse_args(argv)
    th.set_num_threads(args.threads)
    th.manual_seed(0)

    kinds = ("pixels", "states")
    rl = {kind: n / rate for kind, n, rate in zip(kinds, args.steps_per_update, args.steps_per_s, strict=True)}
    rows = []
    for kind in kinds:
        rows += measure(kind, args.frames, args.repeats, rl[kind])

    lines = [
        f"# Diagnostics at {args.frames:,} stored transitions: their cost per VAE update",
        "",
        f"Command: `{command_line(argv)}`",
        "",
        f"Machine: {machine()}; torch {th.__version__}, {args.threads} torch thread(s).",
        "",
        "Run time between two VAE updates: "
        + ", ".join(
            f"{kind} {n} env steps at {rate} steps/s ({rl[kind]:.0f} s)"
            for kind, n, rate in zip(kinds, args.steps_per_update, args.steps_per_s, strict=True)
        )
        + ", plus the refresh (VAE training left out, so the shares are upper bounds).",
        "",
        "| buffer | diagnostic | s per VAE update | skewed refresh, s | share of the refresh | share of the run |",
        "|---|---|---:|---:|---:|---:|",
    ]
    for kind, name, t, refresh_s, interval in rows:
        lines.append(f"| {kind} | {name} | {t:.3f} | {refresh_s:.1f} | {t / refresh_s:.2%} | {t / (interval + t):.2%} |")
    emit(lines, args)


if __name__ == "__main__":
    main()
