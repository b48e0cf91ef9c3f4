"""Look at the trained state-reference agents: the frames of their evaluation episodes.

The state references (``sweeps/state_references.yml``) train SAC + HER and Skew-Fit on the true
state of the tabletop scenes. This script loads the final model of chosen runs of that sweep and
plays ``--episodes`` evaluation episodes of each on the env's own goals (seeded resets, the
deterministic policy), then draws one row per run: for each episode the first frame and the last,
with the goal markers (green: the hand goal, yellow: the object goal) and the final task metric. It
also prints the mean final metric of these episodes, a check that the picture is the agent the
sweep's numbers describe.

With ``--steps-to-target`` it reads the sweep's report (``<sweep>/report/evaluations.json``, from
``sb3_skewfit sweep ... --report``) instead and prints, per run, the task metric of every
evaluation and the first evaluation step from which the metric stays at or below the target
(door 0.05 rad, pusher 0.04 m, pickup 0.01 m).

With ``--by-goal-height`` (Pickup runs) it plays ``--episodes`` seeded evaluation episodes of each
run's final model (or of ``--model``, any SkewFit/Pickup-v0 model zip, e.g. a checkpoint of a run
in progress) and splits the final object distance by the
goal's height above the table: on the ground, and the air goals in three bands. For each band it
prints the episodes, the mean and median distance, the misses (over twice the 0.01 m target), the
share of episodes that end with the cube held, and the mean error of the cube's final height.

Usage: python benchmarks/paper/bench_state_reference.py --sweep logs/sweeps/state_references \\
    --runs sac_SkewFit-Door-v0_her_default_seed0 sac_SkewFit-Pusher-v0_her_default_seed0 \\
    --episodes 4 --out docs/state_references.png
       python benchmarks/paper/bench_state_reference.py --sweep logs/sweeps/state_references --steps-to-target
       python benchmarks/paper/bench_state_reference.py --sweep logs/sweeps/state_skewfit_long --by-goal-height \\
    --runs sac_SkewFit-Pickup-v0_default_default_seed0 --episodes 100
"""

from __future__ import annotations

import argparse
import os
from typing import Any

import numpy as np

UNIT = {"angle_difference": "rad", "puck_distance": "m", "object_distance": "m"}
TARGET = {"angle_difference": 0.05, "puck_distance": 0.04, "object_distance": 0.01}


def metric_of(env_id: str) -> str | None:
    """The task metric of a tabletop env id (its class's ``metric_name``), None for other envs."""
    import gymnasium as gym
    from gymnasium.envs.registration import load_env_creator

    import sb3_skewfit.envs  # noqa: F401
    from sb3_skewfit.envs.tabletop.base import TabletopGoalEnv

    entry_point = gym.spec(env_id).entry_point
    creator = load_env_creator(entry_point) if isinstance(entry_point, str) else entry_point
    is_scene = isinstance(creator, type) and issubclass(creator, TabletopGoalEnv)
    return creator.metric_name if is_scene else None


def steps_to_target(sweep: str) -> None:
    """Print each run's metric curve and the first step from which it stays at or below the target."""
    import json

    path = os.path.join(sweep, "report", "evaluations.json")
    if not os.path.isfile(path):
        raise SystemExit(f"no {path}: run `sb3_skewfit sweep SWEEP.yml --out {sweep} --report` first")
    with open(path) as f:
        rows = json.load(f)
    env_metric = {env_id: metric_of(env_id) for env_id in {row["env"] for row in rows}}
    curves: dict[str, dict[int, float]] = {}
    metrics: dict[str, str] = {}
    for row in rows:
        metric = env_metric[row["env"]]
        if metric in TARGET and row["metric"] == f"final_{metric}":
            curves.setdefault(row["run_id"], {})[int(row["step"])] = float(row["value"])
            metrics[row["run_id"]] = metric
    steps = sorted({s for c in curves.values() for s in c})
    print("| run | " + " | ".join(f"{s:,}" for s in steps) + " | at or below the target from |")
    print("|---|" + "---:|" * len(steps) + "---:|")
    for run_id in sorted(curves):
        curve, target = curves[run_id], TARGET[metrics[run_id]]
        held = None
        for s in sorted(curve, reverse=True):
            if curve[s] > target:
                break
            held = s
        cells = " | ".join(f"{curve[s]:.3f}" if s in curve else "-" for s in steps)
        print(f"| {run_id} | {cells} | {f'{held:,}' if held is not None else 'not reached'} |")


