"""Observation storages of the Skew-Fit replay buffers: where each transition's observations live.

:class:`~stable_baselines3.HerReplayBuffer` keeps ``obs`` and ``next_obs`` of every key in one array
per key. A buffer builds one storage at construction and hands every transition to it:

- :class:`ObservationStorage`: every key in HerReplayBuffer's arrays (vector goal envs);
- :class:`ImageKeyStorage`: the image keys in a :class:`~sb3_skewfit.buffers.frame_store.FrameStore`
  (about one frame per transition instead of two per key, reconstructed exactly); those keys are
  absent from HerReplayBuffer's arrays;
- :class:`InfoFrameStorage`: the frames of ``info["frames"]`` in a frame store, beside latent
  observation keys in HerReplayBuffer's arrays (a :class:`~sb3_skewfit.vec_env.LatentGoalVecEnv`).

The buffer's ``observations`` / ``next_observations`` are :class:`ObservationArrays`: the arrays,
and for the keys of a frame store a :class:`FrameView` that reads like one, so that everything
indexing ``observations[key][batch_indices, env_indices]`` (HerReplayBuffer's goal selection
included) reads every key alike.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, cast

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecEnv

from sb3_skewfit.buffers.frame_store import FrameStore, default_episode_frames_capacity
from sb3_skewfit.latent import FRAMES_INFO_KEY, is_frame_space

GOAL_ENV_KEYS = ("observation", "achieved_goal", "desired_goal")


def select_frame_keys(observation_space: spaces.Dict, frame_keys: str | Sequence[str] | None) -> list[str]:
    """The keys a :class:`~sb3_skewfit.buffers.SkewFitReplayBuffer` stores in its frame store.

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
        found = [k for k in spaces_ if k in GOAL_ENV_KEYS and is_frame_space(spaces_[k])]
        groups: dict[tuple, list[str]] = {}
        for k in found:
            groups.setdefault(tuple(spaces_[k].shape or ()), []).append(k)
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


def env_episode_length(env: VecEnv | None) -> int | None:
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


