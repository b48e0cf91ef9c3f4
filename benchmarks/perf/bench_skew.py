"""Skew-Fit's hot paths, each against the obvious alternative in the same run.

1. SIR: 1024 draws from p_skewed over 1e6 buffer slots. ``SIRSampler`` (CDF built once per
   refresh, ``searchsorted`` per call) against ``np.random.choice(N, 1024, p=w)`` (the 2019 code).
2. Refresh: ``SkewFitReplayBuffer.refresh`` with an ``MlpVAE`` (App. C.2 sizes, IWAE, N = 10) over
   1e5 stored Four Rooms states, in states per second.

Usage: python benchmarks/perf/bench_skew.py [--slots 1000000] [--states 100000] [--threads 2]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch as th

from sb3_skewfit.skew import SIRSampler, skew_weights


def best_of(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def bench_sir(n_slots: int, batch: int, calls: int) -> dict[str, float]:
    rng = np.random.default_rng(0)
    w = skew_weights(rng.normal(0, 3, n_slots), alpha=-1.0)
    build = best_of(lambda: SIRSampler(np.arange(n_slots), w), 3)
    sir = SIRSampler(np.arange(n_slots), w)
    sir_ms = best_of(lambda: [sir.sample(batch, rng) for _ in range(calls)], 3) / calls * 1e3
    np.random.seed(0)
    choice_ms = best_of(lambda: [np.random.choice(n_slots, batch, p=w) for _ in range(max(calls // 20, 5))], 3)
    choice_ms = choice_ms / max(calls // 20, 5) * 1e3
    return {"build_ms": build * 1e3, "sir_ms": sir_ms, "choice_ms": choice_ms}


def bench_refresh(n_states: int) -> dict[str, float]:
    from stable_baselines3.common.env_util import make_vec_env

    import sb3_skewfit.envs  # noqa: F401
    from sb3_skewfit.buffers import SkewFitReplayBuffer
    from sb3_skewfit.vae import MlpVAE

    venv = make_vec_env("SkewFit/FourRooms-v0", n_envs=1)
    buf = SkewFitReplayBuffer(n_states, venv.observation_space, venv.action_space, env=venv, prior_pool_size=0)
    rng = np.random.default_rng(0)
    # Fill the storage directly: 1e5 states in complete 20-step episodes.
    pts = rng.uniform(-10, 10, size=(n_states, 1, 2)).astype(np.float32)
    buf.next_observations["achieved_goal"][:] = pts
    buf.ep_length[:] = 20
    buf.ep_start[:] = (np.arange(n_states) // 20 * 20)[:, None]
    buf.full = True
    vae = MlpVAE(2, latent_dim=8, hidden_sizes=(400, 300), input_low=[-10, -10], input_high=[10, 10])
    seconds = best_of(lambda: buf.refresh(vae), 2)
    return {"seconds": seconds, "states_per_s": n_states / seconds}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--slots", type=int, default=1_000_000)
    parser.add_argument("--batch", type=int, default=1024)
    parser.add_argument("--calls", type=int, default=200)
    parser.add_argument("--states", type=int, default=100_000)
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    th.set_num_threads(args.threads)

    sir = bench_sir(args.slots, args.batch, args.calls)
    print(f"SIR, {args.batch} draws from {args.slots:.0e} slots (ms per call, best of 3)\n")
    print("| method | ms per call |\n|---|---|")
    print(f"| SIRSampler.sample (searchsorted on a CDF) | {sir['sir_ms']:.3f} |")
    print(f"| np.random.choice(N, {args.batch}, p=w) | {sir['choice_ms']:.3f} |")
    print(f"| SIRSampler build (once per refresh) | {sir['build_ms']:.1f} |")
    print(f"\nspeed-up per call: {sir['choice_ms'] / sir['sir_ms']:.0f}x\n")

    ref = bench_refresh(args.states)
    print(f"Refresh of {args.states:.0e} states, MlpVAE [400, 300] latent 8, IWAE N = 10, {args.threads} threads\n")
    print("| seconds | states/s |\n|---|---|")
    print(f"| {ref['seconds']:.2f} | {ref['states_per_s']:.0f} |")


if __name__ == "__main__":
    main()
