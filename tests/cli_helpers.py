"""Running the ``sb3_skewfit`` CLI in a subprocess, as a user would (exit status, stderr, files)."""

import os
import subprocess
import sys

CLI = [sys.executable, "-m", "sb3_skewfit.cli"]


def run_cli(args, cwd, timeout=300, isolated_cache=False, env=None, preexec_fn=None, command=None):
    """Run ``sb3_skewfit ARGS`` in ``cwd``; ``isolated_cache`` keeps goal sets under ``cwd/cache``;
    ``env``: variables set on top of this process's; ``command``: instead of ``python -m sb3_skewfit.cli``."""
    full_env = dict(os.environ, PYTHONWARNINGS="ignore")
    full_env.pop("SB3_SKEWFIT_DEBUG", None)  # errors must be the one-line user form
    if isolated_cache:
        full_env["SB3_SKEWFIT_CACHE"] = str(cwd / "cache")
    full_env.update(env or {})
    return subprocess.run(
        (command or CLI) + list(args),
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=timeout,
        env=full_env,
        preexec_fn=preexec_fn,
    )


def tiny_pixel_args(vae_schedule="[dict(until=None, every=100, batches=3)]"):
    """``train`` arguments that shrink a bundled pixel entry (Tables 2-3) to a run of seconds:
    small networks and batches, a 2K buffer, 150 random steps, a VAE trained 3 batches every 100 steps."""
    return [
        "--final-eval-episodes",
        "2",
        "--num-threads",
        "1",
        "--eval-env-kwargs",
        "eval_goals:True",
        "n_eval_goals:4",
        "-params",
        "policy_kwargs:dict(net_arch=[16,16])",
        "learning_starts:150",
        "batch_size:32",
        "gradient_steps:1",
        "buffer_size:2000",
        f"callback:[{{'sb3_skewfit.callbacks.VAETrainingCallback': dict(schedule={vae_schedule}, "
        "batch_size=16, start_step=100, model_class='conv', log_images=0)}]",
    ]