class FrameView:
    """One key of a frame store, read as HerReplayBuffer reads its observation arrays.

    :param frames: the frame store
    :param key: a key of the store
    :param next_obs: read the frames after each transition instead of the ones before it
    """

    def __init__(self, frames: FrameStore, key: str, next_obs: bool):
        self.frames = frames
        self.key = key
        self.next_obs = next_obs

    def __getitem__(self, index: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
        """``view[batch_indices, env_indices]``: the frames of those slots (a new array)."""
        batch_indices, env_indices = index
        return self.frames.get(self.key, batch_indices, env_indices, next_obs=self.next_obs)


class ObservationArrays(dict):
    """HerReplayBuffer's ``observations`` (or ``next_observations``): key -> array of shape
    ``(buffer_size, n_envs, *obs_shape)``, where ``self[key]`` of a key kept in a frame store is its
    :class:`FrameView`.

    Those keys are not among the dict's keys: what iterates over it (``DictReplayBuffer.add``,
    pickling) sees only the arrays.

    :param arrays: the arrays
    :param views: the views of the frame-store keys
    """

    def __init__(self, arrays: Mapping[str, np.ndarray], views: Mapping[str, FrameView]):
        super().__init__(arrays)
        self.views = dict(views)

    def __missing__(self, key: str) -> FrameView:
        if key in self.views:
            return self.views[key]
        raise KeyError(key)


class ObservationStorage:
    """Every observation key in HerReplayBuffer's arrays.

    Called by the buffer at each step (:meth:`add`) and at each episode end (:meth:`end_episode`).

    :param observation_space: the buffer's observation space
    """

    frames: FrameStore | None = None

    def __init__(self, observation_space: spaces.Dict):
        self.observation_space = observation_space
        self.keys: list[str] = []  # observation keys held here instead of HerReplayBuffer's arrays

    @property
    def parent_space(self) -> spaces.Dict:
        """The space HerReplayBuffer allocates its arrays for: the keys not held here."""
        if not self.keys:
            return self.observation_space
        return spaces.Dict({k: s for k, s in self.observation_space.spaces.items() if k not in self.keys})

    def allocate(self, buffer_size: int, n_envs: int) -> None:
        """Allocate the storage of a ``(buffer_size, n_envs)`` ring of transitions.

        :param buffer_size: slots per env
        :param n_envs: number of envs
        """

    def views(self, next_obs: bool) -> dict[str, FrameView]:
        """:class:`FrameView` s of the observation keys held here.

        :param next_obs: views of the next observations instead of the observations
        """
        return {}

    def add(
        self, pos: int, obs: Mapping[str, np.ndarray], next_obs: Mapping[str, np.ndarray], infos: Sequence[dict[str, Any]]
    ) -> list[tuple[int, int]]:
        """Store what is kept here of one transition per env at ring position ``pos``.

        :return: ``(env, first_slot)`` of every stored episode that lost a frame (to be dropped)
        """
        return []

    def end_episode(self, env_idx: int, next_start: int) -> None:
        """The episode of ``env_idx`` ended; the next one starts at slot ``next_start``."""

    def episode_lost(self, env_idx: int) -> bool:
        """Whether the episode in progress in ``env_idx`` lost a frame (dropped when it ends)."""
        return False

    @property
    def frames_per_transition(self) -> float:
        """Image frames allocated per transition slot (HerReplayBuffer: 2 per image key)."""
        return 2.0 * sum(is_frame_space(s) for s in self.observation_space.spaces.values())


class FrameStorage(ObservationStorage):
    """Frames kept in a :class:`~sb3_skewfit.buffers.frame_store.FrameStore`.

    :param observation_space: the buffer's observation space
    :param frame_shape: shape of one frame
    :param dtype: frame dtype
    :param store_keys: the keys of the frame store
    :param ring_keys: the keys with a ring of their own (see :class:`~sb3_skewfit.buffers.frame_store.FrameStore`)
    :param episode_frames_capacity: entries of the frame store's episode ring; None: two per episode
        the buffer can hold at ``max_episode_steps``
        (:func:`~sb3_skewfit.buffers.frame_store.default_episode_frames_capacity`), doubled whenever
        it would overwrite an episode still stored. A given capacity is fixed: when the ring wraps
        onto a stored episode that episode is dropped
    :param max_episode_steps: the env's episode length, if known
    """

    def __init__(
        self,
        observation_space: spaces.Dict,
        frame_shape: Sequence[int],
        dtype: np.dtype | type,
        store_keys: Sequence[str],
        ring_keys: Sequence[str],
        episode_frames_capacity: int | None,
        max_episode_steps: int | None,
    ):
        super().__init__(observation_space)
        self.frame_shape = tuple(int(s) for s in frame_shape)
        self.dtype = np.dtype(dtype)
        self.store_keys = tuple(store_keys)
        self.ring_keys = tuple(ring_keys)
        self.episode_frames_capacity = episode_frames_capacity
        self.max_episode_steps = max_episode_steps

    def allocate(self, buffer_size: int, n_envs: int) -> None:
        growable = self.episode_frames_capacity is None  # sized here: grow rather than drop episodes
        capacity = self.episode_frames_capacity
        if capacity is None:
            capacity = default_episode_frames_capacity(buffer_size, n_envs, self.max_episode_steps)
        self.frames = FrameStore(
            buffer_size,
            n_envs,
            self.frame_shape,
            self.store_keys,
            self.ring_keys,
            int(capacity),
            dtype=self.dtype,
            growable=growable,
        )

    def _add_frames(
        self, pos: int, obs: Mapping[str, np.ndarray], next_obs: Mapping[str, np.ndarray]
    ) -> list[tuple[int, int]]:
        assert self.frames is not None
        return self.frames.add(pos, obs, next_obs)

    def end_episode(self, env_idx: int, next_start: int) -> None:
        assert self.frames is not None
        self.frames.end_episode(env_idx, next_start)

    def episode_lost(self, env_idx: int) -> bool:
        assert self.frames is not None
        return self.frames.episode_lost(env_idx)

    @property
    def frames_per_transition(self) -> float:
        assert self.frames is not None
        return self.frames.frames_per_transition


class ImageKeyStorage(FrameStorage):
    """Image keys of the observations in a frame store, every other key in HerReplayBuffer's arrays.

    :param observation_space: the buffer's observation space
    :param frame_keys: the image keys (:func:`select_frame_keys`)
    :param episode_frames_capacity: see :class:`FrameStorage`
    :param max_episode_steps: see :class:`FrameStorage`
    :param achieved_goal_is_observation: the achieved-goal image is the observation image of the
        same state: it is then found among the observation frames (frames that differ are still
        stored exactly, as episode entries); False gives achieved_goal a ring of its own
    """

    def __init__(
        self,
        observation_space: spaces.Dict,
        frame_keys: Sequence[str],
        episode_frames_capacity: int | None,
        max_episode_steps: int | None,
        achieved_goal_is_observation: bool = True,
    ):
        ring_keys = [k for k in frame_keys if k != "desired_goal"]
        if achieved_goal_is_observation and "observation" in ring_keys and "achieved_goal" in ring_keys:
            ring_keys.remove("achieved_goal")
        first = observation_space.spaces[frame_keys[0]]
        assert first.shape is not None and first.dtype is not None  # frame keys are image Boxes
        super().__init__(
            observation_space, first.shape, first.dtype, frame_keys, ring_keys, episode_frames_capacity, max_episode_steps
        )
        self.keys = list(frame_keys)

    def views(self, next_obs: bool) -> dict[str, FrameView]:
        assert self.frames is not None
        return {key: FrameView(self.frames, key, next_obs) for key in self.keys}

    def add(
        self, pos: int, obs: Mapping[str, np.ndarray], next_obs: Mapping[str, np.ndarray], infos: Sequence[dict[str, Any]]
    ) -> list[tuple[int, int]]:
        return self._add_frames(pos, obs, next_obs)


class InfoFrameStorage(FrameStorage):
    """The frames of ``info["frames"]`` (a :class:`~sb3_skewfit.vec_env.LatentGoalVecEnv`'s) in a
    frame store, as its keys ``observation`` (s_t and s_{t+1}; the achieved goal is the same image)
    and ``desired_goal``; the observation keys, latents, in HerReplayBuffer's arrays.

    :param observation_space: the buffer's (latent) observation space
    :param frame_shape: shape of the frames
    :param episode_frames_capacity: see :class:`FrameStorage`
    :param max_episode_steps: see :class:`FrameStorage`
    """

    def __init__(
        self,
        observation_space: spaces.Dict,
        frame_shape: Sequence[int],
        episode_frames_capacity: int | None,
        max_episode_steps: int | None,
    ):
        super().__init__(
            observation_space,
            frame_shape,
            np.uint8,
            ("observation", "desired_goal"),
            ("observation",),
            episode_frames_capacity,
            max_episode_steps,
        )

    def add(
        self, pos: int, obs: Mapping[str, np.ndarray], next_obs: Mapping[str, np.ndarray], infos: Sequence[dict[str, Any]]
    ) -> list[tuple[int, int]]:
        frames = [info.get(FRAMES_INFO_KEY) for info in infos]
        assert self.frames is not None
        if len(frames) != self.frames.n_envs or any(f is None for f in frames):
            raise ValueError(
                "LatentSkewFitReplayBuffer stores the frames of info['frames']: "
                "wrap the env in sb3_skewfit.vec_env.LatentGoalVecEnv"
            )
        present = cast(list[dict[str, np.ndarray]], frames)
        goal = np.stack([f["goal"] for f in present])
        return self._add_frames(
            pos,
            {"observation": np.stack([f["obs"] for f in present]), "desired_goal": goal},
            {"observation": np.stack([f["next"] for f in present]), "desired_goal": goal},
        )
