"""The benchmark scripts stay runnable: a rename in the package cannot break one silently.

Every script (``benchmarks/<kind>/*.py``, and those still at ``benchmarks/``) shows its ``--help``
(the script and its top-level imports load, its parser builds), and every ``from sb3_skewfit...
import name`` anywhere in it, inside its functions included, still names something that exists.
The perf/ and analysis/ scripts also run for real in their cheapest form, tiny sizes given by their
own flags, with one thread: seconds each; the heavier ones are marked slow. The analysis scripts
read a finished run: a tiny Four Rooms sweep made once for all of them.
"""

import ast
import importlib
import json
import os
import shlex
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

BENCHMARKS = Path(__file__).resolve().parent.parent / "benchmarks"
KINDS = ("perf", "paper", "analysis")
SCRIPTS = sorted(
    p
    for p in [*BENCHMARKS.glob("*.py"), *(q for kind in KINDS for q in (BENCHMARKS / kind).glob("*.py"))]
    if not p.name.startswith("_")
)
IDS = [p.relative_to(BENCHMARKS).as_posix() for p in SCRIPTS]
ENV = dict(os.environ, OMP_NUM_THREADS="1", MUJOCO_GL="egl", PYTHONWARNINGS="ignore")

# The cheapest real form of each perf/ and analysis/ script: its own flags at tiny sizes. {tmp}: a
# folder of the test's own; {sweep} / {run}: the tiny Four Rooms sweep and its one run.
TINY = {
    "perf/bench_skew.py": "--slots 10000 --calls 5 --states 2000 --threads 1",
    "perf/bench_sac_update.py": "--threads 1 --updates 2 --rounds 1",
    "perf/bench_throughput.py": "--steps 110 --learning-starts 100",
    "perf/bench_frames.py": "--size 300 --real-steps 100",
    "perf/bench_refresh.py": "--frames 300 --real-frames 20 --n-samples 2 --repeats 1 --train-batches 0",
    "perf/bench_refresh_candidates.py": "--sizes 400 --candidates 100 --real-frames 40 --train-batches 2 --n-samples 2",
    "perf/bench_refresh_staleness.py": "--sweep {sweep} --runs sac_SkewFit-FourRooms-v0_default_default_seed0 --age 0 "
    "--candidates 50 --fewer-samples 1 --out {tmp}/staleness.md",
    "perf/bench_diagnostics_cost.py": "--frames 600 --repeats 1",
    "perf/bench_refresh_ant.py": "--sizes 600 1200 --candidates 300 --train-batches 2 --sac-updates 1 --env-steps 5 "
    "--runs 20000 --bins 4",
    "perf/bench_encode_chunk.py": "--frames 300 --chunk-sizes 64 256 --threads 1 --repeats 1 --out {tmp}/encode.md",
    "perf/bench_scenes.py": "--ids SkewFit/VisualDoor-v0 --steps 50 --repeats 1 --subproc-envs 0",
    "perf/bench_visual_timed_run.py": "--device cpu --tiny -n 200 --eval-freq 100 --eval-episodes 1 "
    "--log-folder {tmp}/logs --out {tmp}/report.md",
    "analysis/bench_estimator_noise.py": "--runs {run} --states 200",
    "analysis/bench_skew_truncation.py": "--runs {run} --alphas -2 --ratios none 10",
    "analysis/four_rooms_goal_grid.py": "{sweep} --seed 0 --output {tmp}/grid.png",
    "analysis/ant_visited_positions.py": "--runs {run} --labels tiny --output {tmp}/visited.png --counts {tmp}/v.npz",
    "paper/bench_goal_proposals.py": "--calibrate SkewFit/VisualDoor-v0 --reference 30 --reference-rollout 30 "
    "--check-frames 30",
}
# Over ~20 s with one thread: SAC and the VAE at the settings they measure.
SLOW = {
    "perf/bench_table2_throughput.py": "--configs 1t --window 20 --learning-starts 200 --phase skew --batch-size 32 "
    "--stored-frames 500 --density-candidates 100 --density-neighbors 1 --encode-chunk-size 64",
    "analysis/bench_skew_stability.py": "--steps 2000 --seeds 0 --jobs 1 --modes alg2_uniform_and_p_skewed "
    "--skewed-batches 5 --out {tmp}/stability.json",
}
# paper/: reproductions at the paper's sizes, or reading the runs of a sweep: --help, and the tiny
# form above where a script has one without a trained run.
HELP_ONLY = {i for i in IDS if i.startswith("paper/")}

