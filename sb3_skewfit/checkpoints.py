"""Checkpoint sets: every file of one step written atomically, a completion marker, and resume
from the newest complete set.

A checkpoint at step N is a *set*: ``rl_model_N_steps.zip`` (the model), with
``rl_model_replay_buffer_N_steps.pkl`` (``--save-replay-buffer``), ``rl_model_N_steps_vae.pt``
(the VAE with its optimizer and schedule position) and ``rl_model_vecnormalize_N_steps.pkl`` where
they apply, and last ``rl_model_N_steps.complete``, which lists them. Each file is written under a
temporary name and renamed into place, so a process killed at any moment leaves either the old
state or the complete new file, never a truncated one; a set without its marker is incomplete and
is never resumed from.

:class:`SetCheckpointCallback` writes the sets (SB3's ``CheckpointCallback`` arguments, plus
``keep_last``); :func:`resolve_resume` picks the set to resume from.
"""

from __future__ import annotations

import json
import os
import pickle
import re
import zipfile
from collections.abc import Callable
from typing import Any

from stable_baselines3.common.callbacks import CheckpointCallback

MARKER_SUFFIX = ".complete"


def atomic_write(path: str, write: Callable[[str], Any]) -> None:
    """Run ``write(tmp)`` to a temporary file beside ``path``, then rename it to ``path``.

    The temporary name keeps ``path``'s extension (SB3 appends ``.zip`` / ``.pkl`` to names
    without one). Nothing is left at ``path`` if ``write`` fails or the process dies.
    """
    stem, ext = os.path.splitext(path)
    tmp = f"{stem}.partial{ext}"
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def _marker(folder: str, prefix: str, steps: int) -> str:
    return os.path.join(folder, f"{prefix}_{steps}_steps{MARKER_SUFFIX}")


def complete_sets(folder: str, prefix: str = "rl_model") -> list[tuple[int, dict[str, str]]]:
    """``(steps, files)`` of every complete checkpoint set in ``folder``, newest first; ``files``
    maps ``model`` / ``replay_buffer`` / ``vae`` / ``vecnormalize`` to paths that exist."""
    pattern = re.compile(rf"{re.escape(prefix)}_(\d+)_steps{re.escape(MARKER_SUFFIX)}")
    found = []
    for name in os.listdir(folder) if os.path.isdir(folder) else []:
        match = pattern.fullmatch(name)
        if match is None:
            continue
        try:
            with open(os.path.join(folder, name)) as f:
                files = {k: os.path.join(folder, v) for k, v in json.load(f).items()}
        except (OSError, ValueError, AttributeError):
            continue
        if all(os.path.isfile(p) for p in files.values()) and "model" in files:
            found.append((int(match.group(1)), files))
    return sorted(found, key=lambda item: -item[0])


def set_is_readable(files: dict[str, str]) -> str | None:
    """None if every file of a set opens (zip archive, pickles); else what is wrong, in one line."""
    try:
        with zipfile.ZipFile(files["model"]) as archive:
            if archive.testzip() is not None:
                return f"{files['model']} has a corrupt member"
        for key in ("replay_buffer", "vecnormalize"):
            if key in files:
                with open(files[key], "rb") as f:
                    pickle.load(f)
        if "vae" in files:
            from sb3_skewfit.vae import load_vae

            load_vae(files["vae"])  # a one-line ValueError for a corrupt or truncated file
    except (OSError, zipfile.BadZipFile, pickle.UnpicklingError, EOFError, ValueError, AttributeError) as e:
        return f"{type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}".rstrip(": ")
    return None


