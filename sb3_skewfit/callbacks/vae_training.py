"""``VAETrainingCallback``: trains the density model alongside RL and refreshes p_skewed.

Per its schedule (App. C.2 for Four Rooms, the three schedules of App. C.5 for the visual tasks)
the callback trains the beta-VAE on batches drawn from the replay buffer: uniformly (MLE) in the
first phase, from p_skewed by SIR once the skew starts (Alg. 2 l. 26-30). After each training it
calls :meth:`SkewFitReplayBuffer.refresh`, which recomputes every stored state's log density and
rebuilds the SIR table, so exploration goals and relabelled goals follow the new model.

It runs in ``_on_rollout_end``: after the rollout and before the gradient steps of the policy. The
schedules are those of :mod:`sb3_skewfit.callbacks.schedules`.

Who owns the VAE:

- from states (Four Rooms, Ant, Fetch): the callback. It builds the VAE from ``model_class`` /
  ``vae_kwargs`` over the buffer's ``density_space`` (or takes ``vae``, or the checkpoint of
  ``load_path``), trains it and hands it to :meth:`SkewFitReplayBuffer.refresh`; nothing else
  holds it.
- from pixels (App. C.4, Alg. 2): the frame-sending VecEnv of the training env
  (:class:`~sb3_skewfit.vec_env.LatentGoalVecEnv`, found with
  :func:`sb3_skewfit.latent.frame_sender`), which encodes every observation with it and must
  exist before SB3 builds the policy. The callback trains that same object: a ``vae`` given to
  the callback replaces the wrapper's (``use_vae``), a ``load_path`` checkpoint is loaded into
  the wrapper's own VAE (evaluation envs that share it stay linked) and the optimizer is rebuilt
  over its parameters. It trains it on the frames the buffer stores (a buffer with
  ``stores_env_frames``), whose refresh re-encodes every stored frame; the wrapper then
  re-encodes its current frames and goals.

The callback asks the buffer and the env what it needs (``stores_env_frames``,
``density_inputs_name``, ``density_diagnostics``, ``skews``; :func:`~sb3_skewfit.latent.frame_sender`,
:func:`~sb3_skewfit.vec_env.exploration_wrapper`) and never tests their types.
"""

from __future__ import annotations

import os
import time
import warnings
from typing import TYPE_CHECKING, Any, Protocol, cast, runtime_checkable

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import Image

from sb3_skewfit.callbacks.schedules import SCHEDULES, resolve_schedule
from sb3_skewfit.latent import FrameSender, frame_sender, is_frame_space
from sb3_skewfit.skew import SKEW_PHASE_UNIFORM_FRACTION
from sb3_skewfit.vae import VAE, ConvVAE, MlpVAE, check_input_shape, load_vae, save_vae
from sb3_skewfit.vec_env.exploration_goal import check_goal_source, exploration_wrapper

if TYPE_CHECKING:
    from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

    from sb3_skewfit.buffers import SkewFitReplayBuffer


@runtime_checkable
class DensityBuffer(Protocol):
    """What the callback needs of the replay buffer (a :class:`~sb3_skewfit.buffers.SkewFitReplayBuffer`)."""

    stores_env_frames: bool
    density_inputs_name: str

    def refresh(self, density_model: Any = None, skew: bool = True) -> dict[str, float]: ...

    def sample_density_data(self, n: int, skewed: bool = True) -> np.ndarray: ...

    def skews(self, skew_phase: bool = True) -> bool: ...

    def density_diagnostics(self) -> dict[str, float]: ...


