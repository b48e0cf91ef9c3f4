"""``LatentGoalVecEnv``: RIG's latent goal space over an image goal VecEnv (App. C.4, Alg. 2).

The wrapper owns the beta-VAE (a :class:`~sb3_skewfit.vae.ConvVAE`, built at construction so the
observation space is known before SB3 builds the policy) and shows the policy only latents:
``Dict(observation, achieved_goal, desired_goal)`` of ``Box(-inf, inf, (latent_dim,), float32)``,
each the encoder mean mu(x) of a frame (Alg. 2 l. 9, 13). SB3 then sees vectors and adds no
``VecTransposeImage``.

Per step, every frame that needs a latent (the new frames of all envs, the terminal frames of the
envs whose episode ended and, where the env's own goal is kept, the new goal frames) goes through
the encoder in one batched call. The frames travel to the replay buffer through ``info["frames"]``
(``obs``: frame of s_t, ``next``: frame of s_{t+1}, the terminal frame at an episode end,
``goal``: the episode's goal frame), so a :class:`~sb3_skewfit.buffers.LatentSkewFitReplayBuffer`
stores them once and re-encodes them after each VAE update.

Goals (the exploration-goal logic of :class:`~sb3_skewfit.vec_env.ExplorationGoalVecEnv`): at
every episode start, with a goal sampler attached (the buffer, by the
:class:`~sb3_skewfit.callbacks.VAETrainingCallback`),

- ``source="skewed"``: a state stored in the buffer drawn from p_skewed, its latent and its frame
  (Alg. 2 l. 6; Skew-Fit on door and pickup, Table 3), the prior while the buffer is empty;
- ``source="prior"``: z ~ N(0, I) with the goal frame decoded from z, as the 2019 code stored it
  (Alg. 2 l. 5; RIG, and Skew-Fit on the pusher, Table 3);
- ``source="env"``: the env's own goal image, encoded.

Without a sampler (evaluation envs) the env's own goal image is encoded and kept. Rewards are
-||z' - z_g|| (Alg. 2 l. 16).
"""

from __future__ import annotations

from typing import Any, Protocol, cast

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecEnv

from sb3_skewfit.latent import FRAMES_INFO_KEY, is_frame_space, latent_distance_reward
from sb3_skewfit.seeding import make_generator
from sb3_skewfit.vae import ConvVAE, load_vae
from sb3_skewfit.vec_env.exploration_goal import ExplorationGoalVecEnv, GoalSampler

__all__ = ["FRAMES_INFO_KEY", "LatentGoalSampler", "LatentGoalVecEnv", "latent_distance_reward"]


class LatentGoalSampler(GoalSampler, Protocol):
    """What :class:`LatentGoalVecEnv` draws goals from (a latent
    :class:`~sb3_skewfit.buffer.SkewFitReplayBuffer`; its ``sample_prior_goals``, when it has one,
    gives the prior goals)."""

    @property
    def has_complete_episode(self) -> bool: ...

    def sample_goal_states(self, n: int) -> tuple[np.ndarray, np.ndarray] | None: ...