def load_policy(model_path: str) -> Any:
    """A SAC model for acting only: loaded without the run's (HER / Skew-Fit) replay buffer."""
    from stable_baselines3 import SAC

    no_buffer = {"replay_buffer_class": None, "replay_buffer_kwargs": {}, "buffer_size": 1}
    return SAC.load(model_path, device="cpu", custom_objects=no_buffer)


def play(
    model_path: str, env_id: str, metric: str, episodes: int, size: int
) -> tuple[list[np.ndarray], list[np.ndarray], list[float]]:
    """First frames, last frames and final metrics of ``episodes`` seeded evaluation episodes."""
    import gymnasium as gym

    import sb3_skewfit.envs  # noqa: F401

    env = gym.make(env_id, render_mode="rgb_array", render_size=(size, size))
    model = load_policy(model_path)
    firsts, lasts, finals = [], [], []
    for i in range(episodes):
        obs, _ = env.reset(seed=10_000 + i)
        firsts.append(env.render())
        done = False
        while not done:
            obs, _, terminated, truncated, info = env.step(model.predict(obs, deterministic=True)[0])
            done = terminated or truncated
        lasts.append(env.render())
        finals.append(float(info[metric]))
    env.close()
    return firsts, lasts, finals


# Bands of the pickup goal's height above the cube's rest height (m): on the ground (a released
# cube), then the air goals (3 cm up to the top of the goal box) in three bands.
HEIGHT_BANDS = [
    ("ground", -np.inf, 0.01),
    ("air, 0.03-0.06 m", 0.01, 0.06),
    ("air, 0.06-0.09 m", 0.06, 0.09),
    ("air, 0.09 m and up", 0.09, np.inf),
]


