"""``sb3_skewfit sweep --report``: every evaluation as CSV / JSON, learning curves as PNG, a markdown table."""

from __future__ import annotations

import contextlib
import csv
import glob
import json
import os
import re
import shutil
from collections.abc import Iterator
from typing import Any

from sb3_skewfit.statistics import compare_arms, format_comparison, format_summary, seed_summary
from sb3_skewfit.zoo.sweep.runs import (
    ATTEMPTS_NAME,
    PARTIAL_NAME,
    RESULT_NAME,
    collect_partial,
    config_alpha,
    experiment_folders,
    exported_run_dir,
    read_attempts,
    read_result,
    result_steps,
    run_evaluations,
)
from sb3_skewfit.zoo.sweep.spec import Sweep, SweepError


# ------------------------------------------------------------------------------------ report
def read_results(sweep: Sweep) -> dict[str, dict[str, Any] | None]:
    """Run id -> the run's ``result.json`` (None while it is not done)."""
    return {spec.run_id: read_result(os.path.join(sweep.out, "runs", spec.run_id)) for spec in sweep.runs()}


def iter_evaluation_rows(
    sweep: Sweep,
    results: dict[str, dict[str, Any] | None] | None = None,
    partials: dict[str, dict[str, Any] | None] | None = None,
) -> Iterator[dict[str, Any]]:
    """One row per (run, evaluation step, metric), finished and partial runs alike (``results``:
    :func:`read_results` of the sweep, read here when not given; ``partials``: the unfinished
    runs' exported records, :func:`read_exported`, read from the run folders when not given)."""
    results = read_results(sweep) if results is None else results
    for spec in sweep.runs():
        run_dir = os.path.join(sweep.out, "runs", spec.run_id)
        result = results[spec.run_id]
        if result is None and partials is not None:
            partial = partials[spec.run_id]
            if partial is None:
                continue
            evaluations, alpha = partial["evaluations"], partial["alpha"]
        elif result is None:
            if not os.path.isdir(run_dir):
                continue
            evaluations, alpha = run_evaluations(run_dir, spec.algo), config_alpha(experiment_folders(run_dir, spec.algo))
        else:
            evaluations, alpha = result["evaluations"], result["alpha"]
        for row in evaluations:
            for metric, value in row.items():
                if metric == "step":
                    continue
                yield {
                    "run_id": spec.run_id,
                    "algo": spec.algo,
                    "env": spec.env,
                    "variant": spec.variant or "default",
                    "override": spec.override,
                    "alpha": alpha,
                    "seed": spec.seed,
                    "step": row["step"],
                    "metric": metric,
                    "value": value,
                    "finished": result is not None,
                }


def method_label(row: dict[str, Any]) -> str:
    parts = [row["algo"], row["variant"]]
    if row["override"] != "default":
        parts.append(row["override"])
    return " ".join(parts)


def export_raw(sweep: Sweep) -> dict[str, str]:
    """Copy the raw data of every run into ``<out>/report/runs/<run id>/`` (small files, to commit
    beside a table): ``result.json`` of a finished run (spec, alpha, attempts, the learning curve
    and the final evaluation with its per-episode values) or ``partial.json`` of one that has not
    finished (spec, alpha, attempts, the curve so far and the step of its newest save:
    :func:`~sb3_skewfit.zoo.sweep.runs.collect_partial`), ``config.yml`` (rl_zoo3's saved config)
    and ``resolved_config.py`` (the config the run was trained from). Runs already exported and
    no longer on disk are kept; a run's ``partial.json`` goes once it has finished. Return run id
    -> the exported folder."""
    exported: dict[str, str] = {}
    for spec in sweep.runs():
        run_dir = os.path.join(sweep.out, "runs", spec.run_id)
        target = exported_run_dir(sweep.out, spec.run_id)
        result = read_result(run_dir)
        folders = experiment_folders(run_dir, spec.algo)
        if result is None:
            partial = collect_partial(spec, run_dir) if os.path.isdir(run_dir) else None
            if partial is not None and not os.path.isfile(os.path.join(target, RESULT_NAME)):
                os.makedirs(target, exist_ok=True)
                _write_json(os.path.join(target, PARTIAL_NAME), partial)
                _copy_config_files(folders, target)
            if any(os.path.isfile(os.path.join(target, name)) for name in (RESULT_NAME, PARTIAL_NAME)):
                exported[spec.run_id] = target
            continue
        os.makedirs(target, exist_ok=True)
        full = dict(result)
        final_path = os.path.join(folders[-1], "final_evaluation.json") if folders else ""
        if os.path.isfile(final_path):
            with open(final_path) as f:
                full["final"] = json.load(f)  # with the per-episode values
        if os.path.isfile(os.path.join(run_dir, ATTEMPTS_NAME)):
            full["attempt_log"] = read_attempts(run_dir)
        _write_json(os.path.join(target, RESULT_NAME), full)
        _copy_config_files(folders, target)
        with contextlib.suppress(FileNotFoundError):
            os.remove(os.path.join(target, PARTIAL_NAME))  # superseded by the result
        exported[spec.run_id] = target
    return exported


