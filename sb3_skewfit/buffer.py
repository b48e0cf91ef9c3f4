"""``SkewFitReplayBuffer``: SB3's HER buffer with Skew-Fit's skewed goal distribution.

On top of :class:`~stable_baselines3.HerReplayBuffer` it keeps, for every stored transition, the
density model's estimate log q(s') of the state reached (the ``next_observations`` achieved goal,
as the 2019 code did), and from them p_skewed(s) proportional to q(s)^alpha (Eq. 3). It is sampled
by SIR (:class:`~sb3_skewfit.skew.SIRSampler`); the table is rebuilt only by :meth:`refresh`, which
the :class:`~sb3_skewfit.callbacks.VAETrainingCallback` calls after each density-model update.

Each sampled transition gets its desired goal from one of four sources (App. C.3, Alg. 2 l. 14-15;
the defaults are the paper's 20% rollout / 30% future / 50% exploration goal distribution):

- ``rollout``: the goal the episode was collected with (stored, "real" transitions),
- ``future``: a later achieved goal of the same episode (HER, via ``goal_selection_strategy``),
- ``skewed``: the achieved goal of a buffer slot drawn from p_skewed over the whole buffer,
- ``prior``: a sample of the generative model q_phi^G (z ~ N(0, I), decoded).

Rewards of every sampled transition, real and relabelled, are recomputed with the env's
``compute_reward`` in one vectorised call. With ``skewed_goal_fraction = prior_goal_fraction = 0``
and ``rollout_goal_fraction = 1 / (n_sampled_goal + 1)`` it draws exactly what HerReplayBuffer
draws from the same global numpy seed.

Image keys (``frame_keys``) are kept by a :class:`~sb3_skewfit.frame_store.FrameStore` instead of
HerReplayBuffer's ``observations`` / ``next_observations`` arrays: about one frame per transition
instead of six for image observation, achieved goal and desired goal, reconstructed exactly. Those
keys are then absent from ``observations`` / ``next_observations``; read stored transitions with
:meth:`SkewFitReplayBuffer.stored_observations`.

Latent mode (``latent=True``, RIG / RIG + Skew-Fit from pixels, App. C.4 Alg. 2) goes with a
:class:`~sb3_skewfit.latent.LatentGoalVecEnv`: the observation keys hold the VAE latents the policy
sees, the frames arrive through ``info["frames"]`` and are kept in the frame store, and

- rewards of every sampled transition, real and relabelled, are -||z' - z_g|| from the current
  latents (Alg. 2 l. 16), without ``compute_reward``;
- :meth:`refresh` re-encodes every stored frame (observations, next observations, goals) into the
  latent arrays, then estimates log q on the stored next frames, then rebuilds the SIR table;
- ``prior`` goals are z ~ N(0, I) (Alg. 2 l. 14), ``skewed`` goals the latents of p_skewed slots.

``hazan_lambda`` adds lambda * (-log q(s')) to every reward: the entropy-gradient reward of Hazan
et al. (2019, Sec. 5.2) with the App. C.1 density estimate, the RIG + Hazan et al. baseline of C.3.
"""

from __future__ import annotations

import copy
import math
import warnings
from collections.abc import Sequence
from typing import Any, Protocol

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3 import HerReplayBuffer
from stable_baselines3.common.preprocessing import get_obs_shape
from stable_baselines3.common.type_aliases import DictReplayBufferSamples
from stable_baselines3.common.vec_env import VecEnv, VecNormalize, unwrap_vec_wrapper
from stable_baselines3.her.goal_selection_strategy import GoalSelectionStrategy

from sb3_skewfit.frame_store import FrameStore, default_episode_frames_capacity, pad_rows
from sb3_skewfit.vec_env.latent_goal import FRAMES_INFO_KEY, LatentGoalVecEnv, latent_distance_reward
from sb3_skewfit.seeding import make_generator
from sb3_skewfit.vae import LOG_PROB_PRECISIONS
from sb3_skewfit.skew import (
    SIRSampler,
    check_alpha,
    count_unusable,
    effective_sample_size,
    skew_weights,
    total_variation,
    truncate_weights,
    weight_entropy,
)

GOAL_SOURCES = ("rollout", "future", "skewed", "prior")
GOAL_ENV_KEYS = ("observation", "achieved_goal", "desired_goal")
PRIOR_GOAL_DISTRIBUTIONS = ("standard", "fitted")


class DensityModel(Protocol):
    """What the buffer needs of a density model (both VAEs of :mod:`sb3_skewfit.vae` are one)."""

    def log_prob(self, x: Any, n_samples: int = 10, estimator: str = "iwae") -> th.Tensor: ...

    def sample(self, n: int, noise: bool = True) -> th.Tensor: ...


def check_fractions(**fractions: float) -> dict[str, float]:
    """Validate goal-source fractions: each in [0, 1], summing to 1."""
    out = {}
    for name, value in fractions.items():
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be a number in [0, 1], got {value!r}") from None
        if math.isnan(v) or not 0.0 <= v <= 1.0:
            raise ValueError(f"{name} must be in [0, 1], got {value!r}")
        out[name] = v
    total = sum(out.values())
    if abs(total - 1.0) > 1e-6:
        listing = ", ".join(f"{k}={v:g}" for k, v in out.items())
        raise ValueError(f"goal fractions must sum to 1, got {listing} (sum {total:g})")
    return out


def _is_frame_space(space: spaces.Space) -> bool:
    return isinstance(space, spaces.Box) and space.dtype == np.uint8 and len(space.shape) == 3


