"""Refresh time of a latent frame buffer: SkewFitReplayBuffer.refresh vs the 2019 code's loop.

A refresh after a VAE update re-encodes every stored frame (observation, next observation, goal)
and recomputes log q(s') of every stored next frame with the App. C.1 estimate (IWAE, N latents).

- ours: ``SkewFitReplayBuffer(latent=True).refresh(vae)`` (float32, each distinct frame encoded
  once, the N latents of a chunk decoded in one call);
- naive (written here, as the 2019 code's refresh did it): chunks of 512 slots, a float64 copy of
  the VAE, obs / next / goal frames of each slot encoded, then a Python loop over the N latents,
  one decoder call each.

Fill: ``--real-frames`` rendered SkewFit/VisualDoor-v0 frames (random actions), repeated with
uniform noise of +-8 grey levels so that every stored frame is distinct; episodes of 100 steps,
one goal frame per episode. The VAE is an untrained ConvVAE (latent 16): its cost does not depend
on its weights.

Usage: python benchmarks/bench_refresh.py [--frames 5000] [--n-samples 10] [--repeats 2]
    [--out benchmarks/RESULTS_visual.md [--append]]
"""

from __future__ import annotations

import argparse
import copy
import math
import os
import platform
import sys
import time

import numpy as np
import torch as th

EP_LEN = 100


def real_frames(n: int, seed: int = 0) -> np.ndarray:
    import gymnasium as gym

    import sb3_skewfit.envs  # noqa: F401

    env = gym.make("SkewFit/VisualDoor-v0")
    obs, _ = env.reset(seed=seed)
    out = [obs["observation"]]
    while len(out) < n:
        obs, _, term, trunc, _ = env.step(env.action_space.sample())
        out.append(obs["observation"])
        if term or trunc:
            obs, _ = env.reset()
    env.close()
    return np.stack(out[:n])


