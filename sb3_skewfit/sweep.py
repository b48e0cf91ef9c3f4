"""Sweeps of ``sb3_skewfit train`` runs: ``sb3_skewfit sweep SWEEP.yml [--jobs N | --ray-address ADDR]``.

A sweep is the product ``algos x envs x variants x overrides x seeds``; each point is one ordinary
``sb3_skewfit train`` run (one torch thread) in its own folder ``<out>/runs/<run id>/``:

- ``logs/``: the rl_zoo3 log folder of the run (``-f``); a resumed run adds ``<ENV>_2``, ``_3``, ...
- ``train.log``: the output of every attempt, appended;
- ``attempts.jsonl``: one line per attempt (``"fresh"`` or resumed from a checkpoint set at N steps);
- ``result.json``: written last, atomically, when the run has trained all its steps and been
  evaluated: a run with ``result.json`` is done and is never run again.

Running the same command again after a crash, a reboot or a stopped machine finishes the sweep
without redoing work: a run that was interrupted resumes from the newest complete checkpoint set
of its folder (``--save-freq`` sets, see :mod:`sb3_skewfit.checkpoints`), with the remaining steps.
Each run is held by a lock file that its holder refreshes; two sweeps over the same folder share
the work, and a lock whose holder died (its process is gone, or on another host it has not been
refreshed for :data:`LOCK_STALE_S` seconds) is taken over.

Runs execute in a local process pool sized to the cores by default, or as Ray tasks (1 CPU each)
with ``--ray-address`` (:mod:`sb3_skewfit.sweep_ray`, the optional ``ray`` extra). ``--report``
aggregates finished and partial runs: every evaluation as CSV and JSON, learning curves (mean and
spread over seeds, one panel per env) as PNG, and a markdown table of final metrics.

The sweep file (YAML; each key can also be given as a flag)::

    name: four_rooms                 # optional; out defaults to logs/sweeps/<name>
    out: logs/sweeps/four_rooms
    algos: [sac]
    envs: [SkewFit/FourRooms-v0]
    variants: [null, mle, her]       # null: the env id's own entry (Skew-Fit)
    seeds: [0, 1, 2, 3, 4]
    n_timesteps: 30000
    save_freq: 5000                  # checkpoint sets (the unit of resumption)
    overrides:                       # name -> rl_zoo3 -params of every run with that name
      default: []
      gamma98: ["gamma:0.98"]
    train_args: ["--eval-freq", "5000", "--eval-episodes", "50"]
    gpus_per_run: 0                  # Ray only
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import glob
import json
import os
import re
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field
from typing import Any

from sb3_skewfit.checkpoints import atomic_write, resolve_resume

LOCK_NAME = ".lock"
RESULT_NAME = "result.json"
ATTEMPTS_NAME = "attempts.jsonl"
LOCK_REFRESH_S = 10.0
#: A lock written on another host and not refreshed for this long belongs to a dead holder.
LOCK_STALE_S = 120.0
#: Flags a sweep sets itself: a sweep file that passes them in ``train_args`` is refused.
OWN_FLAGS = ("-f", "--log-folder", "-n", "--n-timesteps", "--seed", "-i", "--trained-agent", "--algo", "--env",
             "--variant", "--save-freq", "-params", "--hyperparams")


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
        cmd = [sys.executable, "-m", "sb3_skewfit.cli", "train", "--algo", self.algo, "--env", self.env,
               "-n", str(self.n_timesteps if steps is None else steps), "--seed", str(self.seed), "-f", log_folder,
               "--save-freq", str(self.save_freq), "--save-replay-buffer", "--keep-checkpoints", "2",
               "--num-threads", "1", "--no-progress"]
        if self.variant:
            cmd += ["--variant", self.variant]
        if resume_from:
            cmd += ["-i", resume_from]
        cmd += list(self.train_args)
        if self.params:
            cmd += ["-params", *self.params]
        return cmd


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
    train_args: list[str] = field(default_factory=list)
    gpus_per_run: float = 0.0
    name: str | None = None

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
            if not isinstance(params, list) or not all(isinstance(p, str) and ":" in p for p in params):
                raise SweepError(f"sweep: override {name!r} must be a list of -params values 'key:value', got {params!r}")
        if not all(isinstance(a, str) for a in self.train_args):
            raise SweepError(f"sweep: train_args must be a list of strings, got {self.train_args!r}")
        for flag in self.train_args:
            if flag.split("=")[0] in OWN_FLAGS:
                raise SweepError(f"sweep: train_args may not set {flag} (the sweep sets it: use the sweep's own key)")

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

    def runs(self) -> list[RunSpec]:
        """Every run, seed-major: a sweep stopped half-way has comparable seeds of every method."""
        return [
            RunSpec(algo, env, variant, name, seed, self.n_timesteps, tuple(params), tuple(self.train_args),
                    self.save_freq, float(self.gpus_per_run))
            for seed in self.seeds
            for algo in self.algos
            for env in self.envs
            for variant in self.variants
            for name, params in self.overrides.items()
        ]


# ---------------------------------------------------------------------------------------- locks
def _process_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:  # a killed process not yet reaped by its new parent is a zombie: dead
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return True


def _lock_is_stale(path: str) -> bool:
    try:
        with open(path) as f:
            holder = json.load(f)
        age = time.time() - os.path.getmtime(path)
    except FileNotFoundError:
        return True
    except (OSError, ValueError):
        return time.time() - os.path.getmtime(path) > LOCK_STALE_S if os.path.exists(path) else True
    if holder.get("host") == socket.gethostname():
        return not any(_process_alive(int(p)) for p in holder.get("pids", []))
    return age > LOCK_STALE_S


class RunLock:
    """An exclusive, refreshed lock on a run folder (a file created with O_EXCL): ``<run_dir>/<name>``."""

    def __init__(self, run_dir: str, name: str = LOCK_NAME):
        self.path = os.path.join(run_dir, name)
        self.pids = [os.getpid()]

    def acquire(self) -> bool:
        for _ in range(2):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
            except FileExistsError:
                if not _lock_is_stale(self.path):
                    return False
                with contextlib.suppress(FileNotFoundError):
                    os.remove(self.path)  # a dead holder's lock
                continue
            with os.fdopen(fd, "w") as f:
                json.dump(self._holder(), f)
            return True
        return False

    def _holder(self) -> dict[str, Any]:
        return {"host": socket.gethostname(), "pids": self.pids, "time": time.time()}

    def add_pid(self, pid: int) -> None:
        """The training process holds the lock too: it may outlive a killed sweep while it saves."""
        self.pids.append(pid)
        self.refresh()

    def refresh(self) -> None:
        atomic_write(self.path, lambda tmp: _dump_json(tmp, self._holder()))

    def release(self) -> None:
        with contextlib.suppress(FileNotFoundError):
            os.remove(self.path)


# ------------------------------------------------------------------------------------ one run
def experiment_folders(run_dir: str, algo: str) -> list[str]:
    """The rl_zoo3 experiment folders of a run (``logs/<algo>/<ENV>_<n>``), oldest first."""
    folders = [d for d in glob.glob(os.path.join(run_dir, "logs", algo, "*_*")) if os.path.isdir(d)]
    numbered = [(int(m.group(1)), d) for d in folders if (m := re.search(r"_(\d+)$", d))]
    return [d for _, d in sorted(numbered)]


def newest_checkpoint(run_dir: str, algo: str) -> tuple[str, int] | None:
    """The model of the newest complete, readable checkpoint set of a run and its step count."""
    best: tuple[str, int] | None = None
    for folder in experiment_folders(run_dir, algo):
        try:
            model, _ = resolve_resume(folder)
        except ValueError:
            continue
        match = re.search(r"_(\d+)_steps\.zip$", model)
        if match and (best is None or int(match.group(1)) >= best[1]):
            best = (model, int(match.group(1)))
    return best


def _parent_death_signal() -> Callable[[], None] | None:
    """A ``preexec_fn`` that makes the training get SIGTERM (and save) when the process that started
    it dies (Linux ``PR_SET_PDEATHSIG``), so that a killed sweep leaves no training behind; None elsewhere.
    libc is loaded here, in the parent: the child only makes the call."""
    try:
        import ctypes

        prctl = ctypes.CDLL("libc.so.6", use_errno=True).prctl
    except (OSError, AttributeError):
        return None
    return lambda: prctl(1, signal.SIGTERM)  # 1 = PR_SET_PDEATHSIG


def _append_json_line(path: str, record: dict[str, Any]) -> None:
    with open(path, "a") as f:
        f.write(json.dumps(record) + "\n")
        f.flush()
        os.fsync(f.fileno())


def _dump_json(path: str, data: Any) -> None:
    with open(path, "w") as f:
        json.dump(data, f, indent=1)
        f.flush()
        os.fsync(f.fileno())  # on disk before the rename: a run is done only once its result survives a reboot


def _write_json_atomic(path: str, data: Any) -> None:
    atomic_write(path, lambda tmp: _dump_json(tmp, data))


def read_result(run_dir: str) -> dict[str, Any] | None:
    path = os.path.join(run_dir, RESULT_NAME)
    if not os.path.isfile(path):
        return None
    with open(path) as f:
        return json.load(f)


def execute_run(spec: RunSpec, out: str, wait_for_lock: bool = False, poll_s: float = LOCK_REFRESH_S) -> dict[str, Any]:
    """Train one run to its ``n_timesteps`` (resuming it if it was interrupted) and write ``result.json``.

    Returns ``{"status": "done" | "skipped" | "held", "run_id", ...}``: ``skipped`` if it was already
    done, ``held`` if another live process holds it (unless ``wait_for_lock``: then wait for it).
    Raises ``RuntimeError`` if the training fails.
    """
    run_dir = os.path.join(out, "runs", spec.run_id)
    os.makedirs(run_dir, exist_ok=True)
    done = read_result(run_dir)
    if done is not None:
        return {"status": "skipped", "run_id": spec.run_id, "result": done}
    lock = RunLock(run_dir)
    while not lock.acquire():
        if not wait_for_lock:
            return {"status": "held", "run_id": spec.run_id}
        time.sleep(poll_s)
        done = read_result(run_dir)
        if done is not None:
            return {"status": "skipped", "run_id": spec.run_id, "result": done}
    try:
        done = read_result(run_dir)  # finished by the previous holder just before we took the lock
        if done is not None:
            return {"status": "skipped", "run_id": spec.run_id, "result": done}
        checkpoint = newest_checkpoint(run_dir, spec.algo)
        if checkpoint is None:
            resume_from, start_step, steps = None, 0, spec.n_timesteps
        else:
            resume_from, start_step = checkpoint
            # A set at the last step (interrupted in the final save or evaluation): one step more
            # runs the final evaluation, which is what is missing.
            steps = max(spec.n_timesteps - start_step, 1)
        attempt = {"time": time.time(), "host": socket.gethostname(),
                   "start": "fresh" if resume_from is None else f"resumed at {start_step} steps",
                   "resume_from": resume_from, "steps": steps}
        _append_json_line(os.path.join(run_dir, ATTEMPTS_NAME), attempt)
        cmd = spec.train_command(os.path.join(run_dir, "logs"), resume_from, steps)
        with open(os.path.join(run_dir, "train.log"), "a") as log:
            log.write(f"\n$ {' '.join(cmd)}\n")
            log.flush()
            proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, preexec_fn=_parent_death_signal())
            lock.add_pid(proc.pid)
            try:
                while True:
                    try:
                        rc = proc.wait(timeout=poll_s)
                        break
                    except subprocess.TimeoutExpired:
                        lock.refresh()
            except BaseException:
                proc.send_signal(signal.SIGTERM)  # it saves, as on Ctrl-C
                with contextlib.suppress(subprocess.TimeoutExpired):
                    proc.wait(timeout=60)
                raise
        if rc != 0:
            raise RuntimeError(f"run {spec.run_id} failed (exit {rc}): see {os.path.join(run_dir, 'train.log')}")
        result = collect_result(spec, run_dir)
        reached = trained_steps(run_dir, spec.algo)
        if reached < spec.n_timesteps:
            # Stopped early (SIGTERM from outside: the CLI saves and exits cleanly): not done.
            raise RuntimeError(f"run {spec.run_id} stopped at {reached} of {spec.n_timesteps} steps: "
                               "the same command resumes it")
        _write_json_atomic(os.path.join(run_dir, RESULT_NAME), result)
        return {"status": "done", "run_id": spec.run_id, "result": result}
    finally:
        lock.release()


def trained_steps(run_dir: str, algo: str) -> int:
    """Env steps of the model saved at the end of the run's newest attempt (-1 if it saved none)."""
    import zipfile

    folders = experiment_folders(run_dir, algo)
    if not folders:
        return -1
    models = [p for p in glob.glob(os.path.join(folders[-1], "**", "*.zip"), recursive=True)
              if not re.search(r"_\d+_steps\.zip$", p) and "best_model" not in p]
    for path in models:
        try:
            with zipfile.ZipFile(path) as z:
                return int(json.loads(z.read("data"))["num_timesteps"])
        except (OSError, KeyError, ValueError, zipfile.BadZipFile):
            continue
    return -1


