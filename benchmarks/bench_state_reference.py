"""State-based reference for the pixel runs: SAC + HER on the true state of a tabletop scene.

The policy sees the true state vector (hand position, door angle / puck / object) and the env's own
goals, with HER relabelling; batch 128 and one gradient step per env step as the ``#cpu`` pixel
profiles. It tells whether a budget is enough to learn the task at all, before the VAE enters.
Every ``--eval-freq`` steps: the deterministic policy on ``--eval-episodes`` episodes started
from seeded resets (closed door / initial puck), final metric and final hand distance.

Usage: python benchmarks/bench_state_reference.py [--env SkewFit/Door-v0] [--steps 15000] [--seed 0]
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
import torch as th

METRIC = {"SkewFit/Door-v0": "angle_difference", "SkewFit/Pusher-v0": "puck_distance", "SkewFit/Pickup-v0": "object_distance"}


def main(argv: list[str] | None = None) -> None:
    import gymnasium as gym
    from stable_baselines3 import SAC, HerReplayBuffer

    import sb3_skewfit.envs  # noqa: F401

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--env", default="SkewFit/Door-v0", choices=sorted(METRIC))
    parser.add_argument("--steps", type=int, default=15000)
    parser.add_argument("--eval-freq", type=int, default=2500)
    parser.add_argument("--eval-episodes", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    th.set_num_threads(1)
    metric = METRIC[args.env]
    model = SAC(
        "MultiInputPolicy",
        gym.make(args.env),
        replay_buffer_class=HerReplayBuffer,
        replay_buffer_kwargs=dict(n_sampled_goal=4, goal_selection_strategy="future"),
        batch_size=128,
        learning_starts=1000,
        learning_rate=1e-3,
        tau=0.005,
        policy_kwargs=dict(net_arch=[256, 256]),
        seed=args.seed,
        verbose=0,
    )
    eval_env = gym.make(args.env)
    horizon = eval_env.spec.max_episode_steps

    def evaluate() -> tuple[float, float]:
        finals, hands = [], []
        for i in range(args.eval_episodes):
            obs, _ = eval_env.reset(seed=10_000 + i)
            for _ in range(horizon):
                obs, _, _, _, info = eval_env.step(model.predict(obs, deterministic=True)[0])
            finals.append(info[metric])
            hands.append(info["hand_distance"])
        return float(np.mean(finals)), float(np.mean(hands))

    print(f"# State reference: SAC + HER on {args.env}, seed {args.seed}\n")
    print(f"Command: `python benchmarks/bench_state_reference.py {' '.join(argv if argv is not None else sys.argv[1:])}`\n")
    print(f"| steps | final {metric} | final hand distance | wall s |\n|---|---:|---:|---:|")
    start = time.perf_counter()
    done = 0
    while done < args.steps:
        chunk = min(args.eval_freq, args.steps - done)
        model.learn(chunk, reset_num_timesteps=False)
        done += chunk
        final, hand = evaluate()
        print(f"| {done:,} | {final:.3f} | {hand:.3f} | {time.perf_counter() - start:.0f} |", flush=True)


if __name__ == "__main__":
    main()
