"""Sweeps on a Ray cluster: each run of :mod:`sb3_skewfit.zoo.sweep` is a Ray task.

``sb3_skewfit sweep SWEEP.yml --ray-address auto|HOST:PORT`` (``pip install sb3_skewfit[ray]``).
A task asks for 1 CPU (and ``gpus_per_run`` GPUs) and runs :func:`sb3_skewfit.zoo.sweep.runs.execute_run`
on whichever node Ray picks, so a run behaves exactly as in a local sweep: it resumes from the
newest checkpoint set in its folder and writes ``result.json`` when done.

- Storage: the sweep folder should be on storage every node sees (NFS, a shared disk); then a run
  whose node died resumes on another node from its last checkpoint set. Each task also returns its
  result to the driver, which writes ``result.json`` into the driver's sweep folder if the node's
  copy is not visible there, so the report works without shared storage (a run retried on another
  node then starts again from its beginning).
- Failures: a task whose node dies is retried by Ray (``max_retries``). A retried run waits for the
  dead holder's lock to go stale (:data:`sb3_skewfit.zoo.sweep.runs.LOCK_STALE_S`) and takes it over.

Ray is imported only here, so the package imports and runs local sweeps without it.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

from sb3_skewfit.zoo.sweep.runs import RESULT_NAME, _describe, _summary, _write_json_atomic, execute_run
from sb3_skewfit.zoo.sweep.spec import Sweep, SweepError

#: Retries of a task after its worker or node died (Ray's ``max_retries``; application errors are not retried).
MAX_RETRIES = 5


def _import_ray():
    try:
        import ray
    except ImportError:
        raise SweepError("--ray-address needs Ray: pip install 'sb3_skewfit[ray]' (or pip install 'ray[default]')") from None
    return ray


def _remote_run(spec, out: str) -> dict[str, Any]:
    """A Ray task: one run, waiting for a lock a dead holder left (a retry after a node failure)."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    try:
        return execute_run(spec, out, wait_for_lock=True)
    except RuntimeError as e:
        return {"status": "failed", "run_id": spec.run_id, "error": str(e)}


def run_ray(sweep: Sweep, address: str, log: Callable[[str], None] = print) -> dict[str, int]:
    """Run every unfinished run of ``sweep`` as a Ray task on the cluster at ``address``."""
    ray = _import_ray()
    out = os.path.abspath(sweep.out)
    if not ray.is_initialized():
        # Workers import the package from their own environment; a folder of the driver's is only
        # meaningful to them on shared storage (see the module docstring).
        ray.init(address=address, log_to_driver=False)
    remote = ray.remote(_remote_run)
    runs = sweep.runs()
    log(f"sweep {sweep.out}: {len(runs)} runs on Ray at {address} ({ray.cluster_resources().get('CPU', 0):g} CPUs)")
    pending = {
        remote.options(num_cpus=1, num_gpus=spec.gpus, max_retries=MAX_RETRIES, retry_exceptions=False).remote(spec, out): spec
        for spec in runs
    }
    counts = {"done": 0, "skipped": 0, "held": 0, "failed": 0}
    while pending:
        ready, _ = ray.wait(list(pending), num_returns=1)
        spec = pending.pop(ready[0])
        try:
            outcome = ray.get(ready[0])
        except Exception as e:  # the task died more than MAX_RETRIES times
            outcome = {"status": "failed", "run_id": spec.run_id, "error": f"{type(e).__name__}: {str(e).splitlines()[0]}"}
        if outcome["status"] in ("done", "skipped"):
            path = os.path.join(out, "runs", spec.run_id, RESULT_NAME)
            if not os.path.isfile(path):  # the node's folder is not the driver's: keep its result here
                os.makedirs(os.path.dirname(path), exist_ok=True)
                _write_json_atomic(path, outcome["result"])
        counts[outcome["status"]] += 1
        log(_describe(outcome))
    log(_summary(counts))
    return counts
