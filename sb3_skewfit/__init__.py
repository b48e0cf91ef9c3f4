"""sb3_skewfit: Skew-Fit (Pong et al., ICML 2020) and RIG for Stable-Baselines3.

The Skew-Fit idea lives in three places:

- :mod:`sb3_skewfit.skew`: log densities -> skew weights q(s)^alpha (Eq. 3), ESS, the SIR sampler.
- :class:`sb3_skewfit.buffers.SkewFitReplayBuffer`: goal relabelling with p_skewed samples
  (:class:`~sb3_skewfit.buffers.LatentSkewFitReplayBuffer` over VAE latents, from pixels).
- :class:`sb3_skewfit.callbacks.VAETrainingCallback`: trains the density model on skewed samples
  and refreshes the buffer's log densities.
"""

import os
from typing import TYPE_CHECKING, Any

# Offscreen MuJoCo rendering on machines without a display (EGL; must be set before mujoco is
# imported anywhere). A user's own choice is kept.
os.environ.setdefault("MUJOCO_GL", "egl")

# ``import sb3_skewfit`` registers the SkewFit/ envs, as ``import gymnasium_robotics`` does (so
# ``gym.register_envs(sb3_skewfit)`` works); registration imports only gymnasium, not torch or SB3.
import sb3_skewfit.envs  # noqa: F401
from sb3_skewfit.version import __version__

if TYPE_CHECKING:  # the lazy exports below, for type checkers and IDEs
    from sb3_skewfit.buffers import LatentSkewFitReplayBuffer, SkewFitReplayBuffer  # noqa: F401
    from sb3_skewfit.callbacks import GoalEvalCallback, VAETrainingCallback  # noqa: F401
    from sb3_skewfit.vae import ConvVAE, MlpVAE, load_vae, save_vae  # noqa: F401
    from sb3_skewfit.vec_env import ExplorationGoalVecEnv, LatentGoalVecEnv  # noqa: F401

# Public names, imported on first use so that registering the envs (``import sb3_skewfit.envs``,
# e.g. in SubprocVecEnv workers) does not import torch and SB3.
_EXPORTS = {
    "SkewFitReplayBuffer": "sb3_skewfit.buffers",
    "LatentSkewFitReplayBuffer": "sb3_skewfit.buffers",
    "VAETrainingCallback": "sb3_skewfit.callbacks",
    "ExplorationGoalVecEnv": "sb3_skewfit.vec_env",
    "LatentGoalVecEnv": "sb3_skewfit.vec_env",
    "GoalEvalCallback": "sb3_skewfit.callbacks",
    "MlpVAE": "sb3_skewfit.vae",
    "ConvVAE": "sb3_skewfit.vae",
    "load_vae": "sb3_skewfit.vae",
    "save_vae": "sb3_skewfit.vae",
}

__all__ = ["__version__", *_EXPORTS]


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        import importlib

        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'sb3_skewfit' has no attribute {name!r}")