def build_density_model(goal_space: spaces.Space, model_class: str | None = None, **kwargs: Any) -> VAE:
    """The VAE for the density model's data space (a buffer's ``density_space``).

    :param goal_space: a Box of state vectors or of uint8 frames (height, width, channels), as the
        frame store keeps them
    :param model_class: ``"mlp"`` (:class:`MlpVAE`, inputs scaled by the space's bounds when they
        are finite), ``"conv"`` (:class:`ConvVAE`, 48x48x3 frames) or None (conv for uint8 frames)
    :param kwargs: VAE keyword arguments
    """
    if not isinstance(goal_space, spaces.Box):
        raise ValueError(f"the density model needs a Box goal space, got {goal_space}")
    is_frame = is_frame_space(goal_space)
    if model_class is None:
        model_class = "conv" if is_frame else "mlp"
    if model_class == "mlp":
        kw = dict(kwargs)
        low, high = goal_space.low.reshape(-1), goal_space.high.reshape(-1)
        if "input_low" not in kw and np.all(np.isfinite(low)) and np.all(np.isfinite(high)):
            kw["input_low"], kw["input_high"] = low.tolist(), high.tolist()
        return MlpVAE(int(np.prod(goal_space.shape)), **kw)
    if model_class == "conv":
        shape = tuple(int(s) for s in goal_space.shape)
        if not is_frame or shape[-1] not in (1, 3):
            raise ValueError(
                f"model_class 'conv' needs uint8 frames (height, width, channels), got {goal_space}: "
                "wrap the image env in sb3_skewfit.vec_env.LatentGoalVecEnv (no VecTransposeImage)"
            )
        return ConvVAE(image_shape=shape, **kwargs)
    raise ValueError(f"model_class must be 'mlp' or 'conv', got {model_class!r}")


def _as_plain(value: Any) -> Any:
    """Lists and tuples compare equal in configs (YAML gives lists)."""
    return [_as_plain(v) for v in value] if isinstance(value, (list, tuple)) else value


def make_adam(params, learning_rate: float) -> th.optim.Adam:
    """Adam for the VAE, fused (one kernel for all parameters) where torch offers it for the
    parameters' device, the plain per-tensor loop otherwise: the same update either way."""
    params = list(params)
    try:
        return th.optim.Adam(params, lr=learning_rate, fused=True)
    except (RuntimeError, TypeError, ValueError):
        return th.optim.Adam(params, lr=learning_rate)


def image_grid(rows: list[np.ndarray]) -> np.ndarray:
    """One HWC uint8 image from rows of equally many (H, W, C) images, 1 px apart."""
    padded = [np.pad(np.asarray(r), ((0, 0), (1, 1), (1, 1), (0, 0)), constant_values=255) for r in rows]
    return np.concatenate([np.concatenate(list(r), axis=1) for r in padded], axis=0)


def _vae_summary(vae: VAE) -> str:
    return ", ".join(f"{k} {vae.config()[k]}" for k in ("latent_dim", "beta", "recon_reduction") if k in vae.config())


