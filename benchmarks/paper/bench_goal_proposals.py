"""App. B.3 / Fig. 12 after RL: the goals a trained RIG or RIG + Skew-Fit run proposes, and the
true states behind them.

For each sweep run on a visual task (finished, or at its newest checkpoint, marked partial), the
script loads the run's VAE and replay buffer and draws ``--goals`` exploration goals the way the
run draws them, by its ``LatentGoalVecEnv`` source:

- ``skewed``: stored frames drawn from p_skewed (Alg. 2 l. 6: RIG + Skew-Fit on door and pickup);
- ``prior``: latents from the buffer's prior (N(0, I), or the fitted Gaussian), decoded (RIG, and
  RIG + Skew-Fit on the pusher, whose VAE is trained on p_skewed).

Where those are not the VAE's own samples, it also decodes prior samples, q_phi^G (what Fig. 12
shows for both methods). As a reference it draws stored frames uniformly (the states the run
visited). The true state behind each goal frame is that of its nearest frame (pixel L2) among
``--reference`` goal images of the env rendered from known states, uniform over the goal box
(``generate_goal_set``), and ``--reference-rollout`` frames of a random-action rollout (the object
near its start, where a short run's visited states lie and uniform goals rarely are). Reported per
run: the std of the task object's coordinates behind the goals (door angle; puck / object
position), their normalised histogram entropy over the goal box (1 = uniform; 20 bins per
coordinate), and the share of goals that show the task done part-way (``TASK_SHARE``: the door open
by more than 0.05 rad, the puck more than 5 cm from its start, the cube more than 3 cm above its rest
height). In the "visited states" rows it is the share of the stored frames: the buffer's coverage.
The PNG has a row of exploration goals per run, then a row of q_phi^G samples where those differ.

The nearest reference is an estimate of the state: each report ends with a calibration row per
task, ``--check-frames`` frames of a random-action rollout (states known, a seed of their own) whose
share is computed both ways, true and through their nearest reference, with the agreement of the
two classifications. ``--calibrate ENV ...`` reports those rows alone, without runs.

Usage: python benchmarks/paper/bench_goal_proposals.py --sweep logs/sweeps/visual_door_table2 \\
    --runs sac_SkewFit-VisualDoor-v0_rig_default_seed0 sac_SkewFit-VisualDoor-v0_default_default_seed0 \\
    --out-png docs/visual_door_goal_proposals.png
       python benchmarks/paper/bench_goal_proposals.py --calibrate SkewFit/VisualPusher-v0
"""

from __future__ import annotations

import argparse
import glob
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # benchmarks/: _report, _timing
from _report import add_output_args, command_line, emit
from bench_vae_latents import task_frames
from bench_vae_skew_dataset import nearest_angles

#: State coordinates of the task object (App. D): door angle; puck x, y; object y, z.
OBJECT_DIMS = {"SkewFit/VisualDoor-v0": [3], "SkewFit/VisualPusher-v0": [2, 3], "SkewFit/VisualPickup-v0": [2, 3]}
#: Per task: the label of "the task done part-way" (thresholds below, judged on the object
#: coordinates above). The pusher's 5 cm is its success radius, above the error of the nearest
#: reference (the calibration row measures it); the pickup's 3 cm is the height of its air goals
#: above the resting cube (``PickupEnv.sample_goal``).
TASK_SHARE = {
    "SkewFit/VisualDoor-v0": "door open > 0.05 rad",
    "SkewFit/VisualPusher-v0": "puck > 5 cm from its start",
    "SkewFit/VisualPickup-v0": "cube > 3 cm above the table",
}
OPEN_ANGLE = 0.05  # rad: a door frame shows an open door above this
PUCK_MOVED = 0.05  # m from the puck's start
CUBE_LIFTED = 0.03  # m above the cube's rest height


def task_done(obj: np.ndarray, env_id: str, start: np.ndarray) -> np.ndarray:
    """Whether each row of object coordinates ``obj`` shows the task done part-way (``TASK_SHARE``);
    ``start`` is the object's coordinates at reset (door angle; puck x, y; cube y, z)."""
    if env_id == "SkewFit/VisualDoor-v0":
        return obj[:, 0] > OPEN_ANGLE
    if env_id == "SkewFit/VisualPusher-v0":
        return np.linalg.norm(obj - start, axis=1) > PUCK_MOVED
    if env_id == "SkewFit/VisualPickup-v0":
        return obj[:, 1] > start[1] + CUBE_LIFTED
    raise ValueError(f"no task share for {env_id}; known: {sorted(TASK_SHARE)}")


