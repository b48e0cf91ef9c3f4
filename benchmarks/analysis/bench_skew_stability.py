"""Is p_skewed density or Monte-Carlo noise? Skew-Fit's goal distribution during RL.

``--task four_rooms``: SAC + Skew-Fit with the Four Rooms setting of zoo_configs/sac.yml, at C.2's
alpha = -1 and 1000-batch skewed VAE trainings by default; ``--alpha -2 --skewed-batches 250`` is
the bundled entry.
``--task point_maze``: the same on Gymnasium-Robotics' PointMaze_UMaze-v3 (a state task from
outside the package). ``--task visual_door``: RIG + Skew-Fit from pixels with the former ``SkewFit/VisualDoor-v0#cpu`` profile
(ConvVAE latent 16, N = 4, alpha = -1/2, MLE 200 batches every 500 steps for 2K steps after the
first 1K, then 100 skewed batches every 500 steps). Each task runs once with the VAE
fine-tuned on p_skewed samples alone after the MLE phase (``uniform_fraction=0``, how the package
trained it before) and once as Alg. 2 l. 29-30 (half uniform, half p_skewed per batch, the default).
At every VAE update it records what the buffer logs as ``skew/*`` and ``goals/*``:

- ``ess_fraction``: effective sample size of p_skewed / number of stored states;
- ``estimator_noise_tv``: total variation between p_skewed under two independent log q estimates
  of the same VAE (on 1024 random slots): the estimator's Monte-Carlo noise, 0 = the skew is
  density, 1 = it is noise; read beside ``estimator_noise_ess_fraction`` (the ESS of those
  weights over the slots), since a p_skewed with all its mass on one state also scores ~0;
- ``refresh_change_tv``: total variation between the same slots' p_skewed before and after one VAE
  training (the previous refresh against this one): how far p_skewed moves between refreshes;
- ``log_density_noise``: mean |delta log q| of the two estimates of one VAE (nats);
- ``skewed_entropy`` / ``visited_entropy``: normalised grid entropy of p_skewed goals / stored states.

(The grid entropies exist for Four Rooms only: a latent task has no grid.)

Usage: python benchmarks/analysis/bench_skew_stability.py --steps 8000 --seeds 0 1 --jobs 2
       python benchmarks/analysis/bench_skew_stability.py --task visual_door --steps 5000 --seeds 0 --jobs 2
"""

from __future__ import annotations

import argparse
import json
import os
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

# uniform_fraction of the VAE's batches after the MLE phase; "mle_vae" keeps MLE training throughout
# (the reference level: p_skewed of a VAE that never saw skewed batches).
MODES = {"p_skewed_only": 0.0, "alg2_uniform_and_p_skewed": 0.5, "mle_vae": 1.0}
KEYS = (
    "skew/ess_fraction",
    "skew/estimator_noise_tv",
    "skew/estimator_noise_ess_fraction",
    "skew/refresh_change_tv",
    "skew/log_density_noise",
    "goals/skewed_entropy",
    "goals/visited_entropy",
)


def state_schedule(uniform_fraction: float, skewed_batches: int = 1000) -> list[dict]:
    """The Four Rooms VAE schedule (C.2: 1000 batches every 1000 steps, MLE first; the entry's
    skewed trainings are 250 batches) with the skewed phase's batch mix."""
    return [
        {"until": 1000, "every": 1000, "batches": 1000, "skew": False},
        {"until": None, "every": 1000, "batches": skewed_batches, "skew": True, "uniform_fraction": uniform_fraction},
    ]


def skewed_history(callback) -> list[dict]:
    """What the callback logged at each skewed VAE update: the step and the KEYS."""
    return [{"step": h["num_timesteps"], **{k: h.get(k) for k in KEYS}} for h in callback.history if h["vae/skewed_training"]]