def by_goal_height(model_path: str, env_id: str, episodes: int) -> list[str]:
    """A markdown table: the pickup's final object distance per band of goal height (HEIGHT_BANDS)."""
    import gymnasium as gym

    import sb3_skewfit.envs  # noqa: F401

    env = gym.make(env_id)
    rest = env.unwrapped.rest_height  # type: ignore[attr-defined]
    model = load_policy(model_path)
    goal_height, distance, held, height_error = [], [], [], []
    for i in range(episodes):
        obs, _ = env.reset(seed=10_000 + i)
        goal = obs["desired_goal"].copy()  # (hand y, z, cube y, z)
        done = False
        while not done:
            obs, _, terminated, truncated, info = env.step(model.predict(obs, deterministic=True)[0])
            done = terminated or truncated
        goal_height.append(goal[3] - rest)
        distance.append(float(info["object_distance"]))
        held.append(bool(info["grasped"]))
        height_error.append(float(obs["achieved_goal"][3] - goal[3]))
    env.close()
    h, d, g, e = (np.asarray(x, dtype=np.float64) for x in (goal_height, distance, held, height_error))
    miss = 2 * TARGET["object_distance"]
    rows = [
        f"| goal | episodes | mean (m) | median (m) | over {miss:.2f} m | cube held at the end | height error (m) |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    bands = [(name, (h >= low) & (h < high)) for name, low, high in HEIGHT_BANDS]
    for name, m in [*bands, ("all", np.ones_like(h, dtype=bool))]:
        if m.any():
            cells = [name, f"{m.sum()}", f"{d[m].mean():.4f}", f"{np.median(d[m]):.4f}", f"{(d[m] > miss).sum()}"]
            cells += [f"{g[m].mean():.2f}", f"{e[m].mean():+.3f}"]
            rows.append("| " + " | ".join(cells) + " |")
    return rows


def main(argv: list[str] | None = None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sweep", default="logs/sweeps/state_references", help="the sweep folder")
    parser.add_argument("--runs", nargs="+", default=[], help="run ids of the sweep (folders under <sweep>/runs)")
    parser.add_argument("--steps-to-target", action="store_true", help="print the curves and the steps to the targets")
    parser.add_argument(
        "--by-goal-height", action="store_true", help="Pickup runs: the final object distance per band of goal height"
    )
    parser.add_argument("--model", default=None, help="with --by-goal-height: a SkewFit/Pickup-v0 model zip instead of --runs")
    parser.add_argument("--episodes", type=int, default=4)
    parser.add_argument("--size", type=int, default=160, help="frame width and height in pixels")
    parser.add_argument("--out", default="docs/state_references.png")
    args = parser.parse_args(argv)
    if args.steps_to_target:
        steps_to_target(args.sweep)
        return
    if args.model is not None:
        if not args.by_goal_height or args.runs:
            raise SystemExit("--model goes with --by-goal-height, instead of --runs")
        print(f"{args.model}, {args.episodes} episodes: final object distance by goal height\n")
        print("\n".join(by_goal_height(args.model, "SkewFit/Pickup-v0", args.episodes)))
        return
    if not args.runs:
        raise SystemExit("name the runs to draw with --runs RUN_ID ... (folders under <sweep>/runs)")
    if args.episodes < 1:
        raise SystemExit(f"--episodes must be >= 1, got {args.episodes}")

    from sb3_skewfit.zoo.sweep.runs import experiment_folders, read_result

    rows = []
    for run_id in args.runs:
        run_dir = os.path.join(args.sweep, "runs", run_id)
        result = read_result(run_dir)
        if result is None:
            raise SystemExit(f"run {run_id!r} has not finished under {args.sweep}/runs (no result of the sweep)")
        spec = result["spec"]
        metric = metric_of(spec["env"])
        if metric is None:
            raise SystemExit(f"run {run_id!r} is on {spec['env']}, not a tabletop scene with a task metric")
        name = spec["env"].replace("/", "-")
        model = os.path.join(experiment_folders(run_dir, spec["algo"])[-1], f"{name}.zip")
        if args.by_goal_height:
            if metric != "object_distance":
                raise SystemExit(f"--by-goal-height splits Pickup runs; {run_id!r} is on {spec['env']}")
            print(f"\n{run_id}, {args.episodes} episodes: final object distance by goal height\n")
            print("\n".join(by_goal_height(model, spec["env"], args.episodes)))
            continue
        firsts, lasts, finals = play(model, spec["env"], metric, args.episodes, args.size)
        print(f"{run_id}: final {metric} over {args.episodes} episodes: mean {np.mean(finals):.4f} {UNIT[metric]}")
        rows.append((run_id, metric, firsts, lasts, finals))

    if args.by_goal_height:
        return
    fig, axes = plt.subplots(len(rows), 2 * args.episodes, figsize=(2 * args.episodes * 1.6, len(rows) * 1.9), squeeze=False)
    for r, (run_id, metric, firsts, lasts, finals) in enumerate(rows):
        for e in range(args.episodes):
            for k, (frame, title) in enumerate(((firsts[e], "start"), (lasts[e], f"end: {finals[e]:.3f} {UNIT[metric]}"))):
                ax = axes[r, 2 * e + k]
                ax.imshow(frame)
                ax.set_xticks([])
                ax.set_yticks([])
                ax.set_title(title, fontsize=7)
        axes[r, 0].set_ylabel(
            run_id.replace("sac_SkewFit-", "").replace("_default_default", "_skewfit").replace("_default", ""), fontsize=7
        )
    title = "State references: first and last frame of evaluation episodes (green: hand goal, yellow: object goal)"
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
