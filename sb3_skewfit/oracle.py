"""The oracle 2D navigation experiment of App. C.2: Skew-Fit without RL.

An oracle policy reaches every goal it is given, so the only thing that decides how much of
Four Rooms gets explored is the goal distribution, i.e. the generative model q_phi^G. Each
iteration:

1. sample ``goals_per_iteration`` goals from q_phi^G (prior latent -> decoder mean + decoder
   noise);
2. the oracle reaches each goal with the env's dynamics (App. D): teleport to the goal projected
   to free space, then Gaussian noise of std 0.0605 stopped at walls;
3. the reached states go into the exploration buffer;
4. the log density log q_phi^G(s) of every buffer state is re-estimated (IWAE, N = 10, App. C.1)
   and turned into skew weights w_i proportional to q(s_i)^alpha (Eq. 3);
5. the VAE is trained for ``vae_batches`` batches of ``batch_size`` states drawn from p_skewed by
   sampling-importance-resampling (SIR); alpha = 0 is uniform sampling, i.e. maximum likelihood.

With alpha < 0 the model is pushed towards rarely seen states, so the goals it generates spread
over all four rooms; with alpha = 0 the model fits the buffer, which stays near the start.

Run: ``sb3_skewfit oracle --alpha -1 --compare 0 --iterations 40 --output out.json --png out.png``
(the command is :mod:`sb3_skewfit.zoo.oracle_command`).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import time
from dataclasses import dataclass, field
from typing import cast

import numpy as np
import torch

from sb3_skewfit.envs.four_rooms import FourRoomsEnv, step_dynamics
from sb3_skewfit.envs.walls import free_cell_mask, project_to_free
from sb3_skewfit.metrics import grid_entropy, histogram_2d
from sb3_skewfit.skew import (
    SKEW_PHASE_UNIFORM_FRACTION,
    SIRSampler,
    check_alpha,
    effective_sample_size,
    skew_weights,
)
from sb3_skewfit.vae import LOG_PROB_ESTIMATORS, MlpVAE

#: Env ids the oracle experiment knows how to "reach" goals in.
SUPPORTED_ENVS = ("SkewFit/FourRooms-v0",)
#: Resolution of the heatmaps stored in the results (the entropies use ``OracleConfig.bins``).
HEATMAP_BINS = 40


@dataclass
class OracleConfig:
    """Arguments of the oracle experiment (App. C.2); defaults follow the appendix."""

    env_id: str = "SkewFit/FourRooms-v0"
    """gymnasium id of the environment; its walls, noise and start come from the env's defaults"""
    env_kwargs: dict = dataclasses.field(default_factory=dict)
    """keyword arguments of the env, e.g. ``{"walls": "serpentine"}`` (a map of WALL_MAPS or boxes)"""
    alpha: float = -1.0
    """skew exponent of Eq. 3, <= 0: -1 is Skew-Fit, 0 is maximum likelihood (no skew)"""
    iterations: int = 40
    """number of (sample goals, reach, train the VAE) iterations"""
    goals_per_iteration: int = 1000
    """goals sampled from q_phi^G and reached per iteration (C.2: VAE trained every 1000 rollouts)"""
    vae_batches: int = 1000
    """VAE gradient steps per iteration (C.2: 1000 batches)"""
    batch_size: int = 256
    """states per VAE batch, drawn by SIR from p_skewed (C.2: 256)"""
    n_importance_samples: int = 10
    """latents N of the App. C.1 density estimate"""
    estimator: str = "iwae"
    """log-density estimator: "iwae" (the App. C.1 formula) or "elbo" (the 2019 code)"""
    initial_states: int = 1000
    """states around the start that fill the buffer before the first iteration"""
    initial_std: float = 0.5
    """std of the Gaussian the initial states are drawn from, around the env's start_center"""
    init_batches: int = 1000
    """uniform VAE batches on the initial states before the first iteration (C.2: "We initialize
    the VAE to the bottom left corner")"""
    latent_dim: int = 8
    """VAE latent dimension (C.2: 8)"""
    hidden_sizes: list[int] = field(default_factory=lambda: [400, 300])
    """hidden layers of the encoder and of the decoder (C.2: [400, 300])"""
    decoder_std: float = 0.1
    """fixed std of the Gaussian decoder in coordinates scaled to [-1, 1] (1.0 in env units)"""
    beta: float = 1.0
    """weight of the KL term of the VAE loss"""
    lr: float = 1e-3
    """Adam learning rate of the VAE"""
    buffer_capacity: int | None = None
    """most recent states kept in the buffer; None keeps all of them"""
    uniform_fraction: float = SKEW_PHASE_UNIFORM_FRACTION
    """fraction of each VAE batch drawn uniformly from the buffer, the rest from p_skewed (Alg. 2
    l. 29-30 fine-tunes on uniform data and on p_skewed data; Alg. 1 and C.2 train on p_skewed
    alone: 0). A deviation from C.2 for stability: see README"""
    max_weight_ratio: float | None = None
    """DEVIATION from the paper, off by default (the paper does not clip the weights): truncate
    the skew weights so that no buffer state gets more than max_weight_ratio / N of p_skewed
    (N = buffer size; see truncate_weights); bounds how much one rare state, or a noisy
    underestimate of its density, can dominate the SIR batches"""
    bins: int = 20
    """grid cells per side for the entropies (App. C.2: 20 x 20 over [-10, 10]^2)"""
    seed: int = 0
    """seed of numpy and torch"""
    threads: int | None = 1
    """torch CPU threads (None: leave torch's default)"""
    verbose: bool = True
    """print one line per iteration"""

    def __post_init__(self) -> None:
        if self.env_id not in SUPPORTED_ENVS:
            raise ValueError(f"--env {self.env_id!r} is not supported: the oracle experiment supports {list(SUPPORTED_ENVS)}")
        try:
            self.alpha = check_alpha(self.alpha)
        except ValueError:
            raise ValueError(
                f"--alpha {self.alpha!r} is not allowed: alpha must be a number <= 0 " "(0 = MLE, -1 = Skew-Fit)"
            ) from None
        for name, minimum in (
            ("iterations", 1),
            ("goals_per_iteration", 1),
            ("vae_batches", 0),
            ("batch_size", 1),
            ("n_importance_samples", 1),
            ("initial_states", 1),
            ("init_batches", 0),
            ("latent_dim", 1),
            ("bins", 2),
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
                flag = "--" + name.replace("_", "-")
                raise ValueError(f"{flag} {value!r} is not allowed: {name} must be an integer >= {minimum}")
        if self.estimator not in LOG_PROB_ESTIMATORS:
            raise ValueError(f"--estimator {self.estimator!r} is not allowed: use one of {list(LOG_PROB_ESTIMATORS)}")
        if self.buffer_capacity is not None and (
            not isinstance(self.buffer_capacity, (int, np.integer)) or self.buffer_capacity < 1
        ):
            raise ValueError(f"--buffer-capacity {self.buffer_capacity!r} is not allowed: use an integer >= 1 or None")
        fraction = self.uniform_fraction
        if isinstance(fraction, bool) or not isinstance(fraction, (int, float)) or not 0.0 <= float(fraction) <= 1.0:
            raise ValueError(
                f"--uniform-fraction {fraction!r} is not allowed: use a number in [0, 1] (0 = p_skewed alone, C.2)"
            )
        self.uniform_fraction = float(fraction)
        if self.max_weight_ratio is not None and not (
            math.isfinite(float(self.max_weight_ratio)) and float(self.max_weight_ratio) >= 1.0
        ):
            raise ValueError(
                f"--max-weight-ratio {self.max_weight_ratio!r} is not allowed: use a number >= 1 "
                "(1 = uniform) or None (no truncation, the paper)"
            )
        for name in ("initial_std", "decoder_std", "lr"):
            value = float(getattr(self, name))
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"--{name.replace('_', '-')} {value!r} is not allowed: it must be a number > 0")
        self.hidden_sizes = [int(h) for h in self.hidden_sizes]