def run(
    mode: str,
    seed: int,
    steps: int,
    task: str = "four_rooms",
    n_importance_samples: int = 4,
    alpha: float = -1.0,
    skewed_batches: int = 1000,
) -> dict:
    if task == "visual_door":
        return run_visual_door(mode, seed, steps, n_importance_samples)
    if task == "point_maze":
        return run_point_maze(mode, seed, steps)
    import torch as th
    from stable_baselines3 import SAC
    from stable_baselines3.common.env_util import make_vec_env

    import sb3_skewfit.envs  # noqa: F401
    from sb3_skewfit import ExplorationGoalVecEnv, SkewFitReplayBuffer, VAETrainingCallback
    from sb3_skewfit.policies import BoundedCombinedExtractor

    th.set_num_threads(1)
    env = ExplorationGoalVecEnv(
        make_vec_env("SkewFit/FourRooms-v0", seed=seed, env_kwargs=dict(reward_type="sparse")), source="skewed"
    )
    # The values of the SkewFit/FourRooms-v0 entry of zoo_configs/sac.yml.
    model = SAC(
        "MultiInputPolicy",
        env,
        learning_rate=1e-3,
        gamma=0.95,
        target_entropy=-6.0,
        batch_size=256,
        buffer_size=100_000,
        learning_starts=1000,
        seed=seed,
        policy_kwargs=dict(net_arch=[256, 256], features_extractor_class=BoundedCombinedExtractor),
        replay_buffer_class=SkewFitReplayBuffer,
        replay_buffer_kwargs=dict(alpha=alpha),
    )
    fraction = MODES[mode]
    schedule = state_schedule(fraction, skewed_batches)
    callback = VAETrainingCallback(schedule=schedule, vae_kwargs=dict(latent_dim=8, hidden_sizes=[400, 300], decoder_std=0.1))
    start = time.time()
    model.learn(steps, callback=callback)
    history = skewed_history(callback)
    return {"mode": mode, "seed": seed, "history": history, "time_s": time.time() - start}


def run_point_maze(mode: str, seed: int, steps: int) -> dict:
    """SAC + Skew-Fit on Gymnasium-Robotics' ``PointMaze_UMaze-v3`` (sparse reward, 100-step
    episodes) with the Four Rooms VAE setting; its positions lie in [-2, 2]^2 (the VAE's input bounds)."""
    import gymnasium as gym
    import gymnasium_robotics
    import torch as th
    from stable_baselines3 import SAC
    from stable_baselines3.common.env_util import make_vec_env

    from sb3_skewfit import ExplorationGoalVecEnv, SkewFitReplayBuffer, VAETrainingCallback

    gym.register_envs(gymnasium_robotics)
    th.set_num_threads(1)
    env = ExplorationGoalVecEnv(
        make_vec_env("PointMaze_UMaze-v3", seed=seed, env_kwargs=dict(max_episode_steps=100)), source="skewed"
    )
    model = SAC(
        "MultiInputPolicy",
        env,
        learning_rate=1e-3,
        gamma=0.95,
        batch_size=256,
        buffer_size=100_000,
        learning_starts=1000,
        seed=seed,
        policy_kwargs=dict(net_arch=[256, 256]),
        replay_buffer_class=SkewFitReplayBuffer,
        replay_buffer_kwargs=dict(alpha=-1.0),
    )
    schedule = state_schedule(MODES[mode])
    callback = VAETrainingCallback(
        schedule=schedule,
        vae_kwargs=dict(latent_dim=8, hidden_sizes=[400, 300], decoder_std=0.1, input_low=[-2.0, -2.0], input_high=[2.0, 2.0]),
    )
    start = time.time()
    model.learn(steps, callback=callback)
    history = skewed_history(callback)
    return {"mode": mode, "seed": seed, "history": history, "time_s": time.time() - start}


