"""``GoalEvalCallback``: evaluation on the env's own (presampled) goal images with true-state metrics.

SB3's :class:`~stable_baselines3.common.callbacks.EvalCallback` logs the mean reward, which for
RIG / Skew-Fit is a latent distance under a VAE that keeps changing. The paper reports final
distances in the true state (App. D: final puck distance, final door angle difference, final
object distance). This subclass runs the same deterministic evaluation and also logs, from the
info of each episode's last step, ``eval/final_<metric>`` (mean over the evaluation's episodes)
and ``eval/success_rate``; ``evaluations.npz`` gets a ``final_<metric>`` array per metric.

The evaluation env's :class:`~sb3_skewfit.latent.LatentGoalVecEnv` has no goal sampler, so it
keeps the env's goal images (presampled with ``eval_goals=True``), and it encodes with the training
env's VAE: the callback links the two before every evaluation.

The best model (``best_model.zip``, what ``--load-best`` loads) is chosen by the lowest final
true-state metric rather than by the mean latent reward, whose scale changes with the VAE; in
latent mode the VAE of that moment is saved beside it as ``best_model_vae.pt``, since the policy
only works with the encoder it was trained on.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import os

import numpy as np
from stable_baselines3.common.callbacks import EvalCallback

from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.vec_env import VecEnv, sync_envs_normalization

from sb3_skewfit.latent import find_latent_env
from sb3_skewfit.vae import save_vae

#: Info keys logged as final metrics when present (App. D metrics, then the other tasks').
DEFAULT_METRICS = ("puck_distance", "angle_difference", "object_distance", "hand_distance", "xy_distance", "distance")


def spearman(a: np.ndarray, b: np.ndarray) -> float:
    """Spearman rank correlation of two samples (average ranks for ties); 0 if one is constant."""
    def ranks(x: np.ndarray) -> np.ndarray:
        r = np.empty(len(x), dtype=np.float64)
        r[np.argsort(x, kind="stable")] = np.arange(len(x), dtype=np.float64)
        _, inverse, counts = np.unique(x, return_inverse=True, return_counts=True)
        return (np.bincount(inverse, weights=r) / counts)[inverse]

    ra, rb = ranks(np.asarray(a, dtype=np.float64)), ranks(np.asarray(b, dtype=np.float64))
    if ra.std() == 0 or rb.std() == 0:
        return 0.0
    return float(np.corrcoef(ra, rb)[0, 1])


class GoalEvalCallback(EvalCallback):
    """EvalCallback that also logs the true-state final metrics of goal-reaching episodes.

    Takes every argument of :class:`~stable_baselines3.common.callbacks.EvalCallback`, plus:

    :param metric_keys: info keys to log as ``eval/final_<key>`` (the value at each episode's last
        step, averaged over episodes); None logs those of :data:`DEFAULT_METRICS` the env reports
    :param best_metric: the final metric (lower is better) that picks ``best_model``: ``"auto"``
        (the first of :data:`DEFAULT_METRICS` the env reports, ``hand_distance`` only if it is the
        only one), an info key, or None for SB3's choice by mean reward
    """

    def __init__(self, *args: Any, metric_keys: Sequence[str] | None = None, best_metric: str | None = "auto",
                 **kwargs: Any):
        super().__init__(*args, **kwargs)
        self.metric_keys = None if metric_keys is None else tuple(metric_keys)
        self.best_metric = best_metric
        self.best_metric_value = np.inf
        self._best_reward = -np.inf
        self._episode_metrics: dict[str, list[float]] = {}
        self.evaluations_metrics: dict[str, list[list[float]]] = {}
        self.last_metrics: dict[str, float] = {}
        self._latent_eval = False
        self._latent_distances: list[float] = []

    def _link_vae(self) -> None:
        eval_latent, train_latent = find_latent_env(self.eval_env), find_latent_env(self.training_env)
        if eval_latent is not None and train_latent is not None and eval_latent.vae is not train_latent.vae:
            eval_latent.use_vae(train_latent.vae)

    def _init_callback(self) -> None:
        super()._init_callback()
        self._link_vae()

    def _log_success_callback(self, locals_: dict[str, Any], globals_: dict[str, Any]) -> None:
        super()._log_success_callback(locals_, globals_)
        if not locals_["done"]:
            return
        info = locals_["info"]
        keys = self.metric_keys if self.metric_keys is not None else [k for k in DEFAULT_METRICS if k in info]
        for key in keys:
            if key in info:
                values = self._episode_metrics.setdefault(key, [])
                values.append(float(info[key]))
                # Recorded after every episode: the logger keeps the last value, the mean of all.
                self.logger.record(f"eval/final_{key}", float(np.mean(values)))
        terminal = info.get("terminal_observation")
        if self._latent_eval and isinstance(terminal, dict) and "achieved_goal" in terminal:
            # The latent distance the policy was rewarded on, to compare with the true metric.
            gap = np.asarray(terminal["achieved_goal"], dtype=np.float64) - np.asarray(terminal["desired_goal"], dtype=np.float64)
            self._latent_distances.append(float(np.linalg.norm(gap)))

    def _log_latent_probe(self) -> None:
        """Latent mode: does the latent distance the policy optimises track the true metric?
        Logs ``eval/final_latent_distance`` and ``eval/latent_true_spearman``, the rank correlation
        over the evaluation's episodes between the final latent distance to the goal and the final
        true-state metric (near 1: a usable reward; near 0: the latents do not see the task)."""
        key = self._selection_key()
        if not self._latent_distances:
            return
        self.logger.record("eval/final_latent_distance", float(np.mean(self._latent_distances)))
        truth = self._episode_metrics.get(key or "", [])
        if len(truth) == len(self._latent_distances) >= 3:
            rho = spearman(np.asarray(self._latent_distances), np.asarray(truth))
            self.last_metrics["latent_true_spearman"] = rho
            self.logger.record("eval/latent_true_spearman", rho)

    def _selection_key(self) -> str | None:
        if self.best_metric != "auto":
            return self.best_metric if self.best_metric in self.last_metrics else None
        found = [k for k in DEFAULT_METRICS if k in self.last_metrics]
        preferred = [k for k in found if k != "hand_distance"]
        return (preferred or found or [None])[0]

    def _save_best(self) -> None:
        """Save the model (and in latent mode its VAE) as the best one; SB3's new-best hook."""
        assert self.best_model_save_path is not None
        path = os.path.join(self.best_model_save_path, "best_model")
        self.model.save(path)
        latent = find_latent_env(self.training_env)
        if latent is not None:
            save_vae(path + "_vae.pt", latent.vae, extra={"num_timesteps": int(self.num_timesteps)})
        if self.callback_on_new_best is not None:
            self.callback_on_new_best.on_step()

    def _on_step(self) -> bool:
        evaluating = self.eval_freq > 0 and self.n_calls % self.eval_freq == 0
        saving_best = evaluating and self.best_model_save_path is not None
        if evaluating:
            self._link_vae()
            self._episode_metrics = {}
            self._latent_eval = find_latent_env(self.eval_env) is not None
            self._latent_distances = []
        if saving_best:
            self.best_mean_reward = np.inf  # this class picks and saves the best model below
        continue_training = super()._on_step()
        if evaluating:
            self.last_metrics = {k: float(np.mean(v)) for k, v in self._episode_metrics.items()}
            self._log_latent_probe()
        if saving_best:
            key = self._selection_key() if self.best_metric is not None else None
            if key is not None:
                if self.last_metrics[key] < self.best_metric_value:
                    self.best_metric_value = self.last_metrics[key]
                    if self.verbose >= 1:
                        print(f"New best final {key}: {self.best_metric_value:.4f}")
                    self._save_best()
                self.logger.record(f"eval/best_final_{key}", self.best_metric_value)
            elif self.last_mean_reward > self._best_reward:
                self._save_best()
            self._best_reward = max(self._best_reward, float(self.last_mean_reward))
            self.best_mean_reward = self._best_reward
        if evaluating:
            if self.verbose >= 1 and self.last_metrics:
                print("Final metrics: " + ", ".join(f"{k} {v:.4f}" for k, v in self.last_metrics.items()))
            for key, values in self._episode_metrics.items():
                self.evaluations_metrics.setdefault(key, []).append(values)
            if self.log_path is not None and self._episode_metrics:
                extra: dict[str, Any] = {f"final_{k}": v for k, v in self.evaluations_metrics.items()}
                if self.evaluations_successes:
                    extra["successes"] = self.evaluations_successes
                np.savez(
                    self.log_path,
                    timesteps=self.evaluations_timesteps,
                    results=self.evaluations_results,
                    ep_lengths=self.evaluations_length,
                    **extra,
                )
        return continue_training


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
    a :class:`~sb3_skewfit.latent.LatentGoalVecEnv` in ``env`` encodes with the training VAE, and
    a VecNormalize takes the training env's statistics.

    :return: ``{"n_episodes", "success_rate", "final_<key>" (mean), "final_<key>_median",
        "successes", "final_<key>_values"}``, and for goals of at most 3 numbers the episodes'
        ``"desired_goals"`` and ``"final_achieved_goals"``
    """
    if int(n_eval_episodes) < 1:
        raise ValueError(f"n_eval_episodes must be >= 1, got {n_eval_episodes!r}")
    train_env = model.get_env()
    if train_env is not None:
        train_latent, eval_latent = find_latent_env(train_env), find_latent_env(env)
        if train_latent is not None and eval_latent is not None and eval_latent.vae is not train_latent.vae:
            eval_latent.use_vae(train_latent.vae)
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