def select_frame_keys(observation_space: spaces.Dict, frame_keys: str | Sequence[str] | None) -> list[str]:
    """The keys a :class:`SkewFitReplayBuffer` stores in its frame store.

    :param observation_space: the buffer's Dict observation space
    :param frame_keys: ``"auto"`` (the uint8 Box keys of rank 3 among observation, achieved_goal
        and desired_goal; where their shapes differ, the largest group of equal shapes), a list of
        keys (Box spaces of one shape and dtype), or None / ``[]`` (no frame store)
    :return: the keys, in observation-space order
    """
    spaces_ = observation_space.spaces
    if frame_keys is None:
        return []
    if isinstance(frame_keys, str):
        if frame_keys != "auto":
            raise ValueError(f"frame_keys must be 'auto', a list of keys or None, got {frame_keys!r}")
        found = [k for k in spaces_ if k in GOAL_ENV_KEYS and _is_frame_space(spaces_[k])]
        groups: dict[tuple, list[str]] = {}
        for k in found:
            groups.setdefault(spaces_[k].shape, []).append(k)
        if not groups:
            return []
        return max(groups.values(), key=lambda g: (len(g), "observation" in g))
    keys = list(frame_keys)
    for k in keys:
        if k not in spaces_ or not isinstance(spaces_[k], spaces.Box):
            raise ValueError(f"frame key {k!r} is not a Box key of the observation space {list(spaces_)}")
    if len({(spaces_[k].shape, spaces_[k].dtype) for k in keys}) > 1:
        raise ValueError(f"frame keys must share one shape and dtype, got { {k: spaces_[k] for k in keys} }")
    return [k for k in spaces_ if k in keys]


def _env_episode_length(env: VecEnv | None) -> int | None:
    """The episode length of ``env`` when it says (time limit of its spec, or a ``max_steps``)."""
    if env is None:
        return None
    for name in ("spec", "_max_episode_steps", "max_steps"):
        # has_attr first: get_attr of a missing attribute raises inside a SubprocVecEnv worker,
        # which kills it (the next reset then fails with BrokenPipeError).
        try:
            if not env.has_attr(name):
                continue
            value = env.get_attr(name, indices=[0])[0]
        except Exception:
            continue
        if name == "spec":
            value = getattr(value, "max_episode_steps", None)
        if isinstance(value, (int, np.integer)) and not isinstance(value, bool) and value > 0:
            return int(value)
    return None


def _check_latent_space(observation_space: spaces.Space, env: VecEnv | None, frame_shape: Sequence[int] | None) -> tuple:
    """Validate the latent observation space of latent mode; return the frame shape."""
    ok = isinstance(observation_space, spaces.Dict) and set(GOAL_ENV_KEYS) <= set(observation_space.spaces)
    if ok:
        shapes = {observation_space.spaces[k].shape for k in GOAL_ENV_KEYS}
        ok = len(shapes) == 1 and all(
            len(observation_space.spaces[k].shape) == 1 and observation_space.spaces[k].dtype == np.float32
            for k in GOAL_ENV_KEYS
        )
    if not ok:
        raise ValueError(
            "SkewFitReplayBuffer(latent=True) needs the latent observation space of a LatentGoalVecEnv "
            f"(observation, achieved_goal, desired_goal: float32 vectors of one size), got {observation_space}"
        )
    if frame_shape is None:
        wrapper = unwrap_vec_wrapper(env, LatentGoalVecEnv)
        if wrapper is None:
            raise ValueError(
                "SkewFitReplayBuffer(latent=True) needs the env wrapped in sb3_skewfit.latent.LatentGoalVecEnv "
                "(or pass frame_shape=(48, 48, 3))"
            )
        frame_shape = wrapper.frame_space.shape
    return tuple(int(s) for s in frame_shape)


