"""Does the ConvVAE use its latents? beta and the reconstruction term on a visual task's frames.

Trains a ConvVAE (``--latent-dim``, default the task's Table 3 value; Adam 1e-3, batches of 64) on
frames of ``--env`` (default SkewFit/VisualDoor-v0) under random actions (reset-free, so the door
opens and closes, the puck is pushed), once per setting, and reports:

- the KL term at the end (nats; ~0 is posterior collapse) and the number of active latents
  (std of the encoder mean over the frames > 0.1);
- the reconstruction error (per-pixel MSE of the decoded encoder means);
- how linearly decodable the true state is from the latents: R^2 of a least-squares probe from z
  to each coordinate of the task's state (door: hand x / y / z and door angle; pusher: hand x / y
  and puck x / y; pickup: hand y / z and cube y / z), fitted on the first 2/3 of the frames,
  scored on the rest;
- the spread of log q over the frames (IWAE, N = 10) and the effective sample size of p_skewed
  for alpha = -0.5 and -1 (what Skew-Fit's SIR would sample from).

A setting is ``REDUCTION:BETA``: ``mean`` is the 2019 code's per-pixel mean squared error,
``sum`` the identity-variance Gaussian NLL of App. C.5 (0.5 x the squared error summed over pixels).

Usage: python benchmarks/paper/bench_vae_latents.py [--env SkewFit/VisualDoor-v0] [--latent-dim 16]
    [--frames 3000] [--batches 2000] [--settings mean:20 sum:20 sum:1 sum:0.2] [--out FILE [--append]]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time

import numpy as np
import torch as th

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # benchmarks/: _report, _timing
from _report import add_output_args, command_line, emit

# Per task: the names of the state achieved goal's entries, Table 3's latent size, the object's
# entries and how far from its first position the object counts as moved (its label).
TASKS = {
    "SkewFit/VisualDoor-v0": (("hand x", "hand y", "hand z", "door angle"), 16, [3], 0.05, "Door open (> 0.05 rad)"),
    "SkewFit/VisualPusher-v0": (("hand x", "hand y", "puck x", "puck y"), 4, [2, 3], 0.01, "Object moved by more than 1 cm"),
    "SkewFit/VisualPickup-v0": (("hand y", "hand z", "cube y", "cube z"), 16, [2, 3], 0.01, "Object moved by more than 1 cm"),
}


def task_frames(env_id: str, n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """``n`` frames of ``env_id`` under uniform random actions and the state achieved goal of each."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    import gymnasium as gym

    import sb3_skewfit.envs  # noqa: F401

    env = gym.make(env_id)
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    frames, states = [], []
    for _ in range(n):
        obs, _, term, trunc, info = env.step(rng.uniform(-1, 1, size=env.action_space.shape))
        frames.append(obs["observation"])
        states.append(info["state_achieved_goal"])
        if term or trunc:
            env.reset()
    env.close()
    return np.stack(frames), np.stack(states).astype(np.float64)


def probe_r2(z: np.ndarray, y: np.ndarray) -> float:
    n_fit = 2 * len(z) // 3
    features = np.concatenate([z, np.ones((len(z), 1))], axis=1)
    w, *_ = np.linalg.lstsq(features[:n_fit], y[:n_fit], rcond=None)
    pred = features[n_fit:] @ w
    return float(1.0 - np.mean((pred - y[n_fit:]) ** 2) / np.var(y[n_fit:]))


def run(
    setting: str, frames: np.ndarray, states: np.ndarray, names: tuple[str, ...], latent_dim: int, batches: int, seed: int
) -> dict[str, float]:
    from sb3_skewfit.skew import effective_sample_size, skew_weights
    from sb3_skewfit.vae import ConvVAE

    reduction, beta = setting.split(":")
    th.manual_seed(seed)
    rng = np.random.default_rng(seed)
    vae = ConvVAE(latent_dim=latent_dim, beta=float(beta), recon_reduction=reduction)
    optimizer = th.optim.Adam(vae.parameters(), lr=1e-3)
    data = th.as_tensor(frames)
    start = time.perf_counter()
    for _ in range(batches):
        loss = vae.loss(data[rng.integers(0, len(data), size=64)])["loss"]
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    vae.eval()
    with th.no_grad():
        kl = float(vae.loss(data[:1000])["kl"])
        z = vae.encode_mean(data).numpy().astype(np.float64)
        recon = vae.denormalize(vae.decode(th.as_tensor(z, dtype=th.float32))).numpy()
    out = {
        "kl": kl,
        "active": float((z.std(axis=0) > 0.1).sum()),
        "mse": float(np.mean(((recon.astype(np.float64) - frames) / 255.0) ** 2)),
        "seconds": time.perf_counter() - start,
    }
    for j, name in enumerate(names):
        out[f"r2 {name}"] = probe_r2(z, states[:, j])
    log_q = vae.log_prob(data[:2000], n_samples=10).numpy().astype(np.float64)
    out["log q std"] = float(log_q.std())
    for alpha in (-0.5, -1.0):
        out[f"ess {alpha}"] = effective_sample_size(skew_weights(log_q, alpha)) / len(log_q)
    return out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--env", choices=sorted(TASKS), default="SkewFit/VisualDoor-v0")
    parser.add_argument("--latent-dim", type=int, default=None, help="default: the task's Table 3 latent size")
    parser.add_argument("--frames", type=int, default=3000)
    parser.add_argument("--batches", type=int, default=2000)
    parser.add_argument("--settings", nargs="+", default=["mean:20", "sum:20", "sum:1", "sum:0.2"])
    parser.add_argument("--seed", type=int, default=0)
    add_output_args(parser)
    args = parser.parse_args(argv)
    th.set_num_threads(1)
    names, table3_latent, objects, threshold, what = TASKS[args.env]
    latent_dim = args.latent_dim or table3_latent
    frames, states = task_frames(args.env, args.frames, args.seed)
    share = float(np.mean(np.linalg.norm(states[:, objects] - states[:1, objects], axis=1) > threshold))
    lines = [
        f"### ConvVAE latents on {args.env} frames: {args.frames} random-action frames, {args.batches} batches "
        f"of 64, latent {latent_dim}",
        "",
        f"Command: `{command_line(argv)}`",
        "",
        f"Machine: {platform.machine()}, {os.cpu_count()} cores, torch {th.__version__} (1 thread, CPU). "
        f"{what} in {share:.0%} of the frames.",
        "",
        "| loss : beta | KL, nats | active latents | recon MSE | R^2 "
        + " / ".join(names)
        + " | log q std, nats | ESS fraction alpha -0.5 / -1 | s |",
        "|---|---:|---:|---:|---|---:|---|---:|",
    ]
    for setting in args.settings:
        r = run(setting, frames, states, names, latent_dim, args.batches, args.seed)
        r2 = " / ".join(f"{r[f'r2 {n}']:.2f}" for n in names)
        lines.append(
            f"| {setting} | {r['kl']:.4f} | {int(r['active'])} | {r['mse']:.4f} | {r2} | {r['log q std']:.2f} | "
            f"{r['ess -0.5']:.4f} / {r['ess -1.0']:.4f} | {r['seconds']:.0f} |"
        )
        print(lines[-1], flush=True)
    emit(lines, args)


if __name__ == "__main__":
    main()