def resolve_resume(path: str, prefix: str = "rl_model") -> tuple[str, str]:
    """The model to resume from for ``-i PATH``, and a one-line account of the choice.

    ``PATH`` may be a run folder (the newest complete, readable checkpoint set in it), a checkpoint
    ``rl_model_N_steps.zip`` (that set if it is complete and readable, else the newest good set
    before it; taken as it is in a folder without any set marker), or any other model zip (taken
    as it is). Raises ``ValueError`` in one line if
    there is nothing to resume from.
    """
    if os.path.isdir(path):
        folder, newest = path, None
    else:
        folder, name = os.path.split(path)
        match = re.fullmatch(rf"{re.escape(prefix)}_(\d+)_steps\.zip", name)
        if match is None:
            if not os.path.isfile(path):
                raise ValueError(f"-i {path}: no such model file")
            return path, f"resuming from {path}"
        newest = int(match.group(1))
        if not any(n.endswith(MARKER_SUFFIX) for n in os.listdir(folder or ".")):
            # Checkpoints written without sets (an older version, or copied by hand): as given.
            if not os.path.isfile(path):
                raise ValueError(f"-i {path}: no such model file")
            return path, f"resuming from {path} (no checkpoint-set markers in its folder: taken as it is)"
    skipped: list[str] = []
    for steps, files in complete_sets(folder or ".", prefix):
        if newest is not None and steps > newest:
            continue
        problem = set_is_readable(files)
        if problem is None:
            note = f"resuming from the checkpoint set at {steps} steps ({files['model']})"
            if skipped:
                note += "; skipped " + "; ".join(skipped)
            elif newest is not None and steps != newest:
                note += f"; the set at {newest} steps is incomplete"
            return files["model"], note
        skipped.append(f"the set at {steps} steps ({problem})")
    where = path if os.path.isdir(path) else f"{folder or '.'} at or before {newest} steps"
    detail = f": {'; '.join(skipped)}" if skipped else ""
    raise ValueError(f"-i {path}: no complete checkpoint set in {where}{detail}")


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

    def _on_step(self) -> bool:
        if self.n_calls % self.save_freq == 0:
            self.save_set()
        return True

    def save_set(self) -> dict[str, str]:
        """Write the set of the current step, its marker last; prune old sets."""
        files: dict[str, str] = {}
        buffer = getattr(self.model, "replay_buffer", None)
        if self.save_replay_buffer and buffer is not None:
            files["replay_buffer"] = self._checkpoint_path("replay_buffer_", extension="pkl")
            atomic_write(files["replay_buffer"], self.model.save_replay_buffer)  # type: ignore[attr-defined]
        if self.vae_callback is not None and getattr(self.vae_callback, "vae", None) is not None:
            files["vae"] = os.path.join(self.save_path, f"{self.name_prefix}_{self.num_timesteps}_steps_vae.pt")
            self.vae_callback.save(files["vae"])  # atomic (save_vae)
        vec_normalize = self.model.get_vec_normalize_env()
        if self.save_vecnormalize and vec_normalize is not None:
            files["vecnormalize"] = self._checkpoint_path("vecnormalize_", extension="pkl")
            atomic_write(files["vecnormalize"], vec_normalize.save)
        files["model"] = self._checkpoint_path(extension="zip")
        atomic_write(files["model"], self.model.save)
        marker = _marker(self.save_path, self.name_prefix, self.num_timesteps)
        atomic_write(marker, lambda tmp: _write_json(tmp, {k: os.path.basename(v) for k, v in files.items()}))
        if self.verbose >= 2:
            print(f"Saved checkpoint set at {self.num_timesteps} steps to {self.save_path}")
        self._prune()
        return files

    def _prune(self) -> None:
        if self.keep_last is None:
            return
        for _, files in complete_sets(self.save_path, self.name_prefix)[self.keep_last :]:
            steps = re.search(r"_(\d+)_steps", os.path.basename(files["model"]))
            marker = _marker(self.save_path, self.name_prefix, int(steps.group(1))) if steps else None
            if marker is not None and os.path.exists(marker):
                os.remove(marker)  # first: a set without its marker is incomplete, never half-pruned
            for path in files.values():
                if os.path.exists(path):
                    os.remove(path)


def _write_json(path: str, data: dict) -> None:
    with open(path, "w") as f:
        json.dump(data, f)