def run_files(run_dir: str) -> tuple[str, str, str, str, bool]:
    """(env id, VAE checkpoint, replay buffer, exploration-goal source, partial) of a sweep run,
    read from the rl_zoo3 files of its newest experiment folder (``args.yml``, ``config.yml``)."""
    import yaml

    from sb3_skewfit.vae.checkpoint import find_vae_checkpoint
    from sb3_skewfit.zoo.sweep.runs import experiment_folders, newest_checkpoint, read_result

    def saved(folder: str, name: str) -> dict:
        paths = glob.glob(os.path.join(folder, "*", name))
        if not paths:
            raise SystemExit(f"no {name} under {folder}: not an rl_zoo3 run folder")
        with open(paths[0]) as f:
            return dict(yaml.load(f, Loader=yaml.UnsafeLoader))

    started = glob.glob(os.path.join(run_dir, "logs", "*", "*", "*", "args.yml"))  # logs/<algo>/<ENV>_<n>/<ENV>/
    if not started:
        raise SystemExit(f"{run_dir} holds no rl_zoo3 run yet: run its sweep first")
    run_args = saved(os.path.dirname(os.path.dirname(started[0])), "args.yml")
    algo, env_id = run_args["algo"], run_args["env"]
    if read_result(run_dir) is not None:
        folder = experiment_folders(run_dir, algo)[-1]
        model, buffer, partial = os.path.join(folder, env_id.replace("/", "-") + ".zip"), "replay_buffer.pkl", False
    else:
        checkpoint = newest_checkpoint(run_dir, algo)
        if checkpoint is None:
            raise SystemExit(f"{run_dir} has no complete checkpoint yet: let the sweep run further")
        model, steps = checkpoint
        folder, buffer, partial = os.path.dirname(model), f"rl_model_replay_buffer_{steps}_steps.pkl", True
    wrappers = saved(folder, "config.yml").get("vec_env_wrapper") or []
    sources = [
        w[k].get("source", "skewed") for w in wrappers if isinstance(w, dict) for k in w if k.endswith("LatentGoalVecEnv")
    ]
    if not sources:
        raise SystemExit(f"{run_dir} has no LatentGoalVecEnv in its config: pick a run on a visual task")
    return env_id, find_vae_checkpoint(model), os.path.join(folder, buffer), sources[0], partial


def proposed_goals(vae, buffer, source: str, n: int) -> np.ndarray:
    """``n`` exploration-goal frames drawn as the run draws them."""
    import torch as th

    if source == "skewed":
        drawn = buffer.sample_goal_states(n)
        if drawn is None:
            raise SystemExit("the buffer holds no complete episode")
        return np.asarray(drawn[1])
    z = th.as_tensor(buffer.sample_prior_goals(n), device=vae.device)
    with th.no_grad():
        return vae.denormalize(vae.decode(z)).cpu().numpy()


def histogram_entropy(points: np.ndarray, low: np.ndarray, high: np.ndarray, bins: int = 20) -> float:
    """Normalised entropy of ``points`` (n, d) on a grid of ``bins`` per coordinate over [low, high]."""
    counts, _ = np.histogramdd(points, bins=bins, range=list(zip(low, high, strict=True)))
    p = counts.ravel() / counts.sum()
    p = p[p > 0]
    return float(-(p * np.log(p)).sum() / np.log(bins ** points.shape[1]))


def describe(obj: np.ndarray, env_id: str, low: np.ndarray, high: np.ndarray, start: np.ndarray) -> str:
    """Table cells for the object coordinates ``obj`` behind some goals: std, entropy, the task's
    share (``TASK_SHARE``) with its 95% Wilson interval."""
    from sb3_skewfit.statistics import proportion_interval

    std = " / ".join(f"{v:.3f}" for v in obj.std(axis=0))
    done = task_done(obj, env_id, start)
    low_ci, high_ci = proportion_interval(int(done.sum()), len(done))
    share = f"{TASK_SHARE[env_id]}: {done.mean():.2f} [{low_ci:.2f}, {high_ci:.2f}]"
    return f"{std} | {histogram_entropy(obj, low, high):.3f} | {share}"