class VAETrainingCallback(BaseCallback):
    """Trains the density model on buffer samples per schedule, then refreshes p_skewed.

    :param schedule: a preset name (``"four_rooms"``, ``"c5_1"``, ``"c5_2"``, ``"c5_3"``) or a list
        of phases ``{"until": steps or None, "every": steps, "batches": n, "skew": bool}``
    :param batch_size: VAE batch size; None takes the preset's (256 for Four Rooms, 64 for C.5)
    :param model_class: ``"mlp"`` (state goals), ``"conv"`` (image goals) or None (conv for
        frames, mlp for vectors). With a :class:`~sb3_skewfit.vec_env.LatentGoalVecEnv` the VAE is
        the wrapper's (its latent_dim / beta are set there) and must be conv
    :param vae_kwargs: keyword arguments of the VAE (latent_dim, beta, hidden_sizes, ...); not
        with a LatentGoalVecEnv
    :param vae: a VAE instance to train instead of building one (given to the LatentGoalVecEnv)
    :param learning_rate: Adam learning rate of the VAE (1e-3 as in the 2019 code)
    :param start_step: env steps before the first VAE training (App. C.3 delays training 10K steps);
        the schedule's step counts start here
    :param log_images: images per TensorBoard grid after each VAE update (reconstructions, prior
        samples, p_skewed goals; App. B.3, Fig. 12) for image density models; 0 disables
    :param exploration_goal_source: if set (``"skewed"``, ``"prior"`` or ``"env"``), overrides the
        source of the :class:`ExplorationGoalVecEnv` found in the training env
    :param entropy_samples: goal samples used for the logged grid entropies (0 disables)
    :param save_path: folder for VAE checkpoints (``vae.pt`` at the end; with ``save_freq``,
        ``{name_prefix}_{steps}_steps_vae.pt`` next to the model checkpoints)
    :param save_freq: save every this many calls (as SB3's CheckpointCallback); <= 0 disables
    :param name_prefix: prefix of periodic checkpoints (the zoo's is ``rl_model``)
    :param load_path: a VAE checkpoint to resume from (model, optimizer and schedule position)
    :param device: torch device of the VAE (``"auto"``: CUDA if available)
    """

    model: OffPolicyAlgorithm  # one with a replay buffer

    def __init__(
        self,
        schedule: str | list[dict[str, Any]] = "four_rooms",
        batch_size: int | None = None,
        model_class: str | None = None,
        vae_kwargs: dict[str, Any] | None = None,
        vae: VAE | None = None,
        learning_rate: float = 1e-3,
        start_step: int = 0,
        exploration_goal_source: str | None = None,
        entropy_samples: int = 2000,
        save_path: str | None = None,
        save_freq: int = -1,
        name_prefix: str = "rl_model",
        load_path: str | None = None,
        device: str = "auto",
        log_images: int = 8,
        verbose: int = 0,
    ):
        super().__init__(verbose)
        self.phases = resolve_schedule(schedule)
        if batch_size is None:
            batch_size = SCHEDULES[schedule]["batch_size"] if isinstance(schedule, str) else 64
        if int(batch_size) < 1:
            raise ValueError(f"batch_size must be >= 1, got {batch_size!r}")
        self.batch_size = int(batch_size)
        self.model_class = model_class
        self.vae_kwargs = dict(vae_kwargs or {})
        self.vae = vae
        if not float(learning_rate) > 0:
            raise ValueError(f"learning_rate must be > 0, got {learning_rate!r}")
        self.learning_rate = float(learning_rate)
        self.start_step = int(start_step)
        self.exploration_goal_source = None if exploration_goal_source is None else check_goal_source(exploration_goal_source)
        self.entropy_samples = int(entropy_samples)
        self.save_path = save_path
        self.save_freq = int(save_freq)
        self.name_prefix = name_prefix
        self.load_path = load_path
        self.device = th.device("cuda" if th.cuda.is_available() else "cpu") if device == "auto" else th.device(device)
        self.optimizer: th.optim.Optimizer | None = None
        self.last_train_step: int | None = None  # steps since start_step at the last training
        self.n_trainings = 0
        self.history: list[dict[str, float]] = []
        self.log_images = int(log_images)
        self.latent_env: FrameSender | None = None
        self._initialised = False

    # ------------------------------------------------------------------ set-up
    @property
    def buffer(self) -> SkewFitReplayBuffer:
        # Checked in _init_callback.
        return cast("SkewFitReplayBuffer", self.model.replay_buffer)

    def _init_callback(self) -> None:
        if not isinstance(self.model.replay_buffer, DensityBuffer):
            raise TypeError(
                "VAETrainingCallback needs replay_buffer_class=SkewFitReplayBuffer, "
                f"got {type(self.model.replay_buffer).__name__}"
            )
        self.latent_env = frame_sender(self.training_env)
        if self.latent_env is not None:
            self._use_latent_env_vae(self.latent_env)
        elif self.buffer.stores_env_frames:
            raise TypeError("LatentSkewFitReplayBuffer needs the training env wrapped in sb3_skewfit.vec_env.LatentGoalVecEnv")
        elif self.load_path is not None:
            self.load(self.load_path)
            self._check_loaded_vae_matches_config()
        elif self.vae is None:
            self.vae = build_density_model(self.buffer.density_space, self.model_class, **self.vae_kwargs)
        assert self.vae is not None
        check_input_shape(self.vae, self.buffer.density_space.shape, what=self.buffer.density_inputs_name)
        self.vae.to(self.device)
        if self.optimizer is None:
            self.optimizer = make_adam(self.vae.parameters(), self.learning_rate)
        self._initialised = True

    def _check_loaded_vae_matches_config(self) -> None:
        """A resumed VAE must be the one the config asks for (e.g. the same latent_dim)."""
        assert self.vae is not None
        config = self.vae.config()
        differ = {
            k: (config[k], v) for k, v in self.vae_kwargs.items() if k in config and _as_plain(config[k]) != _as_plain(v)
        }
        if differ:
            listing = ", ".join(
                f"{k} {saved!r} in the checkpoint but {asked!r} in the config" for k, (saved, asked) in differ.items()
            )
            raise ValueError(f"VAE checkpoint {self.load_path} does not match vae_kwargs: {listing}")

    def _check_schedule_position(self) -> None:
        """A VAE that last trained after the current step (a model resumed without its buffer,
        whose step count restarted at 0) would never train again: restart its schedule."""
        t = self.model.num_timesteps - self.start_step
        if self.last_train_step is not None and self.last_train_step > max(t, 0):
            warnings.warn(
                f"the resumed VAE last trained at step {self.last_train_step + self.start_step} but training restarts at "
                f"step {self.model.num_timesteps} (no replay buffer was resumed): its schedule restarts from here",
                stacklevel=2,
            )
            self.last_train_step = None

    def _use_latent_env_vae(self, env: FrameSender) -> None:
        """Pixels (App. C.4): train the VAE the wrapper encodes with, restoring a checkpoint into it
        (who owns the VAE: the module text)."""
        if not self.buffer.stores_env_frames:
            raise TypeError(
                "a LatentGoalVecEnv needs replay_buffer_class=LatentSkewFitReplayBuffer "
                "(the buffer must store its frames and latents)"
            )
        if self.model_class not in (None, "conv"):
            raise ValueError(f"model_class must be 'conv' (or unset) with a LatentGoalVecEnv, got {self.model_class!r}")
        if self.vae_kwargs:
            raise ValueError(
                f"vae_kwargs {sorted(self.vae_kwargs)} are not used with a LatentGoalVecEnv: set latent_dim / beta / "
                "vae_kwargs on the LatentGoalVecEnv (vec_env_wrapper) instead"
            )
        replaced = self.vae is not None and self.vae is not env.vae
        if replaced:
            env.use_vae(self.vae)  # type: ignore[arg-type]
        if self.load_path is not None:
            replaced = True
            self.load(self.load_path)
            assert self.vae is not None
            if self.vae.config() != env.vae.config():
                raise ValueError(
                    f"VAE checkpoint {self.load_path} has {_vae_summary(self.vae)} but the LatentGoalVecEnv has "
                    f"{_vae_summary(env.vae)}: set the same latent_dim / beta in the config's vec_env_wrapper"
                )
            # Load into the wrapper's own VAE: evaluation envs that share it stay linked.
            env.vae.load_state_dict(self.vae.state_dict())
            state = self.optimizer.state_dict() if self.optimizer is not None else None
            self.optimizer = make_adam(env.vae.parameters(), self.learning_rate)
            if state is not None:
                self.optimizer.load_state_dict(state)
        self.vae = env.vae
        self.device = env.vae.device
        if replaced and env.frames is not None:
            # learn() reset the env before the callbacks started: encode that observation anew.
            self._reencode_current_observation(env)

    def _on_training_start(self) -> None:
        self._check_schedule_position()
        wrapper = exploration_wrapper(self.training_env)
        if wrapper is not None:
            wrapper.attach(self.buffer, self.exploration_goal_source)
            # learn() reset the env before this callback started: the episodes in progress get
            # exploration goals too (Alg. 2 l. 5-6 from the first episode on).
            obs = wrapper.restart_goals()
            if obs is not None:
                self._set_last_obs(obs)
        elif self.exploration_goal_source not in (None, "env") and self.verbose:
            print("VAETrainingCallback: no ExplorationGoalVecEnv in the training env; episodes keep the env's goals")

    # ------------------------------------------------------------------ schedule
    def phase_at(self, t: int) -> dict[str, Any]:
        """The schedule phase in force ``t`` steps after ``start_step``."""
        for p in self.phases:
            if p["until"] is None or t < p["until"]:
                return p
        return self.phases[-1]

    def _on_step(self) -> bool:
        if self.save_freq > 0 and self.save_path is not None and self.n_calls % self.save_freq == 0:
            self.save(os.path.join(self.save_path, f"{self.name_prefix}_{self.num_timesteps}_steps_vae.pt"))
        return True

    def _on_rollout_end(self) -> None:
        t = self.model.num_timesteps - self.start_step
        if t < 0 or not self.buffer.has_complete_episode:
            return
        phase = self.phase_at(t)
        if self.last_train_step is None or t - self.last_train_step >= phase["every"]:
            self.train_and_refresh(phase, t)
            if self.latent_env is not None:
                self._reencode_current_observation(self.latent_env)

    def _reencode_current_observation(self, env: FrameSender) -> None:
        # The next transition starts from the model's last observation: encode it (and the
        # episode goals) with the new VAE, as the refresh did for every stored frame.
        self._set_last_obs(env.reencode())

    def _set_last_obs(self, obs: dict[str, np.ndarray]) -> None:
        """Make ``obs`` (from the exploration wrapper) the observation the next step starts from."""
        vec_normalize = self.model.get_vec_normalize_env()
        model_obs: np.ndarray | dict[str, np.ndarray] = obs
        if vec_normalize is not None:
            self.model._last_original_obs = obs
            model_obs = vec_normalize.normalize_obs(obs)
        self.model._last_obs = model_obs

    #: Write ``<save_path>/vae.pt`` when training ends; False where the VAE is a file of a final
    #: save written by someone else (the zoo's ExperimentManager writes it with the model).
    save_at_training_end = True

    def _on_training_end(self) -> None:
        # Not after a failed set-up (e.g. a corrupt checkpoint): that error must surface, not a save.
        if self.save_path is not None and self.save_at_training_end and getattr(self, "_initialised", False):
            self.save(os.path.join(self.save_path, "vae.pt"))

    # ------------------------------------------------------------------ the work
    def train_vae(
        self, n_batches: int, skewed: bool, uniform_fraction: float = SKEW_PHASE_UNIFORM_FRACTION
    ) -> dict[str, float]:
        """``n_batches`` Adam steps on buffer samples: uniform ones (MLE) unless ``skewed``; with
        ``skewed`` each batch holds ``round(uniform_fraction * batch_size)`` uniform samples and the
        rest from p_skewed by SIR (Alg. 2 l. 29-30; 0 for p_skewed alone)."""
        assert self.vae is not None and self.optimizer is not None
        n_uniform = self.batch_size if not skewed else round(uniform_fraction * self.batch_size)
        n_skewed = self.batch_size - n_uniform
        self.vae.train()
        sums = {"loss": 0.0, "recon": 0.0, "kl": 0.0}
        for _ in range(n_batches):
            parts = []
            if n_uniform:
                parts.append(self.buffer.sample_density_data(n_uniform, skewed=False))
            if n_skewed:
                parts.append(self.buffer.sample_density_data(n_skewed, skewed=True))
            x = parts[0] if len(parts) == 1 else np.concatenate(parts)
            losses = self.vae.loss(th.as_tensor(x, device=self.device))
            self.optimizer.zero_grad()
            losses["loss"].backward()
            self.optimizer.step()
            for k in sums:
                sums[k] += float(losses[k].detach())
        self.vae.eval()
        return {k: v / max(n_batches, 1) for k, v in sums.items()}

    def train_and_refresh(self, phase: dict[str, Any], t: int) -> dict[str, float]:
        """One scheduled VAE update (Alg. 2 l. 25-30) followed by a full refresh of the buffer."""
        skewed = phase["skew"] and self.n_trainings > 0
        if skewed and self.buffer.skews() and not self.buffer.skew_active:
            # Entering the skew phase: build p_skewed from the current model before sampling it.
            self.buffer.refresh(self.vae, skew=True)
        start = time.perf_counter()
        losses = self.train_vae(phase["batches"], skewed=skewed, uniform_fraction=phase["uniform_fraction"])
        train_time = time.perf_counter() - start
        start = time.perf_counter()
        # The table serves until the next training: skew it if that training is in a skew phase.
        stats = self.buffer.refresh(self.vae, skew=self.phase_at(t + phase["every"])["skew"])
        refresh_time = time.perf_counter() - start
        self.last_train_step = t
        self.n_trainings += 1

        record = {f"vae/{k}": v for k, v in losses.items()}
        record.update(
            {"vae/train_time_s": train_time, "vae/refresh_time_s": refresh_time, "vae/n_trainings": self.n_trainings}
        )
        record["vae/skewed_training"] = float(skewed)
        record.update({f"skew/{k}": v for k, v in stats.items()})
        record.update(self.buffer.density_diagnostics())
        record.update(self._goal_entropies())
        for k, v in record.items():
            self.logger.record(k, v)
        self._log_image_grids()
        record["num_timesteps"] = self.model.num_timesteps
        self.history.append(record)
        if self.verbose:
            print(
                f"VAE update {self.n_trainings} at {self.model.num_timesteps} steps "
                f"({'p_skewed' if skewed else 'uniform'}): loss {losses['loss']:.3f}, "
                f"ESS {stats['ess_fraction']:.3f}, {train_time:.1f}s + refresh {refresh_time:.1f}s"
            )
        return record

    @th.no_grad()
    def image_grids(self, n: int) -> dict[str, np.ndarray]:
        """HWC uint8 grids of ``n`` images (App. B.3, Fig. 12): uniform buffer frames above their
        reconstructions (decoded encoder means), samples of q_phi^G (decoded z ~ N(0, I)) and
        p_skewed samples from the buffer (the exploration goals of Skew-Fit)."""
        assert self.vae is not None
        frames = self.buffer.sample_density_data(n, skewed=False)
        recon = self.vae.denormalize(self.vae.decode(self.vae.encode_mean(frames))).cpu().numpy()
        return {
            "vae/reconstructions": image_grid([frames, recon]),
            "vae/prior_samples": image_grid([self.vae.sample(n).cpu().numpy()]),
            "goals/p_skewed_samples": image_grid([self.buffer.sample_density_data(n, skewed=True)]),
        }

    def _log_image_grids(self) -> None:
        if self.log_images <= 0 or not isinstance(self.vae, ConvVAE):
            return
        for key, grid in self.image_grids(self.log_images).items():
            # Images go to TensorBoard only (SB3's text formats cannot write them).
            self.logger.record(key, Image(grid, "HWC"), exclude=("stdout", "log", "json", "csv"))

    def _goal_entropies(self) -> dict[str, float]:
        """Grid entropies of the goal distributions, where the env defines ``coverage_entropy``."""
        if self.entropy_samples <= 0 or self.buffer.stores_env_frames:  # latents: no grid of states
            return {}
        try:
            if not self.training_env.has_attr("coverage_entropy"):
                return {}
        except Exception:
            return {}

        def entropy(points: np.ndarray) -> float:
            return float(self.training_env.env_method("coverage_entropy", points, indices=[0])[0])

        out = {
            "goals/skewed_entropy": entropy(self.buffer.sample_skewed_goals(self.entropy_samples)),
            "goals/visited_entropy": entropy(self.buffer.sample_density_data(self.entropy_samples, skewed=False)),
        }
        if self.buffer.prior_goals is not None:
            out["goals/prior_entropy"] = entropy(self.buffer.sample_prior_goals(self.entropy_samples))
        return out

    # ------------------------------------------------------------------ checkpoints
    def save(self, path: str) -> None:
        """Save the VAE, its optimizer and the schedule position."""
        assert self.vae is not None
        extra = {
            "last_train_step": -1 if self.last_train_step is None else int(self.last_train_step),
            "n_trainings": int(self.n_trainings),
            "num_timesteps": int(getattr(getattr(self, "model", None), "num_timesteps", 0)),
        }
        save_vae(path, self.vae, self.optimizer, extra=extra)

    def load(self, path: str) -> None:
        """Restore a VAE saved by :meth:`save` (model, optimizer and schedule position)."""
        vae, checkpoint = load_vae(path, device=self.device)
        self.vae = vae
        self.optimizer = make_adam(self.vae.parameters(), self.learning_rate)
        if checkpoint.get("optimizer") is not None:
            self.optimizer.load_state_dict(checkpoint["optimizer"])
        extra = checkpoint.get("extra") or {}
        last = int(extra.get("last_train_step", -1))
        self.last_train_step = None if last < 0 else last
        self.n_trainings = int(extra.get("n_trainings", 0))