def _entropy(points: np.ndarray, env, mask: np.ndarray, bins: int) -> float:
    return grid_entropy(points, env.low, env.high, bins, mask, normalise=True) + 0.0  # no -0.0


def run_oracle(config: OracleConfig) -> dict:
    """Run the oracle experiment of App. C.2 for one alpha.

    :param config: the experiment's arguments
    :return: ``{"config", "max_entropy", "max_entropy_nats", "valid_cells", "iterations",
        "final_heatmaps", "walls", "low", "high"}``; ``iterations`` is a list with one dict per
        iteration (normalised entropies of goals / states / buffer / skewed samples, ESS, VAE
        losses, seconds); ``final_heatmaps`` holds 2D histograms of the last iteration
    """
    import gymnasium as gym

    import sb3_skewfit.envs  # noqa: F401  (registers the SkewFit/ envs)

    if config.threads is not None:
        torch.set_num_threads(config.threads)
    rng = np.random.default_rng(config.seed)
    torch.manual_seed(config.seed)

    # The env's own constructor defaults: walls, noise std 0.0605 and start (App. D).
    # Four Rooms, the only supported env (checked by OracleConfig).
    env = cast(FourRoomsEnv, gym.make(config.env_id, **config.env_kwargs).unwrapped)
    walls, low, high = env.walls, env.low, env.high
    mask = free_cell_mask(walls, low, high, config.bins)
    max_nats = math.log(int(mask.sum()))

    def reach(goals: np.ndarray) -> np.ndarray:
        # The oracle: teleport to the goal, then the Gaussian noise of the dynamics, stopped at
        # walls (App. D): one env step from the goal itself.
        return step_dynamics(goals, goals, rng, walls, env.noise_std, low, high)

    vae = MlpVAE(
        input_dim=2,
        latent_dim=config.latent_dim,
        hidden_sizes=config.hidden_sizes,
        beta=config.beta,
        decoder_std=config.decoder_std,
        input_low=low,
        input_high=high,
    )
    # fused: one kernel for all parameters, about 25% faster per step on CPU for this small MLP.
    optimizer = torch.optim.Adam(vae.parameters(), lr=config.lr, fused=True)

    def train_vae(batches: np.ndarray) -> dict[str, float]:
        """One gradient step per batch; batches: (n_batches, batch_size, 2)."""
        sums = {"loss": 0.0, "recon": 0.0, "kl": 0.0}
        data = torch.as_tensor(batches, dtype=torch.float32)
        for batch in data:
            losses = vae.loss(batch)
            optimizer.zero_grad()
            losses["loss"].backward()
            optimizer.step()
            for k in sums:
                sums[k] += losses[k].item()
        return {f"vae_{k}": v / max(len(data), 1) for k, v in sums.items()}

    # C.2: "We initialize the VAE to the bottom left corner": the buffer starts with states
    # around the start and the VAE is first fitted to them (uniform batches).
    initial = env.start_center + config.initial_std * rng.standard_normal((config.initial_states, 2))
    buffer = project_to_free(initial, walls, low, high)
    idx = rng.integers(0, len(buffer), size=(config.init_batches, config.batch_size))
    init_losses = train_vae(buffer[idx])
    if config.verbose:
        print(
            f"[alpha={config.alpha:g}] initial VAE: {config.init_batches} batches on {len(buffer)} states, "
            f"loss {init_losses['vae_loss']:.3f}, max entropy {max_nats:.3f} nats ({int(mask.sum())} valid cells)",
            flush=True,
        )

    history = []
    for it in range(config.iterations):
        t0 = time.perf_counter()
        # 1-3. Goals from q_phi^G, decoder noise included: while the posterior is collapsed (the
        # initial spread is below the decoder std) the decoder mean alone puts every goal on one
        # point. Goals are projected to free space as the env does, reached, and stored.
        goals = project_to_free(vae.sample(config.goals_per_iteration, noise=True).numpy(), walls, low, high)
        states = reach(goals)
        buffer = np.concatenate([buffer, states])
        if config.buffer_capacity is not None:
            buffer = buffer[-config.buffer_capacity :]
        t1 = time.perf_counter()

        # 4. Density of every buffer state (App. C.1), then p_skewed proportional to q^alpha (Eq. 3).
        log_density = (
            vae.log_prob(buffer, n_samples=config.n_importance_samples, estimator=config.estimator).numpy().astype(np.float64)
        )
        weights = skew_weights(log_density, config.alpha, config.max_weight_ratio)
        sampler = SIRSampler(np.arange(len(buffer)), None if config.alpha == 0 else weights)
        t2 = time.perf_counter()

        # 5. Train on SIR batches from p_skewed (alpha = 0: uniform, MLE), each mixed with uniform
        # buffer samples (uniform_fraction; Alg. 2 l. 29-30).
        n_uniform = round(config.uniform_fraction * config.batch_size) if config.alpha != 0 else 0
        n_skewed = config.batch_size - n_uniform
        idx = sampler.sample(config.vae_batches * n_skewed, rng).reshape(config.vae_batches, n_skewed)
        if n_uniform:
            idx = np.concatenate([rng.integers(0, len(buffer), size=(config.vae_batches, n_uniform)), idx], axis=1)
        losses = train_vae(buffer[idx])
        t3 = time.perf_counter()

        skewed = buffer[sampler.sample(len(buffer), rng)]
        ess = effective_sample_size(weights)
        record = {
            "iteration": it,
            "entropy_goals": _entropy(goals, env, mask, config.bins),
            "entropy_states": _entropy(states, env, mask, config.bins),
            "entropy_buffer": _entropy(buffer, env, mask, config.bins),
            "entropy_skewed": _entropy(skewed, env, mask, config.bins),
            "ess": ess,
            "ess_fraction": ess / len(buffer),
            "max_weight_ratio_observed": float(weights.max() * len(buffer)),
            "log_density_mean": float(log_density.mean()),
            "log_density_std": float(log_density.std()),
            "buffer_size": len(buffer),
            **losses,
            "seconds_collect": t1 - t0,
            "seconds_density": t2 - t1,
            "seconds_train": t3 - t2,
            "seconds": time.perf_counter() - t0,
        }
        history.append(record)
        if config.verbose:
            print(
                f"[alpha={config.alpha:g}] it {it:3d}  H(goals) {record['entropy_goals']:.3f}  "
                f"H(states) {record['entropy_states']:.3f}  H(buffer) {record['entropy_buffer']:.3f}  "
                f"H(skewed) {record['entropy_skewed']:.3f}  ESS {100 * record['ess_fraction']:5.1f}%  "
                f"loss {record['vae_loss']:.3f} (kl {record['vae_kl']:.2f})  {record['seconds']:.1f}s",
                flush=True,
            )

    def heatmap(points: np.ndarray) -> list[list[int]]:
        return histogram_2d(points, low, high, HEATMAP_BINS).tolist()

    return {
        "config": dataclasses.asdict(config),
        "max_entropy": 1.0,
        "max_entropy_nats": max_nats,
        "valid_cells": int(mask.sum()),
        "initial_vae": init_losses,
        "iterations": history,
        "final_heatmaps": {
            "bins": HEATMAP_BINS,
            "goals": heatmap(goals),
            "buffer": heatmap(buffer),
            "skewed": heatmap(skewed),
        },
        "walls": np.asarray(walls).tolist(),
        "low": np.asarray(low).tolist(),
        "high": np.asarray(high).tolist(),
    }


def run_alphas(config: OracleConfig, alphas: list[float]) -> dict:
    """Run the experiment once per alpha, everything else (seed included) as in ``config``.

    :return: ``{"runs": [run_oracle(...) per alpha]}``
    """
    configs = [dataclasses.replace(config, alpha=a) for a in alphas]  # validates every alpha first
    return {"runs": [run_oracle(c) for c in configs]}


def write_results(results: dict, path: str) -> None:
    """Write the results as JSON (missing parent folders are created)."""
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, "w") as f:
        json.dump(results, f, indent=1)
