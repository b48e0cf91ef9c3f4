"""Evaluation goals are goals the agent never trained on, whatever the seed.

rl_zoo3 builds the training env and the evaluation env with the same seed, and the goal envs
draw their goals from one generator whose draws do not depend on the actions: with that seed
the evaluation goals are the goals of the first training episodes. Every evaluation env of
``sb3_skewfit`` is seeded with :func:`sb3_skewfit.seeding.evaluation_seed` instead, and Skew-Fit's
training never sees an env goal.
"""

import json
import pickle

import numpy as np
import pytest
from cli_helpers import run_cli
from stable_baselines3.common.env_util import make_vec_env

import sb3_skewfit.envs  # noqa: F401  (registers the SkewFit/ envs)
from sb3_skewfit.seeding import evaluation_seed

TINY = ["-params", "policy_kwargs:dict(net_arch=[32,32])", "learning_starts:100", "batch_size:64"]
TINY_VAE = (
    "callback:[{'sb3_skewfit.callbacks.VAETrainingCallback': dict(schedule=[dict(until=None, every=100, batches=5)], "
    "vae_kwargs=dict(hidden_sizes=[32, 32]), entropy_samples=200)}]"
)


def episode_goals(env_id: str, seed: int | None, n_episodes: int) -> np.ndarray:
    """The env goals of the first ``n_episodes`` episodes of ``make_vec_env(env_id, seed=seed)``
    (how rl_zoo3 builds its envs), with random actions: ``(n_episodes, goal_dim)``."""
    venv = make_vec_env(env_id, n_envs=1, seed=seed)
    venv.action_space.seed(123)
    obs = venv.reset()
    goals = [obs["desired_goal"][0].copy()]
    while len(goals) < n_episodes:
        obs, _, dones, _ = venv.step(np.array([venv.action_space.sample()]))
        if dones[0]:
            goals.append(obs["desired_goal"][0].copy())
    venv.close()
    return np.array(goals)


def shared_rows(a: np.ndarray, b: np.ndarray) -> int:
    """How many rows of ``a`` equal (to 1e-6) some row of ``b``."""
    a, b = np.asarray(a, dtype=np.float64).reshape(len(a), -1), np.asarray(b, dtype=np.float64).reshape(len(b), -1)
    distances = np.abs(a[:, None, :] - b[None, :, :]).max(axis=-1)
    return int((distances.min(axis=1) < 1e-6).sum())


def test_evaluation_seed_is_a_separate_stream():
    seeds = range(200)
    derived = [evaluation_seed(s) for s in seeds]
    assert evaluation_seed(None) is None
    assert derived == [evaluation_seed(s) for s in seeds]  # deterministic
    assert len(set(derived)) == len(derived) and not set(derived) & set(seeds)
    assert all(0 <= d < 2**31 for d in derived)


@pytest.mark.parametrize(
    "env_id, n_episodes",
    [("SkewFit/FourRooms-v0", 100), ("SkewFit/Door-v0", 10), ("SkewFit/Pusher-v0", 20), ("SkewFit/Pickup-v0", 20)],
)
@pytest.mark.parametrize("seed", [0, 7])
def test_evaluation_goals_are_not_training_goals(env_id, n_episodes, seed):
    training = episode_goals(env_id, seed, n_episodes)
    # The leak this guards against: an evaluation env on the training seed replays the training goals.
    assert shared_rows(episode_goals(env_id, seed, n_episodes), training) == n_episodes
    evaluation = episode_goals(env_id, evaluation_seed(seed), n_episodes)
    assert shared_rows(evaluation, training) == 0


def _final_goals(run_dir) -> np.ndarray:
    final = json.loads((run_dir / "final_evaluation.json").read_text())
    return np.array(final["desired_goals"])


def _buffer_goals(run_dir) -> np.ndarray:
    with open(run_dir / "replay_buffer.pkl", "rb") as f:
        buffer = pickle.load(f)
    goals = buffer.observations["desired_goal"]
    return goals[: buffer.pos].reshape(-1, goals.shape[-1])


@pytest.mark.parametrize("variant", ["her", None])
def test_cli_never_evaluates_on_a_training_goal(variant, tmp_path):
    """Train as a user does; the final evaluation's goals are none of the training episodes' env
    goals; plain HER trains on env goals, Skew-Fit on none of them (its first episodes, before
    the buffer holds one to draw from, explore towards their own start state)."""
    seed, steps = 3, 400
    args = ["train", "--algo", "sac", "-n", str(steps), "--seed", str(seed), "-f", "logs", "--eval-freq", "-1"]
    args += ["--final-eval-episodes", "100", "--save-replay-buffer", "--no-progress", "--verbose", "0"]
    args += ["--variant", variant] if variant else []
    result = run_cli([*args, *TINY, *([] if variant else [TINY_VAE])], tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    run_dir = tmp_path / "logs" / "sac" / "SkewFit-FourRooms-v0_1"
    env_goals = episode_goals("SkewFit/FourRooms-v0", seed, steps // 20 + 1)  # 20-step episodes
    final = _final_goals(run_dir)
    assert final.shape == (100, 2) and shared_rows(final, env_goals) == 0
    assert shared_rows(final, episode_goals("SkewFit/FourRooms-v0", evaluation_seed(seed), 100)) == 100
    trained_on = _buffer_goals(run_dir)
    assert len(trained_on) == steps and shared_rows(final, trained_on) == 0
    if variant == "her":
        assert shared_rows(env_goals[:-1], trained_on) == len(env_goals) - 1  # what HER trains on
    else:
        assert shared_rows(env_goals, trained_on) == 0