def skew_line(label: str, stats: dict[str, float] | None) -> str:
    """A row of the p_skewed table from a buffer's ``refresh_stats`` (dashes where a value is missing:
    a buffer that never skewed, or one saved before the statistic existed)."""
    stats = stats or {}

    def cell(key: str, fmt: str) -> str:
        return format(stats[key], fmt) if key in stats else "-"

    span = (
        f"{stats['log_density_max'] - stats['log_density_min']:.1f}"
        if "log_density_max" in stats and "log_density_min" in stats
        else "-"
    )
    return (
        f"| {label} | {cell('n_states', ',.0f')} | {cell('ess', ',.1f')} | {cell('weight_entropy', '.3f')} | "
        f"{span} | {cell('log_density_noise', '.2f')} | {cell('refresh_change_tv', '.3f')} |"
    )


def reference_set(env_id: str, n: int, rollout: int, seed: int) -> dict[str, np.ndarray]:
    """The images with known states that goal frames are matched against: ``n`` goal images of
    ``env_id`` uniform over its goal box and ``rollout`` frames of a random-action rollout (where the
    visited states of a short run lie: the object near its start, which uniform goals rarely show).
    Keys: ``images``, ``states`` (both parts), ``goal_states`` (the uniform part), ``low`` /
    ``high`` (the goal box), ``start`` (the state at reset); states in the env's goal coordinates."""
    import gymnasium as gym

    from sb3_skewfit.envs.goal_sets import generate_goal_set

    env = gym.make(env_id)
    ref = generate_goal_set(env, n, seed=seed + 12345)
    base = env.unwrapped
    out = {
        "goal_states": ref.states,
        "low": np.asarray(base.goal_low),
        "high": np.asarray(base.goal_high),
        "start": np.asarray(base.initial_state()),
    }
    env.close()
    images, states = ref.images, ref.states
    if rollout > 0:
        frames, visited = task_frames(env_id, rollout, seed=seed + 23456)
        images, states = np.concatenate([images, frames]), np.concatenate([states, visited])
    return {**out, "images": images, "states": states}


