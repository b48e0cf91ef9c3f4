"""Output of the benchmark scripts: the command line they ran with and their Markdown report."""

from __future__ import annotations

import argparse
import os
import platform
import shlex
import sys


def add_output_args(parser: argparse.ArgumentParser) -> None:
    """``--out FILE`` (write the Markdown report there) and ``--append``."""
    parser.add_argument("--out", default=None, help="write the Markdown report here")
    parser.add_argument("--append", action="store_true", help="append to --out instead of overwriting it")


def command_line(argv: list[str] | None) -> str:
    """The command that reproduces this run, e.g. ``python benchmarks/perf/bench_x.py --steps 10``."""
    script = os.path.relpath(sys.argv[0]) if sys.argv and sys.argv[0] else "benchmarks/<kind>/<script>.py"
    return shlex.join(["python", script, *(sys.argv[1:] if argv is None else argv)])


def emit(lines: list[str], args: argparse.Namespace) -> str:
    """Print the report and write it to ``args.out`` (appended with ``args.append``, after a blank
    line, so that a table above it ends where the new report starts)."""
    text = "\n".join(lines)
    print(text)
    if args.out:
        after = args.append and os.path.exists(args.out) and os.path.getsize(args.out) > 0
        with open(args.out, "a" if args.append else "w") as fh:
            fh.write(("\n" if after else "") + text + "\n")
    return text


def machine() -> str:
    """The CPU model (from /proc/cpuinfo where there is one), visible cores, RAM and OS."""
    cpu = platform.processor() or "unknown CPU"
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    try:
        mem = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30
    except (ValueError, OSError, AttributeError):  # no sysconf (Windows)
        mem = float("nan")
    return f"{cpu}, {os.cpu_count()} cores visible, {mem:.0f} GiB RAM, {platform.system()} {platform.release()}"
