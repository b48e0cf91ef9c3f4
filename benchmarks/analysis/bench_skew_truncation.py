"""p_skewed over the buffer a finished Skew-Fit run saved, with and without truncated weights.

Reads the final ``replay_buffer.pkl`` of sweep runs, or of ``sb3_skewfit train`` experiment folders
(``<log folder>/<algo>/<ENV>_<N>``, trained with ``--save-replay-buffer``; the log q of every stored state is kept by
:class:`~sb3_skewfit.buffers.SkewFitReplayBuffer`; states added after the last refresh have none
and are left out) and rebuilds p_skewed (Eq. 3) for each alpha and ``max_weight_ratio`` asked. For
each it reports

- ``ESS / states``: effective sample size of p_skewed over the number of states;
- ``top mass``: the probability of the single most likely state;
- ``goal std / uniform std``: per coordinate of the achieved goal, the std of 5000 goals drawn
  from p_skewed over the std of the stored states (1 = as spread as the buffer, < 1 = narrower;
  Skew-Fit's goals should be wider);
- the spread of log q over the states (min, 1st percentile, median, max), which shows the outliers
  that a p_skewed with ESS ~1 is made of.

Usage: python benchmarks/analysis/bench_skew_truncation.py --runs logs/sweeps/state_references/runs/RUN_ID logs/sac/ENV_1 ...
[--alphas -1 -2] [--ratios none 100 30 10]
"""

from __future__ import annotations

import argparse
import functools
import glob
import os
import re
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # benchmarks/: _report, _timing
from _report import add_output_args, command_line, emit


def load_states(run_dir: str) -> tuple[np.ndarray, np.ndarray, float, str]:
    """(achieved goals, log q, the run's alpha, its env id) of the states of a run's final buffer that have a log q."""
    from stable_baselines3.common.save_util import load_from_pkl

    from sb3_skewfit.zoo.sweep.runs import experiment_folders, read_result

    path = os.path.join(run_dir, "replay_buffer.pkl")
    if os.path.isfile(path):  # an experiment folder of `sb3_skewfit train`
        env_id = experiment_env_id(run_dir)
    else:
        result = read_result(run_dir)
        if result is None:
            raise SystemExit(
                f"{run_dir} has no result.json nor replay_buffer.pkl: finish the run first (sb3_skewfit sweep SWEEP.yml), "
                "or train with --save-replay-buffer"
            )
        path = os.path.join(experiment_folders(run_dir, result["spec"]["algo"])[-1], "replay_buffer.pkl")
        env_id = result["spec"]["env"]
    buffer = load_from_pkl(path)
    if not hasattr(buffer, "log_density"):
        raise SystemExit(f"{path} holds a {type(buffer).__name__}, not a SkewFitReplayBuffer: pick a Skew-Fit run")
    b_idx, e_idx = np.unravel_index(buffer.valid_slots(), buffer.ep_length.shape)
    log_q = buffer.log_density[b_idx, e_idx]
    known = np.isfinite(log_q)
    goals = buffer.next_observations["achieved_goal"][b_idx[known], e_idx[known]]
    return goals.astype(np.float64), log_q[known].astype(np.float64), float(buffer.alpha), env_id


def experiment_env_id(folder: str) -> str:
    """The env id of an rl_zoo3 experiment folder, from its ``<ENV>/args.yml`` (read as text: python-tagged YAML)."""
    for args_path in glob.glob(os.path.join(folder, "*", "args.yml")):
        with open(args_path) as f:
            match = re.search(r"^\s*- - env\n\s+- (.+)$", f.read(), re.MULTILINE)
        if match:
            return match.group(1).strip().strip("'\"")
    raise SystemExit(f"{folder}: no <ENV>/args.yml naming the env (an rl_zoo3 experiment folder has one)")


@functools.cache
def env_goal_std(env_id: str, n: int = 1000) -> np.ndarray:
    """Per-coordinate std of the env's own goals (what the agent is evaluated on), over ``n`` resets."""
    import gymnasium as gym

    import sb3_skewfit.envs  # noqa: F401  (registers the envs)

    env = gym.make(env_id)
    goals = np.array([env.reset(seed=i)[0]["desired_goal"] for i in range(n)], dtype=np.float64)
    env.close()
    return goals.std(axis=0)


def measure(goals: np.ndarray, log_q: np.ndarray, alpha: float, ratio: float | None, seed: int) -> dict[str, object]:
    from sb3_skewfit.skew import effective_sample_size, skew_weights

    w = skew_weights(log_q, alpha, ratio)
    drawn = goals[np.random.default_rng(seed).choice(len(w), size=5000, p=w)]
    std = drawn.std(axis=0)
    return {
        "ess": effective_sample_size(w) / len(w),
        "top": float(w.max()),
        "spread": std / np.maximum(goals.std(axis=0), 1e-12),
        "std": std,
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument(
        "--runs",
        nargs="+",
        required=True,
        help="sweep run folders (logs/sweeps/NAME/runs/RUN_ID) or experiment folders (logs/sac/ENV_1)",
    )
    parser.add_argument("--alphas", nargs="*", type=float, default=[], help="alphas besides the run's own")
    parser.add_argument(
        "--ratios", nargs="+", default=["none", "100", "30", "10"], help="max_weight_ratio values ('none': no truncation)"
    )
    parser.add_argument("--seed", type=int, default=0)
    add_output_args(parser)
    args = parser.parse_args(argv)
    ratios = [None if r.lower() == "none" else float(r) for r in args.ratios]
    lines = [
        f"Command: `{command_line(argv)}`",
        "",
        "| run | states | log q min / p1 / median / max | alpha | max_weight_ratio | ESS / states | top mass "
        "| goal std / uniform std, per coordinate | goal std: p_skewed; stored states; the env's goals |",
        "|---|---:|---|---:|---:|---:|---:|---|---|",
    ]
    for run_dir in args.runs:
        goals, log_q, alpha, env_id = load_states(run_dir)
        stored, evaluated = goals.std(axis=0), env_goal_std(env_id)
        spread = " / ".join(f"{v:.1f}" for v in (log_q.min(), np.percentile(log_q, 1), np.median(log_q), log_q.max()))
        name = os.path.basename(os.path.normpath(run_dir))
        for a in dict.fromkeys([alpha, *args.alphas]):
            for ratio in ratios:
                row = measure(goals, log_q, a, ratio, args.seed)
                ratio_text = "none" if ratio is None else f"{ratio:g}"
                std = " / ".join(f"{v:.2f}" for v in row["spread"])  # type: ignore[attr-defined]
                absolute = "; ".join(
                    " / ".join(f"{v:.3f}" for v in values) for values in (row["std"], stored, evaluated)  # type: ignore[attr-defined]
                )
                lines.append(
                    f"| {name} | {len(log_q)} | {spread} | {a:g} | {ratio_text} | {row['ess']:.4f} | {row['top']:.3f} "
                    f"| {std} | {absolute} |"
                )
    emit(lines, args)


if __name__ == "__main__":
    main()