def _write_json(path: str, data: Any) -> None:
    with open(path, "w") as f:
        json.dump(data, f, indent=1)


def _copy_config_files(folders: list[str], target: str) -> None:
    for name, source in _config_files(folders).items():
        shutil.copyfile(source, os.path.join(target, name))


def _conf_file(args_path: str) -> str | None:
    """The ``conf_file`` of rl_zoo3's ``args.yml`` (read as text: it holds python-tagged YAML)."""
    if not os.path.isfile(args_path):
        return None
    with open(args_path) as f:
        match = re.search(r"^\s*- - conf_file\n\s+- (.+)$", f.read(), re.MULTILINE)
    return match.group(1).strip().strip("'\"") if match else None


def _config_files(folders: list[str]) -> dict[str, str]:
    """``config.yml`` and ``resolved_config.py`` of a run's newest attempt, where they exist."""
    files: dict[str, str] = {}
    for folder in reversed(folders):
        for path in glob.glob(os.path.join(folder, "*", "config.yml")):
            files.setdefault("config.yml", path)
            conf = _conf_file(os.path.join(os.path.dirname(path), "args.yml"))
            resolved = os.path.join(os.path.dirname(path), "resolved_config.py")
            for candidate in (resolved, conf):
                if candidate and str(candidate).endswith(".py") and os.path.isfile(str(candidate)):
                    files.setdefault("resolved_config.py", str(candidate))
        if files:
            break
    return files


def read_exported(sweep: Sweep, name: str = RESULT_NAME) -> dict[str, dict[str, Any] | None]:
    """Run id -> its exported ``result.json`` (:func:`export_raw`), or with ``name=PARTIAL_NAME`` the
    ``partial.json`` of a run that has not finished; None where there is none."""
    return {spec.run_id: read_result(exported_run_dir(sweep.out, spec.run_id), name) for spec in sweep.runs()}


def _final_label(metric: str) -> str:
    """The column of a final metric: ``final_distance`` as it is, ``success_rate`` as ``final success_rate``."""
    return metric.replace("_", " ") if metric.startswith("final_") else f"final {metric.replace('_', ' ')}"


def _final_value(result: dict[str, Any], metric: str) -> float | None:
    value = result["final"].get(metric)
    return float(value) if isinstance(value, (int, float)) else None


