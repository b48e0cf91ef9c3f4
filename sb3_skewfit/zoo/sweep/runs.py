"""Running the runs of a sweep: one folder, lock, resume and result per run, in a local process pool."""

from __future__ import annotations

import contextlib
import glob
import json
import os
import re
import signal
import socket
import subprocess
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict
from typing import Any

from sb3_skewfit.checkpoint_files import atomic_write, final_save, newest_complete
from sb3_skewfit.zoo.resume import process_alive, resolve_resume
from sb3_skewfit.zoo.sweep.spec import RunSpec, Sweep

LOCK_NAME = ".lock"
RESULT_NAME = "result.json"
#: What ``sweep --report`` exports of a run that has not finished (:func:`collect_partial`).
PARTIAL_NAME = "partial.json"
ATTEMPTS_NAME = "attempts.jsonl"
LOCK_REFRESH_S = 10.0
#: A lock written on another host and not refreshed for this long belongs to a dead holder.
LOCK_STALE_S = 120.0


# ---------------------------------------------------------------------------------------- locks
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
        return not any(process_alive(int(p)) for p in holder.get("pids", []))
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
    """The model of the newest complete, readable save of a run, checkpoint set or final save (the
    save of a training stopped by SIGTERM between two sets), and its step count."""
    best: tuple[str, int] | None = None
    for folder in experiment_folders(run_dir, algo):
        try:
            model, _ = resolve_resume(folder, final=True)
        except ValueError:
            continue
        match = re.search(r"_(\d+)_steps\.zip$", model)
        final = final_save(folder)
        steps = int(match.group(1)) if match else (final[0] if final and final[1]["model"] == model else None)
        if steps is not None and (best is None or steps >= best[1]):
            best = (model, steps)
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


def read_result(run_dir: str, name: str = RESULT_NAME) -> dict[str, Any] | None:
    """The run's ``result.json`` (or the JSON file ``name``: :data:`PARTIAL_NAME`), None if it has none."""
    path = os.path.join(run_dir, name)
    if not os.path.isfile(path):
        return None
    with open(path) as f:
        return json.load(f)


def result_steps(result: dict[str, Any]) -> int:
    """The ``n_timesteps`` a finished run was trained to (from its ``result.json``)."""
    return int(result.get("spec", {}).get("n_timesteps", 0))


def read_done_result(run_dir: str, n_timesteps: int) -> dict[str, Any] | None:
    """The run's result if it finished at ``n_timesteps`` steps or more; None if it has none or
    finished fewer (a longer sweep then extends it)."""
    done = read_result(run_dir)
    return done if done is not None and result_steps(done) >= n_timesteps else None


def exported_run_dir(out: str, run_id: str) -> str:
    """Where ``sweep --report`` exports a finished run's raw data: ``<out>/report/runs/<run id>``."""
    return os.path.join(out, "report", "runs", run_id)


def read_finished(out: str, spec: RunSpec) -> dict[str, Any] | None:
    """The run's result if it finished at ``spec.n_timesteps`` or more, in its run folder or, where
    that is gone, in the report's exported raw data: a committed report copied into a fresh sweep
    folder (``cp -r <committed>/report <out>/``) lets another machine go on with the runs it lacks."""
    done = read_done_result(os.path.join(out, "runs", spec.run_id), spec.n_timesteps)
    return done if done is not None else read_done_result(exported_run_dir(out, spec.run_id), spec.n_timesteps)


