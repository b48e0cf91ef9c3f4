"""``LatentSkewFitReplayBuffer``: the Skew-Fit buffer over VAE latents (RIG / RIG + Skew-Fit from
pixels, App. C.4 Alg. 2).

It goes with a :class:`~sb3_skewfit.vec_env.LatentGoalVecEnv`: the observation keys hold the VAE
latents the policy sees, the frames arrive through ``info["frames"]`` and are kept in a frame store
(:class:`~sb3_skewfit.buffers.storage.InfoFrameStorage`), and

- rewards of every sampled transition, real and relabelled, are -||z' - z_g|| from the current
  latents (Alg. 2 l. 16), without ``compute_reward``;
- :meth:`~LatentSkewFitReplayBuffer.refresh` re-encodes every stored frame (observations, next
  observations, goals) into the latent arrays, then estimates log q on the stored next frames, then
  rebuilds the SIR table;
- ``prior`` goals are z ~ N(0, I) (Alg. 2 l. 14), ``skewed`` goals the latents of p_skewed slots.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, cast

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecEnv
from stable_baselines3.her.goal_selection_strategy import GoalSelectionStrategy

from sb3_skewfit.buffers.arguments import check_latent_observation_space
from sb3_skewfit.buffers.density_model import DensityModel
from sb3_skewfit.buffers.options import LatentSkewFitReplayBufferOptions, OptionAttribute
from sb3_skewfit.buffers.skewfit_replay_buffer import SkewFitReplayBuffer
from sb3_skewfit.buffers.storage import InfoFrameStorage, ObservationStorage, env_episode_length
from sb3_skewfit.latent import frame_shape as sender_frame_shape
from sb3_skewfit.latent import latent_distance_reward


class LatentSkewFitReplayBuffer(SkewFitReplayBuffer):
    """:class:`~sb3_skewfit.buffers.SkewFitReplayBuffer` for a :class:`~sb3_skewfit.vec_env.LatentGoalVecEnv`:
    latents in the observation keys, the frames of ``info["frames"]`` in a frame store, rewards
    -||z' - z_g|| (Alg. 2 l. 16), and a :meth:`refresh` that re-encodes every stored frame.

    Takes every argument of SkewFitReplayBuffer but ``frame_keys`` (the observation keys hold latents;
    the frame store holds the frames of the infos, and ``achieved_goal_is_observation`` does not
    apply), plus ``frame_shape`` and ``prior_goal_distribution`` (an option, documented and checked
    by :class:`~sb3_skewfit.buffers.LatentSkewFitReplayBufferOptions` with the others). The density
    model is fit to the stored frames of s'.

    :param frame_shape: shape of the frames; None takes the LatentGoalVecEnv's
    """

    density_inputs_name = "stored frames"
    stores_env_frames = True

    options: LatentSkewFitReplayBufferOptions
    options_class = LatentSkewFitReplayBufferOptions
    prior_goal_distribution = OptionAttribute[str]()

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Dict,
        action_space: spaces.Space,
        env: VecEnv,
        device: th.device | str = "auto",
        n_envs: int = 1,
        optimize_memory_usage: bool = False,
        handle_timeout_termination: bool = True,
        n_sampled_goal: int | None = None,
        goal_selection_strategy: GoalSelectionStrategy | str = "future",
        copy_info_dict: bool = False,
        *,
        frame_shape: Sequence[int] | None = None,
        prior_goal_distribution: str = "standard",
        **kwargs: Any,
    ):
        check_latent_observation_space(observation_space)
        self._subclass_options = {"prior_goal_distribution": prior_goal_distribution}  # read by SkewFitReplayBuffer
        self.frame_shape = sender_frame_shape(env, frame_shape, type(self).__name__)  # read by _make_storage
        super().__init__(
            buffer_size,
            observation_space,
            action_space,
            env,
            device=device,
            n_envs=n_envs,
            optimize_memory_usage=optimize_memory_usage,
            handle_timeout_termination=handle_timeout_termination,
            n_sampled_goal=n_sampled_goal,
            goal_selection_strategy=goal_selection_strategy,
            copy_info_dict=copy_info_dict,
            frame_keys=None,
            **kwargs,
        )
        self.latent_dim = int(cast(spaces.Box, observation_space.spaces["observation"]).shape[0])
        # Per-dimension mean and std of the stored states' encodings (last refresh).
        self.latent_mean: np.ndarray | None = None
        self.latent_std: np.ndarray | None = None

    def _make_storage(
        self,
        observation_space: spaces.Dict,
        env: VecEnv | None,
        frame_keys: str | Sequence[str] | None,
        episode_frames_capacity: int | None,
        achieved_goal_is_observation: bool,
    ) -> ObservationStorage:
        """Latents in HerReplayBuffer's arrays, the frames of the infos in a frame store."""
        return InfoFrameStorage(observation_space, self.frame_shape, episode_frames_capacity, env_episode_length(env))

    # ------------------------------------------------------------------ density model
    def density_inputs(self, batch_indices: np.ndarray, env_indices: np.ndarray) -> np.ndarray:
        """What the density model is fit to and evaluated on, per slot: the frame of s'."""
        assert self.frames is not None
        return self.frames.get("observation", batch_indices, env_indices, next_obs=True)

    @property
    def density_space(self) -> spaces.Box:
        """The space of :meth:`density_inputs`: the frames."""
        assert self.frames is not None
        return spaces.Box(0, 255, shape=self.frames.frame_shape, dtype=np.uint8)

    def _check_density_model(self, model: DensityModel) -> None:
        super()._check_density_model(model)
        latent_dim = getattr(model, "latent_dim", self.latent_dim)
        if latent_dim != self.latent_dim:
            raise ValueError(
                f"the VAE has latent_dim {latent_dim} but the buffer stores latents of size {self.latent_dim}: "
                "refresh with the LatentGoalVecEnv's VAE"
            )

    def _follow_density_model(self, model: DensityModel) -> dict[str, float]:
        return {"n_frames_encoded": float(self.reencode(model))}

    @property
    def _log_density_needed(self) -> bool:
        # Nothing reads log q in RIG or in the MLE phase: skip N decoder passes per frame.
        return self.skew_active or bool(self.options.hazan_lambda)

    def _refresh_prior_goals(self, model: DensityModel) -> None:
        """The prior is N(0, I), or fitted to the encodings by :meth:`reencode`."""

    @th.no_grad()
    def reencode(self, vae: Any) -> int:
        """Encode every stored frame with ``vae`` (encoder mean) into the latent arrays (App. C.4:
        the latents of all stored states follow the encoder).

        Each distinct stored frame is encoded once (the frame store's references), in chunks of
        ``refresh_chunk_size``.

        :param vae: the VAE of the LatentGoalVecEnv
        :return: number of frames encoded
        """
        assert self.frames is not None
        b_idx, e_idx = self.live_slots()
        if b_idx.size == 0:
            return 0
        f = self.frames
        refs = np.concatenate(
            [
                f.obs_refs["observation"][b_idx, e_idx],
                f.next_refs["observation"][b_idx, e_idx],
                f.obs_refs["desired_goal"][b_idx, e_idx],
            ]
        )
        unique, inverse = np.unique(refs, return_inverse=True)
        z_unique = np.empty((unique.size, self.latent_dim), dtype=np.float32)
        step = self.options.refresh_chunk_size
        for start in range(0, unique.size, step):
            z_unique[start : start + step] = vae.encode_mean(f.gather(unique[start : start + step])).cpu().numpy()
        z = z_unique[inverse.reshape(-1)]
        n = b_idx.size
        z_obs, z_next, z_goal = z[:n], z[n : 2 * n], z[2 * n :]
        self.observations["observation"][b_idx, e_idx] = z_obs
        self.observations["achieved_goal"][b_idx, e_idx] = z_obs
        self.next_observations["observation"][b_idx, e_idx] = z_next
        self.next_observations["achieved_goal"][b_idx, e_idx] = z_next
        self.observations["desired_goal"][b_idx, e_idx] = z_goal
        self.next_observations["desired_goal"][b_idx, e_idx] = z_goal
        self.latent_mean = z_next.mean(axis=0).astype(np.float32)
        self.latent_std = z_next.std(axis=0).astype(np.float32)
        return int(unique.size)

    # ------------------------------------------------------------------ goals
    def sample_goal_states(self, n: int) -> tuple[np.ndarray, np.ndarray] | None:
        """``n`` states drawn from p_skewed (Alg. 2 l. 6) as (latents, frames) of the stored next
        states; None while the buffer has no complete episode."""
        if not self.has_complete_episode:
            return None
        b_idx, e_idx = self.sample_skewed_slots(n)
        return self._stored("achieved_goal", b_idx, e_idx, next_obs=True), self.density_inputs(b_idx, e_idx)

    def sample_prior_goals(self, n: int) -> np.ndarray:
        """``n`` latents from the prior p(z) (Alg. 2 l. 14): N(0, I), or the Gaussian fitted to the
        encodings with ``prior_goal_distribution="fitted"``."""
        z = self.rng.standard_normal((n, self.latent_dim))
        if self.options.prior_goal_distribution == "fitted" and self.latent_mean is not None and self.latent_std is not None:
            z = self.latent_mean + self.latent_std * z
        return z.astype(np.float32)

    @property
    def _prior_goals_available(self) -> bool:
        return True

    def density_diagnostics(self) -> dict[str, float]:
        """:meth:`latent_diagnostics`, logged as ``latent/<name>``."""
        return {f"latent/{k}": v for k, v in self.latent_diagnostics().items()}

    def latent_diagnostics(self, n: int = 2000) -> dict[str, float]:
        """Is the latent space usable by a policy? From up to ``n`` stored next-state encodings: the
        per-dimension spread of the encoder means (mean and smallest std), the active units
        (dimensions whose variance across states exceeds 0.01, Burda et al. 2016), the median
        distance from an encoding to its nearest other encoding (the scale of the space), and the
        mean distance from p_skewed and prior goals to their nearest encoding (goals far from every
        encoding give nearly constant rewards -||z' - z_g||). Empty while no episode is complete."""
        if not self.has_complete_episode:
            return {}
        valid = self.valid_slots()
        b_idx, e_idx = np.unravel_index(valid[self.rng.integers(0, valid.size, size=n)], self.ep_length.shape)
        z = self.next_observations["achieved_goal"][b_idx, e_idx].astype(np.float64)
        z = np.unique(z, axis=0)
        std = z.std(axis=0)

        def nearest(points: np.ndarray, exclude_self: bool = False) -> np.ndarray:
            d = np.sqrt(np.maximum(((points[:, None, :] - z[None, :, :]) ** 2).sum(-1), 0.0))
            if exclude_self:
                d[d == 0.0] = np.inf
            return d.min(axis=1)

        m = min(500, len(z))
        out = {
            "encoder_std_mean": float(std.mean()),
            "encoder_std_min": float(std.min()),
            "active_units": float((std**2 > 0.01).sum()),
        }
        if len(z) > 1:
            out["encoding_nn_distance"] = float(np.median(nearest(z[:m], exclude_self=True)))
        out["skewed_goal_distance"] = float(nearest(self.sample_skewed_goals(m).astype(np.float64)).mean())
        out["prior_goal_distance"] = float(nearest(self.sample_prior_goals(m).astype(np.float64)).mean())
        return out

    # ------------------------------------------------------------------ RL batches
    def _goal_rewards(
        self, next_achieved_goal: np.ndarray, desired_goal: np.ndarray, batch_indices: np.ndarray, env_indices: np.ndarray
    ) -> np.ndarray:
        """Alg. 2 l. 16: r = -||z' - z_g|| from the current latents, for every sample."""
        return latent_distance_reward(next_achieved_goal, desired_goal).reshape(-1, 1)