def run_visual_door(mode: str, seed: int, steps: int, n_importance_samples: int = 4) -> dict:
    """The former ``SkewFit/VisualDoor-v0#cpu`` values of zoo_configs/sac.yml (N = 4; Table 2's N = 10 with
    ``n_importance_samples``), with the skewed phase's uniform fraction set."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    import torch as th
    from stable_baselines3 import SAC
    from stable_baselines3.common.env_util import make_vec_env

    import sb3_skewfit.envs  # noqa: F401
    from sb3_skewfit import LatentSkewFitReplayBuffer, VAETrainingCallback
    from sb3_skewfit.vec_env import LatentGoalVecEnv

    th.set_num_threads(1)
    th.manual_seed(seed)
    env = LatentGoalVecEnv(
        make_vec_env("SkewFit/VisualDoor-v0", seed=seed), latent_dim=16, beta=1.0, source="skewed", device="cpu", seed=seed
    )
    model = SAC(
        "MultiInputPolicy",
        env,
        learning_rate=1e-3,
        tau=0.001,
        gamma=0.99,
        batch_size=128,
        gradient_steps=1,
        buffer_size=20_000,
        learning_starts=1000,
        seed=seed,
        device="cpu",
        policy_kwargs=dict(net_arch=[400, 300]),
        replay_buffer_class=LatentSkewFitReplayBuffer,
        replay_buffer_kwargs=dict(
            alpha=-0.5,
            rollout_goal_fraction=0.2,
            future_goal_fraction=0.3,
            skewed_goal_fraction=0.5,
            prior_goal_fraction=0.0,
            log_prob_precision="auto",
            n_importance_samples=n_importance_samples,
        ),
    )
    schedule = [
        {"until": 2000, "every": 500, "batches": 200, "skew": False},
        {"until": None, "every": 500, "batches": 100, "skew": True, "uniform_fraction": MODES[mode]},
    ]
    callback = VAETrainingCallback(
        schedule=schedule, batch_size=32, start_step=1000, model_class="conv", device="cpu", log_images=0
    )
    start = time.time()
    model.learn(steps, callback=callback)
    history = skewed_history(callback)
    env.close()
    return {
        "mode": mode,
        "seed": seed,
        "n_importance_samples": n_importance_samples,
        "history": history,
        "time_s": time.time() - start,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=8000)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--task", choices=["four_rooms", "visual_door", "point_maze"], default="four_rooms")
    parser.add_argument("--modes", nargs="+", choices=list(MODES), default=["p_skewed_only", "alg2_uniform_and_p_skewed"])
    parser.add_argument("--n-importance-samples", type=int, default=4, help="visual_door: N of log q (#cpu: 4; Table 2: 10)")
    parser.add_argument("--alpha", type=float, default=-1.0, help="four_rooms: the buffer's alpha (the entry: -2)")
    parser.add_argument(
        "--skewed-batches", type=int, default=1000, help="four_rooms: batches per skewed VAE training (the entry: 250)"
    )
    parser.add_argument("--out", default=None, help="default: benchmarks/results/skew_stability_<task>[_n<N>].json")
    args = parser.parse_args()
    suffix = f"_n{args.n_importance_samples}" if args.task == "visual_door" and args.n_importance_samples != 4 else ""
    if args.task == "four_rooms" and (args.alpha, args.skewed_batches) != (-1.0, 1000):
        suffix = f"_alpha{args.alpha:g}_b{args.skewed_batches}"
    args.out = args.out or f"benchmarks/results/skew_stability_{args.task}{suffix}.json"
    runs = [(m, s) for m in args.modes for s in args.seeds]
    with ProcessPoolExecutor(args.jobs) as pool:
        results = list(
            pool.map(
                run,
                *zip(*runs, strict=False),
                [args.steps] * len(runs),
                [args.task] * len(runs),
                [args.n_importance_samples] * len(runs),
                [args.alpha] * len(runs),
                [args.skewed_batches] * len(runs),
            )
        )
    os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
    with open(args.out, "w") as f:
        json.dump({"args": vars(args), "results": results}, f, indent=1)
    env_id = {
        "four_rooms": f"SkewFit/FourRooms-v0 (alpha = {args.alpha:g}, {args.skewed_batches}-batch skewed trainings)",
        "point_maze": "PointMaze_UMaze-v3",
        "visual_door": f"SkewFit/VisualDoor-v0#cpu, N = {args.n_importance_samples}",
    }[args.task]
    print(
        f"SAC + Skew-Fit on {env_id}, {args.steps} steps, seeds {args.seeds}: skewed VAE updates, "
        "mean over updates and seeds (min - max over updates)\n"
    )
    print("| VAE training after the MLE phase | " + " | ".join(k.split("/")[1] for k in KEYS) + " |")
    print("|---|" + "---|" * len(KEYS))
    for mode in args.modes:
        rows = [h for r in results if r["mode"] == mode for h in r["history"]]
        cells = []
        for k in KEYS:
            v = np.array([h[k] for h in rows if h[k] is not None], dtype=float)
            cells.append(f"{v.mean():.3f} ({v.min():.3f} - {v.max():.3f})" if v.size else "-")
        print(f"| {mode} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
