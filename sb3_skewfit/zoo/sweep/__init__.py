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
of its folder (``--save-freq`` sets, see :mod:`sb3_skewfit.checkpoint_files`), with the remaining steps.
Each run is held by a lock file that its holder refreshes; two sweeps over the same folder share
the work, and a lock whose holder died (its process is gone, or on another host it has not been
refreshed for :data:`LOCK_STALE_S` seconds) is taken over.

Runs execute in a local process pool sized to the cores by default, or as Ray tasks (1 CPU each)
with ``--ray-address`` (:mod:`sb3_skewfit.zoo.sweep.ray_backend`, the optional ``ray`` extra). ``--report``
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
    params: ["batch_size:256"]       # -params of every run, before its override's (a key in both: the override's)
    train_args: ["--eval-freq", "5000", "--eval-episodes", "50"]
    gpus_per_run: 0                  # Ray only
    compare: [[sac mle, sac her]]    # --report: these methods also against each other (first minus second)
"""

from __future__ import annotations

import argparse
import os
import sys

from sb3_skewfit.zoo.config import plain_text
from sb3_skewfit.zoo.sweep.report import report
from sb3_skewfit.zoo.sweep.runs import (
    LOCK_STALE_S,
    RESULT_NAME,
    RunLock,
    execute_run,
    newest_checkpoint,
    read_finished,
    read_result,
    result_steps,
    run_local,
)
from sb3_skewfit.zoo.sweep.spec import RunSpec, Sweep, SweepError

__all__ = [
    "LOCK_STALE_S",
    "RESULT_NAME",
    "RunLock",
    "RunSpec",
    "Sweep",
    "SweepError",
    "execute_run",
    "main",
    "newest_checkpoint",
    "read_finished",
    "read_result",
    "report",
    "result_steps",
    "run_local",
]


# --------------------------------------------------------------------------------------- CLI
def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        prog="sb3_skewfit sweep",
        description=plain_text((__doc__ or "").split("\n\n")[0]),
        epilog="Re-running the same command finishes an interrupted sweep; --report aggregates it.",
    )
    parser.add_argument("sweep_file", nargs="?", help="a sweep YAML (keys as in the flags below)")
    parser.add_argument("--out", default=None, help="the sweep folder (default: logs/sweeps/<name>)")
    parser.add_argument("--algos", nargs="+", default=None)
    parser.add_argument("--envs", nargs="+", default=None)
    parser.add_argument("--variants", nargs="+", default=None, help="config variants; 'default' is the env id's entry")
    parser.add_argument("--seeds", nargs="+", type=int, default=None)
    parser.add_argument(
        "--overrides", nargs="+", default=None, help="run (or report) only these overrides of the sweep file, by name"
    )
    parser.add_argument("-n", "--n-timesteps", type=int, default=None)
    parser.add_argument("--save-freq", type=int, default=None, help="steps between checkpoint sets (resume points)")
    parser.add_argument("--jobs", type=int, default=None, help="local runs at a time (default: the cores)")
    parser.add_argument("--ray-address", default=None, help="run on Ray: 'auto' or HOST:PORT (pip install sb3_skewfit[ray])")
    parser.add_argument("--report", action="store_true", help="aggregate the runs (finished and partial) and run nothing")
    parser.add_argument(
        "--table", default="results.md", help="the report's table file in <out>/report (e.g. one per set of --seeds)"
    )
    parser.add_argument("--dry-run", action="store_true", help="list the runs and their state, run nothing")
    args = parser.parse_args(argv)
    flags = {
        "out": args.out,
        "algos": args.algos,
        "envs": args.envs,
        "seeds": args.seeds,
        "n_timesteps": args.n_timesteps,
        "save_freq": args.save_freq,
        "variants": (
            None if args.variants is None else [None if v in ("default", "none", "null") else v for v in args.variants]
        ),
    }
    if args.sweep_file:
        sweep = Sweep.from_file(args.sweep_file, **flags)
    else:
        if args.out is None:
            raise SweepError("give a sweep file or --out FOLDER (and --algos/--envs/--variants/--seeds/-n)")
        sweep = Sweep(**{k: v for k, v in flags.items() if v is not None})
    if args.overrides is not None:
        sweep.select_overrides(args.overrides)
    if args.jobs is not None and args.jobs < 1:
        raise SweepError(f"--jobs must be >= 1, got {args.jobs}")
    if args.report:
        paths = report(sweep, table=args.table)
        with open(paths["table"]) as f:
            print(f.read())
        for path in paths.values():
            print(f"wrote {path}")
        return
    if args.dry_run:
        for spec in sweep.runs():
            run_dir = os.path.join(sweep.out, "runs", spec.run_id)
            result = read_result(run_dir)
            if result is not None and result_steps(result) < spec.n_timesteps:
                state = f"done at {result_steps(result)} steps: extended to {spec.n_timesteps}"
            elif result is None and read_finished(sweep.out, spec) is not None:
                state = "done (in the report's raw data)"
            else:
                state = "done" if result else ("started" if os.path.isdir(run_dir) else "to run")
            print(f"{spec.run_id}: {state}")
        return
    if args.ray_address:
        from sb3_skewfit.zoo.sweep.ray_backend import run_ray

        counts = run_ray(sweep, args.ray_address)
    else:
        counts = run_local(sweep, args.jobs)
    if counts["failed"]:
        sys.exit(1)
