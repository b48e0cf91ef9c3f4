"""VAE checkpoints: :func:`save_vae`, :func:`load_vae`, and :func:`find_vae_checkpoint`, the VAE
saved beside a model.

A checkpoint holds only plain data and tensors (the class name, :meth:`~sb3_skewfit.vae.VAE.config`,
the state dict, the optimizer state and extra plain data), so it loads with
``torch.load(weights_only=True)``.
"""

from __future__ import annotations

import os
import re
import tempfile
from typing import Any, Literal, overload

import torch

from sb3_skewfit.vae.base import _VAE_CLASSES, VAE, build_vae

#: Value of the ``"format"`` key of a checkpoint written by :func:`save_vae`.
CHECKPOINT_FORMAT = "sb3_skewfit.vae/1"

# Exact types: subclasses such as np.float64 (a float) are refused by weights_only loading.
_PLAIN_SCALARS = (type(None), bool, int, float, str)


def _check_plain(obj: Any, where: str) -> None:
    """Raise TypeError for anything ``torch.load(weights_only=True)`` would refuse."""
    if type(obj) in _PLAIN_SCALARS or isinstance(obj, torch.Tensor):
        return
    if isinstance(obj, dict):
        for key, value in obj.items():
            if not isinstance(key, (str, int)):
                raise TypeError(f"{where}: keys must be str or int, got {type(key).__name__}")
            _check_plain(value, f"{where}[{key!r}]")
        return
    if isinstance(obj, (list, tuple)):
        for i, value in enumerate(obj):
            _check_plain(value, f"{where}[{i}]")
        return
    raise TypeError(
        f"{where} is a {type(obj).__name__}; a VAE checkpoint holds only None, bool, int, float, "
        "str, tensors, lists, tuples and dicts (so it loads with weights_only=True)"
    )


def save_vae(
    path: str | os.PathLike, model: VAE, optimizer: torch.optim.Optimizer | None = None, extra: dict[str, Any] | None = None
) -> None:
    """
    Save a VAE, its optimizer state and extra plain data to one file.

    The file is written next to ``path`` under a temporary name (``.<name>.partial.<pid>.*.tmp``)
    and then renamed over it, so an interrupted save never leaves a half-written file in place of a
    good one.

    :param path: file to write; missing parent folders are created
    :param model: the VAE
    :param optimizer: optimizer whose state to save, or None
    :param extra: plain data to store with the model (ints, floats, strings, tensors, lists,
        tuples, dicts), e.g. training counters
    """
    if not isinstance(model, VAE):
        raise TypeError(f"model must be a sb3_skewfit VAE, got {type(model).__name__}")
    checkpoint = {
        "format": CHECKPOINT_FORMAT,
        "class": type(model).__name__,
        "config": model.config(),
        "state_dict": dict(model.state_dict()),
        "optimizer": None if optimizer is None else optimizer.state_dict(),
        "extra": extra,
    }
    # Checked before writing: a checkpoint that weights_only loading refuses is useless.
    _check_plain(checkpoint, "checkpoint")

    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    fd, tmp_path = tempfile.mkstemp(dir=folder, prefix=f".{os.path.basename(path)}.partial.{os.getpid()}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            torch.save(checkpoint, f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp_path, path)
    except BaseException:
        if os.path.exists(tmp_path):
            os.remove(tmp_path)
        raise


def _one_line(error: BaseException) -> str:
    # torch's messages can span many lines and carry terminal colour codes.
    lines = re.sub(r"\x1b\[[0-9;]*m", "", str(error)).strip().splitlines()
    return f"{type(error).__name__}: {lines[0] if lines else ''}".rstrip(": ")


def load_vae(path: str | os.PathLike, device: torch.device | str = "cpu") -> tuple[VAE, dict[str, Any]]:
    """
    Load a file written by :func:`save_vae` (with ``torch.load(weights_only=True)``).

    :param path: the checkpoint file
    :param device: device to put the model (and the loaded tensors) on
    :return: (model, checkpoint dict with keys ``format``, ``class``, ``config``,
        ``state_dict``, ``optimizer`` (an optimizer state dict or None) and ``extra``)
    """
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise FileNotFoundError(f"VAE checkpoint {path} does not exist")
    try:
        checkpoint = torch.load(path, map_location=device, weights_only=True)
    except Exception as e:
        raise ValueError(f"{path} is not a sb3_skewfit VAE checkpoint (corrupt or truncated): {_one_line(e)}") from e
    found = checkpoint.get("format") if isinstance(checkpoint, dict) else type(checkpoint).__name__
    if found != CHECKPOINT_FORMAT:
        raise ValueError(f"{path} is not a sb3_skewfit VAE checkpoint: format {found!r}, expected " f"{CHECKPOINT_FORMAT!r}")
    missing = [k for k in ("class", "config", "state_dict") if k not in checkpoint]
    if missing:
        raise ValueError(f"{path} is an incomplete sb3_skewfit VAE checkpoint: no {missing}")
    class_name = checkpoint["class"]
    if class_name not in _VAE_CLASSES:
        raise ValueError(f"{path} holds an unknown VAE class {class_name!r}, known: " f"{', '.join(sorted(_VAE_CLASSES))}")
    try:
        model = build_vae(class_name, checkpoint["config"])
        model.load_state_dict(checkpoint["state_dict"])
    except (TypeError, ValueError, RuntimeError) as e:
        raise ValueError(f"{path}: cannot rebuild {class_name} from it: {_one_line(e)}") from e
    return model.to(device), checkpoint


@overload
def find_vae_checkpoint(model_path: str, *, required: Literal[True] = ...) -> str: ...


@overload
def find_vae_checkpoint(model_path: str, *, required: bool) -> str | None: ...


def find_vae_checkpoint(model_path: str, *, required: bool = True) -> str | None:
    """
    The VAE saved with a model: ``<model>_vae.pt`` beside it (e.g. ``rl_model_<steps>_steps_vae.pt``
    beside a checkpoint), else the run's ``vae.pt`` in the model's folder.

    :param model_path: the model zip
    :param required: raise a FileNotFoundError when there is none; ``False``: return None instead
    :return: the VAE checkpoint's path (None where there is none and ``required`` is False)
    """
    stem = model_path[:-4] if model_path.endswith(".zip") else model_path
    for candidate in (stem + "_vae.pt", os.path.join(os.path.dirname(model_path), "vae.pt")):
        if os.path.isfile(candidate):
            return candidate
    if required:
        raise FileNotFoundError(f"no VAE checkpoint (vae.pt or <model>_vae.pt) beside {model_path}: the policy needs its VAE")
    return None