def collect_result(spec: RunSpec, run_dir: str) -> dict[str, Any]:
    """What a finished run reports: its spec, final evaluation and learning curve."""
    folders = experiment_folders(run_dir, spec.algo)
    final: dict[str, Any] = {}
    if folders and os.path.isfile(os.path.join(folders[-1], "final_evaluation.json")):
        with open(os.path.join(folders[-1], "final_evaluation.json")) as f:
            final = json.load(f)
    with open(os.path.join(run_dir, ATTEMPTS_NAME)) as f:
        attempts = [json.loads(line) for line in f if line.strip()]
    return {
        "run_id": spec.run_id,
        "spec": asdict(spec),
        "alpha": config_alpha(folders),
        "final": {k: v for k, v in final.items() if not isinstance(v, list)},
        "evaluations": run_evaluations(run_dir, spec.algo),
        "attempts": len(attempts),
        "finished": time.time(),
    }


def config_alpha(folders: list[str]) -> float | None:
    """The buffer's alpha in a run's saved rl_zoo3 config (``replay_buffer_kwargs``), if it has a skew buffer."""
    for folder in reversed(folders):
        for path in glob.glob(os.path.join(folder, "*", "config.yml")):
            with open(path) as f:
                text = f.read()
            if "SkewFitReplayBuffer" not in text:
                return None
            # The last setting wins: "dict(dict(alpha=-1.0, ...), **{'alpha': -0.5})" is -0.5.
            found = re.findall(r"(?:\balpha=|'alpha': )(-?[0-9.]+(?:e-?[0-9]+)?)", text)
            return float(found[-1]) if found else -1.0  # the buffer's default
    return None


