"""``FrameStore``: image observations of a replay buffer stored about once per transition.

A HER buffer keeps ``obs`` and ``next_obs`` of every key for every transition: with image
observation, achieved goal and desired goal that is 6 frames per transition, although an image
goal env shows about one new frame per step (the observation of s_{t+1}; the achieved goal is the
same image and the desired goal is constant over an episode). The store keeps:

- a ring of per-slot *next* frames, ``next_frames[r, pos, env]`` = the frame of s_{t+1} of
  transition (pos, env), one ring ``r`` per *ring key* (usually only ``observation``);
- a smaller ring of *episode frames* for the frames that are no slot's next frame: the first
  observation of each episode and its desired-goal frame (a new entry whenever it changes);
- per slot and key, an integer reference for the ``obs`` frame and one for the ``next_obs`` frame:
  ``ref >= 0`` indexes the flattened ``next_frames``, ``ref < 0`` is episode entry ``-1 - ref``.

Deduplication is by equality, never by assumption: each incoming frame is compared with the few
frames of the same episode it is likely to equal (the previous slot's next frame, this slot's next
frame, the episode's earlier entries) and referenced if equal, stored as a new episode entry if
not. Reconstruction is therefore exact for any env; an env that breaks the usual pattern only uses
more episode entries. References never cross episodes, so an episode's frames live exactly as long
as its slots and its own entries.

With ``growable`` (the buffer's default when it sizes the ring itself) the ring doubles instead of
overwriting an entry of an episode that is still stored. Otherwise, when the ring wraps, an entry's
previous owner loses a frame. That episode is reported (see
:meth:`FrameStore.add`) so the buffer can drop it the way HerReplayBuffer drops overwritten
episodes (``ep_length = 0``); an episode still in progress is flagged (:meth:`episode_lost`) and
must be dropped when it ends (so is an episode longer than the ring, which overwrites its own
first slots). Frames of dropped episodes are never to be read.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np


def default_episode_frames_capacity(buffer_size: int, n_envs: int, max_episode_steps: int | None = None) -> int:
    """Episode-ring entries that hold every live episode without loss when episodes last
    ``max_episode_steps`` (two entries each: first observation and desired goal).

    A column of ``buffer_size`` slots intersects at most ``ceil(buffer_size / L)`` live episodes
    (plus one of margin) per env. Without a known length, episodes of at least 10 steps are assumed.

    :param buffer_size: slots per env (HerReplayBuffer's ``buffer_size // n_envs``)
    :param n_envs: number of envs
    :param max_episode_steps: episode length L, if known
    :return: the capacity
    """
    length = int(max_episode_steps) if max_episode_steps else 10
    return 2 * n_envs * (math.ceil(buffer_size / max(length, 1)) + 1)


class FrameStore:
    """Frames of a ``(buffer_size, n_envs)`` ring of transitions, stored about once each.

    The caller owns the episode structure: it calls :meth:`add` once per transition (all envs at
    one ring position) and :meth:`end_episode` whenever an env's episode ends (done, or truncated
    after loading a buffer).

    :param buffer_size: slots per env
    :param n_envs: number of envs
    :param frame_shape: shape of one frame (any layout, e.g. HWC or CHW)
    :param keys: observation keys held here (all frames of ``frame_shape`` and ``dtype``)
    :param ring_keys: keys whose next frame gets its own per-slot ring (subset of ``keys``); the
        other keys' frames are matched against them or stored as episode entries
    :param episode_frames_capacity: size of the episode-frame ring (see
        :func:`default_episode_frames_capacity`)
    :param dtype: frame dtype
    :param growable: when the next entry would overwrite one of a live episode (in progress, or
        ended and still in the slot ring), double the episode ring instead (up to two entries per
        slot) rather than drop that episode; for envs whose episode length is not known
    """

    def __init__(
        self,
        buffer_size: int,
        n_envs: int,
        frame_shape: Sequence[int],
        keys: Sequence[str],
        ring_keys: Sequence[str],
        episode_frames_capacity: int,
        dtype: np.dtype | type = np.uint8,
        growable: bool = False,
    ):
        self.keys = tuple(keys)
        self.ring_keys = tuple(ring_keys)
        if not self.keys or len(set(self.keys)) != len(self.keys):
            raise ValueError(f"FrameStore keys must be distinct and non-empty, got {keys!r}")
        if not set(self.ring_keys) <= set(self.keys):
            raise ValueError(f"ring_keys {ring_keys!r} must be a subset of keys {keys!r}")
        if int(episode_frames_capacity) < 1:
            raise ValueError(f"episode_frames_capacity must be >= 1, got {episode_frames_capacity!r}")
        self.buffer_size = int(buffer_size)
        self.n_envs = int(n_envs)
        self.frame_shape = tuple(int(s) for s in frame_shape)
        self.dtype = np.dtype(dtype)
        self.capacity = int(episode_frames_capacity)
        n_slots = self.buffer_size * self.n_envs
        n_ring = len(self.ring_keys) * n_slots
        self.next_frames = np.zeros((len(self.ring_keys), self.buffer_size, self.n_envs, *self.frame_shape), self.dtype)
        self.episode_frames = np.zeros((self.capacity, *self.frame_shape), self.dtype)
        ref_dtype = np.int32 if max(n_ring, self.capacity) < 2**31 - 1 else np.int64
        # Slots never written point at entry 0 (or anything): they are never read as valid.
        self.obs_refs = {k: np.zeros((self.buffer_size, self.n_envs), ref_dtype) for k in self.keys}
        self.next_refs = {k: np.zeros((self.buffer_size, self.n_envs), ref_dtype) for k in self.keys}
        # Owner of each episode entry: env, episode id and its first slot (-1: free).
        self.entry_env = np.full(self.capacity, -1, dtype=np.int64)
        self.entry_episode = np.full(self.capacity, -1, dtype=np.int64)
        self.entry_start = np.zeros(self.capacity, dtype=np.int64)
        self.entry_pos = 0
        # Episode id of the transition written at each slot (-1: never written).
        self.slot_episode = np.full((self.buffer_size, self.n_envs), -1, dtype=np.int64)
        self._episode = np.arange(self.n_envs, dtype=np.int64)
        self._next_episode = self.n_envs
        self._episode_start = np.zeros(self.n_envs, dtype=np.int64)
        self._episode_steps = np.zeros(self.n_envs, dtype=np.int64)
        self._episode_lost = np.zeros(self.n_envs, dtype=bool)
        self.n_episode_entries = 0  # entries written since creation (for statistics)
        self.growable = bool(growable)
        # Two entries per slot hold any episode structure (first observation and goal per slot).
        self.max_capacity = max(self.capacity, 2 * n_slots + 4 * self.n_envs)

    # ------------------------------------------------------------------ pickling
    # Slot arrays (rows = ring positions) and episode-entry arrays, with the value of a row never written.
    _SLOT_ARRAYS = (("slot_episode", -1),)
    _ENTRY_ARRAYS = (("episode_frames", 0), ("entry_env", -1), ("entry_episode", -1), ("entry_start", 0))

    def __getstate__(self) -> dict:
        """Pickle only the rows written so far: slots are written from 0 up, episode entries too."""
        state = self.__dict__.copy()
        written = np.flatnonzero((self.slot_episode >= 0).any(axis=1))
        rows = int(written[-1]) + 1 if written.size else 0
        used = np.flatnonzero(self.entry_env >= 0)
        entries = int(used[-1]) + 1 if used.size else 0
        state["next_frames"] = self.next_frames[:, :rows]
        for name in ("obs_refs", "next_refs"):
            state[name] = {k: v[:rows] for k, v in getattr(self, name).items()}
        for name, _ in self._SLOT_ARRAYS:
            state[name] = getattr(self, name)[:rows]
        for name, _ in self._ENTRY_ARRAYS:
            state[name] = getattr(self, name)[:entries]
        return state

    def __setstate__(self, state: dict) -> None:
        """Restore the rows a pickle left out, as never written."""
        self.__dict__.update(state)
        self.next_frames = pad_rows(self.next_frames, self.buffer_size, 0, axis=1)
        for name in ("obs_refs", "next_refs"):
            setattr(self, name, {k: pad_rows(v, self.buffer_size, 0) for k, v in getattr(self, name).items()})
        for name, fill in self._SLOT_ARRAYS:
            setattr(self, name, pad_rows(getattr(self, name), self.buffer_size, fill))
        for name, fill in self._ENTRY_ARRAYS:
            setattr(self, name, pad_rows(getattr(self, name), self.capacity, fill))

    # ------------------------------------------------------------------ reading
    def gather(self, refs: np.ndarray) -> np.ndarray:
        """Frames of an array of references, shape ``(*refs.shape, *frame_shape)`` (a new array)."""
        refs = np.asarray(refs)
        flat = refs.reshape(-1)
        ring = self.next_frames.reshape(-1, *self.frame_shape)
        in_ring = flat >= 0
        if in_ring.all():
            out = ring[flat]
        else:
            out = np.empty((flat.size, *self.frame_shape), self.dtype)
            out[in_ring] = ring[flat[in_ring]]
            out[~in_ring] = self.episode_frames[-1 - flat[~in_ring]]
        return out.reshape(*refs.shape, *self.frame_shape)

    def get(self, key: str, batch_indices: np.ndarray, env_indices: np.ndarray, next_obs: bool = False) -> np.ndarray:
        """The ``obs`` (or ``next_obs``) frames of ``key`` at slots (batch_indices, env_indices).

        Exact for every slot of an episode that was not reported lost; other slots hold anything.

        :param key: a key of :attr:`keys`
        :param batch_indices: ring positions
        :param env_indices: env indices (same shape)
        :param next_obs: the frame after the transition instead of the one before it
        :return: frames, shape ``(*batch_indices.shape, *frame_shape)``
        """
        refs = (self.next_refs if next_obs else self.obs_refs)[key]
        return self.gather(refs[batch_indices, env_indices])

    def _frame(self, ref: int) -> np.ndarray:
        if ref >= 0:
            return self.next_frames.reshape(-1, *self.frame_shape)[ref]
        return self.episode_frames[-1 - ref]

    # ------------------------------------------------------------------ writing
    def add(self, pos: int, obs: Mapping[str, np.ndarray], next_obs: Mapping[str, np.ndarray]) -> list[tuple[int, int]]:
        """Store the frames of one transition per env at ring position ``pos``.

        :param pos: ring position written (the buffer's ``pos`` before it advances)
        :param obs: for each key, the ``(n_envs, *frame_shape)`` frames before the transition
        :param next_obs: for each key, the frames after it (terminal observation at an episode end)
        :return: ``(env, first_slot)`` of every ended episode that lost a frame to the episode ring
            wrapping (to be dropped by the caller; an episode in progress is flagged instead)
        """
        obs = {k: np.asarray(obs[k]).reshape(self.n_envs, *self.frame_shape) for k in self.keys}
        next_obs = {k: np.asarray(next_obs[k]).reshape(self.n_envs, *self.frame_shape) for k in self.keys}
        n_slots = self.buffer_size * self.n_envs
        for r, key in enumerate(self.ring_keys):
            self.next_frames[r, pos] = next_obs[key]
        self.slot_episode[pos] = self._episode
        lost: list[tuple[int, int]] = []
        prev = (pos - 1) % self.buffer_size
        for env in range(self.n_envs):
            if self._episode_steps[env] >= self.buffer_size:
                # The episode is longer than the ring and overwrites its own first slots.
                self._episode_lost[env] = True
            own = [r * n_slots + pos * self.n_envs + env for r in range(len(self.ring_keys))]
            for key, ref in zip(self.ring_keys, own, strict=False):
                self.next_refs[key][pos, env] = ref
            prev_next: dict[str, int] = {}
            prev_obs: list[int] = []
            if self._episode_steps[env] > 0:  # the previous slot is in the same episode
                prev_next = {k: int(self.next_refs[k][prev, env]) for k in self.keys}
                prev_obs = [int(self.obs_refs[k][prev, env]) for k in self.keys]
            new: list[int] = []  # entries written for this env in this call
            for key in self.keys:
                # Most likely equal first: obs_t is usually next_obs_{t-1}.
                first = [prev_next[key]] if key in prev_next else []
                cands = first + list(prev_next.values()) + prev_obs + own + new
                self.obs_refs[key][pos, env] = self._match_or_store(obs[key][env], cands, env, new, lost)
            for key in self.keys:
                if key in self.ring_keys:
                    continue
                # E.g. achieved_goal is this slot's observation frame, desired_goal the last one.
                first = [prev_next[key]] if key in prev_next else []
                cands = own + first + [int(self.obs_refs[key][pos, env])] + new + list(prev_next.values())
                self.next_refs[key][pos, env] = self._match_or_store(next_obs[key][env], cands, env, new, lost)
            self._episode_steps[env] += 1
        return lost

    def _match_or_store(self, frame: np.ndarray, cands: list[int], env: int, new: list[int], lost: list) -> int:
        episode = self._episode[env]
        for ref in cands:
            # An entry taken over by another episode is no candidate any more.
            if ref < 0 and self.entry_episode[-1 - ref] != episode:
                continue
            if np.array_equal(frame, self._frame(ref)):
                return ref
        i = self.entry_pos
        if self.growable and self._entry_is_live(i) and self.capacity < self.max_capacity:
            i = self._grow()
        self._evict(i, lost)
        self.episode_frames[i] = frame
        self.entry_env[i] = env
        self.entry_episode[i] = episode
        self.entry_start[i] = self._episode_start[env]
        self.entry_pos = (i + 1) % self.capacity
        self.n_episode_entries += 1
        new.append(-1 - i)
        return -1 - i

    def _entry_is_live(self, i: int) -> bool:
        """Whether entry ``i`` belongs to an episode that is in progress or still stored."""
        owner_env, owner = int(self.entry_env[i]), int(self.entry_episode[i])
        if owner < 0:
            return False
        if owner == self._episode[owner_env]:
            return True
        return bool(self.slot_episode[int(self.entry_start[i]), owner_env] == owner)

    def _grow(self) -> int:
        """Double the episode ring (up to ``max_capacity``); return the first new entry."""
        old = self.capacity
        new = min(2 * old, self.max_capacity)
        frames = np.zeros((new, *self.frame_shape), self.dtype)
        frames[:old] = self.episode_frames
        self.episode_frames = frames
        for name, fill in (("entry_env", -1), ("entry_episode", -1), ("entry_start", 0)):
            grown = np.full(new, fill, dtype=np.int64)
            grown[:old] = getattr(self, name)
            setattr(self, name, grown)
        self.capacity = new
        self.entry_pos = old
        return old

    def _evict(self, i: int, lost: list) -> None:
        owner_env, owner = int(self.entry_env[i]), int(self.entry_episode[i])
        if owner < 0:
            return
        if owner == self._episode[owner_env]:
            self._episode_lost[owner_env] = True
            return
        start = int(self.entry_start[i])
        # Ended episode still stored iff its first slot was not overwritten (writes are sequential).
        if self.slot_episode[start, owner_env] == owner and (owner_env, start) not in lost:
            lost.append((owner_env, start))

    def end_episode(self, env: int, next_start: int) -> None:
        """Close the current episode of ``env``; its next episode starts at slot ``next_start``.

        :param env: env index
        :param next_start: ring position of the next episode's first transition
        """
        self._episode[env] = self._next_episode
        self._next_episode += 1
        self._episode_start[env] = int(next_start)
        self._episode_steps[env] = 0
        self._episode_lost[env] = False

    def episode_lost(self, env: int) -> bool:
        """Whether the episode in progress in ``env`` lost a frame (drop it when it ends)."""
        return bool(self._episode_lost[env])

    # ------------------------------------------------------------------ statistics
    @property
    def nbytes(self) -> int:
        """Bytes of all arrays of the store (frames, references, bookkeeping)."""
        arrays = [self.next_frames, self.episode_frames, self.entry_env, self.entry_episode, self.entry_start]
        arrays += [self.slot_episode, *self.obs_refs.values(), *self.next_refs.values()]
        return int(sum(a.nbytes for a in arrays))

    @property
    def frames_per_transition(self) -> float:
        """Frame arrays allocated per transition slot: ring keys plus the episode ring's share."""
        n_slots = self.buffer_size * self.n_envs
        return (len(self.ring_keys) * n_slots + self.capacity) / n_slots


def pad_rows(array: np.ndarray, n: int, fill, axis: int = 0) -> np.ndarray:
    """``array`` extended along ``axis`` to ``n`` rows of ``fill`` (a new array; ``array`` if already ``n``)."""
    if array.shape[axis] == n:
        return array
    shape = list(array.shape)
    shape[axis] = n
    out = np.full(shape, fill, dtype=array.dtype)
    index = [slice(None)] * array.ndim
    index[axis] = slice(0, array.shape[axis])
    out[tuple(index)] = array
    return out