def calibration_row(env_id: str, reference: dict[str, np.ndarray], n: int, seed: int) -> str:
    """The table row that says how far the nearest reference image is from the truth on ``n``
    random-action frames with known states (a rollout of their own seed): their true share, the
    share through their nearest reference, and the fraction of frames both classify alike."""
    dims, start = OBJECT_DIMS[env_id], reference["start"][OBJECT_DIMS[env_id]]
    frames, true_states = task_frames(env_id, n, seed=seed + 54321)
    true = task_done(true_states[:, dims], env_id, start)
    estimated = task_done(nearest_angles(frames, reference["images"], reference["states"])[:, dims], env_id, start)
    return (
        f"| check: {n} random-action frames of {env_id}, states known | true share {true.mean():.2f}; "
        f"through the nearest reference | - | - | {TASK_SHARE[env_id]}: {estimated.mean():.2f} "
        f"({(true == estimated).mean():.0%} of frames classified alike) |"
    )


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sweep", default=None, help="the sweep folder (logs/sweeps/NAME)")
    parser.add_argument("--runs", nargs="+", default=[], help="run ids (folders under <sweep>/runs)")
    parser.add_argument("--calibrate", nargs="+", default=[], metavar="ENV", help="calibration rows of these envs only")
    parser.add_argument("--check-frames", type=int, default=1000, help="random-action frames of each calibration row")
    parser.add_argument("--goals", type=int, default=1000, help="goals drawn per run")
    parser.add_argument("--reference", type=int, default=3000, help="reference goal images with known states")
    parser.add_argument(
        "--reference-rollout", type=int, default=3000, help="random-action frames with known states added to the reference"
    )
    parser.add_argument("--row", type=int, default=12, help="goals shown per run in the PNG")
    parser.add_argument("--out-png", default=None, help="write the goal rows here")
    parser.add_argument("--seed", type=int, default=0)
    add_output_args(parser)
    args = parser.parse_args(argv)
    if bool(args.runs) == bool(args.calibrate) or bool(args.runs) != bool(args.sweep):
        parser.error("pass --sweep with --runs, or --calibrate ENV ... alone")
    unknown = sorted(set(args.calibrate) - set(OBJECT_DIMS))
    if unknown:
        parser.error(f"--calibrate: no task share for {unknown}; known: {sorted(OBJECT_DIMS)}")

    import torch as th
    from stable_baselines3.common.save_util import load_from_pkl

    import sb3_skewfit.envs  # noqa: F401  (registers the envs)
    from sb3_skewfit.callbacks import image_grid
    from sb3_skewfit.vae import load_vae

    th.set_num_threads(1)
    references: dict[str, dict[str, np.ndarray]] = {}
    lines = [
        f"Command: `{command_line(argv)}`",
        "",
        (f"{args.goals} goals per run; t" if args.runs else "T")
        + f"rue states by the nearest (pixel L2) of {args.reference} reference goal images "
        f"uniform over the goal box and {args.reference_rollout} random-action frames, all with known states.",
        "",
        "| run | goals from | object coordinates behind the goals: std | entropy (1 = uniform) | task share [95% interval] |",
        "|---|---|---|---:|---:|",
    ]
    rows = []
    skew_lines: list[str] = []
    for run_id in args.runs:
        run_dir = os.path.join(args.sweep, "runs", run_id)
        env_id, vae_path, buffer_path, source, partial = run_files(run_dir)
        if env_id not in OBJECT_DIMS:
            raise SystemExit(f"run {run_id} is on {env_id}; this script knows {sorted(OBJECT_DIMS)}")
        if env_id not in references:
            references[env_id] = reference_set(env_id, args.reference, args.reference_rollout, args.seed)
        reference = references[env_id]
        dims = OBJECT_DIMS[env_id]
        low, high, start = reference["low"][dims], reference["high"][dims], reference["start"][dims]
        vae, _ = load_vae(vae_path, device="cpu")
        vae.eval()
        buffer = load_from_pkl(buffer_path)
        buffer.rng = np.random.default_rng(args.seed)
        label = run_id + (" (partial)" if partial else "")
        skew_lines.append(skew_line(label, getattr(buffer, "refresh_stats", None)))
        kinds = [(f"exploration goals ({source})", proposed_goals(vae, buffer, source, args.goals))]
        if source != "prior":  # Fig. 12 shows the VAE's own samples, q_phi^G, for every method
            kinds.append(("VAE samples q_phi^G (prior, decoded)", proposed_goals(vae, buffer, "prior", args.goals)))
        kinds.append(
            ("visited states (uniform over the buffer)", np.asarray(buffer.sample_density_data(args.goals, skewed=False)))
        )
        for name, frames in kinds:
            obj = nearest_angles(frames, reference["images"], reference["states"])[:, dims]
            lines.append(f"| {label} | {name} | {describe(obj, env_id, low, high, start)} |")
            if not name.startswith("visited"):
                rows.append(frames[: args.row])
    for env_id in args.calibrate:
        references[env_id] = reference_set(env_id, args.reference, args.reference_rollout, args.seed)
    for env_id, reference in references.items():
        dims = OBJECT_DIMS[env_id]
        low, high, start = reference["low"][dims], reference["high"][dims], reference["start"][dims]
        cells = describe(reference["goal_states"][:, dims], env_id, low, high, start)
        lines.append(f"| reference: {env_id}'s uniform goals | - | {cells} |")
    if args.check_frames > 0:
        for env_id, reference in references.items():
            lines.append(calibration_row(env_id, reference, args.check_frames, args.seed))
    if skew_lines:
        lines += [
            "",
            "p_skewed as the run left it (its buffer's last refresh, `refresh_stats`): stored states, the "
            "effective sample size of the SIR weights q^alpha, their entropy (1 = uniform), the span of log q "
            "over the estimated states, the estimator's own noise (std of log q between two estimates) and how "
            "much p_skewed changed from the refresh before (total variation over the re-estimated states).",
            "",
            "| run | stored states | ESS | weight entropy | log q span (nats) | log q noise (nats) | change (TV) |",
            "|---|---:|---:|---:|---:|---:|---:|",
            *skew_lines,
        ]
    emit(lines, args)
    if args.out_png:
        import cv2

        grid = image_grid(rows)
        grid = cv2.resize(grid, (grid.shape[1] * 2, grid.shape[0] * 2), interpolation=cv2.INTER_NEAREST)
        os.makedirs(os.path.dirname(os.path.abspath(args.out_png)), exist_ok=True)
        cv2.imwrite(args.out_png, cv2.cvtColor(grid, cv2.COLOR_RGB2BGR))
        print(f"wrote {args.out_png}: per run in the order of --runs, its exploration goals, then q_phi^G samples if other")


if __name__ == "__main__":
    main()
