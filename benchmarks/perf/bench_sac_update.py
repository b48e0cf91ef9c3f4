"""Milliseconds per SAC update at the paper's settings (Table 2: [400, 300], batch 1024, fused Adam)
on latent goals, and the ceiling on env steps/s that 2 updates per env step leave.

Three costs of one update, per torch thread count, side by side in one run:

- stock: stable-baselines3's ``SAC.train`` on a ``MultiInputPolicy`` over the latent door's
  observation (three 16-d latents, 3-d action), replay sampling excluded (it is timed apart);
- lean: the same losses, networks and optimizers written out in one function, on one fixed
  batch, without SB3's logging, and without the critic's weight gradients in the actor loss
  (which SB3 computes and discards): what a hand-written SAC could save. The script first checks
  that it gives ``SAC.train``'s parameters, to float rounding;
- GEMMs: the update's matrix products alone (the forward pass, input gradients and weight
  gradients of every linear layer that the lean update runs), each shape timed with ``torch.mm``
  on this CPU and summed: a floor no implementation of these networks goes below in float32.

Usage: python benchmarks/perf/bench_sac_update.py [--threads 1 2] [--updates 100] [--out FILE [--append]]
"""

from __future__ import annotations

import argparse
import copy
import os
import platform
import sys
import time
from collections import Counter
from typing import Any

import numpy as np
import torch as th
import torch.nn.functional as F

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # benchmarks/: _report, _timing
from _report import add_output_args, command_line, emit, machine
from _timing import CallTimer, seconds_per_call

LATENT_DIM, ACTION_DIM, BATCH, NET_ARCH = 16, 3, 1024, (400, 300)
OBS_DIM = 3 * LATENT_DIM  # observation, achieved and desired goal latents, concatenated by SB3


def make_model(seed: int):
    """Stock SAC at Table 2 settings over Dict latent observations, its replay buffer filled with
    10K random transitions."""
    import gymnasium as gym
    from gymnasium import spaces
    from stable_baselines3 import SAC
    from stable_baselines3.common.logger import configure

    class LatentGoalSpaces(gym.Env):
        """Only the spaces of the latent door: SAC reads them, nothing steps it."""

        observation_space = spaces.Dict(
            {
                k: spaces.Box(-np.inf, np.inf, (LATENT_DIM,), np.float32)
                for k in ("observation", "achieved_goal", "desired_goal")
            }
        )
        action_space = spaces.Box(-1.0, 1.0, (ACTION_DIM,), np.float32)

    model = SAC(
        "MultiInputPolicy",
        LatentGoalSpaces(),
        buffer_size=100_000,
        batch_size=BATCH,
        learning_rate=1e-3,
        tau=1e-3,
        gamma=0.99,
        learning_starts=0,
        policy_kwargs=dict(net_arch=list(NET_ARCH), optimizer_kwargs=dict(fused=True)),
        seed=seed,
        device="cpu",
    )
    model.set_logger(configure(None, []))
    rng = np.random.default_rng(seed)
    buffer = model.replay_buffer
    for _ in range(10_000):
        obs = {k: rng.normal(size=(1, LATENT_DIM)).astype(np.float32) for k in model.observation_space.spaces}
        nxt = {k: rng.normal(size=(1, LATENT_DIM)).astype(np.float32) for k in model.observation_space.spaces}
        act = rng.uniform(-1, 1, size=(1, ACTION_DIM)).astype(np.float32)
        buffer.add(obs, nxt, act, rng.normal(size=1).astype(np.float32), np.zeros(1), [{}])  # type: ignore[arg-type]
    return model


def stock_ms(model, updates: int) -> float:
    """Milliseconds per update of ``SAC.train``, less the time in ``replay_buffer.sample``."""
    buffer = model.replay_buffer
    sample, sample_timer = buffer.sample, CallTimer()
    buffer.sample = sample_timer.wrap(sample)
    try:
        model.train(gradient_steps=5, batch_size=BATCH)  # warm-up
        sample_timer.armed = True
        start = time.perf_counter()
        model.train(gradient_steps=updates, batch_size=BATCH)
        wall = time.perf_counter() - start
    finally:
        buffer.sample = sample
    return 1000.0 * (wall - sample_timer.seconds) / updates


