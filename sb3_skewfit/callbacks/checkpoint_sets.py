"""SB3's ``CheckpointCallback`` writing complete checkpoint sets (the files and their markers:
:mod:`sb3_skewfit.checkpoint_files`)."""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

from stable_baselines3.common.callbacks import CheckpointCallback

from sb3_skewfit.checkpoint_files import complete_sets, marker_path, write_set


class SetCheckpointCallback(CheckpointCallback):
    """SB3's ``CheckpointCallback``, writing complete checkpoint sets (see the module text).

    :param vae_callback: the :class:`~sb3_skewfit.callbacks.VAETrainingCallback` whose VAE joins
        each set (its own periodic saving should be off)
    :param keep_last: complete sets kept; older ones are deleted after a new one is complete
        (None keeps all)
    """

    def __init__(self, *args: Any, vae_callback: Any = None, keep_last: int | None = None, **kwargs: Any):
        super().__init__(*args, **kwargs)
        self.vae_callback = vae_callback
        if keep_last is not None and int(keep_last) < 1:
            raise ValueError(f"keep_last must be None or >= 1, got {keep_last!r}")
        self.keep_last = None if keep_last is None else int(keep_last)

    def _on_training_start(self) -> None:
        super()._on_training_start()
        # A resumed run (``reset_num_timesteps=False``) keeps the fresh run's grid of saves: steps
        # are counted from 0, not from the resume (13,963 + 5,000 would save at 18,963, not 15,000).
        self.n_calls = self.model.num_timesteps // self.model.n_envs

    def _on_step(self) -> bool:
        if self.n_calls % self.save_freq == 0:
            self.save_set()
        return True

    def save_set(self) -> dict[str, str]:
        """Write the set of the current step, its marker last; prune old sets.

        :raises WriteFailed: a file could not be written for lack of room (the older sets are intact)
        """
        writes: list[tuple[str, str, Callable[[str], Any]]] = []
        buffer = getattr(self.model, "replay_buffer", None)
        if self.save_replay_buffer and buffer is not None:
            path = self._checkpoint_path("replay_buffer_", extension="pkl")
            writes.append(("replay_buffer", path, self.model.save_replay_buffer))  # type: ignore[attr-defined]
        if self.vae_callback is not None and getattr(self.vae_callback, "vae", None) is not None:
            path = os.path.join(self.save_path, f"{self.name_prefix}_{self.num_timesteps}_steps_vae.pt")
            writes.append(("vae", path, self.vae_callback.save))  # atomic (save_vae)
        vec_normalize = self.model.get_vec_normalize_env()
        if self.save_vecnormalize and vec_normalize is not None:
            writes.append(("vecnormalize", self._checkpoint_path("vecnormalize_", extension="pkl"), vec_normalize.save))
        writes.append(("model", self._checkpoint_path(extension="zip"), self.model.save))
        marker = marker_path(self.save_path, self.name_prefix, self.num_timesteps)
        files = write_set(self.save_path, writes, marker, lambda relative: relative)
        if self.verbose >= 2:
            print(f"Saved checkpoint set at {self.num_timesteps} steps to {self.save_path}")
        self._prune()
        return files

    def _prune(self) -> None:
        if self.keep_last is None:
            return
        for steps, files in complete_sets(self.save_path, self.name_prefix)[self.keep_last :]:
            marker = marker_path(self.save_path, self.name_prefix, steps)
            if os.path.exists(marker):
                os.remove(marker)  # first: a set without its marker is incomplete, never half-pruned
            for path in files.values():
                if os.path.exists(path):
                    os.remove(path)
