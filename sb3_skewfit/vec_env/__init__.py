"""VecEnv wrappers for goal-conditioned exploration (Alg. 2 l. 5-6) and RIG's latent goal space.

- :class:`ExplorationGoalVecEnv`: each episode's goal drawn from p_skewed over the replay buffer
  (Skew-Fit) or from the generative model (RIG), rewards recomputed against it.
- :class:`LatentGoalVecEnv`: image goal observations encoded into VAE latents, with the same
  exploration goals (App. C.4).

Find one in a wrapper chain with :func:`exploration_wrapper` (either) or
:func:`sb3_skewfit.latent.frame_sender` (the one that sends frames: a LatentGoalVecEnv).
"""

from sb3_skewfit.vec_env.exploration_goal import ExplorationGoalVecEnv, exploration_wrapper
from sb3_skewfit.vec_env.latent_goal import LatentGoalVecEnv

__all__ = ["ExplorationGoalVecEnv", "LatentGoalVecEnv", "exploration_wrapper"]
