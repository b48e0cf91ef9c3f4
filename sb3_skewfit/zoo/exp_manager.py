"""rl_zoo3's ExperimentManager for the Skew-Fit runs: the goal evaluation callback, VAE saving,
checkpoint sets, an atomic final save, resumption and a final evaluation on the env's own goals.

Every evaluation env (the periodic evaluation and the final one) is seeded with
:func:`sb3_skewfit.seeding.evaluation_seed` of the run's seed, not with the seed itself, so its
goals come from a stream independent of the training episodes' goals.

The run folder is created exclusively (two runs started together never share one), and the save
at the end (also after SIGTERM / Ctrl-C) is a set as the checkpoints are: ``replay_buffer.pkl``,
``vae.pt``, ``<ENV>/vecnormalize.pkl`` and ``<ENV>.zip``, each written atomically, then the marker
``<ENV>.complete`` (see :mod:`sb3_skewfit.checkpoint_files`)."""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from functools import partial
from typing import Any

from rl_zoo3 import ALGOS
from rl_zoo3.exp_manager import ExperimentManager

import sb3_skewfit.policies  # noqa: F401  (the configs' policy_kwargs name its extractor)
from sb3_skewfit.callbacks import GoalEvalCallback, VAETrainingCallback
from sb3_skewfit.callbacks.checkpoint_sets import SetCheckpointCallback
from sb3_skewfit.checkpoint_files import MARKER_SUFFIX, newest_complete, write_set
from sb3_skewfit.evaluation import evaluate_goal_reaching, format_goal_reaching
from sb3_skewfit.seeding import evaluation_seed
from sb3_skewfit.vae.checkpoint import find_vae_checkpoint
from sb3_skewfit.zoo._zoo_compat import (
    claim_run_folder,
    continued_num_timesteps,
    create_zoo_callbacks,
    final_save_writes,
)
from sb3_skewfit.zoo.config import CLIError, check_hyperparams
from sb3_skewfit.zoo.resume import replay_buffer_for


@dataclass
class RunRecord:
    """What a training run reports to the CLI: its folder, the signal that stopped it, the save."""

    save_path: str | None = None
    signal: int | None = None  # SIGTERM / SIGINT, once received
    saving: bool = False  # the final save is being written (a signal then waits for it)
    saved_steps: int | None = None  # the step count of the complete final save


