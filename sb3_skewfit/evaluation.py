"""Goal-reaching evaluation: success and final true-state metrics on the env's own goals.

:func:`evaluate_goal_reaching` is to goal-conditioned runs what SB3's
:func:`~stable_baselines3.common.evaluation.evaluate_policy` is to the mean reward: the paper
reports final distances in the true state (App. D: final puck distance, final door angle
difference, final object distance), read from the info of each episode's last step.
:class:`~sb3_skewfit.callbacks.GoalEvalCallback` logs the same metrics during training.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.vec_env import VecEnv, sync_envs_normalization

from sb3_skewfit.latent import frame_sender

#: Info keys logged as final metrics when present (App. D metrics, then the other tasks').
DEFAULT_METRICS = ("puck_distance", "angle_difference", "object_distance", "hand_distance", "xy_distance", "distance")


def use_training_vae(eval_env: VecEnv, training_env: VecEnv) -> None:
    """Make the :class:`~sb3_skewfit.vec_env.LatentGoalVecEnv` of ``eval_env`` encode with the VAE
    of the one in ``training_env`` (the policy only works with the encoder it is trained on);
    nothing happens unless both envs have one.

    :param eval_env: the evaluation env
    :param training_env: the training env
    """
    eval_latent = frame_sender(eval_env)
    train_latent = frame_sender(training_env)
    if eval_latent is not None and train_latent is not None and eval_latent.vae is not train_latent.vae:
        eval_latent.use_vae(train_latent.vae)


def evaluate_goal_reaching(
    model: BaseAlgorithm,
    env: VecEnv,
    n_eval_episodes: int = 100,
    deterministic: bool = True,
    metric_keys: Sequence[str] | None = None,
) -> dict[str, Any]:
    """Success rate and final true-state metrics of ``model`` on the env's own goals.

    Runs :func:`~stable_baselines3.common.evaluation.evaluate_policy` and reads each episode's
    last ``info``: ``is_success`` and the metrics of :data:`DEFAULT_METRICS` the env reports (or
    ``metric_keys``). An evaluation env has no goal sampler, so its episodes keep the env's goals
    (uniform over the free space for Four Rooms, the presampled goal images for the visual tasks);
    a :class:`~sb3_skewfit.vec_env.LatentGoalVecEnv` in ``env`` encodes with the training VAE, and
    a VecNormalize takes the training env's statistics.

    :param model: the trained model
    :param env: the evaluation env
    :param n_eval_episodes: episodes to run
    :param deterministic: whether the policy acts deterministically
    :param metric_keys: info keys to report; None takes those of :data:`DEFAULT_METRICS` the env reports
    :return: ``{"n_episodes", "success_rate", "final_<key>" (mean), "final_<key>_median",
        "successes", "final_<key>_values"}``, and for goals of at most 3 numbers the episodes'
        ``"desired_goals"`` and ``"final_achieved_goals"``
    """
    if int(n_eval_episodes) < 1:
        raise ValueError(f"n_eval_episodes must be >= 1, got {n_eval_episodes!r}")
    train_env = model.get_env()
    if train_env is not None:
        use_training_vae(env, train_env)
        try:
            sync_envs_normalization(train_env, env)
        except (TypeError, AttributeError):
            pass  # the two chains differ (no VecNormalize in one): nothing to copy
    successes: list[float] = []
    values: dict[str, list[float]] = {}

    def on_step(locals_: dict[str, Any], _globals: dict[str, Any]) -> None:
        if not locals_["done"]:
            return
        info = locals_["info"]
        if "is_success" in info:
            successes.append(float(info["is_success"]))
        keys = metric_keys if metric_keys is not None else [k for k in DEFAULT_METRICS if k in info]
        for key in keys:
            if key in info:
                values.setdefault(key, []).append(float(info[key]))
        terminal = info.get("terminal_observation")
        if isinstance(terminal, dict) and np.size(terminal.get("desired_goal", ())) <= 3:
            # Small state goals (Four Rooms' 2D positions): where each goal was, and where the episode ended.
            goals.append(np.asarray(terminal["desired_goal"], dtype=np.float64).reshape(-1).tolist())
            ends.append(np.asarray(terminal["achieved_goal"], dtype=np.float64).reshape(-1).tolist())

    goals: list[list[float]] = []
    ends: list[list[float]] = []
    evaluate_policy(model, env, n_eval_episodes=int(n_eval_episodes), deterministic=deterministic, callback=on_step)
    result: dict[str, Any] = {"n_episodes": int(n_eval_episodes)}
    if successes:
        result["success_rate"] = float(np.mean(successes))
        result["successes"] = successes
    for key, vals in values.items():
        result[f"final_{key}"] = float(np.mean(vals))
        result[f"final_{key}_median"] = float(np.median(vals))
        result[f"final_{key}_values"] = vals
    if goals:
        result["desired_goals"], result["final_achieved_goals"] = goals, ends
    return result


def format_goal_reaching(result: dict[str, Any]) -> str:
    """One line of :func:`evaluate_goal_reaching`'s result: success and final metrics."""
    parts = [f"{result['n_episodes']} episodes on the env's goals"]
    if "success_rate" in result:
        parts.append(f"success {result['success_rate']:.2f}")
    for key, value in result.items():
        if key.startswith("final_") and not key.endswith(("_median", "_values", "_goals")):
            parts.append(f"{key} mean {value:.3f} / median {result[key + '_median']:.3f}")
    return "Final evaluation: " + ", ".join(parts)
