"""Env steps/s of RIG + Skew-Fit from pixels at the paper's settings, once training has started,
and where the wall time goes; stock SB3 / torch options side by side in one run.

Every configuration builds the ``SkewFit/VisualDoor-v0`` entry of ``zoo_configs/sac.yml`` (Tables 2-3:
SAC [400, 300], batch 1024, 2 gradient steps per env step, buffer 1e5, lr 1e-3, tau 1e-3;
``LatentSkewFitReplayBuffer`` alpha -1/2 with 20/30/50 rollout/future/skewed goals and N = 10;
``LatentGoalVecEnv`` latent 16, beta 1, goals from p_skewed; ``VAETrainingCallback`` with C.5
schedule 1, VAE batch 64), with C.3's 10K random steps before training unless ``--learning-starts``
says otherwise (the VAE's ``start_step`` follows it). Then ``--window`` env steps are timed: the
throughput once training has started.

The window's wall time is split into:

- SAC gradient work: ``model.train`` less the replay buffer's ``sample`` inside it;
- replay sampling: ``sample`` (goal relabelling, latent lookup, rewards from the current latents);
- VAE gradient work and refresh (re-encoding every stored frame, IWAE log q, priorities): the
  callback's own timers;
- the rest: env step and render, encoding of the observation, acting, buffer writes, logging.

C.5 schedule 1 trains 1000 VAE batches every 500 steps for the first 5K steps after the start
(``--phase mle``, the window's default) and 200 skewed batches every 500 steps after that
(``--phase skew``: the window then runs the second phase of the schedule from its first step).

``--stored-frames N`` times the window at N stored transitions: once the random steps are
stored, their whole episodes are added again, in order, until the buffer holds N (every copy a
frame of its own in the frame store, so a refresh re-encodes N distinct frames and, in the skew
phase, estimates log q of N states, or of ``--density-candidates M`` of them; ``--density-neighbors K``
gives every other stored state the mean log q of its K nearest candidates). The transitions are
the random policy's, the cost per stored frame is a real one. ``--batch-size`` changes SAC's batch
(Table 2: 1024). ``--encode-chunk-size`` sets the frames per encoder call of the refresh's
re-encoding on CPU (``ConvVAE.cpu_encode_chunk_size``; default the package's).

Usage: python benchmarks/perf/bench_table2_throughput.py [--configs 1t 2t 2t-fused] [--window 500]
       [--learning-starts 10000] [--phase mle|skew] [--stored-frames N] [--density-candidates M]
       [--density-neighbors K] [--batch-size B] [--encode-chunk-size C] [--out FILE [--append]]
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import os
import platform
import sys
import time
from collections.abc import Iterator
from typing import Any

import torch as th

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # benchmarks/: _report, _timing
from _report import add_output_args, command_line, emit, machine
from _timing import CallTimer

ENV_ID = "SkewFit/VisualDoor-v0"


def zoo_entry() -> dict[str, Any]:
    """The bundled ``SkewFit/VisualDoor-v0`` entry of zoo_configs/sac.yml, YAML merge keys resolved."""
    import yaml

    from sb3_skewfit.zoo.config import config_dir

    with open(os.path.join(config_dir(), "sac.yml")) as f:
        return yaml.safe_load(f)[ENV_ID]


#: The options compared: torch threads, Adam's fused kernel for SAC's actor and critic (stock:
#: ``policy_kwargs=dict(optimizer_kwargs=dict(fused=True))``), and ``torch.compile`` of SAC's
#: networks (``Module.compile`` on each MLP of the actor, the critic and its target) and of the
#: refresh's decoder pass (the squared-error function of ``ConvVAE.log_prob``).
CONFIGS: dict[str, dict[str, Any]] = {
    "1t": {"threads": 1, "fused": False, "label": "1 thread (the sweeps' setting)"},
    "2t": {"threads": 2, "fused": False, "label": "2 threads"},
    "2t-fused": {"threads": 2, "fused": True, "label": "2 threads, fused Adam for SAC"},
    "1t-fused": {"threads": 1, "fused": True, "label": "1 thread, fused Adam for SAC"},
    "2t-fused-compile": {
        "threads": 2,
        "fused": True,
        "compile": True,
        "label": "2 threads, fused Adam, torch.compile of SAC's networks and the refresh's decoder",
    },
}


@contextlib.contextmanager
def compiled(model) -> Iterator[None]:
    """``torch.compile`` SAC's MLPs in place, and, inside the block, the decoder pass of every
    ``ConvVAE.log_prob`` (benchmark-only: the package's ``log_prob`` stays eager)."""
    from sb3_skewfit.vae.conv import ConvVAE

    actor, critic, target = model.actor, model.critic, model.critic_target
    for module in (actor.latent_pi, actor.mu, actor.log_std, *critic.q_networks, *target.q_networks):
        module.compile()
    eager = ConvVAE._squared_error_fn
    ConvVAE._squared_error_fn = lambda self, dtype: th.compile(eager(self, dtype))  # type: ignore[method-assign]
    try:
        yield
    finally:
        ConvVAE._squared_error_fn = eager  # type: ignore[method-assign]


class Prefill:
    """Records what ``buffer.add`` receives during the random steps, then adds those whole
    episodes again, in order and cyclically, until the buffer holds ``target`` transitions."""

    def __init__(self, buffer, target: int) -> None:
        self.buffer, self.target = buffer, target
        self.recorded: list[tuple] = []
        self.add = buffer.add
        buffer.add = self.recording_add

    def recording_add(self, obs, next_obs, action, reward, done, infos) -> None:
        self.recorded.append(copy.deepcopy((obs, next_obs, action, reward, done, infos)))
        self.add(obs, next_obs, action, reward, done, infos)

    def fill(self) -> float:
        """Add the recorded episodes until the buffer holds ``target``; return the seconds it took."""
        start = time.perf_counter()
        self.buffer.add = self.add
        ends = [i for i, record in enumerate(self.recorded) if bool(record[4][0])]
        if not ends:
            raise SystemExit("--stored-frames: no episode ended during the random steps; raise --learning-starts")
        episodes = self.recorded[: ends[-1] + 1]  # whole episodes only
        while self.buffer.size() < self.target:  # target <= buffer_size (checked): the size grows each pass
            for record in episodes[: self.target - self.buffer.size()]:
                self.add(*record)
        self.recorded = []
        return time.perf_counter() - start


def run(
    config: dict[str, Any],
    window: int,
    learning_starts: int,
    phase: str,
    seed: int,
    stored_frames: int | None = None,
    density_candidates: int | None = None,
    batch_size: int | None = None,
    density_neighbors: int | None = None,
) -> dict[str, float]:
    from stable_baselines3 import SAC
    from stable_baselines3.common.callbacks import BaseCallback, CallbackList
    from stable_baselines3.common.env_util import make_vec_env

    import sb3_skewfit.envs  # noqa: F401
    from sb3_skewfit.buffers import LatentSkewFitReplayBuffer
    from sb3_skewfit.callbacks import VAETrainingCallback
    from sb3_skewfit.callbacks.schedules import SCHEDULES
    from sb3_skewfit.vec_env import LatentGoalVecEnv

    entry = zoo_entry()
    wrapper = entry["vec_env_wrapper"][0]["sb3_skewfit.vec_env.LatentGoalVecEnv"]
    vae_kwargs = entry["callback"][0]["sb3_skewfit.callbacks.VAETrainingCallback"]
    th.set_num_threads(config["threads"])
    th.manual_seed(seed)
    env = LatentGoalVecEnv(make_vec_env(ENV_ID, n_envs=1, seed=seed), device="cpu", seed=seed, **wrapper)
    policy_kwargs = eval(entry["policy_kwargs"])  # rl_zoo3 evaluates this string the same way
    policy_kwargs["optimizer_kwargs"] = dict(fused=config["fused"])
    buffer_kwargs = dict(entry["replay_buffer_kwargs"])
    if density_candidates is not None:
        buffer_kwargs["density_candidates"] = density_candidates
    if density_neighbors is not None:
        buffer_kwargs["density_neighbors"] = density_neighbors
    hyperparams = {
        key: entry[key]
        for key in ("buffer_size", "batch_size", "gradient_steps", "train_freq", "learning_rate", "tau", "gamma")
    }
    if batch_size is not None:
        hyperparams["batch_size"] = batch_size
    if stored_frames is not None and stored_frames > hyperparams["buffer_size"]:
        raise SystemExit(f"--stored-frames {stored_frames} is more than the entry's buffer_size {hyperparams['buffer_size']}")
    model = SAC(
        entry["policy"],
        env,
        replay_buffer_class=LatentSkewFitReplayBuffer,
        replay_buffer_kwargs=buffer_kwargs,
        learning_starts=learning_starts,
        policy_kwargs=policy_kwargs,
        seed=seed,
        device="cpu",
        **hyperparams,
    )
    phases = SCHEDULES[vae_kwargs["schedule"]]["phases"]
    schedule = phases if phase == "mle" else [dict(phases[-1], until=None)]
    vae_cb = VAETrainingCallback(
        schedule=schedule,
        batch_size=vae_kwargs["batch_size"],
        start_step=learning_starts,
        model_class=vae_kwargs["model_class"],
        device="cpu",
        log_images=0,
    )

    train_timer, sample_timer = CallTimer(), CallTimer()
    model.train = train_timer.wrap(model.train)  # type: ignore[method-assign]
    model.replay_buffer.sample = sample_timer.wrap(model.replay_buffer.sample)  # type: ignore[method-assign, union-attr]
    marks: dict[str, float] = {}
    prefill = Prefill(model.replay_buffer, stored_frames) if stored_frames else None

    class WindowStart(BaseCallback):
        """Marks the window's first step, the one after the VAE callback's first training and SAC's
        first update (where ``torch.compile`` compiles): the window of ``window`` steps then holds
        ``window / 500`` VAE trainings and refreshes, the last at its end."""

        def _on_step(self) -> bool:
            # Called before the step's transition is stored: the random steps are all stored here.
            if prefill is not None and self.num_timesteps == learning_starts + 1:
                marks["prefill_s"] = prefill.fill()
            if "start" not in marks and self.num_timesteps > learning_starts + 1:
                marks["start"] = time.perf_counter()
                marks["history"] = float(len(vae_cb.history))
                train_timer.armed = sample_timer.armed = True
            return True

    with compiled(model) if config.get("compile") else contextlib.nullcontext():
        model.learn(learning_starts + 1 + window, callback=CallbackList([WindowStart(), vae_cb]))
    wall = time.perf_counter() - marks["start"]
    history = vae_cb.history[int(marks["history"]) :]
    vae_s = float(sum(h["vae/train_time_s"] for h in history))
    refresh_s = float(sum(h["vae/refresh_time_s"] for h in history))
    sample_s = sample_timer.seconds
    frames_encoded = float(sum(h.get("skew/n_frames_encoded", 0.0) for h in history))
    sac_s = train_timer.seconds - sample_s
    env.close()
    return {
        "wall_s": wall,
        "steps_per_s": window / wall,
        "sac_s": sac_s,
        "sac_ms_per_update": 1000.0 * sac_s / max(1, hyperparams["gradient_steps"] * train_timer.calls),
        "sample_s": sample_s,
        "vae_s": vae_s,
        "refresh_s": refresh_s,
        "rest_s": wall - sac_s - sample_s - vae_s - refresh_s,
        "n_trainings": float(len(history)),
        "buffer_size": float(model.replay_buffer.size()),  # type: ignore[union-attr]
        "frames_encoded": frames_encoded,
        "refresh_ms_per_frame": 1000.0 * refresh_s / max(1.0, frames_encoded),
        "prefill_s": marks.get("prefill_s", 0.0),
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--configs", nargs="+", default=["1t", "2t", "2t-fused"], choices=sorted(CONFIGS))
    parser.add_argument("--window", type=int, default=500, help="timed env steps once training has started")
    parser.add_argument("--learning-starts", type=int, default=10_000, help="random steps before the window (C.3: 10K)")
    parser.add_argument("--phase", choices=["mle", "skew"], default="mle", help="the phase of C.5 schedule 1 in the window")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--stored-frames", type=int, default=None, help="stored transitions in the window (default: the random steps')"
    )
    parser.add_argument(
        "--density-candidates",
        type=int,
        default=None,
        help="the buffer's density_candidates M (default: the entry's full refresh)",
    )
    parser.add_argument(
        "--density-neighbors",
        type=int,
        default=None,
        help="the buffer's density_neighbors K (with --density-candidates; default: none, candidates alone)",
    )
    parser.add_argument("--batch-size", type=int, default=None, help="SAC's batch (default: the entry's, Table 2's 1024)")
    parser.add_argument(
        "--encode-chunk-size",
        type=int,
        default=None,
        help="frames per encoder call when the refresh re-encodes on CPU (default: ConvVAE.cpu_encode_chunk_size)",
    )
    add_output_args(parser)
    args = parser.parse_args(argv)
    os.environ.setdefault("MUJOCO_GL", "egl")

    from sb3_skewfit.vae.precision import native_bfloat16

    for name, value in (
        ("--stored-frames", args.stored_frames),
        ("--density-candidates", args.density_candidates),
        ("--batch-size", args.batch_size),
        ("--density-neighbors", args.density_neighbors),
        ("--encode-chunk-size", args.encode_chunk_size),
    ):
        if value is not None and value < 1:
            parser.error(f"{name} must be a positive integer, got {value}")
    if args.density_neighbors is not None and args.density_candidates is None:
        parser.error("--density-neighbors needs --density-candidates M (the neighbours are searched among the M)")
    from sb3_skewfit.vae import ConvVAE

    if args.encode_chunk_size is not None:
        ConvVAE.cpu_encode_chunk_size = args.encode_chunk_size
    options = dict(
        stored_frames=args.stored_frames,
        density_candidates=args.density_candidates,
        batch_size=args.batch_size,
        density_neighbors=args.density_neighbors,
    )
    results = {
        name: run(CONFIGS[name], args.window, args.learning_starts, args.phase, args.seed, **options) for name in args.configs
    }
    batch = args.batch_size or zoo_entry()["batch_size"]
    refresh = f"log q of M = {args.density_candidates} stored states" if args.density_candidates else "the full refresh"
    if args.density_neighbors:
        refresh += f", the others' from their {args.density_neighbors} nearest"
    batches = {"mle": "1000 MLE batches of 64", "skew": "200 skewed batches of 64"}[args.phase]
    lines = [
        f"# Env steps/s at Table 2 settings, SkewFit/VisualDoor-v0, {args.window} steps once training has started",
        "",
        f"Command: `{command_line(argv)}`",
        "",
        f"Machine: {machine()}; torch {th.__version__}, Python {platform.python_version()}, "
        f"native bfloat16: {native_bfloat16('cpu')} (the refresh's log q runs in "
        f"{'bfloat16' if native_bfloat16('cpu') else 'float32'}); nothing else running.",
        "",
        f"SAC [400, 300], batch {batch}, 2 gradient steps per env step, N = 10; C.5 schedule 1, phase `{args.phase}` "
        f"({batches} and a refresh every 500 steps, {refresh}; re-encoding {ConvVAE.cpu_encode_chunk_size} frames "
        f"per encoder call); {args.learning_starts} random steps before the window"
        + (f", their episodes added again up to {args.stored_frames} stored transitions." if args.stored_frames else "."),
        "",
        "| | env steps/s | SAC ms / update | SAC gradients | replay sampling | VAE gradients | refresh | rest "
        "| not gradients |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for name, r in results.items():

        def share(key: str, r: dict[str, float] = r) -> str:
            return f"{r[key]:.1f} s ({100.0 * r[key] / r['wall_s']:.0f}%)"

        lines.append(
            f"| {CONFIGS[name]['label']} | {r['steps_per_s']:.2f} | {r['sac_ms_per_update']:.1f} | {share('sac_s')} | "
            f"{share('sample_s')} | {share('vae_s')} | {share('refresh_s')} | {share('rest_s')} | "
            f"{100.0 * (1.0 - (r['sac_s'] + r['vae_s']) / r['wall_s']):.0f}% |"
        )
    lines += [
        "",
        "Refresh per distinct stored frame (every frame re-encoded; in the skew phase log q re-estimated "
        "for every stored state or for M of them): "
        + ", ".join(f"{CONFIGS[n]['label']} {r['refresh_ms_per_frame']:.3f} ms" for n, r in results.items())
        + "; at 1e5 stored frames that is "
        + ", ".join(f"{100 * r['refresh_ms_per_frame']:.0f} s" for r in results.values())
        + " per refresh, every 500 steps.",
        "",
        "Frames re-encoded by the window's refreshes: "
        + ", ".join(f"{CONFIGS[n]['label']} {int(r['frames_encoded'])}" for n, r in results.items())
        + (
            "; seconds to add the copies before the window: " + ", ".join(f"{r['prefill_s']:.0f}" for r in results.values())
            if args.stored_frames
            else ""
        )
        + ".",
        "",
        "Shares are of the window's wall time; 'not gradients' is everything but SAC's and the VAE's gradient "
        "work (sampling, refresh, diagnostics, env, rendering, encoding). Rest: env step and render, encoding "
        "the observation, acting, "
        f"buffer writes, logging. VAE trainings in the window: {int(next(iter(results.values()))['n_trainings'])}; "
        f"buffer at the end: {int(next(iter(results.values()))['buffer_size'])} transitions.",
        "",
    ]
    emit(lines, args)


if __name__ == "__main__":
    main()