class SkewFitExperimentManager(ExperimentManager):
    """rl_zoo3's ExperimentManager, taught VAE saving, checkpoint sets, an atomic final save,
    resumption and a final evaluation on the env's own goals.

    It reads ordinary zoo configs: the CLI hands it an entry resolved by
    :func:`sb3_skewfit.zoo.config.resolve_entry`. rl_zoo3's ``train()`` builds it with
    ``ExperimentManager``'s arguments; the options of this class are keywords after them, bound
    with :func:`functools.partial` (see :func:`sb3_skewfit.zoo._zoo_compat.run_train`).

    :param final_eval_episodes: episodes of the final evaluation on the env's own goals (0 skips
        it; it is skipped after a signal, ``record.signal``, too)
    :param keep_checkpoints: complete checkpoint sets kept (None keeps all)
    :param record: what the run reports to the CLI (its folder, the signal, the save)
    """

    def __init__(
        self,
        *args: Any,
        final_eval_episodes: int = 0,
        keep_checkpoints: int | None = None,
        record: RunRecord | None = None,
        **kwargs: Any,
    ):
        super().__init__(*args, **kwargs)
        self.final_eval_episodes = final_eval_episodes
        self.keep_checkpoints = keep_checkpoints
        self.run = record if record is not None else RunRecord()
        self.vae_callbacks: list[VAETrainingCallback] = []

    def read_hyperparameters(self):
        hyperparams, saved = super().read_hyperparameters()
        check_hyperparams(hyperparams, f"the {self.env_name.gym_id} entry with -params")
        return hyperparams, saved

    def create_log_folder(self) -> None:
        try:
            claim_run_folder(self)
        except OSError as e:
            raise CLIError(f"cannot create the run folder {self.save_path}: {e.strerror or e}") from e
        self.run.save_path = self.save_path

    def _save_config(self, saved_hyperparams) -> None:
        super()._save_config(saved_hyperparams)
        if self.config and self.config.endswith(".py") and os.path.isfile(self.config):
            # The resolved config the run was read from, beside rl_zoo3's config.yml.
            shutil.copyfile(self.config, os.path.join(self.params_path, "resolved_config.py"))

    def create_envs(self, n_envs: int, eval_env: bool = False, no_log: bool = False):
        if not eval_env:
            return super().create_envs(n_envs, eval_env=eval_env, no_log=no_log)
        # Evaluation goals from a stream independent of training (rl_zoo3 seeds both alike).
        train_seed = self.seed
        self.seed = evaluation_seed(train_seed)  # type: ignore[assignment]  # None: unseeded
        try:
            return super().create_envs(n_envs, eval_env=eval_env, no_log=no_log)
        finally:
            self.seed = train_seed

    def create_callbacks(self) -> None:
        """rl_zoo3's callbacks, with the goal evaluation (true-state metrics, the training VAE) for
        its evaluation and complete checkpoint sets (model, buffer, VAE, VecNormalize, then a
        marker) for its checkpoints; the config's VAE callbacks save their VAE with those sets."""
        self.vae_callbacks = [cb for cb in self.callbacks if isinstance(cb, VAETrainingCallback)]
        vae_callback = self.vae_callbacks[0] if self.vae_callbacks else None
        create_zoo_callbacks(
            self,
            # The zoo saves the buffer only at the end: keep one per checkpoint, to resume from it.
            checkpoint_callback=partial(
                SetCheckpointCallback,
                save_replay_buffer=self.save_replay_buffer,
                save_vecnormalize=True,
                vae_callback=vae_callback,
                keep_last=self.keep_checkpoints,
            ),
            eval_callback=GoalEvalCallback,
        )
        for cb in self.vae_callbacks:
            if cb.save_path is None:
                cb.save_path = self.save_path
            if self.save_freq > 0:
                cb.save_freq = -1  # its VAE is saved with each checkpoint set instead
            cb.save_at_training_end = False  # vae.pt is a file of the final save (save_trained_model)
            if self.continue_training and cb.load_path is None:
                cb.load_path = find_vae_checkpoint(self.trained_agent, required=False)

    def save_trained_model(self, model) -> None:
        """rl_zoo3's files and ``vae.pt``, each atomic, then ``<ENV>.complete``; a signal
        received meanwhile waits for the save (``record.saving``)."""
        run = self.run
        run.saving = True
        try:
            print(f"Saving to {self.save_path}")
            writes = final_save_writes(self, model)
            vae_cb = next((cb for cb in self.vae_callbacks if cb.vae is not None), None)
            if vae_cb is not None and getattr(vae_cb, "_initialised", False):
                writes.insert(-1, ("vae", os.path.join(self.save_path, "vae.pt"), vae_cb.save))
            marker = os.path.join(self.save_path, f"{self.env_name}{MARKER_SUFFIX}")
            if os.path.exists(marker):
                os.remove(marker)  # first: files being replaced are never listed as complete
            steps = int(model.num_timesteps)
            write_set(self.save_path, writes, marker, lambda files: {"num_timesteps": steps, "files": files})
            run.saved_steps = steps
        finally:
            run.saving = False
        if self.final_eval_episodes > 0 and run.signal is None:
            self.final_evaluation(model, self.final_eval_episodes)

    def final_evaluation(self, model, n_episodes: int) -> dict[str, Any]:
        """Evaluate the trained policy on the env's own goals; print one line and write
        ``final_evaluation.json`` in the run folder."""
        env = self.create_envs(1, eval_env=True)
        try:
            result = evaluate_goal_reaching(model, env, n_eval_episodes=n_episodes)
        finally:
            env.close()
        result["num_timesteps"] = int(model.num_timesteps)
        print(format_goal_reaching(result))
        path = os.path.join(self.save_path, "final_evaluation.json")
        with open(path, "w") as f:
            json.dump(result, f, indent=1)
        print(f"Final evaluation written to {path}")
        return result

    def _load_pretrained_agent(self, hyperparams, env):
        # rl_zoo3's, but a checkpoint loads its own buffer, never the run's final one (newer).
        print("Loading pretrained agent")
        kwargs = {k: v for k, v in hyperparams.items() if k not in ("policy", "policy_kwargs")}
        model = ALGOS[self.algo].load(
            self.trained_agent,
            env=env,
            seed=self.seed,
            tensorboard_log=self.tensorboard_log,
            verbose=self.verbose,
            device=self.device,
            **kwargs,
        )
        path = replay_buffer_for(self.trained_agent)
        if path is not None:
            print(f"Loading replay buffer {path}")
            model.load_replay_buffer(path, truncate_last_traj=self.truncate_last_trajectory)
        return model

    def learn(self, model):
        buffer = getattr(model, "replay_buffer", None)
        try:
            if not self.continue_training or buffer is None or buffer.size() == 0:
                return super().learn(model)  # an empty buffer needs learning_starts again: the zoo's reset
            # Resumed with its buffer: keep the step count, so the VAE schedule and checkpoint names continue.
            with continued_num_timesteps(model):
                return super().learn(model)
        except RuntimeError as e:
            # HER-family buffers sample complete episodes only: say which setting to change.
            if not str(e).startswith("Unable to sample before the end of the first episode"):
                raise
            raise ValueError(_learning_starts_line(model, buffer)) from e


