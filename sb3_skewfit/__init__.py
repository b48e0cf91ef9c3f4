"""sb3_skewfit: Skew-Fit (Pong et al., ICML 2020) and RIG for Stable-Baselines3.

The Skew-Fit idea lives in three places:

- :mod:`sb3_skewfit.skew`: log densities -> skew weights q(s)^alpha (Eq. 3), ESS, the SIR sampler.
- :class:`sb3_skewfit.buffer.SkewFitReplayBuffer`: goal relabelling with p_skewed samples.
- :class:`sb3_skewfit.callbacks.VAETrainingCallback`: trains the density model on skewed samples
  and refreshes the buffer's log densities.
"""

import os

# Offscreen MuJoCo rendering on machines without a display (EGL; must be set before mujoco is
# imported anywhere). A user's own choice is kept.
os.environ.setdefault("MUJOCO_GL", "egl")

from sb3_skewfit.version import __version__  # noqa: E402

__all__ = ["__version__"]
