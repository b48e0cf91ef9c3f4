"""A refresh whose log q cost does not grow with the buffer: ``density_candidates=M`` against the full refresh.

The full refresh (the paper) estimates log q (App. C.1, IWAE with N latents) of every stored
frame; with ``density_candidates=M`` the buffer estimates it for M stored frames drawn uniformly
and builds p_skewed by SIR over them. Both re-encode every stored frame (the latent rewards stay
exact). On the same trained VAE and the same buffer, at each buffer size:

- time of one refresh (re-encoding included), and of its log q part;
- the goals each draws (200K SIR draws), binned by the true state of the scene (door angle; puck
  xy; cube yz): total variation to the first full refresh's goal histogram. The reference level is
  a second full refresh (the estimator's own Monte-Carlo noise: other latents, same VAE);
- ESS of p_skewed as a fraction of the states it is built over.

Fill: ``--real-frames`` rendered frames of the task under random actions, each stored frame one of
them with uniform noise of +-8 grey levels (every stored frame distinct, its true state known),
episodes of 100 steps. The VAE is a ConvVAE trained ``--train-batches`` batches of 64 on the
rendered frames, so that log q separates common from rare states.

Usage: python benchmarks/perf/bench_refresh_candidates.py --sizes 10000 50000 100000 --candidates 5000 10000 20000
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
from bench_refresh import EP_LEN, train_vae

# Which entries of the state achieved goal are the task's object, and its bins.
TRUE_STATE = {
    "SkewFit/VisualDoor-v0": ([3], 20),  # door angle
    "SkewFit/VisualPusher-v0": ([2, 3], 8),  # puck x, y
    "SkewFit/VisualPickup-v0": ([2, 3], 8),  # cube y, z
}


def rendered(env_id: str, n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """``n`` frames of ``env_id`` under random actions and the true object state of each."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    import gymnasium as gym

    import sb3_skewfit.envs  # noqa: F401

    index, _ = TRUE_STATE[env_id]
    env = gym.make(env_id)
    env.action_space.seed(seed)
    obs, info = env.reset(seed=seed)
    frames, states = [obs["observation"]], [info["state_achieved_goal"][index]]
    while len(frames) < n:
        obs, _, term, trunc, info = env.step(env.action_space.sample())
        frames.append(obs["observation"])
        states.append(info["state_achieved_goal"][index])
        if term or trunc:
            obs, info = env.reset()
            frames.append(obs["observation"])
            states.append(info["state_achieved_goal"][index])
    env.close()
    return np.stack(frames[:n]), np.asarray(states[:n], dtype=np.float64)