# Runs every script's --help in one process (torch and the package load once), each as
# "python SCRIPT --help" would: its own folder first on the path, the helpers not yet imported.
HELP_RUNNER = r"""
import contextlib, io, json, os, runpy, sys, traceback
base_path = [p for p in sys.path if p not in ("", os.getcwd())]
results = {}
for path in sys.argv[1:]:
    sys.path[:] = [os.path.dirname(path), *base_path]
    for helper in ("_report", "_timing"):
        sys.modules.pop(helper, None)
    sys.argv = [path, "--help"]
    out = io.StringIO()
    try:
        with contextlib.redirect_stdout(out):
            runpy.run_path(path, run_name="__main__")
        status = "no exit"
    except SystemExit as e:
        status = e.code or 0
    except BaseException:
        status = traceback.format_exc()[-3000:]
    results[path] = {"status": status, "stdout": out.getvalue()[:2000]}  # the usage line comes first
print("RESULTS" + json.dumps(results))
"""


def package_imports(path: Path) -> list[tuple[str, str | None, int]]:
    """``(module, name or None, line)`` of every import of ``sb3_skewfit`` in a script."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == "sb3_skewfit":
            found += [(node.module, alias.name, node.lineno) for alias in node.names]
        elif isinstance(node, ast.Import):
            found += [(a.name, None, node.lineno) for a in node.names if a.name.split(".")[0] == "sb3_skewfit"]
    return found


def test_there_are_benchmarks():
    assert len(SCRIPTS) >= 20 and all(p.name.startswith(("bench_", "four_rooms_", "ant_")) for p in SCRIPTS)
    assert all(p.parent.name in KINDS for p in SCRIPTS), IDS
    # Every perf/ and analysis/ script runs in a tiny form, or is slow, and the lists name scripts that exist.
    for script in IDS:
        assert script in TINY or script in SLOW or script in HELP_ONLY, f"{script}: give it a tiny form in TINY"
    assert set(TINY) | set(SLOW) <= set(IDS)


def test_readme_lists_every_script():
    readme = (BENCHMARKS / "README.md").read_text()
    missing = [script for script in IDS if f"({script})" not in readme]
    assert not missing, f"benchmarks/README.md does not list {missing}"


@pytest.mark.parametrize("path", SCRIPTS, ids=IDS)
def test_benchmark_imports_resolve(path):
    missing = []
    for module, name, line in package_imports(path):
        try:
            imported = importlib.import_module(module)
        except ImportError as e:
            missing.append(f"line {line}: {module} ({e})")
            continue
        if name is not None and not hasattr(imported, name):
            try:
                importlib.import_module(f"{module}.{name}")  # a submodule
            except ImportError:
                missing.append(f"line {line}: {module}.{name}")
    assert not missing, f"{path.name} imports what the package no longer has: {missing}"


@pytest.fixture(scope="module")
def help_results() -> dict:
    result = subprocess.run(
        [sys.executable, "-c", HELP_RUNNER, *map(str, SCRIPTS)],
        cwd=BENCHMARKS.parent,
        capture_output=True,
        text=True,
        timeout=600,
        env=ENV,
    )
    assert "RESULTS" in result.stdout, result.stderr[-3000:]
    return json.loads(result.stdout.split("RESULTS", 1)[1])


@pytest.mark.parametrize("path", SCRIPTS, ids=IDS)
def test_benchmark_help_runs(path, help_results):
    result = help_results[str(path)]
    assert result["status"] == 0, result["status"]
    assert "usage" in result["stdout"].lower()


@pytest.fixture(scope="module")
def tiny_four_rooms_sweep(tmp_path_factory) -> Path:
    """A finished one-run Four Rooms sweep (Skew-Fit, 300 steps, a tiny SAC and VAE), its raw data
    exported as ``sweep --report`` exports it (``report/runs/``)."""
    from sb3_skewfit.zoo.sweep import Sweep
    from sb3_skewfit.zoo.sweep.report import export_raw

    folder = tmp_path_factory.mktemp("sweep")
    spec = {
        "name": "tiny",
        "out": str(folder / "tiny"),
        "envs": ["SkewFit/FourRooms-v0"],
        "variants": [None],
        "seeds": [0],
        "n_timesteps": 300,
        "save_freq": 300,
        "overrides": {
            "default": [
                "policy_kwargs:dict(net_arch=[32,32])",
                "learning_starts:100",
                "batch_size:64",
                "callback:[{'sb3_skewfit.callbacks.VAETrainingCallback': dict(schedule=[dict(until=None, every=100, "
                "batches=5)], vae_kwargs=dict(hidden_sizes=[32, 32]), entropy_samples=200)}]",
            ]
        },
        "train_args": ["--eval-freq", "300", "--eval-episodes", "1", "--final-eval-episodes", "5", "--verbose", "0"],
    }
    path = folder / "tiny.yml"
    path.write_text(yaml.safe_dump(spec))
    result = subprocess.run(
        [sys.executable, "-m", "sb3_skewfit.cli", "sweep", str(path), "--jobs", "1"],
        cwd=folder,
        capture_output=True,
        text=True,
        timeout=300,
        env=ENV,
    )
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    assert export_raw(Sweep.from_file(str(path)))
    return folder / "tiny"


def run_tiny(script: str, args: str, tmp_path: Path, request) -> None:
    values = {"tmp": str(tmp_path)}
    if "{sweep}" in args or "{run}" in args:
        sweep = request.getfixturevalue("tiny_four_rooms_sweep")
        values.update(sweep=str(sweep), run=str(next((sweep / "runs").iterdir())))
    result = subprocess.run(
        [sys.executable, str(BENCHMARKS / script), *shlex.split(args.format(**values))],
        cwd=BENCHMARKS.parent,
        capture_output=True,
        text=True,
        timeout=600,
        env=ENV,
    )
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-3000:]
    assert result.stdout.strip(), "no report"


@pytest.mark.parametrize("script", sorted(TINY))
def test_benchmark_tiny_run(script, tmp_path, request):
    run_tiny(script, TINY[script], tmp_path, request)


@pytest.mark.slow
@pytest.mark.parametrize("script", sorted(SLOW))
def test_benchmark_tiny_run_slow(script, tmp_path, request):
    run_tiny(script, SLOW[script], tmp_path, request)


def test_refresh_staleness_summary_divides_by_each_runs_noise(tmp_path, monkeypatch):
    """``bench_refresh_staleness.py --summarize``: each run's TV over its own "full (again)" row,
    ranged over the rows (runs x draws) of one env and --age, with the multiple's mean."""
    for folder in (BENCHMARKS, BENCHMARKS / "paper", BENCHMARKS / "perf"):
        monkeypatch.syspath_prepend(str(folder))
    summarize = importlib.import_module("bench_refresh_staleness").summarize

    def row(run: str, label: str, tv: float, spread: float, ess: float = 0.5) -> str:
        return f"| {run} | 100 | 50 (50) | {label} | -1 | {tv:.4f} | {ess} | -1.2 | {spread:.4f} | 0.4 |"

    report = tmp_path / "r.md"
    report.write_text(
        "`python benchmarks/perf/bench_refresh_staleness.py --sweep s --runs a b --age 50`\n"
        + "\n".join(
            [
                row("sac_SkewFit-FourRooms-v0_default_default_seed0", "full (again)", 0.01, 0.02),
                row("sac_SkewFit-FourRooms-v0_default_default_seed0", "stale (every state)", 0.05, 0.04, 0.45),
                row("sac_SkewFit-FourRooms-v0_default_default_seed1", "full (again)", 0.02, 0.01),
                row("sac_SkewFit-FourRooms-v0_default_default_seed1", "stale (every state)", 0.03, 0.05, 0.6),
                row("sac_SkewFit-FourRooms-v0_default_default_seed1", "stale (every state)", 0.07, 0.03, 0.3),
            ]
        )
    )
    lines = summarize([str(report)])
    stale = next(line for line in lines if "stale (every state)" in line)
    assert (
        stale == "| SkewFit-FourRooms-v0 | 50 | stale (every state) | 2 | 3 | 0.0300-0.0700 | 1.5-5.0 | 3.3 "
        "| 0.0300-0.0500 | 2.0-5.0 | 3.3 | -0.050 (-0.200, +0.100) |"
    )


def test_skew_truncation_reads_an_experiment_folder_as_its_sweep_run(tiny_four_rooms_sweep, tmp_path):
    """``bench_skew_truncation.py --runs`` takes the experiment folder of a run (``sb3_skewfit train
    --save-replay-buffer``) as well as a sweep run folder: the same buffer, the same rows."""
    run = next((tiny_four_rooms_sweep / "runs").iterdir())
    experiment = next((run / "logs" / "sac").glob("SkewFit-FourRooms-v0_*"))
    rows = []
    for folder in (run, experiment):
        out = tmp_path / f"{folder.name}.md"
        script = BENCHMARKS / "analysis" / "bench_skew_truncation.py"
        result = subprocess.run(
            [sys.executable, str(script), "--runs", str(folder), "--ratios", "none", "10", "--out", str(out)],
            cwd=BENCHMARKS.parent,
            capture_output=True,
            text=True,
            timeout=300,
            env=ENV,
        )
        assert result.returncode == 0, result.stderr[-2000:]
        table = [line.split("|")[2:] for line in out.read_text().splitlines() if line.startswith(f"| {folder.name} |")]
        assert len(table) == 2  # the run's alpha, untruncated and at 10
        rows.append(table)
    assert rows[0] == rows[1]