class SkewFitReplayBuffer(HerReplayBuffer):
    """HER replay buffer whose relabelled goals include samples of p_skewed (Skew-Fit, Eq. 3).

    Takes every argument of :class:`~stable_baselines3.HerReplayBuffer`, plus the ones below. The
    goal mix is set by the four fractions; ``n_sampled_goal`` must stay at its default 4 (any other
    value is refused rather than ignored: HER's ``n_sampled_goal=k`` is ``rollout_goal_fraction =
    1/(k+1), future_goal_fraction = k/(k+1)`` and the other two 0).

    :param alpha: skew exponent, <= 0 (-1 in the paper; 0 is MLE / RIG)
    :param rollout_goal_fraction: fraction of each batch keeping the rollout goal (App. C.3: 0.2)
    :param future_goal_fraction: fraction relabelled with HER ``goal_selection_strategy`` goals (0.3)
    :param skewed_goal_fraction: fraction relabelled with achieved goals drawn from p_skewed over
        the whole buffer (0.5: the exploration goal distribution of Skew-Fit, Alg. 2 l. 15)
    :param prior_goal_fraction: fraction relabelled with samples of the generative model (RIG's
        exploration goal distribution, Alg. 2 l. 14); 0 by default
    :param n_importance_samples: N of the App. C.1 density estimate used by :meth:`refresh`
    :param density_estimator: ``"iwae"`` (App. C.1) or ``"elbo"`` (the 2019 code's mean of log-weights)
    :param log_prob_precision: decoder dtype of the density estimate, passed to the model's
        ``log_prob(precision=...)``: ``"float32"`` (default), ``"bfloat16"``, or ``"auto"``
        (bfloat16 where the device runs it natively; :func:`~sb3_skewfit.vae.resolve_precision`).
        bfloat16 is about 3x faster on CPUs with AMX / AVX-512 BF16 at a per-state error far below
        the Monte-Carlo noise of the N-sample estimate (benchmarks/RESULTS.md)
    :param refresh_chunk_size: states per density-model call in :meth:`refresh`
    :param prior_pool_size: generative-model samples drawn at each refresh for ``prior`` goals
    :param max_weight_ratio: optional stabiliser, a deviation from the paper (which has no
        clipping): truncate p_skewed so no slot gets more than ``max_weight_ratio / N`` of it
        (:func:`~sb3_skewfit.skew.truncate_weights`); None (default) is the paper's Eq. 3
    :param stability_samples: at each skewed refresh, this many random slots get a second,
        independent estimate of log q; ``refresh_stats`` then holds ``stability_tv``, the total
        variation between p_skewed restricted to those slots under the two estimates (0: the skew
        is density, not Monte-Carlo noise; 1: it is noise), and ``log_density_noise``, their mean
        absolute difference in nats. 0 disables it
    :param seed: seed of the SIR random generator; None derives one from the state of numpy's
        global RNG (which SB3 seeds from the model's seed before it builds the buffer) without
        drawing from it (:func:`~sb3_skewfit.seeding.make_generator`)
    :param frame_keys: keys stored once per transition in a :class:`~sb3_skewfit.frame_store.FrameStore`
        (exactly, about 1 frame per transition instead of 2 per key): ``"auto"`` (uint8 images of
        rank 3 among observation / achieved_goal / desired_goal), a list of keys, or None (all keys
        in HerReplayBuffer's arrays)
    :param episode_frames_capacity: entries of the frame store's episode ring (first observation
        and desired goal of each episode); None: two per episode the buffer can hold at the env's
        time limit (:func:`~sb3_skewfit.frame_store.default_episode_frames_capacity`), doubled
        whenever it would overwrite an episode still stored (episodes shorter than the time limit,
        or no known limit), so no episode HerReplayBuffer would sample is ever lost. A given
        capacity is fixed: when the ring wraps onto a stored episode that episode is dropped
    :param achieved_goal_is_observation: the achieved-goal image is the observation image of the
        same state (ImageGoalWrapper, BitFlippingEnv): it is then found among the observation
        frames. Frames that differ are still stored exactly (as episode entries, which fill the
        episode ring quickly); False gives achieved_goal a ring of its own (2 frames per transition)
    :param latent: latent mode for a :class:`~sb3_skewfit.latent.LatentGoalVecEnv` (see the module
        text): latents in the observation keys, frames from ``info["frames"]`` in the frame store,
        rewards -||z' - z_g|| (Alg. 2 l. 16), :meth:`refresh` re-encodes all frames
    :param frame_shape: shape of the frames in latent mode; None takes the LatentGoalVecEnv's
    :param prior_goal_distribution: latent mode, where ``prior`` goals come from: ``"standard"``
        (z ~ N(0, I), Alg. 2 l. 14) or ``"fitted"`` (a diagonal Gaussian fitted to the encodings of
        the stored states at each refresh, Alg. 2 l. 3 "fit prior p(z) to latent encodings"; the 2019
        code's ``dist_mu`` / ``dist_std``). N(0, I) until the first refresh
    :param hazan_lambda: weight lambda of the Hazan et al. reward -log q(s') added to every reward
        (C.3); 0 disables it. Slots stored since the last refresh have no estimate yet and get the
        mean log density of that refresh
    """

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Dict,
        action_space: spaces.Space,
        env: VecEnv,
        device: th.device | str = "auto",
        n_envs: int = 1,
        optimize_memory_usage: bool = False,
        handle_timeout_termination: bool = True,
        n_sampled_goal: int = 4,
        goal_selection_strategy: GoalSelectionStrategy | str = "future",
        copy_info_dict: bool = False,
        *,
        alpha: float = -1.0,
        rollout_goal_fraction: float = 0.2,
        future_goal_fraction: float = 0.3,
        skewed_goal_fraction: float = 0.5,
        prior_goal_fraction: float = 0.0,
        n_importance_samples: int = 10,
        density_estimator: str = "iwae",
        log_prob_precision: str = "float32",
        refresh_chunk_size: int = 4096,
        prior_pool_size: int = 10_000,
        max_weight_ratio: float | None = None,
        stability_samples: int = 1024,
        seed: int | None = None,
        frame_keys: str | Sequence[str] | None = "auto",
        episode_frames_capacity: int | None = None,
        achieved_goal_is_observation: bool = True,
        latent: bool = False,
        frame_shape: Sequence[int] | None = None,
        hazan_lambda: float = 0.0,
        prior_goal_distribution: str = "standard",
    ):
        self.alpha = check_alpha(alpha)
        if n_sampled_goal != 4:
            raise ValueError(
                f"SkewFitReplayBuffer sets its goal mix with the goal fractions, not n_sampled_goal={n_sampled_goal!r}: "
                f"for HER's mix pass rollout_goal_fraction=1/({n_sampled_goal}+1), future_goal_fraction={n_sampled_goal}/"
                f"({n_sampled_goal}+1), skewed_goal_fraction=0, prior_goal_fraction=0"
            )
        if max_weight_ratio is not None and not float(max_weight_ratio) >= 1.0:
            raise ValueError(f"max_weight_ratio must be None or >= 1 (1 = uniform), got {max_weight_ratio!r}")
        self.max_weight_ratio = None if max_weight_ratio is None else float(max_weight_ratio)
        self.latent = bool(latent)
        try:
            self.hazan_lambda = float(hazan_lambda)
        except (TypeError, ValueError):
            raise ValueError(f"hazan_lambda must be a number >= 0, got {hazan_lambda!r}") from None
        if not self.hazan_lambda >= 0 or not math.isfinite(self.hazan_lambda):
            raise ValueError(f"hazan_lambda must be a finite number >= 0 (C.3 tunes 100 ... 0.0001), got {hazan_lambda!r}")
        self.goal_fractions = check_fractions(
            rollout_goal_fraction=rollout_goal_fraction,
            future_goal_fraction=future_goal_fraction,
            skewed_goal_fraction=skewed_goal_fraction,
            prior_goal_fraction=prior_goal_fraction,
        )
        if int(n_importance_samples) < 1:
            raise ValueError(f"n_importance_samples must be an integer >= 1, got {n_importance_samples!r}")
        if density_estimator not in ("iwae", "elbo"):
            raise ValueError(f"density_estimator must be 'iwae' or 'elbo', got {density_estimator!r}")
        if log_prob_precision not in LOG_PROB_PRECISIONS:
            raise ValueError(f"log_prob_precision must be one of {LOG_PROB_PRECISIONS}, got {log_prob_precision!r}")
        if int(refresh_chunk_size) < 1:
            raise ValueError(f"refresh_chunk_size must be >= 1, got {refresh_chunk_size!r}")
        if not isinstance(observation_space, spaces.Dict) or "achieved_goal" not in observation_space.spaces:
            raise ValueError("SkewFitReplayBuffer needs a Dict goal observation space with an 'achieved_goal' key")
        if self.latent:
            frame_shape = _check_latent_space(observation_space, env, frame_shape)
            frame_keys = None  # the observation keys hold latents; frames come from the infos
        self.frame_keys = select_frame_keys(observation_space, frame_keys)
        parent_space = observation_space
        if self.frame_keys:
            # The parent allocates a 1-element placeholder per frame key instead of full frames.
            placeholder = spaces.Box(0, 1, shape=(1,), dtype=np.uint8)
            parent_space = spaces.Dict(
                {k: placeholder if k in self.frame_keys else s for k, s in observation_space.spaces.items()}
            )
        super().__init__(
            buffer_size,
            parent_space,
            action_space,
            env,
            device=device,
            n_envs=n_envs,
            optimize_memory_usage=optimize_memory_usage,
            handle_timeout_termination=handle_timeout_termination,
            n_sampled_goal=n_sampled_goal,
            goal_selection_strategy=goal_selection_strategy,
            copy_info_dict=copy_info_dict,
        )
        self.n_importance_samples = int(n_importance_samples)
        self.latent_dim = int(observation_space.spaces["observation"].shape[0]) if self.latent else None
        self.density_estimator = density_estimator
        self.log_prob_precision = log_prob_precision
        self.refresh_chunk_size = int(refresh_chunk_size)
        self.prior_pool_size = int(prior_pool_size)
        if isinstance(stability_samples, bool) or not isinstance(stability_samples, (int, np.integer)) or stability_samples < 0:
            raise ValueError(f"stability_samples must be an integer >= 0 (0 disables the diagnostic), got {stability_samples!r}")
        self.stability_samples = int(stability_samples)
        # Never a draw from numpy's global generator: HER-configured, this buffer must reproduce
        # HerReplayBuffer's run under the same model seed exactly.
        self.rng = make_generator(seed)

        # log q(s') per slot (NaN: not estimated since the slot was written).
        self.log_density = np.full((self.buffer_size, self.n_envs), np.nan, dtype=np.float64)
        # Slots that are in the current SIR table and were not overwritten since it was built.
        self._in_table = np.zeros((self.buffer_size, self.n_envs), dtype=bool)
        self._sir: SIRSampler | None = None
        self.skew_active = False
        self.prior_goals: np.ndarray | None = None
        self.n_refreshes = 0
        self.n_complete_episodes = 0
        self.n_episodes_lost = 0
        self.refresh_stats: dict[str, float] = {}
        self.frames: FrameStore | None = None
        if self.frame_keys:
            for key in self.frame_keys:
                del self.observations[key], self.next_observations[key]
            self.observation_space = observation_space
            self.obs_shape = get_obs_shape(observation_space)  # type: ignore[assignment]
            ring_keys = [k for k in self.frame_keys if k != "desired_goal"]
            if achieved_goal_is_observation and "observation" in ring_keys and "achieved_goal" in ring_keys:
                ring_keys.remove("achieved_goal")
            growable = episode_frames_capacity is None  # sized here: grow rather than drop episodes
            if episode_frames_capacity is None:
                episode_frames_capacity = default_episode_frames_capacity(
                    self.buffer_size, self.n_envs, _env_episode_length(env)
                )
            first = observation_space.spaces[self.frame_keys[0]]
            self.frames = FrameStore(
                self.buffer_size,
                self.n_envs,
                first.shape,
                self.frame_keys,
                ring_keys,
                int(episode_frames_capacity),
                dtype=first.dtype,
                growable=growable,
            )
        if self.latent:
            assert frame_shape is not None
            growable = episode_frames_capacity is None
            if episode_frames_capacity is None:
                episode_frames_capacity = default_episode_frames_capacity(
                    self.buffer_size, self.n_envs, _env_episode_length(env)
                )
            # Frames of s_t / s_{t+1} (the achieved goal is the same image) and of the episode goal.
            self.frames = FrameStore(
                self.buffer_size,
                self.n_envs,
                frame_shape,
                ("observation", "desired_goal"),
                ("observation",),
                int(episode_frames_capacity),
                dtype=np.uint8,
                growable=growable,
            )
        self._log_density_fill = 0.0  # -log q of slots not estimated yet (Hazan reward)
        if prior_goal_distribution not in PRIOR_GOAL_DISTRIBUTIONS:
            raise ValueError(
                f"prior_goal_distribution must be one of {PRIOR_GOAL_DISTRIBUTIONS}, got {prior_goal_distribution!r}"
            )
        self.prior_goal_distribution = prior_goal_distribution
        # Latent mode: per-dimension mean and std of the stored states' encodings (last refresh).
        self.latent_mean: np.ndarray | None = None
        self.latent_std: np.ndarray | None = None

    # Per-slot arrays (rows = ring positions) and the value of a row never written.
    _SLOT_ARRAYS = (
        ("actions", 0),
        ("rewards", 0),
        ("dones", 0),
        ("timeouts", 0),
        ("ep_start", 0),
        ("ep_length", 0),
        ("log_density", np.nan),
        ("_in_table", False),
    )
    _SLOT_ARRAY_DICTS = ("observations", "next_observations")

    def __getstate__(self) -> dict[str, Any]:
        """Pickle without the env (as HerReplayBuffer) and, until the ring is full, only its filled rows."""
        state = super().__getstate__()
        if not self.full:
            rows = int(self.pos)
            for name, _ in self._SLOT_ARRAYS:
                state[name] = state[name][:rows]
            state["infos"] = state["infos"][:rows]
            for name in self._SLOT_ARRAY_DICTS:
                state[name] = {k: v[:rows] for k, v in state[name].items()}
            state["_pickled_rows"] = rows
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        # Buffers pickled before the frame store existed hold every key in the parent's arrays.
        state.setdefault("frame_keys", [])
        state.setdefault("frames", None)
        state.setdefault("n_episodes_lost", 0)
        state.setdefault("latent", False)
        state.setdefault("latent_dim", None)
        state.setdefault("hazan_lambda", 0.0)
        state.setdefault("_log_density_fill", 0.0)
        state.setdefault("stability_samples", 0)
        state.setdefault("prior_goal_distribution", "standard")
        state.setdefault("latent_mean", None)
        state.setdefault("latent_std", None)
        rows = state.pop("_pickled_rows", None)
        super().__setstate__(state)
        if rows is not None:
            self._pad_slot_arrays()

    def _pad_slot_arrays(self) -> None:
        """Restore the rows a pickle of a ring not yet full left out (as never written)."""
        size = self.buffer_size
        for name, fill in self._SLOT_ARRAYS:
            setattr(self, name, pad_rows(getattr(self, name), size, fill))
        infos = np.array([[{} for _ in range(self.n_envs)] for _ in range(size)])
        infos[: len(self.infos)] = self.infos
        self.infos = infos
        for name in self._SLOT_ARRAY_DICTS:
            setattr(self, name, {k: pad_rows(v, size, 0) for k, v in getattr(self, name).items()})

    # ------------------------------------------------------------------ storage
    def add(  # type: ignore[override]
        self,
        obs: dict[str, np.ndarray],
        next_obs: dict[str, np.ndarray],
        action: np.ndarray,
        reward: np.ndarray,
        done: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> None:
        # super().add() writes at self.pos and then advances it: invalidate the slot first.
        self.log_density[self.pos] = np.nan
        self._in_table[self.pos] = False
        if self.frames is not None:
            frames_obs, frames_next = self._latent_frames(infos) if self.latent else (obs, next_obs)
            for env_idx, start in self.frames.add(self.pos, frames_obs, frames_next):
                self._drop_episode(env_idx, start)
        # The parent only writes the keys it has arrays for (frame keys were removed).
        super().add(obs, next_obs, action, reward, done, infos)

    def _latent_frames(self, infos: list[dict[str, Any]]) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
        frames = [info.get(FRAMES_INFO_KEY) for info in infos]
        if len(frames) != self.n_envs or any(f is None for f in frames):
            raise ValueError(
                "SkewFitReplayBuffer(latent=True) stores the frames of info['frames']: "
                "wrap the env in sb3_skewfit.latent.LatentGoalVecEnv"
            )
        goal = np.stack([f["goal"] for f in frames])
        return (
            {"observation": np.stack([f["obs"] for f in frames]), "desired_goal": goal},
            {"observation": np.stack([f["next"] for f in frames]), "desired_goal": goal},
        )

    def _drop_episode(self, env_idx: int, start: int) -> None:
        """Make a stored episode unsampleable, as HerReplayBuffer does for overwritten ones."""
        length = int(self.ep_length[start, env_idx])
        if length > 0:
            self.ep_length[(start + np.arange(length)) % self.buffer_size, env_idx] = 0
            self._count_lost_episode()

    def _count_lost_episode(self) -> None:
        self.n_episodes_lost += 1
        if self.n_episodes_lost == 1:
            warnings.warn(
                "SkewFitReplayBuffer dropped an episode whose frames were overwritten: the frame store's episode "
                "ring wrapped onto it (episodes end earlier than the time limit or change frames often: raise "
                "episode_frames_capacity) or the episode is longer than the buffer",
                stacklevel=3,
            )

    def _compute_episode_length(self, env_idx: int) -> None:
        lost = self.frames is not None and self.frames.episode_lost(env_idx)
        start = int(self._current_ep_start[env_idx])
        super()._compute_episode_length(env_idx)
        if self.frames is not None:
            self.frames.end_episode(env_idx, self.pos)
        if lost:
            self._drop_episode(env_idx, start)
        else:
            self.n_complete_episodes += 1

    def stored_observations(
        self, batch_indices: np.ndarray, env_indices: np.ndarray, next_obs: bool = False
    ) -> dict[str, np.ndarray]:
        """The stored observation dict of slots (batch_indices, env_indices), frame keys included.

        :param batch_indices: ring positions
        :param env_indices: env indices
        :param next_obs: the observation after the transition instead of the one before it
        :return: one array per key of the observation space
        """
        return {key: self._stored(key, batch_indices, env_indices, next_obs) for key in self.observation_space.spaces}

    def _stored(self, key: str, batch_indices: np.ndarray, env_indices: np.ndarray, next_obs: bool) -> np.ndarray:
        # Index arrays in, a new array out (never a view of the storage).
        if self.frames is not None and key in self.frame_keys:
            return self.frames.get(key, batch_indices, env_indices, next_obs=next_obs)
        return (self.next_observations if next_obs else self.observations)[key][batch_indices, env_indices]

    @property
    def frames_per_transition(self) -> float:
        """Image frames allocated per transition slot (HerReplayBuffer: 2 per image key)."""
        if self.frames is None:
            return 2.0 * sum(_is_frame_space(s) for s in self.observation_space.spaces.values())
        return self.frames.frames_per_transition

    @property
    def has_complete_episode(self) -> bool:
        """Whether an episode has ended since the buffer was created (O(1), unlike scanning
        ``ep_length``; an ended episode stays sampleable until the ring overwrites it)."""
        return self.n_complete_episodes > 0

    def valid_slots(self) -> np.ndarray:
        """Flat (pos * n_envs + env) indices of transitions of complete episodes (never in progress)."""
        return np.flatnonzero(self.ep_length > 0)

    def density_inputs(self, batch_indices: np.ndarray, env_indices: np.ndarray) -> np.ndarray:
        """What the density model is fit to and evaluated on, per slot: the state reached (s'),
        its frame in latent mode."""
        if self.latent:
            assert self.frames is not None
            return self.frames.get("observation", batch_indices, env_indices, next_obs=True)
        return self._stored("achieved_goal", batch_indices, env_indices, next_obs=True)

    @property
    def density_space(self) -> spaces.Box:
        """The space of :meth:`density_inputs`: the achieved goal, or the frames in latent mode."""
        if self.latent:
            assert self.frames is not None
            return spaces.Box(0, 255, shape=self.frames.frame_shape, dtype=np.uint8)
        return self.observation_space.spaces["achieved_goal"]  # type: ignore[return-value]

    def live_slots(self) -> tuple[np.ndarray, np.ndarray]:
        """(pos, env) of every stored transition that is or will become sampleable: complete
        episodes and the episodes in progress (whose latents must follow the encoder too)."""
        live = self.ep_length > 0
        for env_idx in range(self.n_envs):
            start = int(self._current_ep_start[env_idx])
            n = (self.pos - start) % self.buffer_size
            if n and not (self.frames is not None and self.frames.episode_lost(env_idx)):
                live[(start + np.arange(n)) % self.buffer_size, env_idx] = True
        return np.nonzero(live)

    @th.no_grad()
    def reencode(self, vae: Any) -> int:
        """Latent mode: encode every stored frame with ``vae`` (encoder mean) into the latent arrays
        (App. C.4: the latents of all stored states follow the encoder).

        Each distinct stored frame is encoded once (the frame store's references), in chunks of
        ``refresh_chunk_size``.

        :param vae: the VAE of the LatentGoalVecEnv
        :return: number of frames encoded
        """
        assert self.latent and self.frames is not None
        b_idx, e_idx = self.live_slots()
        if b_idx.size == 0:
            return 0
        f = self.frames
        refs = np.concatenate(
            [
                f.obs_refs["observation"][b_idx, e_idx],
                f.next_refs["observation"][b_idx, e_idx],
                f.obs_refs["desired_goal"][b_idx, e_idx],
            ]
        )
        unique, inverse = np.unique(refs, return_inverse=True)
        z_unique = np.empty((unique.size, self.latent_dim), dtype=np.float32)
        step = self.refresh_chunk_size
        for start in range(0, unique.size, step):
            z_unique[start : start + step] = vae.encode_mean(f.gather(unique[start : start + step])).cpu().numpy()
        z = z_unique[inverse.reshape(-1)]
        n = b_idx.size
        z_obs, z_next, z_goal = z[:n], z[n : 2 * n], z[2 * n :]
        self.observations["observation"][b_idx, e_idx] = z_obs
        self.observations["achieved_goal"][b_idx, e_idx] = z_obs
        self.next_observations["observation"][b_idx, e_idx] = z_next
        self.next_observations["achieved_goal"][b_idx, e_idx] = z_next
        self.observations["desired_goal"][b_idx, e_idx] = z_goal
        self.next_observations["desired_goal"][b_idx, e_idx] = z_goal
        self.latent_mean = z_next.mean(axis=0).astype(np.float32)
        self.latent_std = z_next.std(axis=0).astype(np.float32)
        return int(unique.size)

    # ------------------------------------------------------------------ p_skewed
    def refresh(self, density_model: DensityModel | None = None, skew: bool = True) -> dict[str, float]:
        """Recompute log q(s') for every valid slot and rebuild the SIR table (Eq. 3).

        :param density_model: the VAE (anything with ``log_prob`` and ``sample``); None builds a
            uniform table (no density yet)
        :param skew: False builds a uniform table even with a model (MLE phase of the C.5
            schedules, before the skew starts); the log densities are still recomputed
        :return: statistics of the new table (ESS, weight entropy, ...)
        """
        valid = self.valid_slots()
        if valid.size == 0:
            raise RuntimeError(
                "SkewFitReplayBuffer.refresh: no complete episode stored yet; refresh after the first episode ends"
            )
        b_idx, e_idx = np.unravel_index(valid, self.ep_length.shape)
        self._in_table[:] = False
        stats: dict[str, float] = {"n_states": float(valid.size)}
        if density_model is None:
            self._sir = SIRSampler(valid)
            self.skew_active = False
        else:
            self._check_density_model(density_model)
            if self.latent:
                stats["n_frames_encoded"] = float(self.reencode(density_model))
            self.skew_active = bool(skew) and self.alpha != 0.0
            if self.latent and not (self.skew_active or self.hazan_lambda):
                # Nothing reads log q (RIG, or the MLE phase): skip N decoder passes per frame.
                self.log_density[b_idx, e_idx] = np.nan
                log_q = None
            else:
                log_q = self._estimate_log_density(density_model, b_idx, e_idx)
                self.log_density[b_idx, e_idx] = log_q
                self._log_density_fill = float(np.mean(log_q))
            if self.skew_active:
                assert log_q is not None
                w = truncate_weights(skew_weights(log_q, self.alpha), getattr(self, "max_weight_ratio", None))
                self._sir = SIRSampler(valid, w)
                stats["ess"] = effective_sample_size(w)
                stats["ess_fraction"] = stats["ess"] / valid.size
                stats["weight_entropy"] = weight_entropy(w, normalise=True)
                stats.update(self._stability(density_model, b_idx, e_idx, log_q))
            else:
                self._sir = SIRSampler(valid)
                stats["ess"] = float(valid.size)
                stats["ess_fraction"] = 1.0
                stats["weight_entropy"] = 1.0
            if log_q is not None:
                stats["log_density_mean"] = float(np.mean(log_q))
                stats["log_density_min"] = float(np.min(log_q))
                stats["log_density_max"] = float(np.max(log_q))
                # NaN / +inf estimates get no skew weight; counted so a broken model shows.
                stats["n_unusable_log_density"] = float(count_unusable(log_q))
            if not self.latent:
                self.prior_goals = self._sample_prior_pool(density_model)
        self._in_table[b_idx, e_idx] = True
        self.n_refreshes += 1
        self.refresh_stats = stats
        return stats

    def _stability(self, model: DensityModel, b_idx: np.ndarray, e_idx: np.ndarray, log_q: np.ndarray) -> dict[str, float]:
        """Refresh-to-refresh stability of p_skewed: a second independent log q estimate on a
        random subset of the slots, compared with the first (see ``stability_samples``)."""
        m = min(self.stability_samples, b_idx.size)
        if m < 2:
            return {}
        pick = self.rng.choice(b_idx.size, size=m, replace=False)
        again = self._estimate_log_density(model, b_idx[pick], e_idx[pick])
        first, second = skew_weights(log_q[pick], self.alpha), skew_weights(again, self.alpha)
        cap = getattr(self, "max_weight_ratio", None)
        return {
            "stability_tv": total_variation(truncate_weights(first, cap), truncate_weights(second, cap)),
            "log_density_noise": float(np.mean(np.abs(log_q[pick] - again))),
        }

    def _check_density_model(self, model: DensityModel) -> None:
        goal_shape = self.density_space.shape
        expected = getattr(model, "input_shape", None)
        what = "stored frames" if self.latent else "achieved_goal"
        if expected is not None and tuple(expected) != tuple(goal_shape):
            raise ValueError(
                f"density model input shape {tuple(expected)} does not match the buffer's {what} shape "
                f"{tuple(goal_shape)}: build the VAE for the goal space of this env"
            )
        if self.latent and getattr(model, "latent_dim", self.latent_dim) != self.latent_dim:
            raise ValueError(
                f"the VAE has latent_dim {model.latent_dim} but the buffer stores latents of size {self.latent_dim}: "
                "refresh with the LatentGoalVecEnv's VAE"
            )

    @th.no_grad()
    def _estimate_log_density(self, model: DensityModel, b_idx: np.ndarray, e_idx: np.ndarray) -> np.ndarray:
        out = np.empty(b_idx.size, dtype=np.float64)
        step = self.refresh_chunk_size
        precision = getattr(self, "log_prob_precision", "float32")  # buffers pickled before the option
        kwargs = {} if precision == "float32" else {"precision": precision}
        for start in range(0, b_idx.size, step):
            data = self.density_inputs(b_idx[start : start + step], e_idx[start : start + step])
            lq = model.log_prob(data, n_samples=self.n_importance_samples, estimator=self.density_estimator, **kwargs)
            out[start : start + step] = lq.detach().cpu().numpy() if isinstance(lq, th.Tensor) else np.asarray(lq)
        return out

    @th.no_grad()
    def _sample_prior_pool(self, model: DensityModel) -> np.ndarray | None:
        if self.prior_pool_size <= 0 or not hasattr(model, "sample"):
            return None
        x = model.sample(self.prior_pool_size, noise=True)
        x = x.detach().cpu().numpy() if isinstance(x, th.Tensor) else np.asarray(x)
        space = self.observation_space.spaces["achieved_goal"]
        x = x.reshape((self.prior_pool_size, *self.obs_shape["achieved_goal"]))
        if isinstance(space, spaces.Box):
            x = np.clip(x, space.low, space.high)
        return x.astype(space.dtype)

    def sample_skewed_slots(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """(pos, env) indices of ``n`` slots drawn from p_skewed by SIR, only from complete episodes.

        Draws whose slot was overwritten since the last refresh are redrawn; before the first
        refresh (or if redraws keep failing) they fall back to uniform over valid slots.
        """
        flat = np.empty(n, dtype=np.int64)
        todo = np.arange(n)
        if self._sir is not None:
            ep_length, in_table = self.ep_length.reshape(-1), self._in_table.reshape(-1)
            for _ in range(4):
                draw = self._sir.sample(todo.size, self.rng)
                # Checked per draw (O(n)), never over the whole buffer.
                ok = (ep_length[draw] > 0) & in_table[draw]
                flat[todo[ok]] = draw[ok]
                todo = todo[~ok]
                if todo.size == 0:
                    break
        if todo.size:
            valid = self.valid_slots()
            if valid.size == 0:
                raise RuntimeError(
                    "Unable to sample before the end of the first episode: make learning_starts larger than one episode"
                )
            flat[todo] = valid[self.rng.integers(0, valid.size, size=todo.size)]
        b_idx, e_idx = np.unravel_index(flat, self.ep_length.shape)
        return b_idx, e_idx

    def sample_skewed_goals(self, n: int) -> np.ndarray:
        """``n`` achieved goals drawn from p_skewed over the whole buffer (Alg. 2 l. 6 and 15)."""
        b_idx, e_idx = self.sample_skewed_slots(n)
        return self._stored("achieved_goal", b_idx, e_idx, next_obs=True)  # a new array (fancy indexing)

    def sample_goal_states(self, n: int) -> tuple[np.ndarray, np.ndarray] | None:
        """Latent mode: ``n`` states drawn from p_skewed (Alg. 2 l. 6) as (latents, frames) of the
        stored next states; None while the buffer has no complete episode."""
        if not self.latent:
            raise RuntimeError("sample_goal_states needs SkewFitReplayBuffer(latent=True)")
        if not self.has_complete_episode:
            return None
        b_idx, e_idx = self.sample_skewed_slots(n)
        return self._stored("achieved_goal", b_idx, e_idx, next_obs=True), self.density_inputs(b_idx, e_idx)

    def sample_prior_goals(self, n: int) -> np.ndarray:
        """``n`` samples of the generative model q_phi^G (from the pool drawn at the last refresh);
        in latent mode latents from the prior p(z) (Alg. 2 l. 14): N(0, I), or the Gaussian fitted
        to the encodings with ``prior_goal_distribution="fitted"``.

        Before any density model exists they fall back to p_skewed (uniform) buffer goals.
        """
        if self.latent:
            z = self.rng.standard_normal((n, self.latent_dim))
            if getattr(self, "prior_goal_distribution", "standard") == "fitted" and self.latent_mean is not None:
                z = self.latent_mean + self.latent_std * z
            return z.astype(np.float32)
        if self.prior_goals is None:
            return self.sample_skewed_goals(n)
        return self.prior_goals[self.rng.integers(0, len(self.prior_goals), size=n)].copy()

    def latent_diagnostics(self, n: int = 2000) -> dict[str, float]:
        """Latent mode: is the latent space usable by a policy? From up to ``n`` stored next-state
        encodings: the per-dimension spread of the encoder means (mean and smallest std), the active
        units (dimensions whose variance across states exceeds 0.01, Burda et al. 2016), the median
        distance from an encoding to its nearest other encoding (the scale of the space), and the
        mean distance from p_skewed and prior goals to their nearest encoding (goals far from every
        encoding give nearly constant rewards -||z' - z_g||)."""
        if not self.latent or not self.has_complete_episode:
            return {}
        valid = self.valid_slots()
        b_idx, e_idx = np.unravel_index(valid[self.rng.integers(0, valid.size, size=n)], self.ep_length.shape)
        z = self.next_observations["achieved_goal"][b_idx, e_idx].astype(np.float64)
        z = np.unique(z, axis=0)
        std = z.std(axis=0)

        def nearest(points: np.ndarray, exclude_self: bool = False) -> np.ndarray:
            d = np.sqrt(np.maximum(((points[:, None, :] - z[None, :, :]) ** 2).sum(-1), 0.0))
            if exclude_self:
                d[d == 0.0] = np.inf
            return d.min(axis=1)

        m = min(500, len(z))
        out = {
            "encoder_std_mean": float(std.mean()),
            "encoder_std_min": float(std.min()),
            "active_units": float((std**2 > 0.01).sum()),
        }
        if len(z) > 1:
            out["encoding_nn_distance"] = float(np.median(nearest(z[:m], exclude_self=True)))
        out["skewed_goal_distance"] = float(nearest(self.sample_skewed_goals(m).astype(np.float64)).mean())
        out["prior_goal_distance"] = float(nearest(self.sample_prior_goals(m).astype(np.float64)).mean())
        return out

    def sample_density_data(self, n: int, skewed: bool = True) -> np.ndarray:
        """A training batch for the density model: p_skewed (SIR) samples, or uniform (MLE)."""
        if skewed:
            b_idx, e_idx = self.sample_skewed_slots(n)
        else:
            valid = self.valid_slots()
            if valid.size == 0:
                raise RuntimeError("no complete episode stored yet: cannot sample density-model data")
            b_idx, e_idx = np.unravel_index(valid[self.rng.integers(0, valid.size, size=n)], self.ep_length.shape)
        return self.density_inputs(b_idx, e_idx)

    def sample_exploration_goals(self, n: int, source: str = "skewed") -> np.ndarray | None:
        """Goals to explore towards (Alg. 2 l. 5-6); None while the buffer has no complete episode."""
        prior_ready = self.latent or self.prior_goals is not None
        if not (source == "prior" and prior_ready) and not self.has_complete_episode:
            return None
        if source == "skewed":
            return self.sample_skewed_goals(n)
        if source == "prior":
            return self.sample_prior_goals(n)
        raise ValueError(f"exploration goal source must be 'skewed' or 'prior', got {source!r}")

    # ------------------------------------------------------------------ RL batches
    def _sample_goals(self, batch_indices: np.ndarray, env_indices: np.ndarray) -> np.ndarray:
        """HerReplayBuffer's goal strategies (same random draws), reading the stored achieved goals."""
        if self.frames is None or "achieved_goal" not in self.frame_keys:
            return super()._sample_goals(batch_indices, env_indices)
        batch_ep_start = self.ep_start[batch_indices, env_indices]
        batch_ep_length = self.ep_length[batch_indices, env_indices]
        if self.goal_selection_strategy == GoalSelectionStrategy.FINAL:
            transition_indices_in_episode = batch_ep_length - 1
        elif self.goal_selection_strategy == GoalSelectionStrategy.FUTURE:
            current_indices_in_episode = (batch_indices - batch_ep_start) % self.buffer_size
            transition_indices_in_episode = np.random.randint(current_indices_in_episode, batch_ep_length)
        elif self.goal_selection_strategy == GoalSelectionStrategy.EPISODE:
            transition_indices_in_episode = np.random.randint(0, batch_ep_length)
        else:
            raise ValueError(f"Strategy {self.goal_selection_strategy} for sampling goals not supported!")
        transition_indices = (transition_indices_in_episode + batch_ep_start) % self.buffer_size
        return self._stored("achieved_goal", transition_indices, env_indices, next_obs=True)

    def hazan_reward(self, batch_indices: np.ndarray, env_indices: np.ndarray) -> np.ndarray:
        """r_Hazan(s') = -log q(s') of the slots' next states (Hazan et al. 2019 Sec. 5.2, with the
        App. C.1 estimate of the last refresh; slots stored since then get that refresh's mean)."""
        log_q = self.log_density[batch_indices, env_indices]
        return -np.where(np.isnan(log_q), self._log_density_fill, log_q).astype(np.float32)

    def _source_counts(self, batch_size: int) -> dict[str, int]:
        counts = {s: int(self.goal_fractions[f"{s}_goal_fraction"] * batch_size) for s in ("future", "skewed", "prior")}
        counts["rollout"] = batch_size - sum(counts.values())
        return counts

    def sample(self, batch_size: int, env: VecNormalize | None = None) -> DictReplayBufferSamples:  # type: ignore[override]
        """A batch of transitions, uniform over complete episodes, with relabelled goals and rewards."""
        valid = self.valid_slots()
        if valid.size == 0:
            raise RuntimeError(
                "Unable to sample before the end of the first episode. We recommend choosing a value "
                "for learning_starts that is greater than the maximum number of timesteps in the environment."
            )
        # Same global-RNG call as HerReplayBuffer, so the two draw identical transitions.
        sampled = np.random.choice(valid, size=batch_size, replace=True)
        b_idx, e_idx = np.unravel_index(sampled, self.ep_length.shape)
        counts = self._source_counts(batch_size)
        n_fut, n_skw, n_pri = counts["future"], counts["skewed"], counts["prior"]
        n_relabel = n_fut + n_skw + n_pri
        # Layout of the returned batch: [rollout | future | skewed | prior] (HER: [real | virtual]).
        order = np.concatenate([np.arange(n_relabel, batch_size), np.arange(n_relabel)])
        b_idx, e_idx = b_idx[order], e_idx[order]
        n_real = counts["rollout"]

        keys = list(self.observation_space.spaces)
        obs = {key: self._stored(key, b_idx, e_idx, next_obs=False) for key in keys}
        # The next desired goal is replaced below: not read.
        next_obs: dict[str, Any] = {
            key: None if key == "desired_goal" else self._stored(key, b_idx, e_idx, next_obs=True) for key in keys
        }
        goals = obs["desired_goal"]  # a new array: relabelled in place
        if n_fut:
            # HerReplayBuffer is called with the first n_future sampled transitions (in draw order).
            goals[n_real : n_real + n_fut] = self._sample_goals(b_idx[n_real : n_real + n_fut], e_idx[n_real : n_real + n_fut])
        if n_skw:
            goals[n_real + n_fut : n_real + n_fut + n_skw] = self.sample_skewed_goals(n_skw)
        if n_pri:
            goals[n_real + n_fut + n_skw :] = self.sample_prior_goals(n_pri)
        obs["desired_goal"] = goals
        next_obs["desired_goal"] = goals

        if self.latent:
            # Alg. 2 l. 16: r = -||z' - z_g|| from the current latents, for every sample.
            rewards = latent_distance_reward(next_obs["achieved_goal"], goals).reshape(-1, 1)
        else:
            if self.copy_info_dict:
                infos = copy.deepcopy(self.infos[b_idx, e_idx])
            else:
                infos = [{} for _ in range(batch_size)]
            assert self.env is not None, "SkewFitReplayBuffer needs a VecEnv (set_env) to compute rewards"
            # r = reward(s_{t+1}, g): one vectorised call for every sample, real and relabelled.
            rewards = self.env.env_method("compute_reward", next_obs["achieved_goal"], goals, infos, indices=[0])[0]
            rewards = np.asarray(rewards, dtype=np.float32).reshape(-1, 1)
        if self.hazan_lambda:
            rewards = rewards + self.hazan_lambda * self.hazan_reward(b_idx, e_idx).reshape(-1, 1)

        obs_ = self._normalize_obs(obs, env)
        next_obs_ = self._normalize_obs(next_obs, env)
        assert isinstance(obs_, dict) and isinstance(next_obs_, dict)
        return DictReplayBufferSamples(
            observations={key: self.to_torch(o) for key, o in obs_.items()},
            actions=self.to_torch(self.actions[b_idx, e_idx]),
            next_observations={key: self.to_torch(o) for key, o in next_obs_.items()},
            # Only dones that are not time-outs end bootstrapping (episodes end by time limit).
            dones=self.to_torch(self.dones[b_idx, e_idx] * (1 - self.timeouts[b_idx, e_idx])).reshape(-1, 1),
            rewards=self.to_torch(self._normalize_reward(rewards, env)),
        )
