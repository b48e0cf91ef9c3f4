"""What the latent replay buffer and the latent goal VecEnv share (pixels, App. C.4).

A :class:`~sb3_skewfit.vec_env.LatentGoalVecEnv` shows the policy latents and sends the frames
behind them through ``info[FRAMES_INFO_KEY]``; a
:class:`~sb3_skewfit.buffers.LatentSkewFitReplayBuffer` stores those frames and re-encodes them.
Neither imports the other: both import this module. Code that needs the frame-sending env of a
VecEnv wrapper chain asks :func:`frame_sender` (the env declares itself with ``sends_frames``),
never tests its type.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, Protocol, cast

import numpy as np
from gymnasium import spaces

if TYPE_CHECKING:
    from sb3_skewfit.vae import ConvVAE

#: The info key under which a frame-sending VecEnv passes ``{"obs", "next", "goal"}`` frames.
FRAMES_INFO_KEY = "frames"


def is_frame_space(space: spaces.Space) -> bool:
    """Whether ``space`` holds images: uint8 Box of rank 3."""
    return isinstance(space, spaces.Box) and space.dtype == np.uint8 and len(space.shape) == 3


def latent_distance_reward(achieved: np.ndarray, desired: np.ndarray) -> np.ndarray:
    """r = -||z' - z_g|| over the last axis (Alg. 2 l. 16), float32."""
    diff = np.asarray(achieved, dtype=np.float32) - np.asarray(desired, dtype=np.float32)
    return -np.sqrt(np.einsum("...i,...i->...", diff, diff))


class FrameSender(Protocol):
    """A VecEnv that encodes frames with a VAE it owns and sends the frames through
    ``info[FRAMES_INFO_KEY]`` (:class:`~sb3_skewfit.vec_env.LatentGoalVecEnv`)."""

    sends_frames: bool
    frame_space: spaces.Box
    vae: ConvVAE
    frames: np.ndarray | None

    def use_vae(self, vae: ConvVAE) -> None: ...

    def load_vae_weights(self, path: str) -> None: ...

    def reencode(self) -> dict[str, np.ndarray]: ...


def frame_sender(env: Any) -> FrameSender | None:
    """The frame-sending VecEnv of ``env``'s wrapper chain (``env`` itself or one it wraps), or None.

    The class says so (``sends_frames = True``): a VecEnvWrapper above it forwards attribute
    reads to it, so the attribute is looked up on each wrapper's class, not on the instance."""
    while env is not None:
        if getattr(type(env), "sends_frames", False):
            return cast(FrameSender, env)
        env = env.__dict__.get("venv") if hasattr(env, "__dict__") else None
    return None


def frame_shape(env: Any, shape: Sequence[int] | None, who: str) -> tuple[int, ...]:
    """The shape of the frames ``who`` stores: ``shape``, or that of the frame sender of ``env``."""
    if shape is None:
        sender = frame_sender(env)
        if sender is None:
            raise ValueError(
                f"{who} needs the env wrapped in sb3_skewfit.vec_env.LatentGoalVecEnv (or pass frame_shape=(48, 48, 3))"
            )
        shape = sender.frame_space.shape
    return tuple(int(s) for s in shape)
