"""``CompactHerReplayBuffer``: SB3's HER buffer with image keys stored once per transition.

On top of :class:`~stable_baselines3.HerReplayBuffer`:

- its observations live in an observation storage (:mod:`sb3_skewfit.buffers.storage`): image keys
  (``frame_keys``) in a :class:`~sb3_skewfit.buffers.frame_store.FrameStore`, about one frame per
  transition instead of six for image observation, achieved goal and desired goal, reconstructed
  exactly. Those keys are then absent from the keys of ``observations`` / ``next_observations``
  (``observations[key][batch_indices, env_indices]`` still reads them); read stored transitions
  with :meth:`CompactHerReplayBuffer.stored_observations`;
- an episode that lost a frame to the frame store is dropped the way HerReplayBuffer drops
  overwritten episodes (``ep_length = 0``);
- the pickle of a ring not yet full (``save_replay_buffer``) holds only its filled rows;
- :meth:`~CompactHerReplayBuffer.sample` draws the transitions and relabelled goals HerReplayBuffer
  draws from the same global numpy seed, and recomputes the rewards of every sampled transition,
  real and relabelled, with the env's ``compute_reward`` in one vectorised call.
"""

from __future__ import annotations

import copy
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3 import HerReplayBuffer
from stable_baselines3.common.preprocessing import get_obs_shape
from stable_baselines3.common.type_aliases import DictReplayBufferSamples
from stable_baselines3.common.vec_env import VecEnv, VecNormalize
from stable_baselines3.her.goal_selection_strategy import GoalSelectionStrategy

from sb3_skewfit.buffers.arguments import check_goal_observation_space, check_goal_selection_strategy, check_n_sampled_goal
from sb3_skewfit.buffers.frame_store import FrameStore, pad_rows
from sb3_skewfit.buffers.storage import (
    ImageKeyStorage,
    ObservationArrays,
    ObservationStorage,
    env_episode_length,
    select_frame_keys,
)