def fill_buffer(n_frames: int, base: np.ndarray, latent_dim: int, n_samples: int, seed: int = 0):
    from gymnasium import spaces

    from sb3_skewfit.buffer import SkewFitReplayBuffer

    rng = np.random.default_rng(seed)
    latent = spaces.Box(-np.inf, np.inf, shape=(latent_dim,), dtype=np.float32)
    obs_space = spaces.Dict({"observation": latent, "achieved_goal": latent, "desired_goal": latent})
    act_space = spaces.Box(-1, 1, shape=(3,), dtype=np.float32)
    buffer = SkewFitReplayBuffer(
        n_frames, obs_space, act_space, env=None, device="cpu", latent=True, frame_shape=base.shape[1:],
        alpha=-1.0, n_importance_samples=n_samples, episode_frames_capacity=2 * (n_frames // EP_LEN) + 4,
    )

    def noisy() -> np.ndarray:
        frame = base[rng.integers(len(base))].astype(np.int16) + rng.integers(-8, 9, size=base.shape[1:])
        return np.clip(frame, 0, 255).astype(np.uint8)

    z = np.zeros((1, latent_dim), dtype=np.float32)
    zero = {"observation": z, "achieved_goal": z, "desired_goal": z}
    action = np.zeros((1, 3), dtype=np.float32)
    frame, goal = noisy(), noisy()
    for t in range(n_frames):
        nxt = noisy()
        done = (t + 1) % EP_LEN == 0
        info = {"frames": {"obs": frame, "next": nxt, "goal": goal}, "TimeLimit.truncated": done}
        buffer.add(zero, zero, action, np.zeros(1, dtype=np.float32), np.array([done]), [info])
        frame = nxt
        if done:
            frame, goal = noisy(), noisy()
    return buffer


@th.no_grad()
def naive_refresh(buffer, vae, n_samples: int, chunk: int = 512) -> tuple[np.ndarray, np.ndarray]:
    """The 2019 code's refresh: float64, chunks of 512, a Python loop over the N latents."""
    vae64 = copy.deepcopy(vae).double()
    b_idx, e_idx = np.unravel_index(buffer.valid_slots(), buffer.ep_length.shape)
    f = buffer.frames
    log_q = np.empty(b_idx.size, dtype=np.float64)
    z_next_all = np.empty((b_idx.size, vae.latent_dim), dtype=np.float64)

    def prep(frames: np.ndarray) -> th.Tensor:
        return th.as_tensor(frames).permute(0, 3, 1, 2).double() / 255.0

    def enc(x: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        h = vae64.encoder(x)
        return vae64.mu_head(h), vae64.logvar_head(h).clamp(vae64.min_logvar, vae64.max_logvar)

    for start in range(0, b_idx.size, chunk):
        b, e = b_idx[start : start + chunk], e_idx[start : start + chunk]
        x_obs = prep(f.get("observation", b, e))
        x_next = prep(f.get("observation", b, e, next_obs=True))
        x_goal = prep(f.get("desired_goal", b, e))
        enc(x_obs)  # latents of obs and goal: re-encoded like the next frames
        enc(x_goal)
        mu, logvar = enc(x_next)
        z_next_all[start : start + chunk] = mu.numpy()
        std = (0.5 * logvar).exp()
        log_w = []
        for _ in range(n_samples):
            eps = th.randn_like(mu)
            z = mu + std * eps
            log_ratio = 0.5 * (eps.pow(2) + logvar - z.pow(2)).sum(-1)
            sq = (vae64.decoder(z) - x_next).pow(2).flatten(1).sum(-1)
            log_w.append(log_ratio - 0.5 * sq - sq.new_tensor(x_next[0].numel() * 0.5 * math.log(2 * math.pi)))
        log_q[start : start + chunk] = (th.logsumexp(th.stack(log_w), 0) - math.log(n_samples)).numpy()
    return log_q, z_next_all


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--frames", type=int, default=5000, help="transitions stored (default 5000)")
    parser.add_argument("--real-frames", type=int, default=200, help="rendered VisualDoor frames repeated with noise")
    parser.add_argument("--n-samples", type=int, default=10, help="N of the IWAE estimate (App. C.1: 10)")
    parser.add_argument("--latent-dim", type=int, default=16)
    parser.add_argument("--repeats", type=int, default=2, help="timed runs of each; the best is reported")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--out", default=None)
    parser.add_argument("--append", action="store_true")
    args = parser.parse_args(argv)
    th.set_num_threads(args.threads)
    th.manual_seed(0)

    from sb3_skewfit.vae import ConvVAE

    t0 = time.perf_counter()
    base = real_frames(args.real_frames)
    buffer = fill_buffer(args.frames, base, args.latent_dim, args.n_samples)
    fill_s = time.perf_counter() - t0
    vae = ConvVAE(latent_dim=args.latent_dim).eval()
    n_states = buffer.valid_slots().size

    ours, naive = [], []
    for _ in range(args.repeats):
        t = time.perf_counter()
        stats = buffer.refresh(vae)
        ours.append(time.perf_counter() - t)
        t = time.perf_counter()
        log_q_naive, z_naive = naive_refresh(buffer, vae, args.n_samples)
        naive.append(time.perf_counter() - t)
    t_ours, t_naive = min(ours), min(naive)

    # Same quantities: latents equal to float32 rounding, log q equal up to the Monte-Carlo noise.
    b, e = np.unravel_index(buffer.valid_slots(), buffer.ep_length.shape)
    z_err = float(np.abs(buffer.next_observations["observation"][b, e] - z_naive).max())
    lq_ours = buffer.log_density[b, e]
    lq_gap = float(abs(lq_ours.mean() - log_q_naive.mean()))
    lq_spread = float(np.std(lq_ours - log_q_naive))

    speedup = t_naive / t_ours
    scale = 1e5 / n_states
    lines = [
        f"# Refresh of a latent frame buffer: {n_states:,} states (encode + IWAE N = {args.n_samples}), ConvVAE latent {args.latent_dim}",
        "",
        f"Command: `python benchmarks/bench_refresh.py {' '.join(argv if argv is not None else sys.argv[1:])}`",
        "",
        f"Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores visible, torch threads {args.threads}, "
        f"torch {th.__version__}, Python {platform.python_version()} (CPU; a background training job shared the cores).",
        "",
        f"Fill: {args.real_frames} rendered VisualDoor frames repeated with +-8 grey-level noise, episodes of {EP_LEN} steps "
        f"({fill_s:.1f} s). Best of {args.repeats} runs each.",
        "",
        "| | seconds | states/s | extrapolated to 1e5 states, s |",
        "|---|---:|---:|---:|",
        f"| ours: `SkewFitReplayBuffer.refresh` (float32, unique frames, N latents in one decoder call) | {t_ours:.2f} | {n_states / t_ours:,.0f} | {t_ours * scale:.0f} |",
        f"| naive: 2019 loop (float64, chunks of 512, loop over N) | {t_naive:.2f} | {n_states / t_naive:,.0f} | {t_naive * scale:.0f} |",
        "",
        f"Speed-up: **{speedup:.1f}x** (frames encoded by ours: {int(stats['n_frames_encoded']):,} for {n_states:,} states; "
        f"naive encodes 3 per state).",
        f"Check: max |z_ours - z_naive| = {z_err:.2e}; mean log q ours {lq_ours.mean():.1f} vs naive {log_q_naive.mean():.1f} "
        f"(gap {lq_gap:.2f}, std of the per-state difference {lq_spread:.2f}: Monte-Carlo noise).",
        "",
    ]
    text = "\n".join(lines)
    print(text)
    if args.out:
        with open(args.out, "a" if args.append else "w") as fh:
            fh.write(text + "\n")


if __name__ == "__main__":
    main()
