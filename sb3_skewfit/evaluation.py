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
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import EvalCallback

from sb3_skewfit.latent import find_latent_env

#: Info keys logged as final metrics when present (App. D metrics, then the other tasks').
DEFAULT_METRICS = ("puck_distance", "angle_difference", "object_distance", "hand_distance", "xy_distance", "distance")


class GoalEvalCallback(EvalCallback):
    """EvalCallback that also logs the true-state final metrics of goal-reaching episodes.

    Takes every argument of :class:`~stable_baselines3.common.callbacks.EvalCallback`, plus:

    :param metric_keys: info keys to log as ``eval/final_<key>`` (the value at each episode's last
        step, averaged over episodes); None logs those of :data:`DEFAULT_METRICS` the env reports
    """

    def __init__(self, *args: Any, metric_keys: Sequence[str] | None = None, **kwargs: Any):
        super().__init__(*args, **kwargs)
        self.metric_keys = None if metric_keys is None else tuple(metric_keys)
        self._episode_metrics: dict[str, list[float]] = {}
        self.evaluations_metrics: dict[str, list[list[float]]] = {}
        self.last_metrics: dict[str, float] = {}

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

    def _on_step(self) -> bool:
        evaluating = self.eval_freq > 0 and self.n_calls % self.eval_freq == 0
        if evaluating:
            self._link_vae()
            self._episode_metrics = {}
        continue_training = super()._on_step()
        if evaluating:
            self.last_metrics = {k: float(np.mean(v)) for k, v in self._episode_metrics.items()}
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