def run_evaluations(run_dir: str, algo: str) -> list[dict[str, Any]]:
    """Every evaluation of a run, over all its attempts: ``{"step", metric: mean over episodes}``.

    A resumed attempt re-evaluates from its checkpoint on: where two attempts evaluated at the same
    step, the later attempt's evaluation is kept.
    """
    import numpy as np

    by_step: dict[int, dict[str, Any]] = {}
    for folder in experiment_folders(run_dir, algo):
        path = os.path.join(folder, "evaluations.npz")
        if not os.path.isfile(path):
            continue
        with np.load(path) as data:
            steps = np.asarray(data["timesteps"])
            for i, step in enumerate(steps):
                row: dict[str, Any] = {"step": int(step)}
                for key in data.files:
                    if key in ("timesteps", "ep_lengths"):
                        continue
                    values = np.asarray(data[key], dtype=np.float64)
                    if len(values) == len(steps):
                        name = {"results": "reward", "successes": "success_rate"}.get(key, key)
                        row[name] = float(values[i].mean())
                by_step[int(step)] = row
    return [by_step[s] for s in sorted(by_step)]


# -------------------------------------------------------------------------------- the sweep
def run_local(sweep: Sweep, jobs: int | None = None, log: Callable[[str], None] = print) -> dict[str, int]:
    """Run every unfinished run of a sweep in a local pool of ``jobs`` (default: the cores)."""
    runs = sweep.runs()
    jobs = jobs or max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1))
    counts = {"done": 0, "skipped": 0, "held": 0, "failed": 0}
    log(f"sweep {sweep.out}: {len(runs)} runs, {jobs} at a time")

    def one(spec: RunSpec) -> dict[str, Any]:
        try:
            return execute_run(spec, sweep.out)
        except RuntimeError as e:
            return {"status": "failed", "run_id": spec.run_id, "error": str(e)}

    with ThreadPoolExecutor(jobs) as pool:
        for outcome in pool.map(one, runs):
            counts[outcome["status"]] += 1
            log(_describe(outcome))
    log(_summary(counts))
    return counts


