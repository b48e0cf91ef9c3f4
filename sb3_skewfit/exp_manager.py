"""rl_zoo3's ExperimentManager for the Skew-Fit runs: the goal evaluation callback, VAE saving,
checkpoint sets, resumption and a final evaluation on the env's own goals.

Every evaluation env (the periodic evaluation and the final one) is seeded with
:func:`sb3_skewfit.seeding.evaluation_seed` of the run's seed, not with the seed itself, so its
goals come from a stream independent of the training episodes' goals."""

from __future__ import annotations

import os
import re
import shutil
from typing import Any


def make_experiment_manager(final_eval_episodes: int = 0, keep_checkpoints: int | None = None):  # noqa: C901
    """rl_zoo3's ExperimentManager, taught VAE saving, checkpoint sets, resumption and a final
    evaluation on the env's own goals (``final_eval_episodes`` > 0).

    It reads ordinary zoo configs: the CLI hands it an entry resolved by
    :func:`sb3_skewfit.zoo_config.resolve_entry` (``C901``: one class of small overrides).
    """
    from rl_zoo3.exp_manager import ExperimentManager
    from stable_baselines3.common.callbacks import CheckpointCallback, EvalCallback

    import sb3_skewfit.policies  # noqa: F401  (the configs' policy_kwargs name its extractor)
    from sb3_skewfit._zoo_compat import continued_num_timesteps
    from sb3_skewfit.callbacks import GoalEvalCallback, VAETrainingCallback
    from sb3_skewfit.checkpoints import SetCheckpointCallback
    from sb3_skewfit.seeding import evaluation_seed
    from sb3_skewfit.vae.checkpoint import find_vae_checkpoint

    class SkewFitExperimentManager(ExperimentManager):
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
            self.seed = evaluation_seed(train_seed)
            try:
                return super().create_envs(n_envs, eval_env=eval_env, no_log=no_log)
            finally:
                self.seed = train_seed

        def create_callbacks(self):
            super().create_callbacks()
            for i, cb in enumerate(self.callbacks):
                if type(cb) is EvalCallback:
                    # The zoo's evaluation, with the true-state metrics and the training VAE.
                    self.callbacks[i] = GoalEvalCallback(
                        cb.eval_env,
                        callback_on_new_best=cb.callback_on_new_best,
                        n_eval_episodes=cb.n_eval_episodes,
                        eval_freq=cb.eval_freq,
                        log_path=os.path.dirname(cb.log_path) if cb.log_path else None,
                        best_model_save_path=cb.best_model_save_path,
                        deterministic=cb.deterministic,
                        render=cb.render,
                        verbose=cb.verbose,
                        warn=cb.warn,
                    )
            vae_callbacks = [cb for cb in self.callbacks if isinstance(cb, VAETrainingCallback)]
            for i, cb in enumerate(self.callbacks):
                if type(cb) is CheckpointCallback:
                    # Complete sets (model, buffer, VAE, VecNormalize, then a marker), each file atomic;
                    # the zoo saves the buffer only at the end: keep one per checkpoint, to resume from it.
                    self.callbacks[i] = SetCheckpointCallback(
                        save_freq=cb.save_freq,
                        save_path=cb.save_path,
                        name_prefix=cb.name_prefix,
                        save_replay_buffer=self.save_replay_buffer,
                        save_vecnormalize=True,
                        verbose=cb.verbose,
                        vae_callback=vae_callbacks[0] if vae_callbacks else None,
                        keep_last=keep_checkpoints,
                    )
            for cb in vae_callbacks:
                if cb.save_path is None:
                    cb.save_path = self.save_path
                if self.save_freq > 0:
                    cb.save_freq = -1  # its VAE is saved with each checkpoint set instead
                if self.continue_training and cb.load_path is None:
                    cb.load_path = find_vae_checkpoint(self.trained_agent, required=False)

        def save_trained_model(self, model) -> None:
            super().save_trained_model(model)
            if final_eval_episodes > 0:
                self.final_evaluation(model, final_eval_episodes)

        def final_evaluation(self, model, n_episodes: int) -> dict[str, Any]:
            """Evaluate the trained policy on the env's own goals; print one line and write
            ``final_evaluation.json`` in the run folder."""
            import json

            from sb3_skewfit.evaluation import evaluate_goal_reaching, format_goal_reaching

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
            path = replay_buffer_checkpoint_for(self.trained_agent)
            if path is None:
                return super()._load_pretrained_agent(hyperparams, env)  # the run's replay_buffer.pkl, if any
            # A checkpoint has its own buffer: never read the run's final one (it may be corrupt or newer).
            from rl_zoo3 import ALGOS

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
            print(f"Loading replay buffer {path}")
            model.load_replay_buffer(path, truncate_last_traj=self.truncate_last_trajectory)
            return model

        def learn(self, model):
            buffer = getattr(model, "replay_buffer", None)
            if not self.continue_training or buffer is None or buffer.size() == 0:
                return super().learn(model)  # an empty buffer needs learning_starts again: the zoo's reset
            # Resumed with its buffer: keep the step count, so the VAE schedule and checkpoint names continue.
            with continued_num_timesteps(model):
                return super().learn(model)

    return SkewFitExperimentManager


def replay_buffer_checkpoint_for(agent_path: str) -> str | None:
    """``rl_model_replay_buffer_<steps>_steps.pkl`` beside an ``rl_model_<steps>_steps.zip``, or None."""
    name = os.path.basename(agent_path)
    match = re.fullmatch(r"(.+)_(\d+)_steps\.zip", name)
    if match is None:
        return None
    path = os.path.join(os.path.dirname(agent_path), f"{match.group(1)}_replay_buffer_{match.group(2)}_steps.pkl")
    return path if os.path.isfile(path) else None