def fill(n_frames: int, base: np.ndarray, latent_dim: int, n_samples: int, alpha: float, seed: int = 0):
    """A LatentSkewFitReplayBuffer of ``n_frames`` noisy copies of ``base``; return it and the index
    (into ``base``) of the next frame of every slot."""
    from gymnasium import spaces

    from sb3_skewfit.buffers import LatentSkewFitReplayBuffer

    rng = np.random.default_rng(seed)
    latent = spaces.Box(-np.inf, np.inf, shape=(latent_dim,), dtype=np.float32)
    obs_space = spaces.Dict({"observation": latent, "achieved_goal": latent, "desired_goal": latent})
    buffer = LatentSkewFitReplayBuffer(
        n_frames,
        obs_space,
        spaces.Box(-1, 1, shape=(3,), dtype=np.float32),
        env=None,
        device="cpu",
        frame_shape=base.shape[1:],
        alpha=alpha,
        n_importance_samples=n_samples,
        estimator_noise_samples=0,
        episode_frames_capacity=2 * (n_frames // EP_LEN) + 4,
        seed=seed,
    )

    def noisy(i: int) -> np.ndarray:
        frame = base[i].astype(np.int16) + rng.integers(-8, 9, size=base.shape[1:])
        return np.clip(frame, 0, 255).astype(np.uint8)

    z = np.zeros((1, latent_dim), dtype=np.float32)
    zero = {"observation": z, "achieved_goal": z, "desired_goal": z}
    action = np.zeros((1, 3), dtype=np.float32)
    next_index = np.empty(n_frames, dtype=np.int64)
    frame, goal = noisy(rng.integers(len(base))), noisy(rng.integers(len(base)))
    for t in range(n_frames):
        i = int(rng.integers(len(base)))
        nxt = noisy(i)
        next_index[t] = i
        done = (t + 1) % EP_LEN == 0
        info = {"frames": {"obs": frame, "next": nxt, "goal": goal}, "TimeLimit.truncated": done}
        buffer.add(zero, zero, action, np.zeros(1, dtype=np.float32), np.array([done]), [info])
        frame = nxt
        if done:
            frame, goal = noisy(rng.integers(len(base))), noisy(rng.integers(len(base)))
    return buffer, next_index


def state_cells(states: np.ndarray, bins: int) -> np.ndarray:
    """The histogram cell (``bins`` per entry) of each true state."""
    low, high = states.min(0), states.max(0) + 1e-9
    cells = np.clip(((states - low) / (high - low) * bins).astype(int), 0, bins - 1)
    return np.ravel_multi_index(tuple(cells.T), (bins,) * states.shape[1])


def goal_histogram(buffer, next_index: np.ndarray, cells: np.ndarray, n_cells: int, n: int = 200_000) -> np.ndarray:
    """The true states of ``n`` goals drawn from the buffer's p_skewed (SIR), as a normalised histogram."""
    b, _ = buffer.sample_skewed_slots(n)  # one env
    return np.bincount(cells[next_index[b]], minlength=n_cells) / n


def table_log_density(buffer) -> tuple[np.ndarray, np.ndarray]:
    """The slots (one env: their positions) of the buffer's current SIR table and their log q."""
    b, e = np.nonzero(buffer._in_table)
    return b, buffer.log_density[b, e]


def skewed_distribution(buffer, next_index: np.ndarray, cells: np.ndarray, n_cells: int, alpha: float):
    """The exact distribution SIR draws goals from after the last refresh, had its skew been ``alpha``:
    q^alpha over the slots the refresh estimated (all, or its M candidates), from their log q, binned
    by the true state; and its ESS as a fraction of those slots."""
    from sb3_skewfit.skew import effective_sample_size, skew_weights

    b, log_q = table_log_density(buffer)
    w = skew_weights(log_q, alpha, buffer.options.max_weight_ratio)
    return np.bincount(cells[next_index[b]], weights=w, minlength=n_cells), effective_sample_size(w) / w.size


def alpha_for_ess(log_q: np.ndarray, ess_fraction: float) -> float:
    """The skew alpha < 0 at which q^alpha over ``log_q`` has ESS ``ess_fraction`` of the states (bisection)."""
    from sb3_skewfit.skew import effective_sample_size, skew_weights

    def ess(alpha: float) -> float:
        return effective_sample_size(skew_weights(log_q, alpha)) / log_q.size

    low, high = -1e3, 0.0  # ESS falls as alpha goes down
    for _ in range(100):
        mid = 0.5 * (low + high)
        low, high = (mid, high) if ess(mid) < ess_fraction else (low, mid)
    return 0.5 * (low + high)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--env", default="SkewFit/VisualDoor-v0", choices=list(TRUE_STATE))
    parser.add_argument("--sizes", type=int, nargs="+", default=[10_000, 50_000, 100_000], help="stored frames")
    parser.add_argument("--candidates", type=int, nargs="+", default=[5_000, 10_000, 20_000], help="values of M")
    parser.add_argument(
        "--neighbors",
        type=int,
        nargs="*",
        default=[5],
        help="values of k (density_neighbors): each M also with the other states' log q from their k nearest candidates",
    )
    parser.add_argument("--real-frames", type=int, default=5000)
    parser.add_argument("--n-samples", type=int, default=10, help="N of the IWAE estimate (App. C.1: 10)")
    parser.add_argument("--latent-dim", type=int, default=16)
    parser.add_argument("--train-batches", type=int, default=1000)
    parser.add_argument("--alpha", type=float, default=-0.5, help="the skew (Table 3: door -1/2, pusher and pickup -1)")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument(
        "--spread-ess",
        type=float,
        default=0.35,
        help="also compare at the alpha whose p_skewed has this ESS fraction under the first full refresh "
        "(a spread p_skewed, as the door's final buffer after RL: 0.32-0.39); 0 turns it off",
    )
    parser.add_argument(
        "--coverage-only", action="store_true", help="only say how the rendered frames spread over the true-state cells"
    )
    add_output_args(parser)
    args = parser.parse_args(argv)
    th.set_num_threads(args.threads)
    th.manual_seed(0)
    from sb3_skewfit.vae import ConvVAE

    index, bins = TRUE_STATE[args.env]
    base, states = rendered(args.env, args.real_frames)
    counts = np.bincount(state_cells(states, bins), minlength=bins ** len(index))
    coverage = (
        f"The rendered frames occupy {int((counts > 0).sum())} of the {counts.size} true-state cells, the largest "
        f"holding {counts.max() / counts.sum():.0%} of them; the object moved by more than 1 cm from its first "
        f"position in {float((np.abs(states - states[0]).max(1) > 0.01).mean()):.0%} of them."
    )
    if args.coverage_only:
        emit([f"{args.env}: {coverage}"], args)
        return
    vae = train_vae(ConvVAE(latent_dim=args.latent_dim), base, args.train_batches)
    lines = [
        f"### {args.env}: refresh with M candidates against the full refresh",
        "",
        f"`{command_line(argv)}`; {machine()}; {args.threads} torch thread(s), float32, N = {args.n_samples}, "
        f"alpha = {args.alpha:g}.",
        f"{args.real_frames} rendered frames, the VAE trained {args.train_batches} batches of 64 on them; goals binned",
        f"by the true state (entries {index} of the state goal, {bins} bins per entry). TV: total variation of the",
        "goal histogram (200K SIR draws) to the first full refresh's; 'full (again)' is a second full refresh of",
        "the same VAE, the estimator's own noise. 'k = K': the states that are not candidates get the mean log q of",
        "their K nearest candidates (latent space; `density_neighbors`) and p_skewed covers every stored state.",
        "ESS fraction: ESS / states p_skewed is built over.",
        coverage,
    ]
    if args.spread_ess > 0:
        lines += [
            f"Spread: the same refreshes' log q at the alpha whose p_skewed has ESS {args.spread_ess:g} of the states",
            "under the first full refresh of each size (alpha in the column); TV and ESS of the exact distribution",
            "SIR draws from (no sampling noise), binned the same way.",
        ]
    header = "| stored frames | refresh | M | time (s) | log q part (s) | TV to full | ESS fraction |"
    rule = "|---:|---|---:|---:|---:|---:|---:|"
    if args.spread_ess > 0:
        header += " spread: alpha | spread: TV to full | spread: ESS fraction |"
        rule += "---:|---:|---:|"
    lines += ["", header, rule]
    cells = state_cells(states, bins)
    n_cells = bins ** len(index)
    for size in args.sizes:
        buffer, next_index = fill(size, base, args.latent_dim, args.n_samples, args.alpha)
        buffer.refresh(vae, skew=False)  # the latents under this VAE, so that each timed refresh re-encodes alike
        rows = [("full", None, None), ("full (again)", None, None)]
        for m in (m for m in args.candidates if m < size):
            rows += [(f"M = {m}", m, None)] + [(f"M = {m}, k = {k}", m, k) for k in args.neighbors]
        reference = spread_reference = spread_alpha = None
        for label, m, k in rows:
            buffer.density_candidates = m
            buffer.density_neighbors = k
            t = time.perf_counter()
            stats = buffer.refresh(vae)
            seconds = time.perf_counter() - t
            t = time.perf_counter()
            buffer.reencode(vae)
            encode_s = time.perf_counter() - t
            hist = goal_histogram(buffer, next_index, cells, n_cells)
            reference = hist if reference is None else reference
            tv = 0.5 * np.abs(hist - reference).sum()
            line = (
                f"| {size} | {label} | {m or size} | {seconds:.1f} | {max(seconds - encode_s, 0.0):.1f} | "
                f"{tv:.4f} | {stats['ess_fraction']:.3f} |"
            )
            if args.spread_ess > 0:
                if spread_alpha is None:
                    spread_alpha = alpha_for_ess(table_log_density(buffer)[1], args.spread_ess)
                spread, spread_ess = skewed_distribution(buffer, next_index, cells, n_cells, spread_alpha)
                spread_reference = spread if spread_reference is None else spread_reference
                line += f" {spread_alpha:.4g} | {0.5 * np.abs(spread - spread_reference).sum():.4f} | {spread_ess:.3f} |"
            lines.append(line)
            print(lines[-1], flush=True)
    emit(lines, args)


if __name__ == "__main__":
    main()
