"""Step + render throughput of the image goal scenes at 48 px, and a contact sheet of their frames.

Measures, for each registered image goal env:

- the cost of one state step, one 48 x 48 frame and one goal image (save / write / render / restore)
  in a single env (best of ``--repeats``);
- SB3 throughput (env steps per second, resets included) in ``DummyVecEnv(1)`` and in
  ``SubprocVecEnv(--subproc-envs)`` (one EGL context per worker).

Prints a markdown table. Example::

    python benchmarks/perf/bench_scenes.py --steps 2000 --contact-sheet docs/contact_sheet.png
    python benchmarks/perf/bench_scenes.py --no-bench --contact-sheet docs/contact_sheet.png  # sheet only
"""

from __future__ import annotations

import argparse
import platform
import time

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

import sb3_skewfit.envs  # noqa: F401  (registers the envs, sets MUJOCO_GL=egl)
from sb3_skewfit.envs.image_goal import get_image_goal_wrapper

SCENE_IDS = ["SkewFit/VisualPusher-v0", "SkewFit/VisualDoor-v0", "SkewFit/VisualPickup-v0"]
THIRD_PARTY_IDS = ["SkewFit/VisualFetchPush-v0", "SkewFit/VisualFetchPickAndPlace-v0"]


def parse_args() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--ids", nargs="+", default=SCENE_IDS + THIRD_PARTY_IDS, help="registered image goal env ids")
    parser.add_argument("--steps", type=int, default=2000, help="env steps per VecEnv measurement")
    parser.add_argument("--repeats", type=int, default=3, help="repeats of each measurement (best is reported)")
    parser.add_argument("--subproc-envs", type=int, default=2, help="workers of the SubprocVecEnv run (0: skip)")
    parser.add_argument("--start-method", default="forkserver", help="SubprocVecEnv start method")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--contact-sheet", default=None, help="write a PNG of observations and goal images here")
    parser.add_argument("--sheet-columns", type=int, default=4, help="(observation, goal) pairs per scene")
    parser.add_argument("--no-bench", action="store_true", help="only write the contact sheet")
    return parser.parse_args()


def _make(env_id: str):
    def thunk():
        return gym.make(env_id)

    return thunk


def component_times(env_id: str, n: int, repeats: int, seed: int) -> dict[str, float]:
    """Milliseconds per state step, per frame and per goal image in one env (best of ``repeats``)."""
    env = gym.make(env_id)
    wrapper = get_image_goal_wrapper(env)
    env.reset(seed=seed)
    base, adapter = wrapper.env, wrapper.adapter
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1, 1, size=(n, *base.action_space.shape)).astype(np.float32)
    best = {"step_ms": np.inf, "render_ms": np.inf, "goal_image_ms": np.inf}
    for _ in range(repeats):
        t = time.perf_counter()
        for a in actions:
            base.step(a)
        best["step_ms"] = min(best["step_ms"], (time.perf_counter() - t) / n * 1e3)
        t = time.perf_counter()
        for _ in range(n):
            wrapper.render_frame()
        best["render_ms"] = min(best["render_ms"], (time.perf_counter() - t) / n * 1e3)
        goal = adapter.goal_from_env(base)
        m = max(n // 10, 10)
        t = time.perf_counter()
        for _ in range(m):
            wrapper.render_goal_image(goal)
        best["goal_image_ms"] = min(best["goal_image_ms"], (time.perf_counter() - t) / m * 1e3)
    env.close()
    return best


def vec_env_rate(vec_env, steps: int, repeats: int, seed: int) -> float:
    """Env steps per second of random actions (auto-resets included), best of ``repeats``."""
    vec_env.seed(seed)
    vec_env.reset()
    rng = np.random.default_rng(seed)
    shape = (vec_env.num_envs, *vec_env.action_space.shape)
    n_calls = max(steps // vec_env.num_envs, 1)
    best = 0.0
    for _ in range(repeats):
        actions = rng.uniform(-1, 1, size=(n_calls, *shape)).astype(np.float32)
        t = time.perf_counter()
        for a in actions:
            vec_env.step(a)
        best = max(best, n_calls * vec_env.num_envs / (time.perf_counter() - t))
    vec_env.close()
    return best


def contact_sheet(ids: list[str], columns: int, seed: int, path: str) -> None:
    """One row per env: (observation, goal image) pairs at 48 px, upscaled 3x, with labels."""
    import cv2

    scale, rows = 3, []
    for env_id in ids:
        env = gym.make(env_id)
        tiles = []
        for k in range(columns):
            obs, _ = env.reset(seed=seed + k)
            for _ in range(10 * k):  # a few random steps, so the observations differ from the start state
                obs, *_ = env.step(env.action_space.sample())
            for image, label in ((obs["observation"], "obs"), (obs["desired_goal"], "goal")):
                tile = cv2.resize(image, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)
                tile = np.pad(tile, ((14, 2), (2, 2), (0, 0)), constant_values=255)
                cv2.putText(tile, label, (4, 11), cv2.FONT_HERSHEY_SIMPLEX, 0.35, (0, 0, 0), 1, cv2.LINE_AA)
                tiles.append(tile)
        env.close()
        row = np.concatenate(tiles, axis=1)
        header = np.full((16, row.shape[1], 3), 255, dtype=np.uint8)
        cv2.putText(header, env_id, (4, 12), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
        rows.append(np.concatenate([header, row], axis=0))
    width = max(r.shape[1] for r in rows)
    rows = [np.pad(r, ((0, 0), (0, width - r.shape[1]), (0, 0)), constant_values=255) for r in rows]
    cv2.imwrite(path, cv2.cvtColor(np.concatenate(rows, axis=0), cv2.COLOR_RGB2BGR))


def main() -> None:
    args = parse_args()
    if args.no_bench:
        if args.contact_sheet:
            contact_sheet(args.ids, args.sheet_columns, args.seed, args.contact_sheet)
        return
    print(f"machine: {platform.processor() or platform.machine()}, python {platform.python_version()}")
    header = "| env | state step ms | 48 px frame ms | goal image ms | DummyVecEnv(1) steps/s |"
    sep = "|---|---|---|---|---|"
    if args.subproc_envs:
        header += f" SubprocVecEnv({args.subproc_envs}) steps/s |"
        sep += "---|"
    lines = [header, sep]
    for env_id in args.ids:
        try:
            times = component_times(env_id, max(args.steps // 4, 100), args.repeats, args.seed)
            dummy = vec_env_rate(DummyVecEnv([_make(env_id)]), args.steps, args.repeats, args.seed)
            row = (
                f"| {env_id} | {times['step_ms']:.3f} | {times['render_ms']:.3f} | {times['goal_image_ms']:.3f} "
                f"| {dummy:,.0f} |"
            )
            if args.subproc_envs:
                sub = SubprocVecEnv([_make(env_id) for _ in range(args.subproc_envs)], start_method=args.start_method)
                row += f" {vec_env_rate(sub, args.steps, args.repeats, args.seed):,.0f} |"
        except Exception as exc:  # report and go on (e.g. a third-party env that does not run here)
            row = f"| {env_id} | failed: {type(exc).__name__}: {' '.join(str(exc).split())[:120]} |"
        lines.append(row)
        print(row, flush=True)
    print()
    print("\n".join(lines))
    if args.contact_sheet:
        contact_sheet(args.ids, args.sheet_columns, args.seed, args.contact_sheet)
        print(f"\ncontact sheet: {args.contact_sheet}")


if __name__ == "__main__":
    main()
