"""Replay-buffer memory with image goals: SkewFitReplayBuffer's frame store vs HerReplayBuffer.

Both buffers hold the same ``--size`` transitions of a Dict image goal env (observation,
achieved_goal, desired_goal: 48x48x3 uint8 frames for ``SkewFit/VisualDoor-v0``). Each is built and
filled in a fresh subprocess, so the process RSS is that buffer's alone. The first
``--real-steps`` transitions are real env steps (random actions, rendered frames); the rest are
synthetic frames of the same shape and episode structure (a new random frame per step, the achieved
goal equal to the observation, one random goal frame per episode, episodes of the env's time limit),
which keeps the fill fast; pass ``--real-steps`` equal to ``--size`` for real frames only.

Reported per buffer: bytes of all its numpy arrays per transition slot, process RSS after imports
and env creation, after the fill, the difference, peak RSS, and the time of one 256-sample batch.

Usage: python benchmarks/perf/bench_frames.py [--size 100000] [--real-steps 2000] [--env SkewFit/VisualDoor-v0]
    [--out benchmarks/RESULTS_frames.md [--append]]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import time
from typing import Any

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # benchmarks/: _report, _timing
from _report import add_output_args, command_line, emit, machine


def array_bytes(obj: Any, seen: set[int] | None = None) -> int:
    """Bytes of the numpy arrays reachable from ``obj``'s attributes (dicts and objects followed,
    the env skipped); object arrays also count their elements."""
    seen = set() if seen is None else seen
    if id(obj) in seen:
        return 0
    seen.add(id(obj))
    if isinstance(obj, np.ndarray):
        total = obj.nbytes
        if obj.dtype == object:
            total += sum(sys.getsizeof(x) for x in obj.reshape(-1))
        return total
    if isinstance(obj, dict):
        return sum(array_bytes(v, seen) for v in obj.values())
    if isinstance(obj, (list, tuple)):
        return sum(array_bytes(v, seen) for v in obj)
    if hasattr(obj, "__dict__") and type(obj).__module__.split(".")[0] in ("sb3_skewfit", "stable_baselines3"):
        return sum(array_bytes(v, seen) for k, v in vars(obj).items() if k != "env")
    return 0


def rss() -> int:
    """Resident set size of this process, in bytes."""
    try:
        import psutil
    except ImportError:  # Linux without psutil: the resident pages of /proc/self/statm, which psutil reads
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    return int(psutil.Process().memory_info().rss)


def worker(kind: str, env_id: str, size: int, real_steps: int, seed: int) -> dict[str, Any]:
    import torch as th

    th.set_num_threads(1)
    import gymnasium as gym
    from stable_baselines3 import HerReplayBuffer
    from stable_baselines3.common.vec_env import DummyVecEnv

    import sb3_skewfit.envs  # noqa: F401
    from sb3_skewfit.buffers import SkewFitReplayBuffer

    venv = DummyVecEnv([lambda: gym.make(env_id)])
    venv.seed(seed)
    obs = venv.reset()
    ep_len = gym.spec(env_id).max_episode_steps
    rss_start = rss()
    cls = SkewFitReplayBuffer if kind == "skewfit" else HerReplayBuffer
    buf = cls(size, venv.observation_space, venv.action_space, env=venv)
    rng = np.random.default_rng(seed)
    start = time.perf_counter()
    t_in_episode = 0
    for step in range(size):
        actions = rng.uniform(-1, 1, size=(1, *venv.action_space.shape)).astype(np.float32)
        if step < real_steps:
            next_obs, rewards, dones, infos = venv.step(actions)
            stored_next = {k: v.copy() for k, v in next_obs.items()}
            t_in_episode = 0 if dones[0] else t_in_episode + 1
            if dones[0]:
                for k in stored_next:
                    stored_next[k][0] = infos[0]["terminal_observation"][k]
        else:
            # The episode in progress goes on with synthetic frames, its goal unchanged.
            frame = rng.integers(0, 256, size=obs["observation"].shape, dtype=np.uint8)
            stored_next = {"observation": frame, "achieved_goal": frame.copy(), "desired_goal": obs["desired_goal"].copy()}
            t_in_episode += 1
            done = t_in_episode >= ep_len
            dones, rewards = np.array([done]), np.zeros(1, dtype=np.float32)
            infos = [{"TimeLimit.truncated": bool(done)}]
            if done:
                t_in_episode = 0
                first = rng.integers(0, 256, size=frame.shape, dtype=np.uint8)
                goal = rng.integers(0, 256, size=frame.shape, dtype=np.uint8)
                next_obs = {"observation": first, "achieved_goal": first.copy(), "desired_goal": goal}
            else:
                next_obs = stored_next
        buf.add(obs, stored_next, actions, rewards, dones, infos)
        obs = next_obs
    fill_s = time.perf_counter() - start
    rss_end = rss()
    np.random.seed(0)
    buf.sample(256)
    start = time.perf_counter()
    for _ in range(20):
        buf.sample(256)
    sample_ms = (time.perf_counter() - start) / 20 * 1e3
    out = {
        "kind": kind,
        "size": size,
        "real_steps": min(real_steps, size),
        "buffer_bytes": array_bytes(buf),
        "rss_start": rss_start,
        "rss_end": rss_end,
        "peak_rss": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024,
        "fill_s": fill_s,
        "sample_ms": sample_ms,
    }
    if kind == "skewfit":
        out["frames_per_transition"] = buf.frames_per_transition
        out["episode_frames_capacity"] = buf.frames.capacity
        out["episodes_lost"] = buf.n_episodes_lost
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--size", type=int, default=100_000)
    parser.add_argument("--real-steps", type=int, default=2000)
    parser.add_argument("--env", default="SkewFit/VisualDoor-v0")
    parser.add_argument("--seed", type=int, default=0)
    add_output_args(parser)
    parser.add_argument("--worker", choices=["her", "skewfit"], help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        print(json.dumps(worker(args.worker, args.env, args.size, args.real_steps, args.seed)))
        return

    results = {}
    for kind in ("her", "skewfit"):
        cmd = [sys.executable, os.path.abspath(__file__), "--worker", kind, "--size", str(args.size)]
        cmd += ["--real-steps", str(args.real_steps), "--env", args.env, "--seed", str(args.seed)]
        proc = subprocess.run(cmd, capture_output=True, text=True, check=True)
        results[kind] = json.loads(proc.stdout.strip().splitlines()[-1])
        print(kind, results[kind], flush=True)

    mb = 1e6
    her, sf = results["her"], results["skewfit"]
    per_transition = [f"{r['buffer_bytes'] / args.size:,.0f}" for r in (her, sf)]
    rows = [
        ("bytes per transition (all buffer arrays)", *per_transition),
        ("buffer arrays, MB", f"{her['buffer_bytes'] / mb:,.0f}", f"{sf['buffer_bytes'] / mb:,.0f}"),
        ("process RSS before the buffer, MB", f"{her['rss_start'] / mb:,.0f}", f"{sf['rss_start'] / mb:,.0f}"),
        ("process RSS after the fill, MB", f"{her['rss_end'] / mb:,.0f}", f"{sf['rss_end'] / mb:,.0f}"),
        (
            "RSS increase (the buffer), MB",
            f"{(her['rss_end'] - her['rss_start']) / mb:,.0f}",
            f"{(sf['rss_end'] - sf['rss_start']) / mb:,.0f}",
        ),
        ("peak RSS, MB", f"{her['peak_rss'] / mb:,.0f}", f"{sf['peak_rss'] / mb:,.0f}"),
        ("frames per transition", "6", f"{sf['frames_per_transition']:.3f}"),
        ("fill time, s", f"{her['fill_s']:.1f}", f"{sf['fill_s']:.1f}"),
        ("sample(256), ms", f"{her['sample_ms']:.2f}", f"{sf['sample_ms']:.2f}"),
    ]
    ratio_bytes = her["buffer_bytes"] / sf["buffer_bytes"]
    ratio_rss = (her["rss_end"] - her["rss_start"]) / (sf["rss_end"] - sf["rss_start"])
    real = min(args.real_steps, args.size)
    fill = "real frames only" if real >= args.size else f"{real:,} real env steps, then synthetic frames of the same shape"
    lines = [
        f"# Image replay buffer memory: {args.env}, {args.size:,} transitions",
        "",
        f"Command: `{command_line(None)}`",
        "",
        f"Machine: {machine()}; Python {platform.python_version()}, numpy {np.__version__}.",
        "",
        f"Fill: {fill} (each buffer in its own fresh subprocess, same transitions).",
        f"Episode-frame ring: {sf['episode_frames_capacity']} entries (from the env's time limit); "
        f"episodes dropped: {sf['episodes_lost']}.",
        "",
        "| | HerReplayBuffer | SkewFitReplayBuffer |",
        "|---|---:|---:|",
        *[f"| {name} | {a} | {b} |" for name, a, b in rows],
        "",
        f"SkewFitReplayBuffer is {ratio_bytes:.1f}x smaller in buffer arrays and {ratio_rss:.1f}x smaller in RSS increase.",
        "",
    ]
    emit(lines, args)


if __name__ == "__main__":
    main()
