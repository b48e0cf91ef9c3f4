"""``sb3_skewfit sweep --report``: every evaluation as CSV / JSON, learning curves as PNG, a markdown table."""

from __future__ import annotations

import csv
import json
import os
from collections.abc import Iterator
from typing import Any

from sb3_skewfit.sweep.runs import config_alpha, experiment_folders, read_result, result_steps, run_evaluations
from sb3_skewfit.sweep.spec import Sweep


# ------------------------------------------------------------------------------------ report
def read_results(sweep: Sweep) -> dict[str, dict[str, Any] | None]:
    """Run id -> the run's ``result.json`` (None while it is not done)."""
    return {spec.run_id: read_result(os.path.join(sweep.out, "runs", spec.run_id)) for spec in sweep.runs()}


def iter_evaluation_rows(sweep: Sweep, results: dict[str, dict[str, Any] | None] | None = None) -> Iterator[dict[str, Any]]:
    """One row per (run, evaluation step, metric), finished and partial runs alike (``results``:
    :func:`read_results` of the sweep, read here when not given)."""
    results = read_results(sweep) if results is None else results
    for spec in sweep.runs():
        run_dir = os.path.join(sweep.out, "runs", spec.run_id)
        if not os.path.isdir(run_dir):
            continue
        result = results[spec.run_id]
        evaluations = result["evaluations"] if result else run_evaluations(run_dir, spec.algo)
        alpha = result["alpha"] if result else config_alpha(experiment_folders(run_dir, spec.algo))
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


def report(sweep: Sweep, last_n: int = 2) -> dict[str, str]:
    """Write ``<out>/report/``: evaluations.csv/.json, curves_<metric>.png and results.md; return the paths."""
    import numpy as np

    folder = os.path.join(sweep.out, "report")
    os.makedirs(folder, exist_ok=True)
    run_results = read_results(sweep)
    rows = list(iter_evaluation_rows(sweep, run_results))
    paths = {
        "csv": os.path.join(folder, "evaluations.csv"),
        "json": os.path.join(folder, "evaluations.json"),
        "table": os.path.join(folder, "results.md"),
    }
    columns = ["run_id", "algo", "env", "variant", "override", "alpha", "seed", "step", "metric", "value", "finished"]
    with open(paths["csv"], "w", newline="") as f:
        writer = csv.DictWriter(f, columns)
        writer.writeheader()
        writer.writerows(rows)
    with open(paths["json"], "w") as f:
        json.dump(rows, f, indent=1)
    for metric in sorted({r["metric"] for r in rows} - {"reward"}):
        paths[f"curves_{metric}"] = _plot_curves(rows, metric, os.path.join(folder, f"curves_{metric}.png"))

    # Finished runs report the steps they were trained to (a sweep extended with -n has several).
    steps = sorted({result_steps(r) for r in run_results.values() if r is not None} or {sweep.n_timesteps})
    lines = [
        f"# Sweep {sweep.name or os.path.basename(os.path.normpath(sweep.out))}",
        "",
        f"{' or '.join(str(n) for n in steps)} env steps per finished run; mean +- std over seeds. "
        "'final' is the CLI's final evaluation "
        f"(deterministic policy on the env's own goals); 'last {last_n}' averages the last {last_n} evaluations "
        "of the learning curve. Partial runs are counted in 'last' only, and marked.",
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
    lines.append(
        "| env | method | alpha | runs done | "
        + " | ".join(f"final {m}" for m in metrics)
        + f" | success, last {last_n} | per seed (final success) |"
    )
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
        per_seed = ", ".join(
            f"{r['spec']['seed']}: {r['final']['success_rate']:.2f}" for r in results if "success_rate" in r["final"]
        )
        lines.append(
            f"| {env} | {label} | {', '.join(f'{a:g}' for a in alphas) or '-'} | {len(results)} of "
            f"{len(sweep.seeds)} | " + " | ".join(cells) + f" | {last_cell} | {per_seed} |"
        )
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
    for ax, env in zip(axes[0], envs, strict=False):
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