def execute_run(spec: RunSpec, out: str, wait_for_lock: bool = False, poll_s: float = LOCK_REFRESH_S) -> dict[str, Any]:
    """Train one run to its ``n_timesteps`` (resuming it if it was interrupted) and write ``result.json``.

    A run that finished at fewer steps (the same sweep run again with a larger ``n_timesteps``) is
    extended from its newest checkpoint; its earlier result is kept as ``result_<steps>_steps.json``.

    Returns ``{"status": "done" | "skipped" | "held", "run_id", ...}``: ``skipped`` if it was already
    done, ``held`` if another live process holds it (unless ``wait_for_lock``: then wait for it).
    Raises ``RuntimeError`` if the training fails.
    """
    run_dir = os.path.join(out, "runs", spec.run_id)
    done = read_finished(out, spec)
    if done is not None:
        return {"status": "skipped", "run_id": spec.run_id, "result": done}
    os.makedirs(run_dir, exist_ok=True)
    lock = RunLock(run_dir)
    while not lock.acquire():
        if not wait_for_lock:
            return {"status": "held", "run_id": spec.run_id}
        time.sleep(poll_s)
        done = read_done_result(run_dir, spec.n_timesteps)
        if done is not None:
            return {"status": "skipped", "run_id": spec.run_id, "result": done}
    try:
        # Finished by the previous holder just before we took the lock, or at fewer steps?
        done = read_result(run_dir)
        if done is not None and result_steps(done) >= spec.n_timesteps:
            return {"status": "skipped", "run_id": spec.run_id, "result": done}
        if done is not None:  # finished at fewer steps: extended below, its result kept aside
            os.replace(os.path.join(run_dir, RESULT_NAME), os.path.join(run_dir, f"result_{result_steps(done)}_steps.json"))
        checkpoint = newest_checkpoint(run_dir, spec.algo)
        if checkpoint is None:
            resume_from, start_step, steps = None, 0, spec.n_timesteps
        else:
            resume_from, start_step = checkpoint
            # A set at the last step (interrupted in the final save or evaluation): one step more
            # runs the final evaluation, which is what is missing.
            steps = max(spec.n_timesteps - start_step, 1)
        attempt = {
            "time": time.time(),
            "host": socket.gethostname(),
            "start": "fresh" if resume_from is None else f"resumed at {start_step} steps",
            "resume_from": resume_from,
            "steps": steps,
        }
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
        if rc in (130, 143):  # the CLI saved on SIGINT / SIGTERM from outside, then exited so
            raise RuntimeError(
                f"run {spec.run_id} stopped at {trained_steps(run_dir, spec.algo)} of {spec.n_timesteps} steps "
                f"(exit {rc}, saved): the same command resumes it"
            )
        if rc != 0:
            raise RuntimeError(f"run {spec.run_id} failed (exit {rc}): see {os.path.join(run_dir, 'train.log')}")
        result = collect_result(spec, run_dir)
        reached = trained_steps(run_dir, spec.algo)
        if reached < spec.n_timesteps:
            # Stopped early (SIGTERM from outside: the CLI saves and exits cleanly): not done.
            raise RuntimeError(
                f"run {spec.run_id} stopped at {reached} of {spec.n_timesteps} steps: " "the same command resumes it"
            )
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
    models = [
        p
        for p in glob.glob(os.path.join(folders[-1], "**", "*.zip"), recursive=True)
        if not re.search(r"_\d+_steps\.zip$", p) and "best_model" not in p
    ]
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
    attempts = read_attempts(run_dir)
    return {
        "run_id": spec.run_id,
        "spec": asdict(spec),
        "alpha": config_alpha(folders),
        "final": {k: v for k, v in final.items() if not isinstance(v, list)},
        "evaluations": run_evaluations(run_dir, spec.algo),
        "attempts": len(attempts),
        "finished": time.time(),
    }


def read_attempts(run_dir: str) -> list[dict[str, Any]]:
    """The run's ``attempts.jsonl``: how each attempt began (empty if it has none)."""
    path = os.path.join(run_dir, ATTEMPTS_NAME)
    if not os.path.isfile(path):
        return []
    with open(path) as f:
        return [json.loads(line) for line in f if line.strip()]


def collect_partial(spec: RunSpec, run_dir: str) -> dict[str, Any] | None:
    """What a run that has not finished reports: its spec, the learning curve so far, the step of
    its newest complete save (where the same sweep resumes it; None if it saved none) and its
    attempts. None if it has no evaluation yet."""
    evaluations = run_evaluations(run_dir, spec.algo)
    if not evaluations:
        return None
    folders = experiment_folders(run_dir, spec.algo)
    saves = [save[0] for folder in folders if (save := newest_complete(folder)) is not None]
    return {
        "run_id": spec.run_id,
        "spec": asdict(spec),
        "alpha": config_alpha(folders),
        "evaluations": evaluations,
        "saved_steps": max(saves, default=None),
        "attempt_log": read_attempts(run_dir),
    }


def config_alpha(folders: list[str]) -> float | None:
    """The buffer's alpha in a run's saved rl_zoo3 config (``replay_buffer_kwargs``), if it has a skew buffer."""
    for folder in reversed(folders):
        for path in glob.glob(os.path.join(folder, "*", "config.yml")):
            with open(path) as f:
                text = f.read()
            if "SkewFitReplayBuffer" not in text:
                return None
            # rl_zoo3 saves the mapping ("alpha: -0.5"); a string config the expression, where the
            # last setting wins: "dict(dict(alpha=-1.0, ...), **{'alpha': -0.5})" is -0.5.
            found = re.findall(r"(?:\balpha=|'alpha': |^\s*(?:- )?alpha: )(-?[0-9.]+(?:e-?[0-9]+)?)", text, re.MULTILINE)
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
