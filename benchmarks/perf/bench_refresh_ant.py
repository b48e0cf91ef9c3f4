"""The Ant's refresh as its buffer grows to 1M positions, and what it costs a 500K / 1M-step run.

``SkewFit/AntGoal-v0`` (Table 4) fits an MLP VAE to the 2D torso positions and refreshes log q of
every stored position (App. C.1, IWAE with N = 10) after each VAE training, every 4,000 steps
(C.5 schedule 3), into a 1M-transition buffer. The refresh grows with the buffer; SAC's update
(one batch of 512 every 4 steps) does not. At each buffer size, on the same trained VAE and buffer,
with the entry of ``zoo_configs/sac.yml`` (its buffer options, VAE and SAC settings):

- one refresh: full (the paper), again (the estimator's own noise), and with ``density_candidates=M``
  (log q of M stored positions drawn half uniformly, half by the last p_skewed, and the others'
  from their nearest candidate: the pusher and pickup sweeps' setting), with its seconds;
- the goals each draws (200K SIR draws), binned by position (``--bins`` per axis over the +-5 m
  input box): total variation to the first full refresh's histogram; ESS of p_skewed as a fraction;
- SAC's update (``model.train(1, 512)``: sampling the buffer with its goal mix and one gradient step)
  and one VAE training of 200 batches of 64 (the schedule's skew phase).

Then the run: refreshes at 10K, 14K, ... steps, each over as many positions as steps taken (the
buffer holds every one up to 1M), their seconds interpolated linearly in the buffer size, against
the SAC updates, VAE trainings and env steps (``--env-steps`` steps with the policy's action,
timed) of the same run.

Fill: episodes of 300 steps from the origin, each a random walk (step std 2 cm) with its own drift
(std 1 cm per step), clipped to the +-5 m box: most positions near the start, a thin spread to
+-3 m and beyond, as an exploring ant's. The VAE is trained 1000 batches of 64 on them (the
schedule's first phase), again at each buffer size. Synthetic positions, so the goals and ESS are a check of the estimator,
not the Ant's result.

Usage: python benchmarks/perf/bench_refresh_ant.py --sizes 10000 100000 500000 1000000 --candidates 10000
    [--threads 1] [--out benchmarks/results/ant_refresh.md]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time
from typing import Any

import numpy as np
import torch as th

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # benchmarks/: _report, _timing
from _report import add_output_args, command_line, emit, machine
from _timing import seconds_per_call

ENV_ID = "SkewFit/AntGoal-v0"
EP_LEN = 300
BOX = 5.0  # the VAE's input box (input_low / input_high of the entry)


def ant_entry() -> dict[str, Any]:
    """The bundled ``SkewFit/AntGoal-v0`` entry of zoo_configs/sac.yml, resolved."""
    from sb3_skewfit.zoo.config import config_dir, resolve_entry

    return resolve_entry(os.path.join(config_dir(), "sac.yml"), ENV_ID, None).hyperparams


def callback_kwargs(entry: dict[str, Any]) -> dict[str, Any]:
    """The keyword arguments of the entry's VAETrainingCallback."""
    for item in entry["callback"]:
        ((name, kwargs),) = item.items()
        if name.endswith("VAETrainingCallback"):
            return kwargs
    raise ValueError(f"{ENV_ID}: no VAETrainingCallback in its entry")


