"""The bundled zoo configs: where they are, their ``ID#variant`` entries, ``_inherit`` / ``_overrides``
and ``-params NAME.KEYWORD:VALUE``, and the resolution of one entry into an ordinary rl_zoo3 config
(a python config module, read by ``python -m rl_zoo3.train -conf <file>``)."""

from __future__ import annotations

import argparse
import ast
import difflib
import os
import pprint
import re
from dataclasses import dataclass, field
from importlib import resources
from typing import Any


class CLIError(Exception):
    """A user error: printed as one line, exit status 2."""


class OneLineParser(argparse.ArgumentParser):
    """argparse's parser, whose usage errors (``-n abc``) are CLIErrors: one line, not usage + error."""

    def error(self, message: str):  # type: ignore[override]
        raise CLIError(message)


def config_dir() -> str:
    """The folder of the bundled zoo configs: the source tree's top-level ``zoo_configs/`` when the
    package is imported from a checkout, else the one inside the installed package."""
    package = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))  # sb3_skewfit/
    checkout = os.path.join(os.path.dirname(package), "zoo_configs")
    if os.path.isfile(os.path.join(checkout, "sac.yml")):
        return checkout
    return str(resources.files("sb3_skewfit.zoo_configs"))


def default_config(algo: str) -> str:
    path = os.path.join(config_dir(), f"{algo}.yml")
    if not os.path.isfile(path):
        available = sorted(f[:-4] for f in os.listdir(config_dir()) if f.endswith(".yml"))
        raise CLIError(f"no bundled config for --algo {algo!r}: bundled configs exist for {available} (or pass -conf FILE)")
    return path


#: The algorithms the package trains: off-policy ones, whose replay buffer Skew-Fit weights.
SUPPORTED_ALGOS = ("sac", "td3", "tqc")


def check_algo(algo: str) -> None:
    if algo in SUPPORTED_ALGOS:
        return
    from rl_zoo3 import ALGOS

    if algo not in ALGOS:
        raise CLIError(f"unknown --algo {algo!r}: use one of {list(SUPPORTED_ALGOS)}")
    if algo not in SUPPORTED_ALGOS:
        raise CLIError(
            f"--algo {algo}: this package trains SAC / TD3 / TQC (off-policy, with a Skew-Fit replay buffer): "
            f"use --algo {' / '.join(SUPPORTED_ALGOS)}"
        )


def plain_text(text: str | None) -> str:
    """A docstring without its reStructuredText markup (roles, double backticks, ``::``), for --help."""
    text = re.sub(r":\w+:`~?(?:[\w.]+\.)?(\w+)`", r"\1", text or "")
    return text.replace("``", "").replace("::\n", ":\n")


def int_flag(argv: list[str], name: str, minimum: int, meaning: str) -> int | None:
    """The value of ``name N`` / ``name=N`` in ``argv`` (the last one given), None if absent;
    a CLIError unless it is an integer >= ``minimum``."""
    values = [argv[i + 1] for i, a in enumerate(argv[:-1]) if a == name]
    values += [a.split("=", 1)[1] for a in argv if a.startswith(name + "=")]
    if not values and name in argv:
        raise CLIError(f"{name} needs a value ({meaning})")
    if not values:
        return None
    try:
        value = int(values[-1])
    except ValueError:
        value = None
    if value is None or value < minimum:
        raise CLIError(f"{name} must be an integer >= {minimum} ({meaning}), got {values[-1]!r}")
    return value


def check_writable_folder(path: str, flag: str) -> None:
    """A CLIError unless ``path`` is a folder, or can be made one, that this process may write in."""
    probe = os.path.abspath(path)
    while not os.path.exists(probe):
        probe = os.path.dirname(probe)
    if not os.path.isdir(probe):
        where = "is a file" if probe == os.path.abspath(path) else f"is inside a file ({probe})"
        raise CLIError(f"{flag} {path} {where}, not a folder")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise CLIError(f"{flag} {path}: {probe} is read-only for this user (permission denied)")


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


