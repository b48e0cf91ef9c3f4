"""Env steps/s of RIG + Skew-Fit from pixels against plain SAC + HER on the same latent envs.

Both runs: SAC on SkewFit/VisualDoor-v0 through a :class:`~sb3_skewfit.vec_env.LatentGoalVecEnv`
(ConvVAE latent 16, beta 20), the same networks and SAC settings (the former ``#cpu`` profile: [400, 300],
batch 128, 1 gradient step per step), the same ``--steps`` and ``--learning-starts``.

- Skew-Fit: exploration goals from p_skewed, ``LatentSkewFitReplayBuffer(alpha=-0.5)``
  with 20/30/50 rollout/future/skewed goals, and a ``VAETrainingCallback`` with the former ``#cpu``
  schedule (MLE 100 batches every 500 steps for 1K steps, then Skew-Fit 50 batches every 500 steps;
  VAE batch 32, N = 4), starting at ``learning_starts``;
- SAC + HER: the same wrapper with a frozen VAE and ``source="env"`` (the env's goal images),
  ``LatentSkewFitReplayBuffer`` with skewed and prior fractions 0 (20% rollout, 80% future:
  HerReplayBuffer's n_sampled_goal = 4 mix; HerReplayBuffer itself would call the image env's
  ``compute_reward`` on latents) and no callback.

Skew-Fit's overhead is (t_skewfit - t_her) / t_her; the callback's own VAE training and refresh
times are reported beside it.

Usage: python benchmarks/perf/bench_throughput.py [--steps 3000] [--learning-starts 500] [--out FILE [--append]]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time

import torch as th

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # benchmarks/: _report, _timing
from _report import add_output_args, command_line, emit

ENV_ID = "SkewFit/VisualDoor-v0"


def run(kind: str, steps: int, learning_starts: int, seed: int) -> dict[str, float]:
    from stable_baselines3 import SAC
    from stable_baselines3.common.env_util import make_vec_env

    import sb3_skewfit.envs  # noqa: F401
    from sb3_skewfit.buffers import LatentSkewFitReplayBuffer
    from sb3_skewfit.callbacks import VAETrainingCallback
    from sb3_skewfit.vec_env import LatentGoalVecEnv

    th.manual_seed(seed)
    skewfit = kind == "skewfit"
    venv = make_vec_env(ENV_ID, n_envs=1, seed=seed)
    env = LatentGoalVecEnv(venv, latent_dim=16, beta=1.0, source="skewed" if skewfit else "env", device="cpu", seed=seed)
    if skewfit:
        fractions = dict(rollout_goal_fraction=0.2, future_goal_fraction=0.3, skewed_goal_fraction=0.5, alpha=-0.5)
    else:
        fractions = dict(rollout_goal_fraction=0.2, future_goal_fraction=0.8, skewed_goal_fraction=0.0, alpha=0.0)
    model = SAC(
        "MultiInputPolicy",
        env,
        replay_buffer_class=LatentSkewFitReplayBuffer,
        replay_buffer_kwargs=dict(prior_goal_fraction=0.0, n_importance_samples=4, log_prob_precision="auto", **fractions),
        buffer_size=max(steps, 1000),
        batch_size=128,
        gradient_steps=1,
        learning_starts=learning_starts,
        learning_rate=1e-3,
        tau=0.001,
        policy_kwargs=dict(net_arch=[400, 300]),
        seed=seed,
        device="cpu",
    )
    callbacks = []
    if skewfit:
        callbacks.append(
            VAETrainingCallback(
                schedule=[
                    {"until": 1000, "every": 500, "batches": 100, "skew": False},
                    {"until": None, "every": 500, "batches": 50, "skew": True},
                ],
                batch_size=32,
                start_step=learning_starts,
                model_class="conv",
                device="cpu",
                log_images=0,
            )
        )
    start = time.perf_counter()
    model.learn(steps, callback=callbacks)
    wall = time.perf_counter() - start
    out = {"wall_s": wall, "steps_per_s": steps / wall}
    if skewfit:
        history = callbacks[0].history
        out["n_trainings"] = float(len(history))
        out["vae_train_s"] = float(sum(h["vae/train_time_s"] for h in history))
        out["refresh_s"] = float(sum(h["vae/refresh_time_s"] for h in history))
    env.close()
    return out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--learning-starts", type=int, default=500)
    parser.add_argument("--seed", type=int, default=0)
    add_output_args(parser)
    args = parser.parse_args(argv)
    th.set_num_threads(1)
    os.environ.setdefault("MUJOCO_GL", "egl")

    her = run("her", args.steps, args.learning_starts, args.seed)
    sf = run("skewfit", args.steps, args.learning_starts, args.seed)
    overhead = 100.0 * (sf["wall_s"] - her["wall_s"]) / her["wall_s"]
    callback_s = sf["vae_train_s"] + sf["refresh_s"]
    rest = sf["wall_s"] - callback_s - her["wall_s"]
    lines = [
        f"# Env steps/s from pixels: RIG + Skew-Fit vs SAC + HER, SkewFit/VisualDoor-v0, {args.steps} steps",
        "",
        f"Command: `{command_line(argv)}`",
        "",
        f"Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores visible, torch threads 1, "
        f"torch {th.__version__}, Python {platform.python_version()} (CPU).",
        "",
        f"SAC [400, 300], batch 128, 1 gradient step, learning_starts {args.learning_starts}; ConvVAE latent 16; one env.",
        "",
        "| | wall, s | env steps/s |",
        "|---|---:|---:|",
        f"| SAC + HER (frozen VAE, env goals, no callback) | {her['wall_s']:.1f} | {her['steps_per_s']:.1f} |",
        f"| RIG + Skew-Fit (VAE training + refresh, p_skewed goals) | {sf['wall_s']:.1f} | {sf['steps_per_s']:.1f} |",
        "",
        f"Skew-Fit overhead: **{overhead:+.1f}%**. Inside it: {int(sf['n_trainings'])} VAE trainings "
        f"{sf['vae_train_s']:.1f} s + refreshes {sf['refresh_s']:.1f} s = {callback_s:.1f} s; "
        f"the other {rest:+.1f} s are the skewed goal sampling, the re-encoding of the current observation "
        "and run-to-run noise.",
        "",
    ]
    emit(lines, args)


if __name__ == "__main__":
    main()