def lean_update(model, batch: Any, target_entropy: float) -> None:
    """One SAC update (SB3's losses, networks and optimizers) with no logging, and the critic's
    weights frozen while the actor loss back-propagates through it."""
    policy, obs, next_obs = model.policy, batch.observations, batch.next_observations
    actions_pi, log_prob = policy.actor.action_log_prob(obs)
    log_prob = log_prob.reshape(-1, 1)
    ent_coef = th.exp(model.log_ent_coef.detach())
    ent_loss = -(model.log_ent_coef * (log_prob + target_entropy).detach()).mean()
    model.ent_coef_optimizer.zero_grad()
    ent_loss.backward()
    model.ent_coef_optimizer.step()
    with th.no_grad():
        next_actions, next_log_prob = policy.actor.action_log_prob(next_obs)
        next_q = th.cat(policy.critic_target(next_obs, next_actions), dim=1).min(dim=1, keepdim=True)[0]
        next_q = next_q - ent_coef * next_log_prob.reshape(-1, 1)
        target_q = batch.rewards + (1 - batch.dones) * model.gamma * next_q
    critic_loss = 0.5 * sum(F.mse_loss(q, target_q) for q in policy.critic(obs, batch.actions))
    policy.critic.optimizer.zero_grad()
    critic_loss.backward()
    policy.critic.optimizer.step()
    critic_params = list(policy.critic.parameters())
    for p in critic_params:
        p.requires_grad_(False)
    q_pi = th.cat(policy.critic(obs, actions_pi), dim=1).min(dim=1, keepdim=True)[0]
    actor_loss = (ent_coef * log_prob - q_pi).mean()
    policy.actor.optimizer.zero_grad()
    actor_loss.backward()
    policy.actor.optimizer.step()
    for p in critic_params:
        p.requires_grad_(True)
    with th.no_grad():
        th._foreach_lerp_(list(policy.critic_target.parameters()), critic_params, model.tau)


def check_lean_matches_stock(model, updates: int = 3) -> float:
    """Largest parameter difference between ``SAC.train`` and :func:`lean_update` after
    ``updates`` updates from copies of ``model`` on the same batch and noise; raises if it is not
    float rounding. ``model`` itself is left as it was."""
    stock, lean = copy.deepcopy(model), copy.deepcopy(model)
    batch = stock.replay_buffer.sample(BATCH)
    stock.replay_buffer.sample = lambda *args, **kwargs: batch
    for i in range(updates):
        th.manual_seed(i)
        stock.train(gradient_steps=1, batch_size=BATCH)
        th.manual_seed(i)
        lean_update(lean, batch, float(lean.target_entropy))
    params = [
        (p, q)
        for name in ("actor", "critic", "critic_target")
        for p, q in zip(getattr(stock.policy, name).parameters(), getattr(lean.policy, name).parameters(), strict=True)
    ]
    diff = max(float((p - q).abs().max()) for p, q in [*params, (stock.log_ent_coef, lean.log_ent_coef)])
    if diff > 1e-5:
        raise RuntimeError(f"the lean update drifted from SAC.train by {diff:.2e}: it no longer runs the same update")
    return diff


def lean_ms(model, updates: int) -> float:
    """Milliseconds per :func:`lean_update` on one fixed batch."""
    batch = model.replay_buffer.sample(BATCH)
    target_entropy = float(model.target_entropy)
    return 1000.0 * seconds_per_call(lambda: lean_update(model, batch, target_entropy), updates)