def report(sweep: Sweep, last_n: int = 2, table: str = "results.md") -> dict[str, str]:
    """Write ``<out>/report/``: the raw data of every run, finished or not (:func:`export_raw`),
    evaluations.csv/.json, curves_<metric>.png, the table ``table`` (results.md; a sweep
    restricted to some seeds may name its own) and its comparisons (JSON); return the paths.
    A table of another name gets its own evaluations and curves (``<stem>_evaluations.csv``,
    ``<stem>_curves_<metric>.png``), so one report per set of seeds leaves the others' intact.

    The table is built from the exported raw files alone, so a committed report folder rebuilds
    it (``--report`` with ``--out`` at the folder that holds ``report/``) where the runs are gone,
    a partial table (runs not finished: their curves so far and the step of their newest save) too.
    Each final metric is the mean over seeds, the sample std and the 95% t interval, with n
    (:mod:`sb3_skewfit.statistics`); every method is compared with the env's first method, and
    the pairs of the sweep's ``compare`` with each other (difference, Welch 95% interval, Welch's t-test).
    """
    folder = os.path.join(sweep.out, "report")
    os.makedirs(folder, exist_ok=True)
    export_raw(sweep)
    run_results = read_exported(sweep)
    partials = {k: None if run_results[k] else v for k, v in read_exported(sweep, PARTIAL_NAME).items()}
    rows = list(iter_evaluation_rows(sweep, run_results, partials))
    stem = os.path.splitext(table)[0]
    prefix = "" if stem == "results" else f"{stem}_"
    paths = {
        "csv": os.path.join(folder, f"{prefix}evaluations.csv"),
        "json": os.path.join(folder, f"{prefix}evaluations.json"),
        "table": os.path.join(folder, table),
    }
    columns = ["run_id", "algo", "env", "variant", "override", "alpha", "seed", "step", "metric", "value", "finished"]
    with open(paths["csv"], "w", newline="") as f:
        writer = csv.DictWriter(f, columns)
        writer.writeheader()
        writer.writerows(rows)
    with open(paths["json"], "w") as f:
        json.dump(rows, f, indent=1)
    for metric in sorted({r["metric"] for r in rows} - {"reward"}):
        paths[f"curves_{metric}"] = _plot_curves(rows, metric, os.path.join(folder, f"{prefix}curves_{metric}.png"))

    # Finished runs report the steps they were trained to (a sweep extended with -n has several).
    steps = sorted({result_steps(r) for r in run_results.values() if r is not None} or {sweep.n_timesteps})
    episodes = sorted({int(r["final"]["n_episodes"]) for r in run_results.values() if r and "n_episodes" in r["final"]})
    lines = [
        f"# Sweep {sweep.name or os.path.basename(os.path.normpath(sweep.out))}",
        "",
        f"{' or '.join(str(n) for n in steps)} env steps per finished run. Each cell: mean over seeds "
        "± sample std [95% t interval of the mean] (n seeds). 'final' is the CLI's final evaluation "
        f"({' or '.join(map(str, episodes)) or '-'} episodes, deterministic policy, on evaluation goals "
        f"from a stream independent of training); 'last {last_n}' averages the last {last_n} evaluations "
        "of the learning curve. Partial runs are counted in 'last' only, and marked. Raw data of every "
        "finished run: `runs/<run id>/`.",
        "",
    ]
    finals: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for spec in sweep.runs():
        result = run_results[spec.run_id]
        key = (spec.env, method_label({"algo": spec.algo, "variant": spec.variant or "default", "override": spec.override}))
        finals.setdefault(key, [])
        if result is not None:
            finals[key].append(result)
    metrics = sorted(
        {
            m
            for results in finals.values()
            for r in results
            for m in r["final"]
            if m.startswith(("success", "final_")) and isinstance(r["final"][m], (int, float))
        }
    )
    if any(finals.values()):
        lines += _table_lines(sweep, finals, metrics, _curves(rows, "success_rate"), last_n)
    else:
        lines.append(f"No run of seeds {', '.join(map(str, sweep.seeds))} has finished yet.")
    lines += _comparison_lines(finals, metrics, sweep.compare)
    lines += _resume_lines(finals)
    lines += _partial_lines([p for spec in sweep.runs() if (p := partials[spec.run_id]) is not None])
    with open(paths["table"], "w") as f:
        f.write("\n".join(lines) + "\n")
    paths["comparisons"] = os.path.join(folder, f"{stem}_comparisons.json")
    with open(paths["comparisons"], "w") as f:
        json.dump(_comparisons(finals, metrics, sweep.compare), f, indent=1)
    return paths


