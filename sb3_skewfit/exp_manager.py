"""rl_zoo3's ExperimentManager for the Skew-Fit configs: variants, the Skew-Fit buffers, VAE saving,
checkpoint sets, resumption and a final evaluation on the env's own goals."""

from __future__ import annotations

import os
import re
import types
from typing import Any

from sb3_skewfit.zoo_config import CLIError, apply_dotted_params, config_entries, load_config, variant_key


def make_experiment_manager(  # noqa: C901  (one class of small overrides, counted as one function)
    variant: str | None, final_eval_episodes: int = 0, keep_checkpoints: int | None = None
):
    """rl_zoo3's ExperimentManager, taught the config variants, the Skew-Fit buffer, VAE saving and
    a final evaluation on the env's own goals (``final_eval_episodes`` > 0)."""
    import rl_zoo3.exp_manager as exp_manager_module
    import yaml
    from rl_zoo3.exp_manager import ExperimentManager
    from stable_baselines3.common.callbacks import CheckpointCallback, EvalCallback

    import sb3_skewfit
    import sb3_skewfit.policies  # policy_kwargs strings name its extractor
    from sb3_skewfit.buffers import LatentSkewFitReplayBuffer, SkewFitReplayBuffer
    from sb3_skewfit.callbacks import GoalEvalCallback, VAETrainingCallback
    from sb3_skewfit.checkpoints import SetCheckpointCallback
    from sb3_skewfit.vae.checkpoint import find_vae_checkpoint

    # replay_buffer_class / policy_kwargs strings are eval'd in rl_zoo3.exp_manager's globals.
    exp_manager_module.SkewFitReplayBuffer = SkewFitReplayBuffer  # type: ignore[attr-defined]
    exp_manager_module.LatentSkewFitReplayBuffer = LatentSkewFitReplayBuffer  # type: ignore[attr-defined]
    exp_manager_module.sb3_skewfit = sb3_skewfit  # type: ignore[attr-defined]

    class SkewFitExperimentManager(ExperimentManager):
        def read_hyperparameters(self):
            if not (self.config.endswith(".yml") or self.config.endswith(".yaml")):
                return super().read_hyperparameters()
            entries = load_config(self.config)
            env_id = self.env_name.gym_id
            key = variant_key(env_id, variant)
            if key not in entries:
                if variant:
                    raise CLIError(
                        f"no --variant {variant!r} for {env_id} in {self.config}: "
                        f"variants are {config_entries(entries, env_id)}"
                    )
                if "default" not in entries:
                    raise CLIError(f"no hyperparameters for {env_id} in {self.config}: entries are {sorted(entries)}")
                key = "default"
            entry = dict(entries[key])
            # ``-params replay_buffer_kwargs.alpha:-0.5``: one keyword of a dict-valued entry.
            dotted = {k: v for k, v in (self.custom_hyperparams or {}).items() if "." in k}
            for k in dotted:
                del self.custom_hyperparams[k]
            entry = apply_dotted_params(entry, dotted, f"{key} in {self.config}")
            # Not an rl_zoo3 key: the evaluation env's kwargs on top of env_kwargs.
            eval_env_kwargs = entry.pop("eval_env_kwargs", None) or {}
            if not isinstance(eval_env_kwargs, dict):
                raise CLIError(f"eval_env_kwargs of {key} in {self.config} must be a mapping, got {eval_env_kwargs!r}")
            # rl_zoo3 reads the file again and picks the env id's entry: hand it the chosen one.
            selected = {env_id: entry}
            exp_manager_module.yaml = types.SimpleNamespace(safe_load=lambda _f: selected)
            try:
                result = super().read_hyperparameters()
            finally:
                exp_manager_module.yaml = yaml
            if self._eval_env_kwargs_args is None:
                env_kwargs = self.env_kwargs or entry.get("env_kwargs") or {}
                if isinstance(env_kwargs, str):
                    env_kwargs = eval(env_kwargs)
                self.eval_env_kwargs = {**env_kwargs, **eval_env_kwargs}
            return result

        def create_callbacks(self):
            # The zoo's EvalCallback, with the true-state metrics and the training VAE.
            exp_manager_module.EvalCallback = GoalEvalCallback
            try:
                super().create_callbacks()
            finally:
                exp_manager_module.EvalCallback = EvalCallback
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
            # Patched on the class for this call: an instance attribute would be saved in checkpoints.
            cls = type(model)
            own, original = cls.__dict__.get("learn"), cls.learn

            def learn(self_, *a, **kw):
                return original(self_, *a, **{**kw, "reset_num_timesteps": False})

            cls.learn = learn
            try:
                return super().learn(model)
            finally:
                if own is None:
                    del cls.learn
                else:
                    cls.learn = own

    return SkewFitExperimentManager


def replay_buffer_checkpoint_for(agent_path: str) -> str | None:
    """``rl_model_replay_buffer_<steps>_steps.pkl`` beside an ``rl_model_<steps>_steps.zip``, or None."""
    name = os.path.basename(agent_path)
    match = re.fullmatch(r"(.+)_(\d+)_steps\.zip", name)
    if match is None:
        return None
    path = os.path.join(os.path.dirname(agent_path), f"{match.group(1)}_replay_buffer_{match.group(2)}_steps.pkl")
    return path if os.path.isfile(path) else None
