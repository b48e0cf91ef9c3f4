"""Running the ``sb3_skewfit`` CLI in a subprocess, as a user would (exit status, stderr, files)."""

import os
import subprocess
import sys

CLI = [sys.executable, "-m", "sb3_skewfit.cli"]


def run_cli(args, cwd, timeout=300, isolated_cache=False):
    """Run ``sb3_skewfit ARGS`` in ``cwd``; ``isolated_cache`` keeps goal sets under ``cwd/cache``."""
    env = dict(os.environ, PYTHONWARNINGS="ignore")
    env.pop("SB3_SKEWFIT_DEBUG", None)  # errors must be the one-line user form
    if isolated_cache:
        env["SB3_SKEWFIT_CACHE"] = str(cwd / "cache")
    return subprocess.run(CLI + list(args), cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env)