def _table_lines(
    sweep: Sweep,
    finals: dict[tuple[str, str], list[dict[str, Any]]],
    metrics: list[str],
    curves: dict[tuple[str, str, int], tuple[list[int], list[float]]],
    last_n: int,
) -> list[str]:
    """The table of final metrics: a row per (env, method), the per-seed successes."""
    lines = []
    lines.append(
        "| env | method | alpha | runs done | "
        + " | ".join(_final_label(m) for m in metrics)
        + f" | success, last {last_n} | per seed (final success) |"
    )
    lines.append("|---|---|---|---|" + "---|" * len(metrics) + "---|---|")
    for (env, label), results in finals.items():
        cells = []
        for m in metrics:
            values = [v for r in results if (v := _final_value(r, m)) is not None]
            cells.append(format_summary(seed_summary(values)) if values else "-")
        last = [
            float(sum(v[-last_n:]) / len(v[-last_n:])) for (e, lab, _), (_, v) in curves.items() if e == env and lab == label
        ]
        partial = sum(1 for (e, lab, seed), _ in curves.items() if e == env and lab == label) - len(results)
        last_cell = format_summary(seed_summary(last)) if last else "-"
        if partial > 0:
            last_cell += f" ({partial} partial)"
        alphas = sorted({r["alpha"] for r in results if r["alpha"] is not None})
        per_seed = ", ".join(
            f"{r['spec']['seed']}: {r['final']['success_rate']:.2f}" for r in results if "success_rate" in r["final"]
        )
        lines.append(
            f"| {env} | {label} | {', '.join(f'{a:g}' for a in alphas) or '-'} | {len(results)} of "
            f"{len(sweep.seeds)} | " + " | ".join(cells) + f" | {last_cell} | {per_seed} |"
        )
    return lines


def _comparisons(
    finals: dict[tuple[str, str], list[dict[str, Any]]], metrics: list[str], pairs: list[list[str]] | None = None
) -> list[dict[str, Any]]:
    """Every method against the first method of its env, then each of the sweep's ``compare`` pairs
    (first minus second) in every env that has both, per final metric (seeds of both with a value)."""
    out = []
    known = sorted({lab for _, lab in finals})
    for a_label, b_label in pairs or []:
        if a_label not in known or b_label not in known:
            raise SweepError(f"sweep: compare names {[a_label, b_label]}; the report's methods are {known}")

    def compare(env: str, label: str, against: str) -> None:
        for m in metrics:
            a = [v for r in finals[(env, label)] if (v := _final_value(r, m)) is not None]
            b = [v for r in finals[(env, against)] if (v := _final_value(r, m)) is not None]
            if a and b:
                out.append({"env": env, "method": label, "against": against, "metric": m, **compare_arms(a, b)})

    for env in dict.fromkeys(e for e, _ in finals):
        labels = [lab for e, lab in finals if e == env and finals[(e, lab)]]
        for label in labels[1:]:
            compare(env, label, labels[0])
        for a_label, b_label in pairs or []:
            if a_label in labels and b_label in labels and b_label != labels[0]:
                compare(env, a_label, b_label)
    return out


def _comparison_lines(
    finals: dict[tuple[str, str], list[dict[str, Any]]], metrics: list[str], pairs: list[list[str]] | None = None
) -> list[str]:
    comparisons = _comparisons(finals, metrics, pairs)
    if not comparisons:
        return []
    lines = [
        "",
        "Method minus the env's first method"
        + (" (then the sweep's `compare` pairs: method minus 'against')" if pairs else "")
        + ": difference of the means [Welch 95% interval], Welch's t-test (two-sided).",
        "",
        "| env | method | against | metric | difference |",
        "|---|---|---|---|---|",
    ]
    for c in comparisons:
        lines.append(f"| {c['env']} | {c['method']} | {c['against']} | {_final_label(c['metric'])} | {format_comparison(c)} |")
    return lines


def _attempt_starts(result: dict[str, Any]) -> list[str]:
    """How each attempt of a run began: ``fresh`` or ``resumed at N`` (the step of the save)."""
    starts = []
    for attempt in result.get("attempt_log", []):
        match = re.fullmatch(r"resumed at (\d+) steps", str(attempt.get("start", "")))
        starts.append(f"resumed at {int(match.group(1)):,}" if match else str(attempt.get("start", "?")))
    return starts