class CompactHerReplayBuffer(HerReplayBuffer):
    """HER replay buffer whose image keys are stored once per transition (see the module text).

    Takes every argument of :class:`~stable_baselines3.HerReplayBuffer`, with its meaning
    (``n_sampled_goal``: an integer >= 0, None is HER's 4; ``goal_selection_strategy``: ``"future"``,
    ``"final"``, ``"episode"`` or a GoalSelectionStrategy, anything else one ValueError), plus the ones below.

    :param frame_keys: keys stored once per transition in a :class:`~sb3_skewfit.buffers.frame_store.FrameStore`
        (exactly, about 1 frame per transition instead of 2 per key): ``"auto"`` (uint8 images of
        rank 3 among observation / achieved_goal / desired_goal), a list of keys, or None (all keys
        in HerReplayBuffer's arrays)
    :param episode_frames_capacity: entries of the frame store's episode ring (first observation
        and desired goal of each episode); None: two per episode the buffer can hold at the env's
        time limit (:func:`~sb3_skewfit.buffers.frame_store.default_episode_frames_capacity`), doubled
        whenever it would overwrite an episode still stored (episodes shorter than the time limit,
        or no known limit), so no episode HerReplayBuffer would sample is ever lost. A given
        capacity is fixed: when the ring wraps onto a stored episode that episode is dropped
    :param achieved_goal_is_observation: the achieved-goal image is the observation image of the
        same state (ImageGoalWrapper, BitFlippingEnv): it is then found among the observation
        frames. Frames that differ are still stored exactly (as episode entries, which fill the
        episode ring quickly); False gives achieved_goal a ring of its own (2 frames per transition)
    """

    observations: ObservationArrays  # type: ignore[assignment]
    next_observations: ObservationArrays  # type: ignore[assignment]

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
        n_sampled_goal: int | None = 4,
        goal_selection_strategy: GoalSelectionStrategy | str = "future",
        copy_info_dict: bool = False,
        *,
        frame_keys: str | Sequence[str] | None = "auto",
        episode_frames_capacity: int | None = None,
        achieved_goal_is_observation: bool = True,
    ):
        check_goal_observation_space(observation_space)
        n_sampled_goal = check_n_sampled_goal(n_sampled_goal)
        goal_selection_strategy = check_goal_selection_strategy(goal_selection_strategy)
        storage = self._make_storage(observation_space, env, frame_keys, episode_frames_capacity, achieved_goal_is_observation)
        super().__init__(
            buffer_size,
            storage.parent_space,
            action_space,
            env,
            device=device,
            n_envs=n_envs,
            optimize_memory_usage=optimize_memory_usage,
            handle_timeout_termination=handle_timeout_termination,
            n_sampled_goal=4 if n_sampled_goal is None else n_sampled_goal,
            goal_selection_strategy=goal_selection_strategy,
            copy_info_dict=copy_info_dict,
        )
        self.observation_space = observation_space
        self.obs_shape = get_obs_shape(observation_space)  # type: ignore[assignment]
        storage.allocate(self.buffer_size, self.n_envs)
        self.storage = storage
        self._wrap_observations()
        self.n_complete_episodes = 0
        self.n_episodes_lost = 0

    def _make_storage(
        self,
        observation_space: spaces.Dict,
        env: VecEnv | None,
        frame_keys: str | Sequence[str] | None,
        episode_frames_capacity: int | None,
        achieved_goal_is_observation: bool,
    ) -> ObservationStorage:
        """The observation storage of this buffer (see :mod:`sb3_skewfit.buffers.storage`)."""
        keys = select_frame_keys(observation_space, frame_keys)
        if not keys:
            return ObservationStorage(observation_space)
        return ImageKeyStorage(
            observation_space, keys, episode_frames_capacity, env_episode_length(env), achieved_goal_is_observation
        )

    def _wrap_observations(self) -> None:
        # Frame-store keys read through views: self.observations[key][b, e] reads any key.
        self.observations = ObservationArrays(self.observations, self.storage.views(next_obs=False))
        self.next_observations = ObservationArrays(self.next_observations, self.storage.views(next_obs=True))

    @property
    def frames(self) -> FrameStore | None:
        """The frame store (None when every key is in HerReplayBuffer's arrays)."""
        return self.storage.frames

    @property
    def frame_keys(self) -> list[str]:
        """The observation keys kept in the frame store instead of HerReplayBuffer's arrays."""
        return self.storage.keys

    @property
    def frames_per_transition(self) -> float:
        """Image frames allocated per transition slot (HerReplayBuffer: 2 per image key)."""
        return self.storage.frames_per_transition

    # ------------------------------------------------------------------ pickling
    # Per-slot arrays (rows = ring positions) and the value of a row never written.
    _SLOT_ARRAYS: tuple[tuple[str, Any], ...] = (
        ("actions", 0),
        ("rewards", 0),
        ("dones", 0),
        ("timeouts", 0),
        ("ep_start", 0),
        ("ep_length", 0),
    )
    _SLOT_ARRAY_DICTS = ("observations", "next_observations")

    def __getstate__(self) -> dict[str, Any]:
        """Pickle without the env (as HerReplayBuffer) and, until the ring is full, only its filled rows."""
        state = super().__getstate__()
        for name in self._SLOT_ARRAY_DICTS:
            state[name] = dict(state[name])  # the arrays; the views are rebuilt on loading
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
        trimmed = state.pop("_pickled_rows", None) is not None
        super().__setstate__(state)
        if trimmed:
            self._pad_slot_arrays()
        self._wrap_observations()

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
        for env_idx, start in self.storage.add(self.pos, obs, next_obs, infos):
            self._drop_episode(env_idx, start)
        # The parent only writes the keys it has arrays for.
        super().add(obs, next_obs, action, reward, done, infos)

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
                f"{type(self).__name__} dropped an episode whose frames were overwritten: the frame store's episode "
                "ring wrapped onto it (episodes end earlier than the time limit or change frames often: raise "
                "episode_frames_capacity) or the episode is longer than the buffer",
                stacklevel=3,
            )

    def _compute_episode_length(self, env_idx: int) -> None:
        lost = self.storage.episode_lost(env_idx)
        start = int(self._current_ep_start[env_idx])
        super()._compute_episode_length(env_idx)
        self.storage.end_episode(env_idx, self.pos)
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
        return (self.next_observations if next_obs else self.observations)[key][batch_indices, env_indices]

    @property
    def has_complete_episode(self) -> bool:
        """Whether an episode has ended since the buffer was created (O(1), unlike scanning
        ``ep_length``; an ended episode stays sampleable until the ring overwrites it)."""
        return self.n_complete_episodes > 0

    def valid_slots(self) -> np.ndarray:
        """Flat (pos * n_envs + env) indices of transitions of complete episodes (never in progress)."""
        return np.flatnonzero(self.ep_length > 0)

    def live_slots(self) -> tuple[np.ndarray, np.ndarray]:
        """(pos, env) of every stored transition that is or will become sampleable: complete
        episodes and the episodes in progress."""
        live = self.ep_length > 0
        for env_idx in range(self.n_envs):
            start = int(self._current_ep_start[env_idx])
            n = (self.pos - start) % self.buffer_size
            if n and not self.storage.episode_lost(env_idx):
                live[(start + np.arange(n)) % self.buffer_size, env_idx] = True
        transitions, envs = np.nonzero(live)
        return transitions, envs

    # ------------------------------------------------------------------ RL batches
    def _source_counts(self, batch_size: int) -> dict[str, int]:
        """Transitions of a batch per goal source: ``rollout`` (stored goals) and the relabelled ones."""
        n_future = int(self.her_ratio * batch_size)
        return {"future": n_future, "rollout": batch_size - n_future}

    def _relabel_goals(
        self, goals: np.ndarray, batch_indices: np.ndarray, env_indices: np.ndarray, counts: dict[str, int]
    ) -> None:
        """Write the relabelled desired goals of a batch in place.

        :param goals: the desired goals of the relabelled transitions, sources in ``counts`` order
        :param batch_indices: their ring positions
        :param env_indices: their env indices
        :param counts: :meth:`_source_counts`
        """
        n = counts["future"]
        if n:
            # HerReplayBuffer is called with the first n_future sampled transitions (in draw order).
            goals[:n] = self._sample_goals(batch_indices[:n], env_indices[:n])

    def _compute_rewards(
        self, next_achieved_goal: np.ndarray, desired_goal: np.ndarray, batch_indices: np.ndarray, env_indices: np.ndarray
    ) -> np.ndarray:
        """r = reward(s_{t+1}, g) of sampled transitions, shape ``(n, 1)``: the env's ``compute_reward``,
        in one vectorised call for every sample, real and relabelled."""
        if self.copy_info_dict:
            infos = copy.deepcopy(self.infos[batch_indices, env_indices])
        else:
            infos = [{} for _ in range(len(batch_indices))]
        assert self.env is not None, f"{type(self).__name__} needs a VecEnv (set_env) to compute rewards"
        rewards = self.env.env_method("compute_reward", next_achieved_goal, desired_goal, infos, indices=[0])[0]
        return np.asarray(rewards, dtype=np.float32).reshape(-1, 1)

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
        n_real = counts["rollout"]
        n_relabel = batch_size - n_real
        # Layout of the returned batch: [rollout | relabelled] (HER: [real | virtual]).
        order = np.concatenate([np.arange(n_relabel, batch_size), np.arange(n_relabel)])
        b_idx, e_idx = b_idx[order], e_idx[order]

        keys = list(self.observation_space.spaces)
        obs = {key: self._stored(key, b_idx, e_idx, next_obs=False) for key in keys}
        # The next desired goal is replaced below: not read.
        next_obs: dict[str, Any] = {
            key: None if key == "desired_goal" else self._stored(key, b_idx, e_idx, next_obs=True) for key in keys
        }
        goals = obs["desired_goal"]  # a new array: relabelled in place
        self._relabel_goals(goals[n_real:], b_idx[n_real:], e_idx[n_real:], counts)
        next_obs["desired_goal"] = goals
        rewards = self._compute_rewards(next_obs["achieved_goal"], goals, b_idx, e_idx)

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