# name -> (check, what it must be), for the hyperparameters whose bad values fail late or silently.
_HYPERPARAM_CHECKS: dict[str, tuple[Any, str]] = {
    "buffer_size": (lambda v: _is_int(v) and v >= 1, "an integer >= 1 (transitions kept)"),
    "batch_size": (lambda v: _is_int(v) and v >= 1, "an integer >= 1"),
    "learning_starts": (lambda v: _is_int(v) and v >= 0, "an integer >= 0 (random steps first)"),
    "gradient_steps": (lambda v: _is_int(v) and (v >= 1 or v == -1), "an integer >= 1, or -1 (as many as env steps)"),
    "train_freq": (
        lambda v: (_is_int(v) and v >= 1)
        or (isinstance(v, (list, tuple)) and len(v) == 2 and _is_int(v[0]) and v[0] >= 1 and v[1] in ("step", "episode")),
        "an integer >= 1 or (N, 'step' / 'episode')",
    ),
    "gamma": (lambda v: _number(v) and 0 <= v <= 1, "a number in [0, 1]"),
    "tau": (lambda v: _number(v) and 0 < v <= 1, "a number in (0, 1]"),
    "learning_rate": (lambda v: not _number(v) or v > 0, "> 0"),
    "n_envs": (lambda v: _is_int(v) and v >= 1, "an integer >= 1"),
}


def check_hyperparams(hyperparams: dict[str, Any], where: str) -> None:
    """A one-line CLIError for a hyperparameter value that would fail only once training runs
    (``buffer_size:-1``) or be ignored; values given as strings (schedules, expressions) are left
    to rl_zoo3."""
    for name, (ok, what) in _HYPERPARAM_CHECKS.items():
        value = hyperparams.get(name)
        if value is None or isinstance(value, str) or callable(value):
            continue
        if not ok(value):
            raise CLIError(f"{name} must be {what}, got {value!r} ({where})")


