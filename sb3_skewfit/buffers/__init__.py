"""Replay buffers of Skew-Fit, subclasses of SB3's :class:`~stable_baselines3.HerReplayBuffer`.

- :class:`CompactHerReplayBuffer`: HerReplayBuffer with image keys stored once per transition
  (:mod:`~sb3_skewfit.buffers.compact_her_replay_buffer`);
- :class:`SkewFitReplayBuffer`: on top of it, HER relabelling with p_skewed and prior goals and
  per-slot log densities (:mod:`~sb3_skewfit.buffers.skewfit_replay_buffer`);
- :class:`LatentSkewFitReplayBuffer`: the same over the VAE latents of a
  :class:`~sb3_skewfit.vec_env.LatentGoalVecEnv`, re-encoding its stored frames at each refresh
  (:mod:`~sb3_skewfit.buffers.latent_replay_buffer`);
- :mod:`~sb3_skewfit.buffers.storage`: where a buffer keeps its observations (HerReplayBuffer's
  arrays, or a :class:`~sb3_skewfit.buffers.frame_store.FrameStore` of frames);
- :class:`SkewFitReplayBufferOptions` and :class:`LatentSkewFitReplayBufferOptions`: the Skew-Fit
  options those two take as keyword arguments, each documented with its check
  (:mod:`~sb3_skewfit.buffers.options`), kept by a buffer as ``buffer.options``;
- :mod:`~sb3_skewfit.buffers.arguments`: the checks of HerReplayBuffer's own arguments and the goal mix.
"""

from sb3_skewfit.buffers.compact_her_replay_buffer import CompactHerReplayBuffer
from sb3_skewfit.buffers.frame_store import FrameStore, default_episode_frames_capacity
from sb3_skewfit.buffers.latent_replay_buffer import LatentSkewFitReplayBuffer
from sb3_skewfit.buffers.density_model import DensityModel
from sb3_skewfit.buffers.options import LatentSkewFitReplayBufferOptions, SkewFitReplayBufferOptions
from sb3_skewfit.buffers.skewfit_replay_buffer import SkewFitReplayBuffer
from sb3_skewfit.buffers.storage import select_frame_keys

__all__ = [
    "CompactHerReplayBuffer",
    "DensityModel",
    "FrameStore",
    "LatentSkewFitReplayBuffer",
    "LatentSkewFitReplayBufferOptions",
    "SkewFitReplayBuffer",
    "SkewFitReplayBufferOptions",
    "default_episode_frames_capacity",
    "select_frame_keys",
]