def positions(n: int, seed: int = 0) -> np.ndarray:
    """``n`` torso positions of exploring episodes (module docstring), shape (n, 2)."""
    rng = np.random.default_rng(seed)
    n_eps = -(-n // EP_LEN)
    drift = rng.normal(0.0, 0.01, size=(n_eps, 1, 2))
    steps = rng.normal(0.0, 0.02, size=(n_eps, EP_LEN, 2)) + drift
    return np.clip(np.cumsum(steps, axis=1), -BOX, BOX).reshape(-1, 2)[:n].astype(np.float32)


def make_model(entry: dict[str, Any], buffer_size: int, seed: int = 0):
    """SAC with the entry's networks, batch and buffer (SkewFitReplayBuffer, its options) on the Ant env."""
    from stable_baselines3 import SAC
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.logger import configure

    import sb3_skewfit.envs  # noqa: F401  (registers the env ids)
    from sb3_skewfit.buffers import SkewFitReplayBuffer

    venv = make_vec_env(ENV_ID, n_envs=1, seed=seed, env_kwargs=entry.get("env_kwargs") or {})
    model = SAC(
        "MultiInputPolicy",
        venv,
        learning_rate=entry["learning_rate"],
        buffer_size=buffer_size,
        batch_size=entry["batch_size"],
        gamma=entry["gamma"],
        learning_starts=0,
        policy_kwargs=eval(entry["policy_kwargs"]),  # the entry's "dict(net_arch=[400, 300])"
        replay_buffer_class=SkewFitReplayBuffer,
        replay_buffer_kwargs=dict(entry["replay_buffer_kwargs"], seed=seed),
        seed=seed,
        device="cpu",
    )
    model.set_logger(configure(None, []))  # train() records its losses
    return model


def fill(buffer, points: np.ndarray) -> None:
    """Store ``points`` as the achieved goals of complete episodes (the other entries stay zero)."""
    n = len(points)
    for key in ("observations", "next_observations"):
        getattr(buffer, key)["achieved_goal"][:n, 0] = points
    buffer.observations["desired_goal"][:n, 0] = points[::-1]
    buffer.next_observations["desired_goal"][:n, 0] = points[::-1]
    buffer.ep_start[:n, 0] = np.arange(n) // EP_LEN * EP_LEN
    buffer.ep_length[:n, 0] = np.minimum(EP_LEN, n - buffer.ep_start[:n, 0])
    buffer.pos, buffer.full = n % buffer.buffer_size, n == buffer.buffer_size


def train_vae(vae, buffer, batches: int, skewed: bool) -> float:
    """``batches`` Adam steps of 64 on the buffer's density samples; the seconds they took."""
    opt = th.optim.Adam(vae.parameters(), lr=1e-3)
    vae.train()
    start = time.perf_counter()
    for _ in range(batches):
        loss = vae.loss(th.as_tensor(buffer.sample_density_data(64, skewed=skewed)))["loss"]
        opt.zero_grad()
        loss.backward()
        opt.step()
    vae.eval()
    return time.perf_counter() - start


def goal_histogram(buffer, points: np.ndarray, bins: int, n: int = 200_000) -> np.ndarray:
    """Positions of ``n`` goals drawn from the buffer's p_skewed, binned ``bins`` per axis over the box."""
    b, _ = buffer.sample_skewed_slots(n)
    cells = np.clip(((points[b] + BOX) / (2 * BOX) * bins).astype(int), 0, bins - 1)
    return np.bincount(cells[:, 0] * bins + cells[:, 1], minlength=bins * bins) / n


def env_step_seconds(model, steps: int) -> float:
    """Seconds per env step with the policy's (stochastic) action, as a training step takes one."""
    env = model.get_env()
    obs = env.reset()
    start = time.perf_counter()
    for _ in range(steps):
        action, _ = model.predict(obs, deterministic=False)
        obs, _, _, _ = env.step(action)
    return (time.perf_counter() - start) / steps


def refresh_steps(total: int, start: int = 10_000, every: int = 4_000) -> np.ndarray:
    """The steps of a run of ``total`` steps at which C.5 schedule 3 trains the VAE and refreshes."""
    return np.arange(start, total + 1, every)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[10_000, 100_000, 500_000, 1_000_000], help="stored positions")
    parser.add_argument("--candidates", type=int, default=10_000, help="M (density_candidates)")
    parser.add_argument("--train-batches", type=int, default=1000, help="VAE batches of 64 on each buffer")
    parser.add_argument("--bins", type=int, default=20, help="position bins per axis over the +-5 m box")
    parser.add_argument("--sac-updates", type=int, default=50, help="timed SAC updates per size")
    parser.add_argument("--env-steps", type=int, default=2000, help="timed env steps")
    parser.add_argument("--runs", type=int, nargs="+", default=[500_000, 1_000_000], help="run lengths to cost")
    parser.add_argument("--threads", type=int, default=1)
    add_output_args(parser)
    args = parser.parse_args(argv)
    th.set_num_threads(args.threads)
    th.manual_seed(0)
    from sb3_skewfit.callbacks.vae_training import build_density_model

    entry = ant_entry()
    cb = callback_kwargs(entry)
    sizes = sorted(args.sizes)
    model = make_model(entry, max(sizes))
    buffer = model.replay_buffer
    points = positions(max(sizes))
    vae = build_density_model(buffer.density_space, cb.get("model_class"), **cb.get("vae_kwargs", {}))
    fill(buffer, points[: min(sizes)])
    # One VAE training of C.5 schedule 3: 1000 uniform batches until 40K steps, 200 half-skewed after
    # (each timed over --train-batches batches and scaled).
    vae_first_s = train_vae(vae, buffer, args.train_batches, skewed=False) / args.train_batches * 1000
    buffer.refresh(vae, skew=False)
    buffer.refresh(vae)  # p_skewed, so that the skew-phase VAE batches and SAC's goals draw from it
    vae_skew_s = train_vae(vae, buffer, args.train_batches, skewed=True) / args.train_batches * 200
    env_s = env_step_seconds(model, args.env_steps)

    lines = [
        f"### {ENV_ID}: the refresh at up to {max(sizes):,} stored positions, and a run's time",
        "",
        f"`{command_line(argv)}`; {machine()}; {args.threads} torch thread(s). The entry of zoo_configs/sac.yml: "
        f"alpha = {buffer.options.alpha:g}, N = {buffer.options.n_importance_samples}, VAE {cb.get('vae_kwargs')}, "
        f"SAC batch {entry['batch_size']}, {entry['policy_kwargs']}. Synthetic exploring positions (the script's "
        f"docstring); the VAE trained {args.train_batches} batches of 64 on each buffer before its refreshes. "
        "TV: total variation of the goal "
        f"histogram (200K SIR draws, {args.bins} x {args.bins} cells over +-5 m) to the first full refresh's; "
        "'full (again)': a second full refresh of the same VAE (the estimator's noise). M: "
        f"`density_candidates={args.candidates}, density_neighbors=1, density_candidate_skew=0.5`.",
        "",
        "| stored positions | refresh | time (s) | TV to full | ESS fraction | log q min / mean / max | SAC update (ms) |",
        "|---:|---|---:|---:|---:|---|---:|",
    ]
    full_s, cand_s, sac_ms = [], [], []
    for size in sizes:
        fill(buffer, points[:size])
        train_vae(vae, buffer, args.train_batches, skewed=False)  # the VAE follows the buffer, as the schedule's do
        reference = None
        rows = [("full", None), ("full (again)", None), (f"M = {args.candidates}", args.candidates)]
        for label, m in rows:
            buffer.options = dataclasses.replace(
                buffer.options,
                density_candidates=m,
                density_neighbors=1 if m else None,
                density_candidate_skew=0.5 if m else 0.0,
            )
            start = time.perf_counter()
            stats = buffer.refresh(vae)
            seconds = time.perf_counter() - start
            hist = goal_histogram(buffer, points, args.bins)
            reference = hist if reference is None else reference
            update = ""
            if label == "full":  # SAC's update draws its goals from this p_skewed
                full_s.append(seconds)
                train = lambda: model.train(gradient_steps=1, batch_size=entry["batch_size"])  # noqa: E731
                sac_ms.append(1e3 * seconds_per_call(train, args.sac_updates, warmup=1))
                update = f"{sac_ms[-1]:.1f}"
            elif m:
                cand_s.append(seconds)
            lines.append(
                f"| {size:,} | {label} | {seconds:.2f} | {0.5 * np.abs(hist - reference).sum():.4f} | "
                f"{stats['ess_fraction']:.3f} | {stats['log_density_min']:.1f} / {stats['log_density_mean']:.1f} / "
                f"{stats['log_density_max']:.1f} | {update} |"
            )
            print(lines[-1], flush=True)

    per_step_updates = entry["gradient_steps"] / entry["train_freq"]
    lines += [
        "",
        f"One VAE training: {vae_first_s:.1f} s for 1000 batches (steps 10K-40K), {vae_skew_s:.1f} s for 200 "
        f"(after). An env step with the policy's action: {1e3 * env_s:.2f} ms. A run's time in each part, "
        f"hours on {args.threads} thread(s): refreshes at 10K, 14K, ... over as many positions as steps "
        "(linear in the buffer size between the measured sizes, the smallest's below it), "
        f"{per_step_updates:g} SAC updates per step "
        "(the update's time interpolated alike), the VAE trainings, the env steps:",
        "",
        "| run (steps) | refreshes | refresh, full (h) | refresh, M (h) | SAC updates (h) | VAE trainings (h) | "
        "env steps (h) | full refresh's share | M's share |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for total in sorted(args.runs):
        at = np.minimum(refresh_steps(total), buffer.buffer_size)
        refresh_full = float(np.interp(at, sizes, full_s).sum()) / 3600
        refresh_cand = float(np.interp(at, sizes, cand_s).sum()) / 3600
        train_at = np.arange(10_000, total, 1000)  # the update's time at the buffer size, per 1,000 steps
        sac = float((np.interp(train_at, sizes, sac_ms) * 1e-3 * 1000 * per_step_updates).sum()) / 3600
        vae_h = (sum(vae_first_s if s < 40_000 else vae_skew_s for s in refresh_steps(total))) / 3600
        env_h = total * env_s / 3600
        rest = sac + vae_h + env_h
        lines.append(
            f"| {total:,} | {at.size} | {refresh_full:.2f} | {refresh_cand:.2f} | {sac:.2f} | {vae_h:.2f} | "
            f"{env_h:.2f} | {refresh_full / (rest + refresh_full):.0%} | {refresh_cand / (rest + refresh_cand):.0%} |"
        )
    emit(lines, args)


if __name__ == "__main__":
    main()