def _describe(outcome: dict[str, Any]) -> str:
    status, run_id = outcome["status"], outcome["run_id"]
    if status == "failed":
        return f"  {run_id}: FAILED: {outcome['error']}"
    if status == "held":
        return f"  {run_id}: held by another live sweep, left to it"
    final = outcome["result"].get("final", {})
    metric = f", success {final['success_rate']:.2f}" if "success_rate" in final else ""
    return f"  {run_id}: {'done' if status == 'done' else 'already done'}{metric}"


def _summary(counts: dict[str, int]) -> str:
    text = f"{counts['done']} trained, {counts['skipped']} already done"
    if counts["held"]:
        text += f", {counts['held']} held by another sweep (run the command again once it stops)"
    if counts["failed"]:
        text += f", {counts['failed']} FAILED (see their train.log; the same command retries them)"
    return text


# ------------------------------------------------------------------------------------ report
def iter_evaluation_rows(sweep: Sweep) -> Iterator[dict[str, Any]]:
    """One row per (run, evaluation step, metric), finished and partial runs alike."""
    for spec in sweep.runs():
        run_dir = os.path.join(sweep.out, "runs", spec.run_id)
        if not os.path.isdir(run_dir):
            continue
        result = read_result(run_dir)
        evaluations = result["evaluations"] if result else run_evaluations(run_dir, spec.algo)
        alpha = result["alpha"] if result else config_alpha(experiment_folders(run_dir, spec.algo))
        for row in evaluations:
            for metric, value in row.items():
                if metric == "step":
                    continue
                yield {"run_id": spec.run_id, "algo": spec.algo, "env": spec.env, "variant": spec.variant or "default",
                       "override": spec.override, "alpha": alpha, "seed": spec.seed, "step": row["step"],
                       "metric": metric, "value": value, "finished": result is not None}


