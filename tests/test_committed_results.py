"""Every table the docs build from a committed sweep report is rebuilt, byte for byte, from the
committed raw data alone, by the command the docs page gives for it.

A table whose runs' raw files are missing from the repository (ignored, forgotten, renamed) fails
here: its rebuild has no finished run to count.
"""

from __future__ import annotations

import glob
import os
import re
import shlex
import shutil

import pytest

from sb3_skewfit.zoo.sweep import main as sweep_main

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
COMMAND = re.compile(r"^\s*(sb3_skewfit sweep \S+\.yml --out docs/results/\S+ .*--report.*?)\s*(#.*)?$", re.MULTILINE)


def _rebuild_commands() -> list[str]:
    commands = []
    for page in sorted(glob.glob(os.path.join(ROOT, "docs", "**", "*.md"), recursive=True)):
        with open(page) as f:
            commands += [m.group(1) for m in COMMAND.finditer(f.read())]
    return commands


def test_the_docs_give_rebuild_commands():
    assert _rebuild_commands(), "no docs page gives a 'sb3_skewfit sweep ... --out docs/results/... --report' command"


@pytest.mark.parametrize("command", _rebuild_commands())
def test_a_committed_table_is_rebuilt_from_its_committed_raw_data(command, tmp_path, monkeypatch, capsys):
    argv = shlex.split(command)[2:]
    out = argv[argv.index("--out") + 1]
    table = argv[argv.index("--table") + 1] if "--table" in argv else "results.md"
    committed = os.path.join(ROOT, out, "report")
    assert os.path.isfile(os.path.join(committed, table)), f"{out}/report/{table} is not committed"
    copy = tmp_path / "out"
    shutil.copytree(committed, copy / "report")
    argv[argv.index("--out") + 1] = str(copy)
    monkeypatch.chdir(ROOT)  # the sweep file's path is relative to the repository
    sweep_main(argv)
    capsys.readouterr()
    with open(os.path.join(committed, table)) as f:
        expected = f.read()
    rebuilt = (copy / "report" / table).read_text()
    assert rebuilt == expected, f"{table} does not follow from the committed raw data in {out}/report/runs"
    stem = os.path.splitext(table)[0]
    with open(os.path.join(committed, f"{stem}_comparisons.json")) as f:
        assert (copy / "report" / f"{stem}_comparisons.json").read_text() == f.read()


# Benchmark reports rebuilt from their committed raw results: (the command, the report it writes).
REPORT_ONLY = [
    ("benchmarks/paper/bench_vae_skew_dataset.py table1 --report-only", "benchmarks/results/vae_skew_table1.md"),
    (
        "benchmarks/paper/bench_vae_skew_dataset.py table1 --open-fraction 0.03 --report-only",
        "benchmarks/results/vae_skew_table1_open0.03.md",
    ),
]


@pytest.mark.parametrize(("command", "report"), REPORT_ONLY)
def test_a_committed_benchmark_report_is_rebuilt_from_its_committed_raw_results(command, report, tmp_path, monkeypatch):
    assert os.path.isfile(os.path.join(ROOT, report)), f"{report} is not committed"
    import runpy
    import sys

    out = tmp_path / "report.md"
    script, *args = shlex.split(command)
    monkeypatch.chdir(ROOT)
    monkeypatch.setattr(sys, "argv", [script, *args, "--out", str(out)])
    runpy.run_path(script, run_name="__main__")
    with open(os.path.join(ROOT, report)) as f:
        assert out.read_text() == f.read(), f"{report} does not follow from its committed raw results"
