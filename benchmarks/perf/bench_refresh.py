"""Refresh time of a latent frame buffer: LatentSkewFitReplayBuffer.refresh vs the 2019 code's loop.

A refresh after a VAE update re-encodes every stored frame (observation, next observation, goal)
and recomputes log q(s') of every stored next frame with the App. C.1 estimate (IWAE, N latents).

- ours: ``LatentSkewFitReplayBuffer.refresh(vae)`` (each distinct frame encoded once, the
  N latents of a chunk decoded in one call, the last deconvolution run as its sub-pixel
  convolution), with ``log_prob_precision="float32"`` and with ``"bfloat16"`` (the ``auto``
  setting of the zoo configs on CPUs with AMX / AVX-512 BF16 and on CUDA);
- naive (written here, as the 2019 code's refresh did it): chunks of 512 slots, a float64 copy of
  the VAE, obs / next / goal frames of each slot encoded, then a Python loop over the N latents,
  one decoder call each.

Fill: ``--real-frames`` rendered SkewFit/VisualDoor-v0 frames (random actions), repeated with
uniform noise of +-8 grey levels so that every stored frame is distinct; episodes of 100 steps,
one goal frame per episode. The VAE is an untrained ConvVAE (latent 16): its cost does not depend
on its weights.

Usage: python benchmarks/perf/bench_refresh.py [--frames 5000] [--n-samples 10] [--repeats 2]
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

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # benchmarks/: _report, _timing
from _report import add_output_args, command_line, emit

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


def fill_buffer(n_frames: int, base: np.ndarray, latent_dim: int, n_samples: int, seed: int = 0, precision: str = "float32"):
    from gymnasium import spaces

    from sb3_skewfit.buffers import LatentSkewFitReplayBuffer

    rng = np.random.default_rng(seed)
    latent = spaces.Box(-np.inf, np.inf, shape=(latent_dim,), dtype=np.float32)
    obs_space = spaces.Dict({"observation": latent, "achieved_goal": latent, "desired_goal": latent})
    act_space = spaces.Box(-1, 1, shape=(3,), dtype=np.float32)
    buffer = LatentSkewFitReplayBuffer(
        n_frames,
        obs_space,
        act_space,
        env=None,
        device="cpu",
        frame_shape=base.shape[1:],
        alpha=-1.0,
        n_importance_samples=n_samples,
        log_prob_precision=precision,
        episode_frames_capacity=2 * (n_frames // EP_LEN) + 4,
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


def train_vae(vae, frames: np.ndarray, batches: int, seed: int = 0):
    """A few Adam steps on the rendered frames, so that log q has realistic magnitudes."""
    gen = th.Generator().manual_seed(seed)
    data = th.as_tensor(frames)
    opt = th.optim.Adam(vae.parameters(), lr=1e-3)
    vae.train()
    for _ in range(batches):
        idx = th.randint(0, len(data), (64,), generator=gen)
        loss = vae.loss(data[idx])["loss"]
        opt.zero_grad()
        loss.backward()
        opt.step()
    return vae.eval()


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--frames", type=int, default=5000, help="transitions stored (default 5000)")
    parser.add_argument("--real-frames", type=int, default=200, help="rendered VisualDoor frames repeated with noise")
    parser.add_argument("--n-samples", type=int, default=10, help="N of the IWAE estimate (App. C.1: 10)")
    parser.add_argument("--latent-dim", type=int, default=16)
    parser.add_argument(
        "--train-batches", type=int, default=300, help="VAE batches of 64 on the rendered frames before timing (0: untrained)"
    )
    parser.add_argument("--repeats", type=int, default=2, help="timed runs of each; the best is reported")
    parser.add_argument("--threads", type=int, default=1)
    add_output_args(parser)
    args = parser.parse_args(argv)
    th.set_num_threads(args.threads)
    th.manual_seed(0)

    from sb3_skewfit.vae import ConvVAE, native_bfloat16

    t0 = time.perf_counter()
    base = real_frames(args.real_frames)
    buffer = fill_buffer(args.frames, base, args.latent_dim, args.n_samples)
    fill_s = time.perf_counter() - t0
    vae = train_vae(ConvVAE(latent_dim=args.latent_dim), base, args.train_batches)
    n_states = buffer.valid_slots().size
    b, e = np.unravel_index(buffer.valid_slots(), buffer.ep_length.shape)

    precisions = ("float32", "bfloat16")
    times: dict[str, list[float]] = {p: [] for p in (*precisions, "naive")}
    log_q: dict[str, np.ndarray] = {}
    for _ in range(args.repeats):
        for precision in precisions:
            buffer.log_prob_precision = precision
            t = time.perf_counter()
            stats = buffer.refresh(vae)
            times[precision].append(time.perf_counter() - t)
            log_q[precision] = buffer.log_density[b, e].copy()
        t = time.perf_counter()
        log_q["naive"], z_naive = naive_refresh(buffer, vae, args.n_samples)
        times["naive"].append(time.perf_counter() - t)
    best = {k: min(v) for k, v in times.items()}

    # Same quantities: latents equal to float32 rounding, log q equal up to the Monte-Carlo noise.
    z_err = float(np.abs(buffer.next_observations["observation"][b, e] - z_naive).max())
    noise = float(np.std(log_q["float32"] - log_q["naive"]))
    # The bfloat16 decoder's own error: the same latents (eps) through both precisions.
    x = buffer.density_inputs(b[:1000], e[:1000])
    eps = th.randn(args.n_samples, len(x), args.latent_dim, generator=th.Generator().manual_seed(1))
    lq32 = vae.log_prob(x, n_samples=args.n_samples, eps=eps)
    lq16 = vae.log_prob(x, n_samples=args.n_samples, eps=eps, precision="bfloat16")
    bf_err = (lq16 - lq32).double()

    scale = 1e5 / n_states
    rows = [
        ('ours, `log_prob_precision="float32"`', best["float32"]),
        ('ours, `log_prob_precision="bfloat16"`', best["bfloat16"]),
        ("naive: 2019 loop (float64, chunks of 512, loop over N)", best["naive"]),
    ]
    lines = [
        f"# Refresh of a latent frame buffer: {n_states:,} states (encode + IWAE N = {args.n_samples}), "
        f"ConvVAE latent {args.latent_dim}",
        "",
        f"Command: `{command_line(argv)}`",
        "",
        f"Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores visible, "
        f"torch threads {args.threads}, "
        f"torch {th.__version__}, Python {platform.python_version()}, native bfloat16: {native_bfloat16('cpu')} (CPU).",
        "",
        f"Fill: {args.real_frames} rendered VisualDoor frames repeated with +-8 grey-level noise, episodes of {EP_LEN} steps "
        f"({fill_s:.1f} s). VAE trained for {args.train_batches} batches of 64 on the rendered frames. "
        f"Best of {args.repeats} runs each, interleaved.",
        "",
        "| | seconds | states/s | extrapolated to 1e5 states, s | speed-up vs naive |",
        "|---|---:|---:|---:|---:|",
    ]
    for name, t in rows:
        lines.append(f"| {name} | {t:.2f} | {n_states / t:,.0f} | {t * scale:.0f} | {best['naive'] / t:.1f}x |")
    lines += [
        "",
        f"Frames encoded by ours: {int(stats['n_frames_encoded']):,} for {n_states:,} states (naive encodes 3 per state).",
        f"Checks: max |z_ours - z_naive| = {z_err:.2e}; mean log q float32 {log_q['float32'].mean():.1f}, "
        f"bfloat16 {log_q['bfloat16'].mean():.1f}, naive {log_q['naive'].mean():.1f}; "
        f"std of the per-state difference float32 - naive {noise:.2f} nats (the Monte-Carlo noise of N = {args.n_samples}); "
        f"bfloat16 - float32 with the same latents: mean {bf_err.mean().item():+.3f}, std {bf_err.std().item():.3f}, "
        f"max |.| {bf_err.abs().max().item():.3f} nats over {len(x):,} states.",
        "",
    ]
    emit(lines, args)


if __name__ == "__main__":
    main()