def method_label(row: dict[str, Any]) -> str:
    parts = [row["algo"], row["variant"]]
    if row["override"] != "default":
        parts.append(row["override"])
    return " ".join(parts)


def report(sweep: Sweep, last_n: int = 2) -> dict[str, str]:
    """Write ``<out>/report/``: evaluations.csv/.json, curves_<metric>.png and results.md; return the paths."""
    import numpy as np

    folder = os.path.join(sweep.out, "report")
    os.makedirs(folder, exist_ok=True)
    rows = list(iter_evaluation_rows(sweep))
    paths = {"csv": os.path.join(folder, "evaluations.csv"), "json": os.path.join(folder, "evaluations.json"),
             "table": os.path.join(folder, "results.md")}
    columns = ["run_id", "algo", "env", "variant", "override", "alpha", "seed", "step", "metric", "value", "finished"]
    with open(paths["csv"], "w", newline="") as f:
        writer = csv.DictWriter(f, columns)
        writer.writeheader()
        writer.writerows(rows)
    with open(paths["json"], "w") as f:
        json.dump(rows, f, indent=1)
    for metric in sorted({r["metric"] for r in rows} - {"reward"}):
        paths[f"curves_{metric}"] = _plot_curves(rows, metric, os.path.join(folder, f"curves_{metric}.png"))

    lines = [f"# Sweep {sweep.name or os.path.basename(os.path.normpath(sweep.out))}", "",
             f"{sweep.n_timesteps} env steps per run; mean +- std over seeds. 'final' is the CLI's final evaluation "
             f"(deterministic policy on the env's own goals); 'last {last_n}' averages the last {last_n} evaluations "
             "of the learning curve. Partial runs are counted in 'last' only, and marked.", ""]
    finals: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for spec in sweep.runs():
        result = read_result(os.path.join(sweep.out, "runs", spec.run_id))
        key = (spec.env, method_label({"algo": spec.algo, "variant": spec.variant or "default", "override": spec.override}))
        finals.setdefault(key, [])
        if result is not None:
            finals[key].append(result)
    metrics = sorted({m for results in finals.values() for r in results for m in r["final"]
                      if m.startswith(("success", "final_")) and isinstance(r["final"][m], (int, float))})
    lines.append("| env | method | alpha | runs done | " + " | ".join(f"final {m}" for m in metrics)
                 + f" | success, last {last_n} | per seed (final success) |")
    lines.append("|---|---|---|---|" + "---|" * len(metrics) + "---|---|")
    curves = _curves(rows, "success_rate")
    for (env, label), results in finals.items():
        cells = []
        for m in metrics:
            values = [r["final"][m] for r in results if m in r["final"]]
            cells.append(f"{np.mean(values):.3f} +- {np.std(values):.3f}" if values else "-")
        last = [float(np.mean(v[-last_n:])) for (e, lab, _), (_, v) in curves.items() if e == env and lab == label]
        partial = sum(1 for (e, lab, seed), _ in curves.items() if e == env and lab == label) - len(results)
        last_cell = f"{np.mean(last):.3f} +- {np.std(last):.3f}" if last else "-"
        if partial > 0:
            last_cell += f" ({partial} partial)"
        alphas = sorted({r["alpha"] for r in results if r["alpha"] is not None})
        per_seed = ", ".join(f"{r['spec']['seed']}: {r['final']['success_rate']:.2f}" for r in results
                             if "success_rate" in r["final"])
        lines.append(f"| {env} | {label} | {', '.join(f'{a:g}' for a in alphas) or '-'} | {len(results)} of "
                     f"{len(sweep.seeds)} | " + " | ".join(cells) + f" | {last_cell} | {per_seed} |")
    with open(paths["table"], "w") as f:
        f.write("\n".join(lines) + "\n")
    return paths


