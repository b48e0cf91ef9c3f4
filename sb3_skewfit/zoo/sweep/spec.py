"""What a sweep is: its runs (``algos x envs x variants x overrides x seeds``), read from YAML or flags."""

from __future__ import annotations

import os
import re
import sys
from dataclasses import dataclass, field
from typing import Any

#: Flags a sweep sets itself: a sweep file that passes them in ``train_args`` is refused.
OWN_FLAGS = (
    "-f",
    "--log-folder",
    "-n",
    "--n-timesteps",
    "--seed",
    "-i",
    "--trained-agent",
    "--algo",
    "--env",
    "--variant",
    "--save-freq",
    "-params",
    "--hyperparams",
)


class SweepError(ValueError):
    """A sweep file or flag that cannot be run; the message says what to change."""


@dataclass(frozen=True)
class RunSpec:
    """One point of a sweep: an ``sb3_skewfit train`` run."""

    algo: str
    env: str
    variant: str | None
    override: str
    seed: int
    n_timesteps: int
    params: tuple[str, ...] = ()
    train_args: tuple[str, ...] = ()
    save_freq: int = 5000
    gpus: float = 0.0

    @property
    def run_id(self) -> str:
        env = re.sub(r"[^A-Za-z0-9.]+", "-", self.env).strip("-")
        return f"{self.algo}_{env}_{self.variant or 'default'}_{self.override}_seed{self.seed}"

    def train_command(self, log_folder: str, resume_from: str | None = None, steps: int | None = None) -> list[str]:
        """The ``sb3_skewfit train`` command line of this run (``steps`` more env steps, resumed from a model)."""
        cmd = [
            sys.executable,
            "-m",
            "sb3_skewfit.cli",
            "train",
            "--algo",
            self.algo,
            "--env",
            self.env,
            "-n",
            str(self.n_timesteps if steps is None else steps),
            "--seed",
            str(self.seed),
            "-f",
            log_folder,
            "--save-freq",
            str(self.save_freq),
            "--save-replay-buffer",
            "--keep-checkpoints",
            "2",
            "--num-threads",
            "1",
            "--no-progress",
        ]
        if self.variant:
            cmd += ["--variant", self.variant]
        if resume_from:
            cmd += ["-i", resume_from]
        cmd += list(self.train_args)
        if self.params:
            cmd += ["-params", *self.params]
        return cmd


def _check_params(what: str, params: Any) -> None:
    if not isinstance(params, list) or not all(isinstance(p, str) and ":" in p for p in params):
        raise SweepError(f"sweep: {what} must be a list of -params values 'key:value', got {params!r}")


@dataclass
class Sweep:
    """A sweep file: the runs and where they live."""

    out: str
    algos: list[str] = field(default_factory=lambda: ["sac"])
    envs: list[str] = field(default_factory=lambda: ["SkewFit/FourRooms-v0"])
    variants: list[str | None] = field(default_factory=lambda: [None])
    seeds: list[int] = field(default_factory=lambda: [0, 1, 2])
    n_timesteps: int = 30000
    save_freq: int = 5000
    overrides: dict[str, list[str]] = field(default_factory=lambda: {"default": []})
    params: list[str] = field(default_factory=list)
    train_args: list[str] = field(default_factory=list)
    gpus_per_run: float = 0.0
    name: str | None = None
    compare: list[list[str]] = field(default_factory=list)

    def __post_init__(self) -> None:
        for key in ("algos", "envs", "variants", "seeds"):
            value = getattr(self, key)
            if not isinstance(value, list):
                setattr(self, key, [value])  # a single value
            if not getattr(self, key):
                raise SweepError(f"sweep: {key} is empty: give at least one value")
        if any(isinstance(s, bool) or not isinstance(s, int) for s in self.seeds):
            raise SweepError(f"sweep: seeds must be integers, got {self.seeds}")
        for key in ("n_timesteps", "save_freq"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise SweepError(f"sweep: {key} must be an integer >= 1, got {value!r}")
        if not isinstance(self.overrides, dict) or not self.overrides:
            raise SweepError(f"sweep: overrides must be a mapping name -> list of -params values, got {self.overrides!r}")
        for name, params in self.overrides.items():
            if not re.fullmatch(r"[A-Za-z0-9._=+-]+", str(name)):
                raise SweepError(f"sweep: override name {name!r} must be letters, digits and ._=+- (it names run folders)")
            _check_params(f"override {name!r}", params)
        _check_params("params", self.params)
        self._check_compare()
        if not all(isinstance(a, str) for a in self.train_args):
            raise SweepError(f"sweep: train_args must be a list of strings, got {self.train_args!r}")
        for flag in self.train_args:
            if flag.split("=")[0] in OWN_FLAGS:
                raise SweepError(f"sweep: train_args may not set {flag} (the sweep sets it: use the sweep's own key)")

    def _check_compare(self) -> None:
        """``compare``: pairs of two different method labels (as the report names them)."""
        if not isinstance(self.compare, list):
            raise SweepError(f"sweep: compare must be a list of method pairs, got {self.compare!r}")
        for pair in self.compare:
            if not (isinstance(pair, list) and len(pair) == 2 and all(isinstance(m, str) for m in pair)) or pair[0] == pair[1]:
                raise SweepError(
                    f"sweep: compare must list pairs of two different methods as the report names them, "
                    f"e.g. [['sac rig-fitted', 'sac rig']]; got {pair!r}"
                )

    @classmethod
    def from_file(cls, path: str, **overrides: Any) -> Sweep:
        import yaml

        if not os.path.isfile(path):
            raise SweepError(f"sweep file {path} does not exist")
        with open(path) as f:
            try:
                data = yaml.safe_load(f) or {}
            except yaml.YAMLError as e:
                raise SweepError(f"sweep file {path} is not YAML: {str(e).splitlines()[0]}") from None
        if not isinstance(data, dict):
            raise SweepError(f"sweep file {path} must be a mapping of sweep keys, got {type(data).__name__}")
        known = {f for f in cls.__dataclass_fields__}
        unknown = set(data) - known
        if unknown:
            raise SweepError(f"sweep file {path}: unknown keys {sorted(unknown)} (known: {sorted(known)})")
        data.update({k: v for k, v in overrides.items() if v is not None})
        if "out" not in data:
            data["out"] = os.path.join("logs", "sweeps", data.get("name") or os.path.splitext(os.path.basename(path))[0])
        return cls(**data)

    def select_overrides(self, names: list[str]) -> None:
        """Keep only the overrides ``names`` (in that order), e.g. one point of an alpha sweep.

        :param names: override names of this sweep
        :raises SweepError: for a name the sweep does not have
        """
        unknown = [n for n in names if n not in self.overrides]
        if unknown:
            raise SweepError(
                f"sweep: no override named {', '.join(map(repr, unknown))} (this sweep has {sorted(self.overrides)})"
            )
        self.overrides = {n: self.overrides[n] for n in dict.fromkeys(names)}

    def runs(self) -> list[RunSpec]:
        """Every run, seed-major: a sweep stopped half-way has comparable seeds of every method."""
        return [
            RunSpec(
                algo,
                env,
                variant,
                name,
                seed,
                self.n_timesteps,
                (*self.params, *params),  # the override's own come last: a key in both is the override's
                tuple(self.train_args),
                self.save_freq,
                float(self.gpus_per_run),
            )
            for seed in self.seeds
            for algo in self.algos
            for env in self.envs
            for variant in self.variants
            for name, params in self.overrides.items()
        ]
