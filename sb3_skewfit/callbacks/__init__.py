"""Callbacks: the density model's training alongside RL, and goal-reaching evaluation.

- :class:`VAETrainingCallback`: trains the VAE on replay-buffer samples per schedule
  (:mod:`sb3_skewfit.callbacks.schedules`) and refreshes p_skewed.
- :class:`GoalEvalCallback`: SB3's EvalCallback with the true-state final metrics, the best model
  picked by them.
"""

from sb3_skewfit.callbacks.goal_eval import GoalEvalCallback
from sb3_skewfit.callbacks.schedules import SCHEDULES, resolve_schedule
from sb3_skewfit.callbacks.vae_training import VAETrainingCallback, build_density_model, image_grid, make_adam

__all__ = [
    "SCHEDULES",
    "GoalEvalCallback",
    "VAETrainingCallback",
    "build_density_model",
    "image_grid",
    "make_adam",
    "resolve_schedule",
]
