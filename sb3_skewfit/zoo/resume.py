"""Resuming from a checkpoint set or final save (:mod:`sb3_skewfit.checkpoint_files`):
which save ``-i PATH`` takes, the replay buffer that comes with it, and the removal of the
temporary files of a write that was killed."""

from __future__ import annotations

import os
import pickle
import re
import zipfile

from sb3_skewfit.checkpoint_files import MARKER_SUFFIX, complete_sets, final_save
from sb3_skewfit.zoo.config import CLIError


def replay_buffer_for(model_path: str) -> str | None:
    """The replay buffer a resume from ``model_path`` loads: a checkpoint's own
    ``<prefix>_replay_buffer_<N>_steps.pkl``, any other model's ``replay_buffer.pkl`` beside it;
    None where that file does not exist (a checkpoint never takes the run's final buffer)."""
    folder, name = os.path.split(model_path)
    match = re.fullmatch(r"(.+)_(\d+)_steps\.zip", name)
    if match is None:
        path = os.path.join(folder, "replay_buffer.pkl")
    else:
        path = os.path.join(folder, f"{match.group(1)}_replay_buffer_{match.group(2)}_steps.pkl")
    return path if os.path.isfile(path) else None


def set_is_readable(files: dict[str, str]) -> str | None:
    """None if every file of a set opens (zip archive, pickles, VAE); else what is wrong, in one line."""
    path = files["model"]
    try:
        with zipfile.ZipFile(path) as archive:
            if archive.testzip() is not None:
                return f"{path} has a corrupt member"
        for key in ("replay_buffer", "vecnormalize"):
            if key in files:
                path = files[key]
                with open(path, "rb") as f:
                    pickle.load(f)
        if "vae" in files:
            from sb3_skewfit.vae import load_vae

            path = files["vae"]
            load_vae(path)  # a one-line ValueError (naming the file) for a corrupt or truncated file
    except (OSError, zipfile.BadZipFile, pickle.UnpicklingError, EOFError, ValueError, AttributeError) as e:
        what = f"{type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}".rstrip(": ")
        return what if path in what else f"{os.path.basename(path)}: {what}"
    return None


def resolve_resume(path: str, prefix: str = "rl_model", final: bool = False) -> tuple[str, str]:
    """The model to resume from for ``-i PATH``, and a one-line account of the choice.

    ``PATH`` may be a run folder (its newest complete, readable checkpoint set; with ``final``, the
    final save too where it is newer), a checkpoint ``rl_model_N_steps.zip`` (that set if it is
    complete and readable, else the newest good set before it; taken as it is in a folder without
    any set marker), or any other model zip (taken as it is; with ``final``, checked with the
    replay buffer and VAE beside it, and replaced by the newest good set if they do not open).
    Raises ``ValueError`` in one line if there is nothing to resume from.
    """
    if os.path.isdir(path):
        return _newest_good(path, prefix, final, None, path)
    folder, name = os.path.split(path)
    folder = folder or "."
    if not os.path.isfile(path):
        raise ValueError(f"-i {path}: no such model file or run folder")
    if not name.endswith(".zip") or not zipfile.is_zipfile(path):
        what = "not a zip archive (corrupt or truncated)" if name.endswith(".zip") else "not a model (.zip) or a run folder"
        raise ValueError(f"-i {path}: {what}")
    match = re.fullmatch(rf"{re.escape(prefix)}_(\d+)_steps\.zip", name)
    if match is None:
        if not final:
            return path, f"resuming from {path}"
        return _resume_final(path, folder, prefix)
    if not any(n.endswith(MARKER_SUFFIX) for n in os.listdir(folder)):
        # Checkpoints written without sets (an older version, or copied by hand): as given.
        return path, f"resuming from {path} (no checkpoint-set markers in its folder: taken as it is)"
    return _newest_good(folder, prefix, False, int(match.group(1)), path)