def _learning_starts_line(model: Any, buffer: Any) -> str:
    """The error of a run whose training began before any of its episodes had ended."""
    env = model.get_env()
    n_envs = getattr(env, "num_envs", 1)
    length = "the episode length"
    try:
        spec = env.get_attr("spec", indices=[0])[0]
        if getattr(spec, "max_episode_steps", None):
            length = f"{spec.max_episode_steps} steps of {spec.id}"
    except Exception:  # an env without a spec
        pass
    per_env = f" x {n_envs} envs" if n_envs > 1 else ""
    return (
        f"learning_starts={model.learning_starts}: training began before any episode had ended, and "
        f"{type(buffer).__name__} samples complete episodes only: set learning_starts above {length}{per_env}"
    )


def stopped_line(run: RunRecord | None, signum: int) -> str:
    """One line on a command (a training ``run``) stopped by ``signum``: where the run saved, or
    what is left to resume from."""
    import signal

    name = signal.Signals(signum).name
    if run is None:
        return f"interrupted by {name}"
    if run.save_path is None:
        return f"interrupted by {name} before training started; nothing was saved"
    if run.saved_steps is not None:
        return f"stopped by {name}; saved {run.saved_steps} steps to {run.save_path} (resume with -i {run.save_path})"
    newest = newest_complete(run.save_path)
    left = f"{newest[2]} in {run.save_path} is complete" if newest else f"no save in {run.save_path} is complete"
    return f"stopped by {name} before the final save; {left}"


@contextmanager
def signals_stop_training(run: RunRecord) -> Iterator[None]:
    """Within the block SIGTERM (``timeout``, a cluster scheduler) and Ctrl-C end training as a
    KeyboardInterrupt: rl_zoo3 then saves (the final save, above) and the CLI exits 128 + the
    signal. A signal during the final save waits for it to finish; later signals are ignored."""
    import signal

    def handler(signum, frame):
        if run.signal is not None:
            return
        run.signal = signum
        if not run.saving:
            raise KeyboardInterrupt(signal.Signals(signum).name)

    previous = {sig: signal.signal(sig, handler) for sig in (signal.SIGTERM, signal.SIGINT)}
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)