def update_gemms() -> list[tuple[int, int, int]]:
    """(m, k, n) of every matrix product of one lean update: for each linear layer (in -> out) on
    the batch B, the forward pass (B x in @ in x out), the input gradient (B x out @ out x in) and
    the weight gradient (out x B @ B x in), counted where the update runs them."""
    actor = [(OBS_DIM, NET_ARCH[0]), (NET_ARCH[0], NET_ARCH[1]), (NET_ARCH[1], ACTION_DIM), (NET_ARCH[1], ACTION_DIM)]
    critic = [(OBS_DIM + ACTION_DIM, NET_ARCH[0]), (NET_ARCH[0], NET_ARCH[1]), (NET_ARCH[1], 1)]

    def forward(layers):
        return [(BATCH, i, o) for i, o in layers]

    def input_grads(layers):
        return [(BATCH, o, i) for i, o in layers]

    def weight_grads(layers):
        return [(o, BATCH, i) for i, o in layers]

    gemms: list[tuple[int, int, int]] = []
    # Actor on the batch (forward, then both gradients; the first layer needs no input gradient)
    # and on the next observations (forward only).
    gemms += 2 * forward(actor) + weight_grads(actor) + input_grads(actor[1:])
    for _ in range(2):  # two Q-networks
        gemms += forward(critic)  # target network on the next observations
        gemms += forward(critic) + weight_grads(critic) + input_grads(critic[1:])  # critic loss
        gemms += forward(critic) + input_grads(critic)  # actor loss, down to the actions
    return gemms


def gemm_ms(repeats: int) -> float:
    """Milliseconds of all :func:`update_gemms`, each shape timed on its own with ``torch.mm``."""
    total = 0.0
    for (m, k, n), count in Counter(update_gemms()).items():
        a, b = th.randn(m, k), th.randn(k, n)
        total += count * seconds_per_call(lambda a=a, b=b: th.mm(a, b), repeats)
    return 1000.0 * total


def update_gflop() -> float:
    """Floating-point operations of :func:`update_gemms` (2 per multiply-add), in GFLOP."""
    return sum(2.0 * m * k * n for m, k, n in update_gemms()) / 1e9


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--threads", nargs="+", type=int, default=[1, 2])
    parser.add_argument("--updates", type=int, default=100, help="timed updates per measurement")
    parser.add_argument("--rounds", type=int, default=3, help="measurements per cost (the best is reported)")
    parser.add_argument("--seed", type=int, default=0)
    add_output_args(parser)
    args = parser.parse_args(argv)

    th.manual_seed(args.seed)
    model = make_model(args.seed)
    drift = check_lean_matches_stock(model)
    results: dict[int, dict[str, float]] = {}
    for threads in args.threads:
        th.set_num_threads(threads)
        best = {"stock": np.inf, "lean": np.inf, "gemm": np.inf}
        for _ in range(args.rounds):  # interleaved, so a slow spell of the machine hits all three
            best["stock"] = min(best["stock"], stock_ms(model, args.updates))
            best["lean"] = min(best["lean"], lean_ms(model, args.updates))
            best["gemm"] = min(best["gemm"], gemm_ms(args.updates))
        results[threads] = best

    flop = update_gflop()
    lines = [
        f"# One SAC update at Table 2 settings ([400, 300], batch {BATCH}, fused Adam), latent door observations",
        "",
        f"Command: `{command_line(argv)}`",
        "",
        f"Machine: {machine()}; torch {th.__version__}, Python {platform.python_version()}, CPU capability "
        f"{th.backends.cpu.get_cpu_capability()}; nothing else running.",
        "",
        f"Best of {args.rounds} interleaved measurements of {args.updates} updates each. Env steps/s cap: "
        "1000 / (2 x ms per update), the rate with 2 updates per env step and nothing else running.",
        "",
        "| torch threads | stock SB3 `SAC.train` (ms) | lean update (ms) | its GEMMs alone (ms) | GEMM GFLOP/s | "
        "steps/s cap: stock | lean | GEMMs |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for threads, r in results.items():
        caps = " | ".join(f"{500.0 / r[key]:.1f}" for key in ("stock", "lean", "gemm"))
        lines.append(
            f"| {threads} | {r['stock']:.1f} | {r['lean']:.1f} | {r['gemm']:.1f} | {flop / r['gemm'] * 1000:.0f} | {caps} |"
        )
    lines += [
        "",
        f"The lean update's matrix products: {len(update_gemms())} GEMMs, {flop:.2f} GFLOP per update. "
        f"The lean update is SB3's: after 3 updates from one model on one batch their parameters differ by {drift:.1e}.",
        "",
    ]
    emit(lines, args)


if __name__ == "__main__":
    main()