def _resume_lines(finals: dict[tuple[str, str], list[dict[str, Any]]]) -> list[str]:
    """The finished runs trained in more than one attempt: how each attempt began and the steps of
    the run's evaluations (a run resumed off its evaluation grid shows it here)."""
    resumed = [(r, starts) for results in finals.values() for r in results if len(starts := _attempt_starts(r)) > 1]
    if not resumed:
        return []
    lines = [
        "",
        "Runs trained in more than one attempt (each run's `attempts.jsonl`, in its `result.json`): how each "
        "attempt began, and the steps of the run's evaluations.",
        "",
        "| run | attempts | evaluation steps |",
        "|---|---|---|",
    ]
    for r, starts in resumed:
        steps = ", ".join(f"{int(e['step']):,}" for e in r["evaluations"])
        lines.append(f"| {r['run_id']} | {'; '.join(starts)} | {steps or '-'} |")
    return lines


def _partial_lines(partials: list[dict[str, Any]]) -> list[str]:
    """The runs not finished when the report was made: the step of the newest save (where the same
    sweep resumes them), how each attempt began, and the curve so far."""
    if not partials:
        return []
    lines = [
        "",
        "Runs not finished when this report was made (partial: each run's `partial.json`): the step of "
        "its newest save, where the same sweep command resumes it; how each attempt began; its last "
        "evaluation (mean over the evaluation's episodes).",
        "",
        "| run | saved at | attempts | evaluation steps | last evaluation |",
        "|---|---|---|---|---|",
    ]
    for p in partials:
        saved = f"{int(p['saved_steps']):,}" if p.get("saved_steps") is not None else "-"
        steps = ", ".join(f"{int(e['step']):,}" for e in p["evaluations"])
        last = p["evaluations"][-1]
        values = ", ".join(f"{k.replace('_', ' ')} {v:.3f}" for k, v in last.items() if k not in ("step", "reward"))
        lines.append(f"| {p['run_id']} | {saved} | {'; '.join(_attempt_starts(p)) or '-'} | {steps} | {values or '-'} |")
    return lines


def _curves(rows: list[dict[str, Any]], metric: str) -> dict[tuple[str, str, int], tuple[list[int], list[float]]]:
    curves: dict[tuple[str, str, int], tuple[list[int], list[float]]] = {}
    for r in rows:
        if r["metric"] == metric:
            steps, values = curves.setdefault((r["env"], method_label(r), r["seed"]), ([], []))
            steps.append(r["step"])
            values.append(r["value"])
    return curves


def mean_curve(runs: list[tuple[list[int], list[float]]]) -> tuple[Any, Any, Any]:
    """(steps, mean, sample std) over the seeds' learning curves ``runs`` (each (steps, values)).

    Seeds evaluated at different steps (a run resumed off its evaluation grid) are interpolated
    linearly onto every step any of them was evaluated at, within the steps all of them reached;
    one seed is its own curve with std 0.
    """
    import numpy as np

    ordered = []
    for run_steps, run_values in runs:
        order = np.argsort(run_steps)
        ordered.append((np.asarray(run_steps, dtype=float)[order], np.asarray(run_values, dtype=float)[order]))
    start, end = max(s[0] for s, _ in ordered), min(s[-1] for s, _ in ordered)
    grid = np.unique(np.concatenate([s for s, _ in ordered]))
    grid = grid[(grid >= start) & (grid <= end)]
    values = np.stack([np.interp(grid, s, v) for s, v in ordered])
    std = values.std(0, ddof=1) if len(ordered) > 1 else np.zeros(grid.size)
    return grid, values.mean(0), std


def _plot_curves(rows: list[dict[str, Any]], metric: str, path: str) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    curves = _curves(rows, metric)
    envs = sorted({env for env, _, _ in curves})
    fig, axes = plt.subplots(1, len(envs), figsize=(5 * len(envs), 3.8), squeeze=False)
    for ax, env in zip(axes[0], envs, strict=False):
        for label in sorted({lab for e, lab, _ in curves if e == env}):
            runs = [curves[k] for k in curves if k[0] == env and k[1] == label]
            steps, mean, std = mean_curve(runs)
            ax.plot(steps, mean, label=f"{label} ({len(runs)} seed{'s' if len(runs) != 1 else ''})")
            ax.fill_between(steps, mean - std, mean + std, alpha=0.2)  # sample std over seeds
        ax.set_title(env)
        ax.set_xlabel("env steps")
        ax.set_ylabel(metric.replace("_", " "))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