class LatentGoalVecEnv(ExplorationGoalVecEnv):
    """Encodes image goal observations into VAE latents and draws the exploration goals.

    :param venv: a VecEnv of image goal envs: Dict observations with uint8 ``observation`` and
        ``desired_goal`` frames of one shape (the ``achieved_goal`` frame is the observation frame,
        as :class:`~sb3_skewfit.envs.image_goal.ImageGoalWrapper` shows it)
    :param latent_dim: dimension of z (Table 3: 4 pusher, 16 door and pickup)
    :param beta: KL weight of the beta-VAE (Table 3: 20 pusher and door, 30 pickup, with the 2019 code's
        per-pixel mean loss; 1 here, see :class:`~sb3_skewfit.vae.ConvVAE`)
    :param source: exploration goals, ``"skewed"``, ``"prior"`` or ``"env"`` (see the module text)
    :param sampler: the goal sampler (a :class:`~sb3_skewfit.buffers.LatentSkewFitReplayBuffer`);
        usually attached later by the VAE training callback
    :param vae: a VAE to use instead of building one (its ``latent_dim`` must match)
    :param vae_kwargs: more keyword arguments of :class:`~sb3_skewfit.vae.ConvVAE`
    :param device: torch device of the VAE (``"auto"``: CUDA if available)
    :param seed: seed of the prior-goal generator; None derives one from the state of numpy's
        global RNG without drawing from it
    """

    sampler: LatentGoalSampler | None
    #: It sends its frames through ``info[FRAMES_INFO_KEY]`` (:func:`sb3_skewfit.latent.frame_sender`).
    sends_frames = True

    def __init__(
        self,
        venv: VecEnv,
        latent_dim: int = 16,
        beta: float = 1.0,
        source: str = "skewed",
        sampler: Any = None,
        vae: ConvVAE | None = None,
        vae_kwargs: dict[str, Any] | None = None,
        device: str | th.device = "auto",
        seed: int | None = None,
    ):
        super().__init__(venv, source=source, sampler=sampler)
        space = venv.observation_space
        if not isinstance(space, spaces.Dict) or not {"observation", "desired_goal"} <= set(space.spaces):
            raise ValueError(
                f"LatentGoalVecEnv needs a Dict image goal env (observation, achieved_goal, desired_goal), got {space}"
            )
        # A uint8 Box: checked with the other keys below.
        frame_space = cast(spaces.Box, space.spaces["observation"])
        for key in ("observation", "achieved_goal", "desired_goal"):
            s = space.spaces.get(key, frame_space)
            if not (is_frame_space(s) and s.shape == frame_space.shape):
                raise ValueError(
                    f"LatentGoalVecEnv needs uint8 HWC frames of one shape for observation/achieved_goal/desired_goal, "
                    f"got {key}={s}: wrap an image goal env (e.g. SkewFit/VisualDoor-v0) without VecTransposeImage"
                )
        self.frame_space = frame_space
        if device == "auto":
            device = "cuda" if th.cuda.is_available() else "cpu"
        if vae is None:
            vae = ConvVAE(image_shape=frame_space.shape, latent_dim=latent_dim, beta=beta, **(vae_kwargs or {}))
        elif vae.latent_dim != int(latent_dim):
            raise ValueError(f"the VAE has latent_dim {vae.latent_dim} but LatentGoalVecEnv got latent_dim={latent_dim}")
        self.vae = vae.to(device).eval()
        self.latent_dim = self.vae.latent_dim
        latent = spaces.Box(-np.inf, np.inf, shape=(self.latent_dim,), dtype=np.float32)
        self.observation_space = spaces.Dict({"observation": latent, "achieved_goal": latent, "desired_goal": latent})
        self.rng = make_generator(seed)  # never a draw from numpy's global stream
        self.frames: np.ndarray | None = None  # frame of the current state s_t per env
        self.goal_frames: np.ndarray | None = None  # frame of each env's current goal
        self._next_goals: tuple[np.ndarray, np.ndarray] | None = None  # goals of episodes starting now

    # ------------------------------------------------------------------ the VAE
    def use_vae(self, vae: ConvVAE) -> None:
        """Encode with ``vae`` from now on (e.g. the training env's VAE in an evaluation env).

        :param vae: a VAE with this wrapper's latent dimension
        """
        if vae.latent_dim != self.latent_dim:
            raise ValueError(
                f"cannot share a VAE with latent_dim {vae.latent_dim}: this LatentGoalVecEnv has latent_dim "
                f"{self.latent_dim} (set the same latent_dim in both wrappers)"
            )
        self.vae = vae

    def load_vae_weights(self, path: str) -> None:
        """Load the weights of a VAE checkpoint (e.g. the ``vae.pt`` saved with a model) into this
        wrapper's VAE, which must have the same configuration.

        :param path: a checkpoint written by :func:`~sb3_skewfit.vae.save_vae`
        """
        vae, _ = load_vae(path, device=self.vae.device)
        if vae.config() != self.vae.config():
            raise ValueError(
                f"VAE checkpoint {path} has latent_dim {vae.latent_dim}, beta {vae.beta} but the LatentGoalVecEnv has "
                f"latent_dim {self.vae.latent_dim}, beta {self.vae.beta}: set the same values in its vec_env_wrapper"
            )
        self.vae.load_state_dict(vae.state_dict())

    def encode(self, frames: np.ndarray) -> np.ndarray:
        """Encoder means of uint8 frames ``(B, H, W, 3)``, float32 ``(B, latent_dim)``."""
        return self.vae.encode_mean(frames).cpu().numpy().astype(np.float32, copy=False)

    @th.no_grad()
    def decode(self, latents: np.ndarray) -> np.ndarray:
        """uint8 frames of the decoder means of ``latents`` ``(B, latent_dim)``."""
        z = th.as_tensor(np.asarray(latents, dtype=np.float32), device=self.vae.device)
        return self.vae.denormalize(self.vae.decode(z)).cpu().numpy()

    def reencode(self) -> dict[str, np.ndarray]:
        """Re-encode the current frames and goal frames after a VAE update (the goals' latents
        change with the encoder, as the buffer's do on refresh).

        :return: the current observation under the new encoder
        """
        if self.frames is None or self.goal_frames is None:
            raise RuntimeError("LatentGoalVecEnv.reencode: reset the env first")
        n = self.num_envs
        z = self.encode(np.concatenate([self.frames, self.goal_frames]))
        self.goals = z[n:].copy()
        return self._latent_obs(z[:n])

    def restart_goals(self) -> dict[str, np.ndarray] | None:
        """Exploration goals (and their frames) for the episodes that have just started, when
        the sampler is attached after :meth:`reset` (see the base class).

        :return: the current observation with the new goals, or None if nothing changed
        """
        if self.steps_since_reset or self.frames is None or self.goals is None:
            return None
        drawn = self._draw_goal_states(self.num_envs)
        if drawn is None:
            return None
        z, frames = drawn
        assert self.goal_frames is not None  # set with self.goals in reset()
        self.goals[:] = z
        self.goal_frames[:] = frames
        self.n_exploration_goals += self.num_envs
        return self._latent_obs(self.encode(self.frames))

    def _latent_obs(self, z_obs: np.ndarray) -> dict[str, np.ndarray]:
        assert self.goals is not None
        return {"observation": z_obs, "achieved_goal": z_obs.copy(), "desired_goal": self.goals.copy()}

    # ------------------------------------------------------------------ goals
    def _draw_goal_states(self, n: int) -> tuple[np.ndarray, np.ndarray] | None:
        """``n`` exploration goals as (latents, frames); None keeps the env's own goals."""
        if self.sampler is None or self.source == "env":
            return None
        if self.source == "skewed":
            drawn = self.sampler.sample_goal_states(n)
            if drawn is not None:
                return drawn
        # Alg. 2 l. 5 (RIG, Table 3 "q_phi^G"), and l. 6 while the buffer is empty: the buffer's prior
        # (N(0, I) or the Gaussian fitted to the encodings), N(0, I) before it has one.
        if self.source == "prior" and hasattr(self.sampler, "sample_prior_goals") and self.sampler.has_complete_episode:
            z = np.asarray(self.sampler.sample_prior_goals(n), dtype=np.float32)
        else:
            z = self.rng.standard_normal((n, self.latent_dim)).astype(np.float32)
        return z, self.decode(z)

    def _start_episodes(self, obs: dict[str, np.ndarray], env_indices: np.ndarray) -> None:
        # The caller prepared the goals of the starting episodes in self._next_goals.
        if env_indices.size and self._next_goals is not None:
            assert self.goals is not None and self.goal_frames is not None
            z, frames = self._next_goals
            self.goals[env_indices] = z
            self.goal_frames[env_indices] = frames
            if self.sampler is not None and self.source != "env":
                self.n_exploration_goals += env_indices.size
        self._next_goals = None
        assert self.goals is not None
        obs["desired_goal"] = self.goals.copy()

    def _compute_reward(self, achieved: np.ndarray, desired: np.ndarray, infos: list[dict[str, Any]]) -> np.ndarray:
        return latent_distance_reward(achieved, desired)

    # ------------------------------------------------------------------ VecEnv API
    def reset(self):
        images = self.venv.reset()
        n = self.num_envs
        drawn = self._draw_goal_states(n)
        if drawn is None:
            z = self.encode(np.concatenate([images["observation"], images["desired_goal"]]))
            drawn = (z[n:], np.array(images["desired_goal"]))
            z_obs = z[:n]
        else:
            z_obs = self.encode(images["observation"])
        self.frames = np.array(images["observation"])
        self.goals = np.zeros((n, self.latent_dim), dtype=np.float32)
        self.goal_frames = np.zeros((n, *self.frame_space.shape), dtype=np.uint8)
        self._next_goals = drawn
        obs = self._latent_obs(z_obs)
        self._start_episodes(obs, np.arange(n))
        self.steps_since_reset = 0
        return obs

    def step_wait(self):
        assert self.frames is not None and self.goal_frames is not None
        images, rewards, dones, infos = self.venv.step_wait()
        n = self.num_envs
        done_idx = np.flatnonzero(dones)
        terminal = [infos[i].get("terminal_observation") for i in done_idx]
        if any(t is None for t in terminal):
            raise RuntimeError("LatentGoalVecEnv needs info['terminal_observation'] at episode ends (a stock SB3 VecEnv)")
        batch = [images["observation"]]
        if done_idx.size:
            batch.append(np.stack([t["observation"] for t in terminal]))
            drawn = self._draw_goal_states(done_idx.size)
            if drawn is None:
                batch.append(images["desired_goal"][done_idx])  # the new episodes' own goals
        else:
            drawn = None
        # One encoder call per step for all envs (App. C.4: latents of every frame seen).
        z = self.encode(np.concatenate(batch))
        z_next, z_terminal = z[:n], z[n : n + done_idx.size]
        if done_idx.size:
            self._next_goals = drawn if drawn is not None else (z[n + done_idx.size :], images["desired_goal"][done_idx])
        next_frames = np.array(images["observation"])
        stored_next = next_frames.copy() if done_idx.size else next_frames
        for j, i in enumerate(done_idx):
            stored_next[i] = terminal[j]["observation"]
            infos[i]["terminal_observation"] = {
                "observation": z_terminal[j],
                "achieved_goal": z_terminal[j].copy(),
                "desired_goal": self.goals[i].copy(),
            }
        for i, info in enumerate(infos):
            info[FRAMES_INFO_KEY] = {"obs": self.frames[i], "next": stored_next[i], "goal": self.goal_frames[i].copy()}
        self.frames = next_frames
        obs = self._latent_obs(z_next)
        return self._finish_step(obs, rewards, dones, infos)  # counts the step
