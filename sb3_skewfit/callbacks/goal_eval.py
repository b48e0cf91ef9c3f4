"""``GoalEvalCallback``: evaluation on the env's own (presampled) goal images with true-state metrics.

SB3's :class:`~stable_baselines3.common.callbacks.EvalCallback` logs the mean reward, which for
RIG / Skew-Fit is a latent distance under a VAE that keeps changing. The paper reports final
distances in the true state (App. D: final puck distance, final door angle difference, final
object distance). This subclass runs the same deterministic evaluation and also logs, from the
info of each episode's last step, ``eval/final_<metric>`` (mean over the evaluation's episodes)
and ``eval/success_rate``; ``evaluations.npz`` gets a ``final_<metric>`` array per metric.

The evaluation env's :class:`~sb3_skewfit.vec_env.LatentGoalVecEnv` has no goal sampler, so it
keeps the env's goal images (presampled with ``eval_goals=True``), and it encodes with the training
env's VAE: the callback links the two before every evaluation.

The best model (``best_model.zip``, what ``--load-best`` loads) is chosen by the lowest final
true-state metric rather than by the mean latent reward, whose scale changes with the VAE; in
latent mode the VAE of that moment is saved beside it as ``best_model_vae.pt``, since the policy
only works with the encoder it was trained on.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.callbacks import BaseCallback, EvalCallback
from stable_baselines3.common.vec_env import VecEnv

from sb3_skewfit.evaluation import DEFAULT_METRICS, use_training_vae
from sb3_skewfit.vae import save_vae
from sb3_skewfit.latent import frame_sender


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

    Takes the arguments of :class:`~stable_baselines3.common.callbacks.EvalCallback`, with these
    differences and additions:

    :param best_model_save_path: folder of ``best_model.zip`` (and, in latent mode,
        ``best_model_vae.pt``), picked by ``best_metric``; ``callback_on_new_best`` is triggered
        on each model saved there. Without it the best mean reward triggers
        ``callback_on_new_best``, as in SB3
    :param metric_keys: info keys to log as ``eval/final_<key>`` (the value at each episode's last
        step, averaged over episodes); None logs those of
        :data:`~sb3_skewfit.evaluation.DEFAULT_METRICS` the env reports
    :param best_metric: the final metric (lower is better) that picks ``best_model``: ``"auto"``
        (the first of :data:`~sb3_skewfit.evaluation.DEFAULT_METRICS` the env reports,
        ``hand_distance`` only if it is the only one), an info key, or None for SB3's choice by
        mean reward
    """

    def __init__(
        self,
        eval_env: gym.Env | VecEnv,
        callback_on_new_best: BaseCallback | None = None,
        callback_after_eval: BaseCallback | None = None,
        n_eval_episodes: int = 5,
        eval_freq: int = 10000,
        log_path: str | None = None,
        best_model_save_path: str | None = None,
        deterministic: bool = True,
        render: bool = False,
        verbose: int = 1,
        warn: bool = True,
        *,
        metric_keys: Sequence[str] | None = None,
        best_metric: str | None = "auto",
    ):
        # This class picks and saves the best model (see _update_best_model): SB3's EvalCallback,
        # which would pick it by mean reward, gets neither the folder nor the callback to trigger.
        saves_best = best_model_save_path is not None
        super().__init__(
            eval_env,
            callback_on_new_best=None if saves_best else callback_on_new_best,
            callback_after_eval=callback_after_eval,
            n_eval_episodes=n_eval_episodes,
            eval_freq=eval_freq,
            log_path=log_path,
            best_model_save_path=None,
            deterministic=deterministic,
            render=render,
            verbose=verbose,
            warn=warn,
        )
        self.best_model_dir = best_model_save_path
        self.callback_on_new_best_model = callback_on_new_best if saves_best else None
        if self.callback_on_new_best_model is not None:
            self.callback_on_new_best_model.parent = self
        self.metric_keys = None if metric_keys is None else tuple(metric_keys)
        self.best_metric = best_metric
        self.best_metric_value = np.inf
        self._episode_metrics: dict[str, list[float]] = {}
        self.evaluations_metrics: dict[str, list[list[float]]] = {}
        self.last_metrics: dict[str, float] = {}
        self._latent_eval = False
        self._latent_distances: list[float] = []

    def _init_callback(self) -> None:
        super()._init_callback()
        if self.best_model_dir is not None:
            os.makedirs(self.best_model_dir, exist_ok=True)
        if self.callback_on_new_best_model is not None:
            self.callback_on_new_best_model.init_callback(self.model)
        use_training_vae(self.eval_env, self.training_env)

    def _on_training_start(self) -> None:
        super()._on_training_start()
        # A resumed run (``reset_num_timesteps=False``) evaluates on the fresh run's grid: steps
        # are counted from 0, not from the resume, so every run of a sweep has the same curve steps.
        self.n_calls = self.model.num_timesteps // self.model.n_envs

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
            gap = np.asarray(terminal["achieved_goal"], dtype=np.float64) - np.asarray(
                terminal["desired_goal"], dtype=np.float64
            )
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
        candidates = preferred or found
        return candidates[0] if candidates else None

    def _update_best_model(self, new_best_reward: bool) -> None:
        """Save the model if the evaluation just run is the best so far: by the lowest final
        ``best_metric``, or by the mean reward where there is no such metric.

        :param new_best_reward: whether this evaluation's mean reward is the best so far
        """
        key = self._selection_key() if self.best_metric is not None else None
        if key is None:
            if new_best_reward:
                self._save_best()
            return
        if self.last_metrics[key] < self.best_metric_value:
            self.best_metric_value = self.last_metrics[key]
            if self.verbose >= 1:
                print(f"New best final {key}: {self.best_metric_value:.4f}")
            self._save_best()
        self.logger.record(f"eval/best_final_{key}", self.best_metric_value)

    def _save_best(self) -> None:
        """Save the model (and in latent mode its VAE) as the best one, then trigger
        ``callback_on_new_best``."""
        assert self.best_model_dir is not None
        path = os.path.join(self.best_model_dir, "best_model")
        self.model.save(path)
        latent = frame_sender(self.training_env)
        if latent is not None:
            save_vae(path + "_vae.pt", latent.vae, extra={"num_timesteps": int(self.num_timesteps)})
        if self.callback_on_new_best_model is not None:
            self.callback_on_new_best_model.on_step()

    def _on_step(self) -> bool:
        evaluating = self.eval_freq > 0 and self.n_calls % self.eval_freq == 0
        if evaluating:
            use_training_vae(self.eval_env, self.training_env)
            self._episode_metrics = {}
            self._latent_eval = frame_sender(self.eval_env) is not None
            self._latent_distances = []
        best_mean_reward = self.best_mean_reward  # SB3's evaluation below updates it
        continue_training = super()._on_step()
        if evaluating:
            self.last_metrics = {k: float(np.mean(v)) for k, v in self._episode_metrics.items()}
            self._log_latent_probe()
            if self.best_model_dir is not None:
                self._update_best_model(new_best_reward=self.last_mean_reward > best_mean_reward)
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