def _curves(rows: list[dict[str, Any]], metric: str) -> dict[tuple[str, str, int], tuple[list[int], list[float]]]:
    curves: dict[tuple[str, str, int], tuple[list[int], list[float]]] = {}
    for r in rows:
        if r["metric"] == metric:
            steps, values = curves.setdefault((r["env"], method_label(r), r["seed"]), ([], []))
            steps.append(r["step"])
            values.append(r["value"])
    return curves


def _plot_curves(rows: list[dict[str, Any]], metric: str, path: str) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    curves = _curves(rows, metric)
    envs = sorted({env for env, _, _ in curves})
    fig, axes = plt.subplots(1, len(envs), figsize=(5 * len(envs), 3.8), squeeze=False)
    for ax, env in zip(axes[0], envs):
        for label in sorted({lab for e, lab, _ in curves if e == env}):
            runs = [curves[k] for k in curves if k[0] == env and k[1] == label]
            n = min(len(s) for s, _ in runs)  # the steps every seed has reached
            steps = np.asarray(runs[0][0][:n])
            values = np.stack([np.asarray(v[:n]) for _, v in runs])
            mean, std = values.mean(0), values.std(0)
            ax.plot(steps, mean, label=f"{label} ({len(runs)} seeds)")
            ax.fill_between(steps, mean - std, mean + std, alpha=0.2)
        ax.set_title(env)
        ax.set_xlabel("env steps")
        ax.set_ylabel(metric.replace("_", " "))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# --------------------------------------------------------------------------------------- CLI