def _newest_good(folder: str, prefix: str, final: bool, newest: int | None, path: str) -> tuple[str, str]:
    """The newest complete, readable save of ``folder`` (at or before ``newest`` steps)."""
    candidates = [(steps, files, f"the checkpoint set at {steps} steps") for steps, files in complete_sets(folder, prefix)]
    saved = final_save(folder) if final else None
    if saved is not None:
        candidates.append((saved[0], saved[1], f"the final save at {saved[0]} steps"))
    candidates.sort(key=lambda item: (-item[0], not item[2].startswith("the checkpoint")))  # a set first on a tie
    skipped: list[str] = []
    for steps, files, what in candidates:
        if newest is not None and steps > newest:
            continue
        problem = set_is_readable(files)
        if problem is None:
            note = f"resuming from {what} ({files['model']})"
            if skipped:
                note += "; skipped " + "; ".join(skipped)
            elif newest is not None and steps != newest:
                note += f"; the set at {newest} steps is incomplete"
            elif final and saved is None and _unmarked_final(folder, prefix):
                note += f"; the final save ({_unmarked_final(folder, prefix)}) is incomplete"
            return files["model"], note
        skipped.append(f"{what.replace('the checkpoint set', 'the set')} ({problem})")
    where = folder if newest is None else f"{folder} at or before {newest} steps"
    detail = f": {'; '.join(skipped)}" if skipped else ""
    raise ValueError(f"-i {path}: no complete checkpoint set in {where}{detail}")


def _unmarked_final(folder: str, prefix: str) -> str | None:
    """A final model zip in ``folder`` (not a checkpoint, not ``best_model.zip``), by name, or None."""
    for name in sorted(os.listdir(folder)):
        if name.endswith(".zip") and name != "best_model.zip" and not re.fullmatch(r".+_\d+_steps\.zip", name):
            return name
    return None


def _resume_final(path: str, folder: str, prefix: str) -> tuple[str, str]:
    """``-i <run>/<ENV>.zip``: the final save if it is complete and readable, else the newest good set."""
    saved = final_save(folder)
    if saved is not None and os.path.abspath(saved[1]["model"]) == os.path.abspath(path):
        files, what = saved[1], f"the final save at {saved[0]} steps"
    else:
        # No marker (an older version, or killed before it): the files beside it, if they open.
        files, what = {"model": path}, path
        for key, name in (("replay_buffer", "replay_buffer.pkl"), ("vae", "vae.pt")):
            if os.path.isfile(os.path.join(folder, name)):
                files[key] = os.path.join(folder, name)
    problem = set_is_readable(files)
    if problem is None:
        return path, f"resuming from {what} ({path})" if what != path else f"resuming from {path}"
    try:
        model, note = _newest_good(folder, prefix, False, None, path)
    except ValueError:
        raise ValueError(f"-i {path}: {problem}, and no complete checkpoint set in {folder} to resume from instead") from None
    return model, f"{note}; {path} is unusable ({problem})"


def remove_leftovers(folder: str) -> list[tuple[str, int]]:
    """Delete the temporary files of killed writes in ``folder`` and its subfolders one level down
    (``*.partial.<pid>.*`` of :func:`atomic_write`, ``.*.tmp`` of :func:`~sb3_skewfit.vae.save_vae`),
    except those of a process that is still running here; return ``(path, size)`` of each removed."""
    removed = []
    folders = [folder] + [e.path for e in os.scandir(folder) if e.is_dir()] if os.path.isdir(folder) else []
    for where in folders:
        for entry in os.scandir(where):
            match = re.search(r"\.partial(?:\.(\d+))?(?:\.|$)", entry.name)
            if not entry.is_file() or (match is None and not entry.name.endswith(".tmp")):
                continue
            pid = int(match.group(1)) if match and match.group(1) else None
            if pid is not None and process_alive(pid):
                continue
            try:
                size = entry.stat().st_size
                os.remove(entry.path)
            except OSError:
                continue
            removed.append((entry.path, size))
    return removed


def process_alive(pid: int) -> bool:
    """Whether process ``pid`` runs on this host (a zombie, killed but not yet reaped, does not)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return True


def resume_from(path: str) -> str:
    """``-i PATH``: the model to resume from (the newest complete save of a run folder, final or
    checkpoint set), after removing the leftovers of killed writes in its folder; one line says
    which it took, one more if no replay buffer comes with it."""
    folder = path if os.path.isdir(path) else os.path.dirname(path) or "."
    removed = remove_leftovers(folder)
    if removed:
        size = sum(n for _, n in removed) / 1e6
        files = f"{len(removed)} temporary file{'s' if len(removed) > 1 else ''}"
        print(f"removed {files} of an interrupted write ({size:.1f} MB) in {folder}")
    try:
        model_path, note = resolve_resume(path, final=True)
    except ValueError as e:
        raise CLIError(str(e)) from None
    print(note)
    if replay_buffer_for(model_path) is None:
        print(
            f"no replay buffer saved with {model_path} (--save-replay-buffer keeps one): "
            "the step count restarts at 0, with learning_starts random steps first"
        )
    return model_path