def check_env_id(env_id: str) -> None:
    import gymnasium as gym

    import sb3_skewfit.envs  # noqa: F401  (registers the SkewFit/ envs)

    if env_id not in gym.envs.registry:
        base, _, variant = env_id.partition("#")
        if variant and base in gym.envs.registry:
            raise CLIError(
                f"--env {env_id!r} names a config entry, not an env: use --env {base} --variant {variant} to train it,"
                f" --env {base} to watch or record one of its runs"
            )
        close = difflib.get_close_matches(env_id, list(gym.envs.registry), n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise CLIError(f"unknown --env {env_id!r}: not a registered gymnasium env id{hint}")


def load_config(path: str, _seen: tuple[str, ...] = ()) -> dict[str, Any]:
    """The entries of a zoo config file.

    A file may build on another: ``_inherit: sac.yml`` (a path relative to the file) takes every
    entry of that file, ``_drop: [key, ...]`` removes keys from each inherited entry (another
    algorithm's own settings), ``_overrides: {key: value, ...}`` is merged into each, and the file's
    own entries are added or replace inherited ones.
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
    drop = entries.pop("_drop", None) or []
    if not isinstance(drop, list) or not all(isinstance(key, str) for key in drop):
        raise CLIError(f"_drop in {path} must be a list of keys, got {drop!r}")
    if base is None:
        return entries
    inherited = load_config(os.path.join(os.path.dirname(path), str(base)), (*_seen, path))
    merged = {key: {**{k: v for k, v in entry.items() if k not in drop}, **overrides} for key, entry in inherited.items()}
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


# --------------------------------------------------------------------------------------------
# Resolving an entry into an ordinary rl_zoo3 config
# --------------------------------------------------------------------------------------------
# Entry values rl_zoo3 evaluates as Python when they are strings (ExperimentManager._preprocess_hyperparams).
PYTHON_VALUED_KEYS = ("policy_kwargs", "replay_buffer_class", "replay_buffer_kwargs")

# The names a config string may use: the ones rl_zoo3's own configs rely on, and the package's.
RESOLVED_HEADER_IMPORTS = """\
import numpy as np
import torch
import torch as th
from stable_baselines3 import HerReplayBuffer
from torch import nn

import sb3_skewfit
import sb3_skewfit.policies
from sb3_skewfit.buffers import LatentSkewFitReplayBuffer, SkewFitReplayBuffer
"""


@dataclass
class ResolvedEntry:
    """One config entry as plain rl_zoo3 takes it, and what rl_zoo3 takes as flags instead."""

    env_id: str
    key: str  # the entry it came from: "<env id>", "<env id>#<variant>" or "default"
    source: str  # the config file
    hyperparams: dict[str, Any]
    eval_env_kwargs: dict[str, Any] = field(default_factory=dict)  # the entry's additions for the evaluation env
    algo: str = "ALGO"

    def eval_env_kwargs_args(self, env_kwargs: dict[str, Any] | None = None) -> list[str]:
        """``--eval-env-kwargs`` values for rl_zoo3: the training env's kwargs (``env_kwargs``, the
        ``--env-kwargs`` given, else the entry's) with the entry's ``eval_env_kwargs`` on top.

        Without the flag rl_zoo3 would build the evaluation env from ``--env-kwargs`` alone, not
        from the config's ``env_kwargs``.
        """
        base = env_kwargs if env_kwargs is not None else self.hyperparams.get("env_kwargs") or {}
        merged = {**base, **self.eval_env_kwargs}
        return [
            f"{name}:{_python_value(name, value, self.key, '--env-kwargs / eval_env_kwargs')}"
            for name, value in merged.items()
        ]

    def plain_command(self, path: str) -> str:
        """The plain rl_zoo3 command that trains this entry from the config written at ``path``."""
        command = f"python -m rl_zoo3.train --algo {self.algo} --env {self.env_id} --gym-packages sb3_skewfit -conf {path}"
        flags = self.eval_env_kwargs_args()
        return command + (" --eval-env-kwargs " + " ".join(f'"{flag}"' for flag in flags) if flags else "")

    def python_source(self) -> str:
        """A python config module (``hyperparams = {env_id: {...}}``) that rl_zoo3 reads with ``-conf``."""
        lines = [f"    {self.env_id!r}: {{"]
        for name, value in self.hyperparams.items():
            source = _python_value(name, value, self.key, self.source)
            separator = " "
            if not isinstance(value, str) and len(source) > 96:  # a long literal, on lines of its own
                wrapped = pprint.pformat(value, width=96, sort_dicts=False)
                separator, source = "\n            ", wrapped.replace("\n", "\n            ")
            lines.append(f"        {name!r}:{separator}{source},")
        lines.append("    },")
        body = "\n".join(lines)
        return (
            f'"""The {self.key!r} entry of {self.source}, resolved into an ordinary rl_zoo3 config.\n\n'
            f"Plain rl_zoo3 trains it with\n\n    {self.plain_command('<this file>')}\n"
            '"""\n\n'
            f"{RESOLVED_HEADER_IMPORTS}\n"
            f"hyperparams = {{\n{body}\n}}\n"
        )

    def write(self, folder: str) -> str:
        """Write :meth:`python_source` to ``folder/<entry>-<content hash>.py`` (atomic; runs that
        resolve the same entry with the same overrides share the file) and return its path."""
        import hashlib

        text = self.python_source()
        digest = hashlib.sha256(text.encode()).hexdigest()[:10]
        name = re.sub(r"[^A-Za-z0-9_.-]+", "-", self.key).strip("-")
        path = os.path.join(folder, f"{name}-{digest}.py")
        try:
            os.makedirs(folder, exist_ok=True)
            if not os.path.isfile(path):
                tmp = f"{path}.{os.getpid()}.tmp"
                with open(tmp, "w") as f:
                    f.write(text)
                os.replace(tmp, path)
        except OSError as e:
            raise CLIError(f"cannot write the resolved config {path}: {e.strerror or e}") from e
        return path


