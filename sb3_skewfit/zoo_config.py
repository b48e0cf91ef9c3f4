"""The bundled zoo configs: where they are, their ``ID#variant`` entries, ``_inherit`` / ``_overrides``
and ``-params NAME.KEYWORD:VALUE``."""

from __future__ import annotations

import difflib
import os
from importlib import resources
from typing import Any


class CLIError(Exception):
    """A user error: printed as one line, exit status 2."""


def config_dir() -> str:
    """The folder of the bundled zoo configs: inside the installed package, or the source tree's
    top-level ``zoo_configs/`` when the package is imported from a checkout."""
    try:
        return str(resources.files("sb3_skewfit.zoo_configs"))
    except ModuleNotFoundError:
        return os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "zoo_configs")


def default_config(algo: str) -> str:
    path = os.path.join(config_dir(), f"{algo}.yml")
    if not os.path.isfile(path):
        available = sorted(f[:-4] for f in os.listdir(config_dir()) if f.endswith(".yml"))
        raise CLIError(f"no bundled config for --algo {algo!r}: bundled configs exist for {available} (or pass -conf FILE)")
    return path


def check_algo(algo: str) -> None:
    from rl_zoo3 import ALGOS

    if algo not in ALGOS:
        raise CLIError(f"unknown --algo {algo!r}: use one of {sorted(ALGOS)}")


def check_env_id(env_id: str) -> None:
    import gymnasium as gym

    import sb3_skewfit.envs  # noqa: F401  (registers the SkewFit/ envs)

    if env_id not in gym.envs.registry:
        close = difflib.get_close_matches(env_id, list(gym.envs.registry), n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise CLIError(f"unknown --env {env_id!r}: not a registered gymnasium env id{hint}")


def load_config(path: str, _seen: tuple[str, ...] = ()) -> dict[str, Any]:
    """The entries of a zoo config file.

    A file may build on another: ``_inherit: sac.yml`` (a path relative to the file) takes every
    entry of that file, ``_overrides: {key: value, ...}`` is merged into each inherited entry, and
    the file's own entries are added or replace inherited ones.
    """
    import yaml

    path = os.path.abspath(path)
    if path in _seen:
        raise CLIError(f"config {path} inherits from itself (through {' -> '.join(_seen)})")
    try:
        with open(path) as f:
            entries = yaml.safe_load(f) or {}
    except (OSError, yaml.YAMLError) as e:
        raise CLIError(f"cannot read config {path}: {str(e).splitlines()[0]}") from None
    if not isinstance(entries, dict):
        raise CLIError(f"config {path} must be a mapping of env ids to hyperparameters")
    base = entries.pop("_inherit", None)
    overrides = entries.pop("_overrides", None) or {}
    if not isinstance(overrides, dict):
        raise CLIError(f"_overrides in {path} must be a mapping, got {overrides!r}")
    if base is None:
        return entries
    inherited = load_config(os.path.join(os.path.dirname(path), str(base)), (*_seen, path))
    merged = {key: {**entry, **overrides} for key, entry in inherited.items()}
    merged.update(entries)
    return merged


def variant_key(env_id: str, variant: str | None) -> str:
    return env_id if not variant else f"{env_id}#{variant}"


def config_entries(config: dict[str, Any], env_id: str) -> list[str]:
    return sorted(k.split("#", 1)[1] for k in config if k.startswith(env_id + "#"))


def apply_dotted_params(entry: dict[str, Any], dotted: dict[str, Any], where: str) -> dict[str, Any]:
    """``{"replay_buffer_kwargs.alpha": -0.5}`` sets one keyword of a dict-valued config entry.

    The entry may hold the dict as a mapping or as the zoo's Python string (``"dict(alpha=-1.0, ...)"``,
    evaluated later by rl_zoo3); a string becomes ``"dict(<original>, **{'alpha': -0.5})"``.
    """
    entry = dict(entry)
    for dotted_key, value in dotted.items():
        name, _, keyword = dotted_key.partition(".")
        if not keyword or "." in keyword or not keyword.isidentifier():
            raise CLIError(f"-params {dotted_key}: use NAME.KEYWORD:VALUE with one dot (e.g. replay_buffer_kwargs.alpha:-0.5)")
        current = entry.get(name)
        if current is None:
            entry[name] = {keyword: value}
        elif isinstance(current, dict):
            entry[name] = {**current, keyword: value}
        elif isinstance(current, str) and current.strip().startswith("dict("):
            entry[name] = f"dict({current.strip()}, **{{{keyword!r}: {value!r}}})"
        else:
            raise CLIError(
                f"-params {dotted_key}: {name} of {where} is {current!r}, not a dict: set all of it with -params {name}:..."
            )
    return entry
