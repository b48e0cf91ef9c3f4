"""Checkpoint sets and final saves on disk: every file written atomically, a completion marker last,
and the complete saves of a folder listed.

A checkpoint at step N is a *set*: ``rl_model_N_steps.zip`` (the model), with
``rl_model_replay_buffer_N_steps.pkl`` (``--save-replay-buffer``), ``rl_model_N_steps_vae.pt``
(the VAE with its optimizer and schedule position) and ``rl_model_vecnormalize_N_steps.pkl`` where
they apply, and last ``rl_model_N_steps.complete``, which lists them. Each file is written under a
temporary name and renamed into place, so a process killed at any moment leaves either the old
state or the complete new file, never a truncated one; a set without its marker is incomplete and
is never resumed from.

The save at the end of a run (and after SIGTERM / Ctrl-C) follows the same rules: ``replay_buffer.pkl``,
``vae.pt``, ``<ENV>/vecnormalize.pkl`` and ``<ENV>.zip``, each atomic, then ``<ENV>.complete``, which
lists them with the step count (:func:`final_save`).

:func:`write_set` writes any set (:class:`~sb3_skewfit.callbacks.checkpoint_sets.SetCheckpointCallback`
the periodic ones) and :func:`complete_sets` / :func:`final_save` list the complete ones;
resuming from them is :mod:`sb3_skewfit.zoo.resume`'s. A write that fails for lack of space
(ENOSPC, EFBIG, EDQUOT) raises :class:`WriteFailed`, whose one-line message names the file and the
last complete save, which is intact.

Nothing here imports torch or SB3: the sweep runner and the CLI's checks of ``-i`` read saves
without them.
"""

from __future__ import annotations

import errno
import json
import os
import re
from collections.abc import Callable, Iterable
from typing import Any

MARKER_SUFFIX = ".complete"
#: errno values of a write that failed for lack of room: disk full, file too large, quota exceeded.
NO_ROOM = (errno.ENOSPC, errno.EFBIG, errno.EDQUOT)


def atomic_write(path: str, write: Callable[[str], Any]) -> None:
    """Run ``write(tmp)`` to a temporary file beside ``path``, then rename it to ``path``.

    The temporary name, ``<stem>.partial.<pid><ext>``, keeps ``path``'s extension (SB3 appends
    ``.zip`` / ``.pkl`` to names without one) and names the writing process (see
    :func:`remove_leftovers`). Nothing is left at ``path`` if ``write`` fails or the process dies.
    """
    stem, ext = os.path.splitext(path)
    tmp = f"{stem}.partial.{os.getpid()}{ext}"
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def marker_path(folder: str, prefix: str, steps: int) -> str:
    return os.path.join(folder, f"{prefix}_{steps}_steps{MARKER_SUFFIX}")


# A checkpoint set's marker, whatever its prefix; any other ``*.complete`` is a final save's.
_SET_MARKER = re.compile(rf".+_\d+_steps{re.escape(MARKER_SUFFIX)}")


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
        except (OSError, ValueError, AttributeError, TypeError):
            continue
        if all(os.path.isfile(p) for p in files.values()) and "model" in files:
            found.append((int(match.group(1)), files))
    return sorted(found, key=lambda item: -item[0])


def final_save(folder: str) -> tuple[int, dict[str, str]] | None:
    """``(steps, files)`` of the complete final save in a run folder (its ``<ENV>.complete`` marker,
    whose files all exist), or None."""
    for name in sorted(os.listdir(folder)) if os.path.isdir(folder) else []:
        if not name.endswith(MARKER_SUFFIX) or _SET_MARKER.fullmatch(name):
            continue
        try:
            with open(os.path.join(folder, name)) as f:
                data = json.load(f)
            steps = int(data["num_timesteps"])
            files = {k: os.path.join(folder, v) for k, v in data["files"].items()}
        except (OSError, ValueError, KeyError, TypeError, AttributeError):
            continue
        if "model" in files and all(os.path.isfile(p) for p in files.values()):
            return steps, files
    return None


def newest_complete(folder: str, prefix: str = "rl_model") -> tuple[int, str, str] | None:
    """``(steps, model, description)`` of the newest complete save in ``folder`` (a checkpoint set
    or the final save; a set on a tie), unread; None if there is none."""
    found = [(steps, files["model"], f"the checkpoint set at {steps} steps") for steps, files in complete_sets(folder, prefix)]
    final = final_save(folder)
    if final is not None:
        found.append((final[0], final[1]["model"], f"the final save at {final[0]} steps"))
    return max(found, key=lambda item: (item[0], item[2].startswith("the checkpoint")), default=None)


def intact_note(folder: str) -> str:
    """Which complete save of ``folder`` a failed write left as it was, in words."""
    newest = newest_complete(folder)
    if newest is None:
        return f"no save in {folder} was complete yet, and none was overwritten"
    _, model, what = newest
    return f"the last complete save, {what} ({model}), is intact"


class WriteFailed(Exception):
    """A file of a save could not be written for lack of room (:data:`NO_ROOM`); the message says
    which file and which complete save is intact, in one line."""

    def __init__(self, path: str, cause: OSError, folder: str):
        self.path, self.cause, self.folder = path, cause, folder
        reason = cause.strerror or errno.errorcode.get(cause.errno or 0, str(cause))
        super().__init__(f"could not write {path} ({reason}); {intact_note(folder)}")


def no_room_error(error: BaseException | None) -> OSError | None:
    """The OSError for lack of room (:data:`NO_ROOM`) in ``error`` or the exceptions it was raised
    from (torch reports a failed write as a RuntimeError raised while handling it), or None."""
    seen: set[int] = set()
    while error is not None and id(error) not in seen:
        seen.add(id(error))
        if isinstance(error, OSError) and error.errno in NO_ROOM:
            return error
        for code in NO_ROOM:  # a message that only names it (a C++ writer's)
            if not isinstance(error, OSError) and os.strerror(code) in str(error):
                return OSError(code, os.strerror(code))
        error = error.__cause__ or error.__context__
    return None


def write_set(
    folder: str,
    writes: Iterable[tuple[str, str, Callable[[str], Any]]],
    marker: str,
    marker_content: Callable[[dict[str, str]], dict[str, Any]],
    writes_itself: tuple[str, ...] = ("vae",),
) -> dict[str, str]:
    """Write the files of one save, then its marker; return ``{key: path}`` of the files.

    :param writes: ``(key, path, write)``, written in order: ``write(tmp)`` through
        :func:`atomic_write`, or ``write(path)`` for the keys in ``writes_itself`` (their writer
        is atomic on its own, as :func:`~sb3_skewfit.vae.save_vae` is)
    :param marker: the marker file, written last
    :param marker_content: the marker's JSON from ``{key: path relative to folder}``
    :raises WriteFailed: a write failed for lack of room (the file is left as it was)
    """
    files: dict[str, str] = {}
    path = marker
    try:
        for key, path, write in writes:
            if key in writes_itself:
                write(path)
            else:
                atomic_write(path, write)
            files[key] = path
        path = marker
        content = marker_content({k: os.path.relpath(v, folder) for k, v in files.items()})
        atomic_write(marker, lambda tmp: _write_json(tmp, content))
    except Exception as e:
        cause = no_room_error(e)
        if cause is None:
            raise
        raise WriteFailed(path, cause, folder) from e
    return files


def _write_json(path: str, data: dict) -> None:
    with open(path, "w") as f:
        json.dump(data, f)
