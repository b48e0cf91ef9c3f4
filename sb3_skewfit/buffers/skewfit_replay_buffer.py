"""``SkewFitReplayBuffer``: SB3's HER buffer with Skew-Fit's skewed goal distribution.

On top of SB3's :class:`~stable_baselines3.HerReplayBuffer` (through
:class:`~sb3_skewfit.buffers.CompactHerReplayBuffer`, which stores image keys once per transition)
it keeps, for every stored transition, the density model's estimate log q(s') of the state reached
(the ``next_observations`` achieved goal, as the 2019 code did), and from them p_skewed(s)
proportional to q(s)^alpha (Eq. 3), sampled by SIR (:class:`~sb3_skewfit.skew.SIRSampler`). The
table is rebuilt only by :meth:`refresh`, after each density-model update.

Each sampled transition gets its desired goal from one of four sources (App. C.3, Alg. 2 l. 14-15;
the defaults are the paper's 20% rollout / 30% future / 50% exploration goal distribution):

- ``rollout``: the goal the episode was collected with (stored, "real" transitions),
- ``future``: a later achieved goal of the same episode (HER, via ``goal_selection_strategy``),
- ``skewed``: the achieved goal of a buffer slot drawn from p_skewed over the whole buffer,
- ``prior``: a sample of the generative model q_phi^G (z ~ N(0, I), decoded).

Rewards of every sampled transition, real and relabelled, are recomputed with the env's
``compute_reward`` in one vectorised call. HER's arguments keep their meaning
(:mod:`sb3_skewfit.buffers.arguments`): given ``n_sampled_goal`` (and any ``goal_selection_strategy``)
without goal fractions, or with agreeing fractions and ``skewed_goal_fraction = prior_goal_fraction = 0``,
it draws exactly what HerReplayBuffer draws from the same global numpy seed.

``hazan_lambda`` adds lambda * (-log q(s')) to every reward: the entropy-gradient reward of Hazan
et al. (2019, Sec. 5.2) with the App. C.1 density estimate, the RIG + Hazan et al. baseline of C.3.

From pixels, :class:`~sb3_skewfit.buffers.LatentSkewFitReplayBuffer` is this buffer over the
latents of a :class:`~sb3_skewfit.vec_env.LatentGoalVecEnv`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecEnv
from stable_baselines3.her.goal_selection_strategy import GoalSelectionStrategy

from sb3_skewfit.buffers.compact_her_replay_buffer import CompactHerReplayBuffer
from sb3_skewfit.buffers.density_model import DensityModel, draw_density_candidates, impute_log_density
from sb3_skewfit.buffers.options import OptionAttribute, SkewFitReplayBufferOptions
from sb3_skewfit.seeding import make_generator
from sb3_skewfit.skew import (
    SIRSampler,
    count_unusable,
    effective_sample_size,
    skew_weights,
    skewed_tv,
    weight_entropy,
)


class SkewFitReplayBuffer(CompactHerReplayBuffer):
    """HER replay buffer whose relabelled goals include samples of p_skewed (Skew-Fit, Eq. 3).

    Takes every argument of :class:`~sb3_skewfit.buffers.CompactHerReplayBuffer` (HerReplayBuffer's
    and ``frame_keys``, ``episode_frames_capacity``, ``achieved_goal_is_observation``), plus the
    Skew-Fit options, keyword arguments documented and checked by
    :class:`~sb3_skewfit.buffers.SkewFitReplayBufferOptions` (``alpha``, the goal fractions,
    ``n_importance_samples``, ...). The buffer keeps them as :attr:`options`; ``buffer.alpha`` and the
    other options' attributes read them there.

    :param n_sampled_goal: HER's relabelled goals per rollout goal; with the goal fractions it sets
        the goal mix (:attr:`SkewFitReplayBufferOptions.goal_fractions
        <sb3_skewfit.buffers.SkewFitReplayBufferOptions.goal_fractions>`); None: not passed
    :param goal_selection_strategy: how the ``future`` share is relabelled, as HerReplayBuffer does:
        ``"future"`` (a later achieved goal of the episode, inclusive), ``"final"`` (its last achieved goal),
        ``"episode"`` (any achieved goal of the episode), or a GoalSelectionStrategy
    """

    density_inputs_name = "achieved_goal"  #: what the density model is fit to, as messages name it
    #: Whether the density inputs are frames a frame sender (:func:`sb3_skewfit.latent.frame_sender`) passes in infos.
    stores_env_frames: bool = False

    #: The Skew-Fit options of this buffer, from its keyword arguments.
    options: SkewFitReplayBufferOptions
    #: The class of :attr:`options` (a subclass with options of its own sets its own).
    options_class: type[SkewFitReplayBufferOptions] = SkewFitReplayBufferOptions

    # Each option read as an attribute of the buffer (``buffer.alpha`` is ``buffer.options.alpha``).
    alpha = OptionAttribute[float]()
    n_importance_samples = OptionAttribute[int]()
    density_estimator = OptionAttribute[str]()
    log_prob_precision = OptionAttribute[str]()
    refresh_chunk_size = OptionAttribute[int]()
    prior_pool_size = OptionAttribute[int]()
    max_weight_ratio = OptionAttribute[float | None]()
    estimator_noise_samples = OptionAttribute[int]()
    density_candidates = OptionAttribute[int | None]()
    density_neighbors = OptionAttribute[int | None]()
    density_candidate_skew = OptionAttribute[float]()
    hazan_lambda = OptionAttribute[float]()

    @property
    def goal_fractions(self) -> dict[str, float]:
        """The goal mix, ``options.goal_fractions``: goal source fraction name -> fraction of each batch."""
        return self.options.goal_fractions

    # Whether the caller passed n_sampled_goal (set by __new__, read once by __init__).
    _n_sampled_goal_passed: bool

    def __new__(cls, *args: Any, **kwargs: Any):
        buffer = super().__new__(cls)
        if args or kwargs:  # a construction, not a copy or an unpickling
            # n_sampled_goal sets the goal mix only when the caller passed it, not when a subclass
            # forwards its signature's default (positionally it is the 9th argument).
            buffer._n_sampled_goal_passed = kwargs.get("n_sampled_goal", args[8] if len(args) > 8 else None) is not None
        return buffer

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
        n_sampled_goal: int | None = None,
        goal_selection_strategy: GoalSelectionStrategy | str = "future",
        copy_info_dict: bool = False,
        *,
        alpha: float = -1.0,
        rollout_goal_fraction: float | None = None,
        future_goal_fraction: float | None = None,
        skewed_goal_fraction: float | None = None,
        prior_goal_fraction: float | None = None,
        n_importance_samples: int = 10,
        density_estimator: str = "iwae",
        log_prob_precision: str = "float32",
        refresh_chunk_size: int = 4096,
        prior_pool_size: int = 10_000,
        max_weight_ratio: float | None = None,
        estimator_noise_samples: int = 1024,
        density_candidates: int | None = None,
        density_neighbors: int | None = None,
        density_candidate_skew: float = 0.0,
        seed: int | None = None,
        frame_keys: str | Sequence[str] | None = "auto",
        episode_frames_capacity: int | None = None,
        achieved_goal_is_observation: bool = True,
        hazan_lambda: float = 0.0,
    ):
        if not self.__dict__.pop("_n_sampled_goal_passed", True):
            n_sampled_goal = None
        # The options of a subclass's own, if any (set by its __init__ before it calls this one).
        subclass_options = self.__dict__.pop("_subclass_options", {})
        self.options = self.options_class(
            alpha=alpha,
            rollout_goal_fraction=rollout_goal_fraction,
            future_goal_fraction=future_goal_fraction,
            skewed_goal_fraction=skewed_goal_fraction,
            prior_goal_fraction=prior_goal_fraction,
            n_importance_samples=n_importance_samples,
            density_estimator=density_estimator,
            log_prob_precision=log_prob_precision,
            refresh_chunk_size=refresh_chunk_size,
            prior_pool_size=prior_pool_size,
            max_weight_ratio=max_weight_ratio,
            estimator_noise_samples=estimator_noise_samples,
            density_candidates=density_candidates,
            density_neighbors=density_neighbors,
            density_candidate_skew=density_candidate_skew,
            seed=seed,
            hazan_lambda=hazan_lambda,
            n_sampled_goal=n_sampled_goal,
            **subclass_options,
        )
        super().__init__(
            buffer_size,
            observation_space,
            action_space,
            env,
            device=device,
            n_envs=n_envs,
            optimize_memory_usage=optimize_memory_usage,
            handle_timeout_termination=handle_timeout_termination,
            n_sampled_goal=self.options.n_sampled_goal,
            goal_selection_strategy=goal_selection_strategy,
            copy_info_dict=copy_info_dict,
            frame_keys=frame_keys,
            episode_frames_capacity=episode_frames_capacity,
            achieved_goal_is_observation=achieved_goal_is_observation,
        )
        # Never a draw from numpy's global generator: HER-configured, this buffer must reproduce
        # HerReplayBuffer's run under the same model seed exactly.
        self.rng = make_generator(self.options.seed)

        # log q(s') per slot (NaN: not estimated since the slot was written).
        self.log_density = np.full((self.buffer_size, self.n_envs), np.nan, dtype=np.float64)
        # Slots that are in the current SIR table and were not overwritten since it was built.
        self._in_table = np.zeros((self.buffer_size, self.n_envs), dtype=bool)
        self._sir: SIRSampler | None = None
        self.skew_active = False
        self.prior_goals: np.ndarray | None = None
        self.n_refreshes = 0
        self.refresh_stats: dict[str, float] = {}
        self._log_density_fill = 0.0  # -log q of slots not estimated yet (Hazan reward)

    # Pickled, until the ring is full, only in their filled rows (and the value of a row never written).
    _SLOT_ARRAYS = (*CompactHerReplayBuffer._SLOT_ARRAYS, ("log_density", np.nan), ("_in_table", False))

    def __setstate__(self, state: dict[str, Any]) -> None:
        if "options" not in state:  # pickled when each option was an attribute of its own
            state["options"] = self.options_class.from_attributes(state)
        super().__setstate__(state)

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
        super().add(obs, next_obs, action, reward, done, infos)

    def density_inputs(self, batch_indices: np.ndarray, env_indices: np.ndarray) -> np.ndarray:
        """What the density model is fit to and evaluated on, per slot: the state reached (s')."""
        return self._stored("achieved_goal", batch_indices, env_indices, next_obs=True)

    @property
    def density_space(self) -> spaces.Box:
        """The space of :meth:`density_inputs`."""
        return self.observation_space.spaces["achieved_goal"]  # type: ignore[return-value]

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
                f"{type(self).__name__}.refresh: no complete episode stored yet; refresh after the first episode ends"
            )
        b_idx, e_idx = np.unravel_index(valid, self.ep_length.shape)
        self._in_table[:] = False
        stats: dict[str, float] = {"n_states": float(valid.size)}
        if density_model is None:
            self._sir = SIRSampler(valid)
            self.skew_active = False
        else:
            self._check_density_model(density_model)
            stats.update(self._follow_density_model(density_model))
            self.skew_active = self.skews(skew)
            if self._log_density_needed:
                # Positions (into valid) of the slots whose log q is estimated, drawn given the last estimates.
                o, last = self.options, self.log_density[b_idx, e_idx]
                table = draw_density_candidates(
                    self.rng, last, o.density_candidates, o.density_candidate_skew, o.alpha, o.max_weight_ratio
                )
                est_b, est_e = b_idx[table], e_idx[table]
                log_q = self._estimate_log_density(density_model, est_b, est_e)
                previous = self.log_density[est_b, est_e].copy()  # the last refresh's model; NaN: new slots
                self.log_density[est_b, est_e] = log_q
                self._log_density_fill = float(np.mean(log_q))
                stats["n_density_candidates"] = float(table.size)
            else:
                self.log_density[b_idx, e_idx] = np.nan
                log_q = None
            if self.skew_active:
                assert log_q is not None
                table_log_q = log_q
                if self.options.density_neighbors is not None and table.size < valid.size:
                    table, table_log_q = self._impute_log_density(b_idx, e_idx, table, log_q)
                w = skew_weights(table_log_q, self.options.alpha, self.options.max_weight_ratio)
                self._sir = SIRSampler(valid[table], w)
                # ESS over the table's slots, as a fraction: the estimate of the buffer's fraction.
                stats["ess_fraction"] = effective_sample_size(w) / table.size
                stats["ess"] = stats["ess_fraction"] * valid.size
                stats["weight_entropy"] = weight_entropy(w, normalise=True)
                stats.update(self._estimator_noise(density_model, est_b, est_e, log_q))
                stats.update(skewed_tv("refresh_change", previous, log_q, self.options.alpha, self.options.max_weight_ratio))
            else:
                table = np.arange(valid.size)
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
            self._refresh_prior_goals(density_model)
            b_idx, e_idx = b_idx[table], e_idx[table]
        self._in_table[b_idx, e_idx] = True
        self.n_refreshes += 1
        self.refresh_stats = stats
        return stats

    def skews(self, skew_phase: bool = True) -> bool:
        """ "Are we skewing now", decided here only: in a skew phase, with alpha != 0 (:meth:`refresh` too)."""
        return bool(skew_phase) and self.options.alpha != 0.0

    def density_diagnostics(self) -> dict[str, float]:
        """Statistics logged after each VAE update, by logged name (the latent buffer's ``latent/*``)."""
        return {}

    def _follow_density_model(self, model: DensityModel) -> dict[str, float]:
        """What :meth:`refresh` updates from a new model before estimating log q; its statistics."""
        return {}

    @property
    def _log_density_needed(self) -> bool:
        """Whether :meth:`refresh` estimates log q (:meth:`refresh` sets ``skew_active`` first)."""
        return True

    def _refresh_prior_goals(self, model: DensityModel) -> None:
        """Draw the pool of prior goals (:meth:`sample_prior_goals`) from a new model."""
        self.prior_goals = self._sample_prior_pool(model)

    def _estimator_noise(
        self, model: DensityModel, b_idx: np.ndarray, e_idx: np.ndarray, log_q: np.ndarray
    ) -> dict[str, float]:
        """Monte-Carlo noise of p_skewed for one fixed model: a second independent log q estimate
        on a random subset of the slots, compared with the first (see ``estimator_noise_samples``)."""
        m = min(self.options.estimator_noise_samples, b_idx.size)
        if m < 2:
            return {}
        pick = self.rng.choice(b_idx.size, size=m, replace=False)
        again = self._estimate_log_density(model, b_idx[pick], e_idx[pick])
        stats = skewed_tv("estimator_noise", log_q[pick], again, self.options.alpha, self.options.max_weight_ratio)
        stats.pop("estimator_noise_slots", None)
        return {**stats, "log_density_noise": float(np.mean(np.abs(log_q[pick] - again)))}

    def _impute_log_density(
        self, b_idx: np.ndarray, e_idx: np.ndarray, table: np.ndarray, log_q: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """log q of every valid slot (``b_idx``, ``e_idx``): the candidates' (positions ``table``)
        estimates ``log_q``, every other slot the mean of its ``density_neighbors`` nearest
        candidates' in the achieved-goal space. Stored in ``log_density``; returns (all positions, log q)."""
        k = int(self.options.density_neighbors)  # type: ignore[arg-type]
        rest = np.ones(b_idx.size, dtype=bool)
        rest[table] = False
        points = self._stored("achieved_goal", b_idx, e_idx, next_obs=True).reshape(b_idx.size, -1)
        every = np.empty(b_idx.size, dtype=np.float64)
        every[table] = log_q
        every[rest] = impute_log_density(points[table], log_q, points[rest], k)
        self.log_density[b_idx[rest], e_idx[rest]] = every[rest]
        return np.arange(b_idx.size), every

    def _check_density_model(self, model: DensityModel) -> None:
        goal_shape = self.density_space.shape
        expected = getattr(model, "input_shape", None)
        if expected is not None and tuple(expected) != tuple(goal_shape):
            raise ValueError(
                f"density model input shape {tuple(expected)} does not match the buffer's {self.density_inputs_name} "
                f"shape {tuple(goal_shape)}: build the VAE for the goal space of this env"
            )

    @th.no_grad()
    def _estimate_log_density(self, model: DensityModel, b_idx: np.ndarray, e_idx: np.ndarray) -> np.ndarray:
        out = np.empty(b_idx.size, dtype=np.float64)
        step = self.options.refresh_chunk_size
        kwargs = {} if self.options.log_prob_precision == "float32" else {"precision": self.options.log_prob_precision}
        for start in range(0, b_idx.size, step):
            data = self.density_inputs(b_idx[start : start + step], e_idx[start : start + step])
            lq = model.log_prob(
                data, n_samples=self.options.n_importance_samples, estimator=self.options.density_estimator, **kwargs
            )
            out[start : start + step] = lq.detach().cpu().numpy() if isinstance(lq, th.Tensor) else np.asarray(lq)
        return out

    @th.no_grad()
    def _sample_prior_pool(self, model: DensityModel) -> np.ndarray | None:
        if self.options.prior_pool_size <= 0 or not hasattr(model, "sample"):
            return None
        sampled = model.sample(self.options.prior_pool_size, noise=True)
        x = sampled.detach().cpu().numpy() if isinstance(sampled, th.Tensor) else np.asarray(sampled)
        space = self.observation_space.spaces["achieved_goal"]
        x = x.reshape((self.options.prior_pool_size, *self.obs_shape["achieved_goal"]))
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

    def sample_prior_goals(self, n: int) -> np.ndarray:
        """``n`` samples of the generative model q_phi^G (from the pool drawn at the last refresh).

        Before any density model exists they fall back to p_skewed (uniform) buffer goals.
        """
        if self.prior_goals is None:
            return self.sample_skewed_goals(n)
        return self.prior_goals[self.rng.integers(0, len(self.prior_goals), size=n)].copy()

    @property
    def _prior_goals_available(self) -> bool:
        """Whether :meth:`sample_prior_goals` draws without a complete episode stored."""
        return self.prior_goals is not None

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
        if not (source == "prior" and self._prior_goals_available) and not self.has_complete_episode:
            return None
        if source == "skewed":
            return self.sample_skewed_goals(n)
        if source == "prior":
            return self.sample_prior_goals(n)
        raise ValueError(f"exploration goal source must be 'skewed' or 'prior', got {source!r}")

    # ------------------------------------------------------------------ RL batches
    def hazan_reward(self, batch_indices: np.ndarray, env_indices: np.ndarray) -> np.ndarray:
        """r_Hazan(s') = -log q(s') of the slots' next states (Hazan et al. 2019 Sec. 5.2, with the
        App. C.1 estimate of the last refresh; slots stored since then get that refresh's mean)."""
        log_q = self.log_density[batch_indices, env_indices]
        return -np.where(np.isnan(log_q), self._log_density_fill, log_q).astype(np.float32)

    def _source_counts(self, batch_size: int) -> dict[str, int]:
        counts = {
            s: int(self.options.goal_fractions[f"{s}_goal_fraction"] * batch_size) for s in ("future", "skewed", "prior")
        }
        counts["rollout"] = batch_size - sum(counts.values())
        return counts

    def _relabel_goals(
        self, goals: np.ndarray, batch_indices: np.ndarray, env_indices: np.ndarray, counts: dict[str, int]
    ) -> None:
        """Goals of the relabelled transitions: [future | skewed | prior]."""
        super()._relabel_goals(goals, batch_indices, env_indices, counts)
        n_fut, n_skw, n_pri = counts["future"], counts["skewed"], counts["prior"]
        if n_skw:
            goals[n_fut : n_fut + n_skw] = self.sample_skewed_goals(n_skw)
        if n_pri:
            goals[n_fut + n_skw : n_fut + n_skw + n_pri] = self.sample_prior_goals(n_pri)

    def _compute_rewards(
        self, next_achieved_goal: np.ndarray, desired_goal: np.ndarray, batch_indices: np.ndarray, env_indices: np.ndarray
    ) -> np.ndarray:
        """The reward of reaching the goal (:meth:`_goal_rewards`) plus lambda * the Hazan et al. reward."""
        rewards = self._goal_rewards(next_achieved_goal, desired_goal, batch_indices, env_indices)
        if self.options.hazan_lambda:
            rewards = rewards + self.options.hazan_lambda * self.hazan_reward(batch_indices, env_indices).reshape(-1, 1)
        return rewards

    def _goal_rewards(
        self, next_achieved_goal: np.ndarray, desired_goal: np.ndarray, batch_indices: np.ndarray, env_indices: np.ndarray
    ) -> np.ndarray:
        """r = reward(s_{t+1}, g), shape ``(n, 1)``: the env's ``compute_reward``."""
        return super()._compute_rewards(next_achieved_goal, desired_goal, batch_indices, env_indices)
