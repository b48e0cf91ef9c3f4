"""The benchmark scripts stay runnable: a rename in the package cannot break one silently.

The cheapest form of each is its ``--help`` (the script and its top-level imports load); and every
``from sb3_skewfit... import name`` anywhere in a script, inside its functions included, still
names something that exists.
"""

import ast
import importlib
import subprocess
import sys
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parent.parent / "benchmarks"
KINDS = ("perf", "paper", "analysis")
# Every script: benchmarks/<kind>/*.py, and those not yet in a folder of their kind (benchmarks/*.py).
SCRIPTS = sorted(
    p
    for p in [*BENCHMARKS.glob("*.py"), *(q for k in KINDS for q in (BENCHMARKS / k).glob("*.py"))]
    if not p.name.startswith("_")
)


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
    assert len(SCRIPTS) >= 20 and all(p.name.startswith(("bench_", "four_rooms_")) for p in SCRIPTS)


@pytest.mark.parametrize("path", SCRIPTS, ids=[str(p.relative_to(BENCHMARKS)) for p in SCRIPTS])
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


@pytest.mark.parametrize("path", SCRIPTS, ids=[str(p.relative_to(BENCHMARKS)) for p in SCRIPTS])
def test_benchmark_help_runs(path):
    result = subprocess.run(
        [sys.executable, str(path), "--help"], cwd=BENCHMARKS.parent, capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert "usage" in result.stdout.lower()