def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        prog="sb3_skewfit sweep", description=(__doc__ or "").split("\n\n")[0],
        epilog="Re-running the same command finishes an interrupted sweep; --report aggregates it.",
    )
    parser.add_argument("sweep_file", nargs="?", help="a sweep YAML (keys as in the flags below)")
    parser.add_argument("--out", default=None, help="the sweep folder (default: logs/sweeps/<name>)")
    parser.add_argument("--algos", nargs="+", default=None)
    parser.add_argument("--envs", nargs="+", default=None)
    parser.add_argument("--variants", nargs="+", default=None, help="config variants; 'default' is the env id's entry")
    parser.add_argument("--seeds", nargs="+", type=int, default=None)
    parser.add_argument("-n", "--n-timesteps", type=int, default=None)
    parser.add_argument("--save-freq", type=int, default=None, help="steps between checkpoint sets (resume points)")
    parser.add_argument("--jobs", type=int, default=None, help="local runs at a time (default: the cores)")
    parser.add_argument("--ray-address", default=None, help="run on Ray: 'auto' or HOST:PORT (pip install sb3_skewfit[ray])")
    parser.add_argument("--report", action="store_true", help="aggregate the runs (finished and partial) and run nothing")
    parser.add_argument("--dry-run", action="store_true", help="list the runs and their state, run nothing")
    args = parser.parse_args(argv)
    flags = {"out": args.out, "algos": args.algos, "envs": args.envs, "seeds": args.seeds,
             "n_timesteps": args.n_timesteps, "save_freq": args.save_freq,
             "variants": None if args.variants is None else [None if v in ("default", "none", "null") else v
                                                              for v in args.variants]}
    if args.sweep_file:
        sweep = Sweep.from_file(args.sweep_file, **flags)
    else:
        if args.out is None:
            raise SweepError("give a sweep file or --out FOLDER (and --algos/--envs/--variants/--seeds/-n)")
        sweep = Sweep(**{k: v for k, v in flags.items() if v is not None})
    if args.jobs is not None and args.jobs < 1:
        raise SweepError(f"--jobs must be >= 1, got {args.jobs}")
    if args.report:
        paths = report(sweep)
        with open(paths["table"]) as f:
            print(f.read())
        for key, path in paths.items():
            print(f"wrote {path}")
        return
    if args.dry_run:
        for spec in sweep.runs():
            run_dir = os.path.join(sweep.out, "runs", spec.run_id)
            state = "done" if read_result(run_dir) else ("started" if os.path.isdir(run_dir) else "to run")
            print(f"{spec.run_id}: {state}")
        return
    if args.ray_address:
        from sb3_skewfit.sweep_ray import run_ray

        counts = run_ray(sweep, args.ray_address)
    else:
        counts = run_local(sweep, args.jobs)
    if counts["failed"]:
        sys.exit(1)