def _python_value(name: str, value: Any, key: str, source: str) -> str:
    """The Python source of one entry value: a string rl_zoo3 would evaluate stays that expression
    (checked to parse, not run), anything else is written as its literal."""
    if name in PYTHON_VALUED_KEYS and isinstance(value, str):
        try:
            ast.parse(value, mode="eval")
        except SyntaxError as e:
            raise CLIError(f"{name} of {key} in {source} is not a Python expression ({e.msg}): {value!r}") from None
        return value
    text = repr(value)
    try:
        same = ast.literal_eval(text) == value
    except (ValueError, SyntaxError):
        same = False
    if not same:
        raise CLIError(f"{name} of {key} in {source} must be a number, string, list or mapping, got {value!r}")
    return text


def resolve_entry(
    config_path: str, env_id: str, variant: str | None, dotted: dict[str, Any] | None = None, algo: str = "ALGO"
) -> ResolvedEntry:
    """The entry of ``env_id`` (``--variant``: ``"<env id>#<variant>"``, else the env id's, else
    ``"default"``) with its ``_inherit`` chain and ``-params NAME.KEYWORD:VALUE`` overrides applied,
    and ``eval_env_kwargs`` split off (rl_zoo3 takes those as ``--eval-env-kwargs``)."""
    entries = load_config(config_path)
    key = variant_key(env_id, variant)
    if key not in entries:
        if variant:
            raise CLIError(
                f"no --variant {variant!r} for {env_id} in {config_path}: variants are {config_entries(entries, env_id)}"
            )
        if "default" not in entries:
            raise CLIError(f"no hyperparameters for {env_id} in {config_path}: entries are {sorted(entries)}")
        key = "default"
    entry = entries[key]
    if not isinstance(entry, dict):
        raise CLIError(f"{key} in {config_path} must be a mapping of hyperparameters, got {entry!r}")
    entry = apply_dotted_params(entry, dotted or {}, f"{key} in {config_path}")
    eval_env_kwargs = entry.pop("eval_env_kwargs", None) or {}
    if not isinstance(eval_env_kwargs, dict):
        raise CLIError(f"eval_env_kwargs of {key} in {config_path} must be a mapping, got {eval_env_kwargs!r}")
    env_kwargs = entry.get("env_kwargs")
    if env_kwargs is not None and not isinstance(env_kwargs, dict):
        raise CLIError(f"env_kwargs of {key} in {config_path} must be a mapping, got {env_kwargs!r}")
    return ResolvedEntry(env_id, key, os.path.abspath(config_path), entry, dict(eval_env_kwargs), algo)


def parse_store_dict(tokens: list[str] | None) -> dict[str, Any] | None:
    """``["key:value", ...]`` as rl_zoo3's ``StoreDict`` reads ``-params`` / ``--env-kwargs``
    (values are Python expressions, evaluated by rl_zoo3); None for None."""
    if tokens is None:
        return None
    from rl_zoo3.utils import StoreDict

    holder = argparse.Namespace()
    StoreDict(option_strings=[], dest="values")(argparse.ArgumentParser(), holder, tokens)
    return holder.values


def split_dotted_params(tokens: list[str]) -> tuple[list[str], dict[str, Any]]:
    """``-params`` tokens for rl_zoo3 (``NAME:VALUE``) and the ``NAME.KEYWORD:VALUE`` ones, read,
    that :func:`resolve_entry` applies to the entry."""
    plain = [t for t in tokens if "." not in t.split(":", 1)[0]]
    dotted = [t for t in tokens if "." in t.split(":", 1)[0]]
    return plain, parse_store_dict(dotted) or {}
