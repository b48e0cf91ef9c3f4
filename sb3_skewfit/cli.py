"""``sb3_skewfit`` command line: ``train`` and ``enjoy`` through rl_zoo3 with the bundled configs,
``sweep`` (many ``train`` runs, resumable, locally or on Ray: :mod:`sb3_skewfit.sweep`), ``record-video`` (an MP4 of a trained pixel agent, observation beside goal), ``oracle`` (the
Four Rooms entropy experiment of App. C.2) and ``plot`` (learning curves).

``sb3_skewfit train --algo sac --env SkewFit/FourRooms-v0 [--variant mle] [rl_zoo3 flags...]``
runs rl_zoo3's training with ``zoo_configs/<algo>.yml``, with a progress bar (``--no-progress``
turns it off) and one torch thread unless ``--num-threads N`` says otherwise, then evaluates the
trained policy on the env's own goals (``--final-eval-episodes N``, 100 by default, 0 skips it):
it prints the success rate and the final distances and writes them to ``final_evaluation.json``
in the run folder. A config file holds one entry per env id (the Skew-Fit configuration) and
variants keyed ``"<env id>#<variant>"`` (e.g. the alpha = 0 /
RIG baselines); ``--variant`` picks one. Every other flag is rl_zoo3's own (-n, --seed, -f,
--tensorboard-log, -params, --progress, -conf, --eval-freq, ...).

Two additions to the zoo's behaviour: an entry may hold ``eval_env_kwargs`` (keyword arguments of
the evaluation env on top of ``env_kwargs``, e.g. ``eval_goals: true`` for the presampled goal
images; ``--eval-env-kwargs`` overrides them), and the zoo's evaluation callback is a
:class:`~sb3_skewfit.callbacks.GoalEvalCallback` (true-state final metrics, the training VAE).
"""

from __future__ import annotations

import argparse
import difflib
import os
import re
import sys
import types
from importlib import resources
from typing import Any

DEFAULT_ENV = "SkewFit/FourRooms-v0"
DEFAULT_ALGO = "sac"
ENV_PACKAGE = "sb3_skewfit.envs"


TRAIN_HELP = """usage: sb3_skewfit train [--algo ALGO] [--env ENV_ID] [--variant NAME] [--final-eval-episodes N]
                         [--no-progress] [rl_zoo3 flags ...]

Train with rl_zoo3 and the bundled configs (zoo_configs/<algo>.yml), then evaluate the trained
policy on the env's own goals.

sb3_skewfit flags:
  --algo ALGO               sac (default), td3, tqc
  --env ENV_ID              a registered SkewFit/ env (default SkewFit/FourRooms-v0)
  --variant NAME            the config entry "<env id>#NAME" (e.g. mle, her, rig, hazan, cpu);
                            without it, the env id's entry (RIG + Skew-Fit / Skew-Fit)
  --final-eval-episodes N   episodes of the final evaluation on the env's goals (default 100; 0 skips);
                            success and final distances are printed and written to final_evaluation.json
  --no-progress             no progress bar (on by default)
  --num-threads N           torch threads (default here 1: faster for these small networks on few cores)
  --save-freq N             a checkpoint set every N steps: model, VAE, VecNormalize and (with
                            --save-replay-buffer) the buffer, each file atomic, then a .complete marker
  --keep-checkpoints K      keep only the K newest complete sets (default: all)
  -i PATH                   resume: a run folder (its newest complete set) or rl_model_<N>_steps.zip
                            (that set, or the newest good one before it if it is incomplete or corrupt)
"""


class CLIError(Exception):
    """A user error: printed as one line, exit status 2."""


def config_dir() -> str:
    """The folder of the bundled zoo configs: inside the installed package, or the source tree's
    top-level ``zoo_configs/`` when the package is imported from a checkout."""
    try:
        return str(resources.files("sb3_skewfit.zoo_configs"))
    except ModuleNotFoundError:
        return os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "zoo_configs")


def default_config(algo: str) -> str:
    path = os.path.join(config_dir(), f"{algo}.yml")
    if not os.path.isfile(path):
        available = sorted(f[:-4] for f in os.listdir(config_dir()) if f.endswith(".yml"))
        raise CLIError(f"no bundled config for --algo {algo!r}: bundled configs exist for {available} (or pass -conf FILE)")
    return path


def check_algo(algo: str) -> None:
    from rl_zoo3 import ALGOS

    if algo not in ALGOS:
        raise CLIError(f"unknown --algo {algo!r}: use one of {sorted(ALGOS)}")


def check_env_id(env_id: str) -> None:
    import gymnasium as gym

    import sb3_skewfit.envs  # noqa: F401  (registers the SkewFit/ envs)

    if env_id not in gym.envs.registry:
        close = difflib.get_close_matches(env_id, list(gym.envs.registry), n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise CLIError(f"unknown --env {env_id!r}: not a registered gymnasium env id{hint}")


def load_config(path: str, _seen: tuple[str, ...] = ()) -> dict[str, Any]:
    """The entries of a zoo config file.

    A file may build on another: ``_inherit: sac.yml`` (a path relative to the file) takes every
    entry of that file, ``_overrides: {key: value, ...}`` is merged into each inherited entry, and
    the file's own entries are added or replace inherited ones.
    """
    import yaml

    path = os.path.abspath(path)
    if path in _seen:
        raise CLIError(f"config {path} inherits from itself (through {' -> '.join(_seen)})")
    try:
        with open(path) as f:
            entries = yaml.safe_load(f) or {}
    except (OSError, yaml.YAMLError) as e:
        raise CLIError(f"cannot read config {path}: {str(e).splitlines()[0]}") from None
    if not isinstance(entries, dict):
        raise CLIError(f"config {path} must be a mapping of env ids to hyperparameters")
    base = entries.pop("_inherit", None)
    overrides = entries.pop("_overrides", None) or {}
    if not isinstance(overrides, dict):
        raise CLIError(f"_overrides in {path} must be a mapping, got {overrides!r}")
    if base is None:
        return entries
    inherited = load_config(os.path.join(os.path.dirname(path), str(base)), (*_seen, path))
    merged = {key: {**entry, **overrides} for key, entry in inherited.items()}
    merged.update(entries)
    return merged


def variant_key(env_id: str, variant: str | None) -> str:
    return env_id if not variant else f"{env_id}#{variant}"


def config_entries(config: dict[str, Any], env_id: str) -> list[str]:
    return sorted(k.split("#", 1)[1] for k in config if k.startswith(env_id + "#"))


def _make_experiment_manager(variant: str | None, final_eval_episodes: int = 0, keep_checkpoints: int | None = None):
    """rl_zoo3's ExperimentManager, taught the config variants, the Skew-Fit buffer, VAE saving and
    a final evaluation on the env's own goals (``final_eval_episodes`` > 0)."""
    import rl_zoo3.exp_manager as exp_manager_module
    import yaml
    from rl_zoo3.exp_manager import ExperimentManager
    from stable_baselines3.common.callbacks import CheckpointCallback, EvalCallback

    import sb3_skewfit
    import sb3_skewfit.buffers
    import sb3_skewfit.callbacks
    import sb3_skewfit.policies  # noqa: F401  (policy_kwargs strings name its extractor)
    from sb3_skewfit.buffers import LatentSkewFitReplayBuffer, SkewFitReplayBuffer
    from sb3_skewfit.callbacks import GoalEvalCallback, VAETrainingCallback
    from sb3_skewfit.checkpoints import SetCheckpointCallback
    from sb3_skewfit.vae.checkpoint import find_vae_checkpoint

    # replay_buffer_class / policy_kwargs strings are eval'd in rl_zoo3.exp_manager's globals.
    exp_manager_module.SkewFitReplayBuffer = SkewFitReplayBuffer
    exp_manager_module.LatentSkewFitReplayBuffer = LatentSkewFitReplayBuffer
    exp_manager_module.sb3_skewfit = sb3_skewfit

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
                        save_freq=cb.save_freq, save_path=cb.save_path, name_prefix=cb.name_prefix,
                        save_replay_buffer=self.save_replay_buffer, save_vecnormalize=True, verbose=cb.verbose,
                        vae_callback=vae_callbacks[0] if vae_callbacks else None, keep_last=keep_checkpoints,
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
            model = ALGOS[self.algo].load(self.trained_agent, env=env, seed=self.seed, tensorboard_log=self.tensorboard_log,
                                          verbose=self.verbose, device=self.device, **kwargs)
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


def apply_dotted_params(entry: dict[str, Any], dotted: dict[str, Any], where: str) -> dict[str, Any]:
    """``{"replay_buffer_kwargs.alpha": -0.5}`` sets one keyword of a dict-valued config entry.

    The entry may hold the dict as a mapping or as the zoo's Python string (``"dict(alpha=-1.0, ...)"``,
    evaluated later by rl_zoo3); a string becomes ``"dict(<original>, **{'alpha': -0.5})"``.
    """
    entry = dict(entry)
    for dotted_key, value in dotted.items():
        name, _, keyword = dotted_key.partition(".")
        if not keyword or "." in keyword or not keyword.isidentifier():
            raise CLIError(f"-params {dotted_key}: use NAME.KEYWORD:VALUE with one dot (e.g. replay_buffer_kwargs.alpha:-0.5)")
        current = entry.get(name)
        if current is None:
            entry[name] = {keyword: value}
        elif isinstance(current, dict):
            entry[name] = {**current, keyword: value}
        elif isinstance(current, str) and current.strip().startswith("dict("):
            entry[name] = f"dict({current.strip()}, **{{{keyword!r}: {value!r}}})"
        else:
            raise CLIError(f"-params {dotted_key}: {name} of {where} is {current!r}, not a dict: set all of it with -params {name}:...")
    return entry


def replay_buffer_checkpoint_for(agent_path: str) -> str | None:
    """``rl_model_replay_buffer_<steps>_steps.pkl`` beside an ``rl_model_<steps>_steps.zip``, or None."""
    name = os.path.basename(agent_path)
    match = re.fullmatch(r"(.+)_(\d+)_steps\.zip", name)
    if match is None:
        return None
    path = os.path.join(os.path.dirname(agent_path), f"{match.group(1)}_replay_buffer_{match.group(2)}_steps.pkl")
    return path if os.path.isfile(path) else None


def _zoo_argv(rest: list[str], algo: str, env_id: str, has_conf: bool, algo_flag: str) -> list[str]:
    argv = [algo_flag, algo, "--env", env_id, *rest]
    if not has_conf:
        argv += ["-conf", default_config(algo)]
    if "--gym-packages" not in rest:
        argv += ["--gym-packages", ENV_PACKAGE]
    return argv


def cmd_train(argv: list[str]) -> None:
    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--algo", default=DEFAULT_ALGO)
    pre.add_argument("--env", default=DEFAULT_ENV)
    pre.add_argument("--variant", default=None)
    pre.add_argument("--final-eval-episodes", type=int, default=100)
    pre.add_argument("-n", "--n-timesteps", type=int, default=-1)
    pre.add_argument("--no-progress", action="store_true")
    pre.add_argument("--keep-checkpoints", type=int, default=None)
    pre.add_argument("-i", "--trained-agent", default="")
    pre.add_argument("-h", "--help", action="store_true")
    args, rest = pre.parse_known_args(argv)
    if args.keep_checkpoints is not None and args.keep_checkpoints < 1:
        raise CLIError(f"--keep-checkpoints must be >= 1 (complete checkpoint sets kept), got {args.keep_checkpoints}")
    if args.trained_agent:
        from sb3_skewfit.checkpoints import resolve_resume

        try:
            model_path, note = resolve_resume(args.trained_agent)
        except ValueError as e:
            raise CLIError(str(e)) from None
        print(note)
        rest = [*rest, "-i", model_path]
    if args.n_timesteps == 0 or args.n_timesteps < -1:
        raise CLIError(f"-n must be a number of env steps >= 1 (or left out for the config's n_timesteps), got {args.n_timesteps}")
    if args.n_timesteps != -1:
        rest = [*rest, "-n", str(args.n_timesteps)]
    if args.final_eval_episodes < 0:
        raise CLIError(f"--final-eval-episodes must be >= 0 (0 skips the final evaluation), got {args.final_eval_episodes}")
    if not args.no_progress and not any(a in ("-P", "--progress") for a in rest):
        rest = [*rest, "--progress"]
    if not any(a == "--num-threads" or a.startswith("--num-threads=") for a in rest):
        # One torch thread: these small-batch networks ran 5x slower with torch's default of one
        # thread per core on a 2-core machine (threads fight over the cores with the env and VAE).
        rest = [*rest, "--num-threads", "1"]
    _check_optimize_dependencies(rest)
    if args.help:
        print(TRAIN_HELP)
        print("rl_zoo3 flags (all accepted):\n")
    check_algo(args.algo)
    check_env_id(args.env)
    has_conf = any(a in ("-conf", "--conf-file") for a in rest)
    if not has_conf:
        default_config(args.algo)  # a clear error before the zoo starts
    import rl_zoo3.train
    import rl_zoo3.utils

    import sb3_skewfit.policies  # noqa: F401

    # -params values are eval'd in rl_zoo3.utils: let them name the package's classes too.
    rl_zoo3.utils.sb3_skewfit = sys.modules["sb3_skewfit"]
    rl_zoo3.train.ExperimentManager = _make_experiment_manager(args.variant, args.final_eval_episodes, args.keep_checkpoints)
    _save_on_sigterm()
    sys.argv = ["sb3_skewfit train", *_zoo_argv(rest + (["--help"] if args.help else []), args.algo, args.env, has_conf, "--algo")]
    rl_zoo3.train.train()


def _check_optimize_dependencies(rest: list[str]) -> None:
    """``--optimize`` (rl_zoo3's Optuna search) needs pandas for its report and a driver for a
    PostgreSQL ``--storage``: say so before the search starts, not after its trials."""
    if not any(a == "-optimize" or a.startswith("--optimize") for a in rest):
        return
    import importlib.util

    if importlib.util.find_spec("pandas") is None:
        raise CLIError("--optimize writes its report with pandas: pip install 'sb3_skewfit[optimize]'")
    storage = next((rest[i + 1] for i, a in enumerate(rest[:-1]) if a == "--storage"), "")
    if storage.startswith("postgresql") and importlib.util.find_spec("psycopg") is None:
        raise CLIError(f"--storage {storage.split('@')[-1]}: PostgreSQL storage needs psycopg: pip install 'sb3_skewfit[optimize]'")


def _save_on_sigterm() -> None:
    """SIGTERM (``timeout``, a cluster scheduler) ends training as Ctrl-C does: rl_zoo3 then saves
    the model (and the replay buffer with ``--save-replay-buffer``) and the VAE is saved with it."""
    import signal

    def handler(signum, frame):
        raise KeyboardInterrupt(f"signal {signum}")

    signal.signal(signal.SIGTERM, handler)


def cmd_enjoy(argv: list[str]) -> None:
    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--algo", default=DEFAULT_ALGO)
    pre.add_argument("--env", default=DEFAULT_ENV)
    args, rest = pre.parse_known_args(argv)
    check_algo(args.algo)
    check_env_id(args.env)
    import rl_zoo3.enjoy

    original = rl_zoo3.enjoy.get_saved_hyperparams

    def saved_hyperparams(*a, **kw):
        hyperparams, stats_path = original(*a, **kw)
        # rl_zoo3 passes the env to ``load`` only for "HerReplayBuffer" configs; ours is a subclass.
        if "SkewFitReplayBuffer" in str(hyperparams.get("replay_buffer_class", "")):
            hyperparams["replay_buffer_class"] = "HerReplayBuffer"
        return hyperparams, stats_path

    rl_zoo3.enjoy.get_saved_hyperparams = saved_hyperparams

    from stable_baselines3.common.vec_env import unwrap_vec_wrapper

    from sb3_skewfit.vae.checkpoint import find_vae_checkpoint
    from sb3_skewfit.vec_env import LatentGoalVecEnv

    model_paths: list[str] = []
    original_model_path, original_create_env = rl_zoo3.enjoy.get_model_path, rl_zoo3.enjoy.create_test_env

    def get_model_path(*a, **kw):
        found = original_model_path(*a, **kw)
        model_paths.append(found[1])
        return found

    def create_test_env(*a, **kw):
        env = original_create_env(*a, **kw)
        latent = unwrap_vec_wrapper(env, LatentGoalVecEnv)
        if latent is not None:
            # The policy acts on latents: encode with the VAE trained alongside it.
            model_path = model_paths[-1] if model_paths else "the model"
            checkpoint = find_vae_checkpoint(model_path, required=False) if model_paths else None
            if checkpoint is None:
                raise CLIError(f"no VAE checkpoint (vae.pt or <model>_vae.pt) beside {model_path}: the policy needs its VAE")
            latent.load_vae_weights(checkpoint)
        return env

    rl_zoo3.enjoy.get_model_path, rl_zoo3.enjoy.create_test_env = get_model_path, create_test_env
    sys.argv = ["sb3_skewfit enjoy", "--algo", args.algo, "--env", args.env, *rest]
    if "--gym-packages" not in rest:
        sys.argv += ["--gym-packages", ENV_PACKAGE]
    rl_zoo3.enjoy.enjoy()


def cmd_record_video(argv: list[str]) -> None:
    parser = argparse.ArgumentParser(
        prog="sb3_skewfit record-video",
        description="Write an MP4 of a trained pixel agent: each frame is the observation beside its goal image.",
    )
    parser.add_argument("--algo", default=DEFAULT_ALGO)
    parser.add_argument("--env", default="SkewFit/VisualDoor-v0")
    parser.add_argument("-f", "--folder", default="logs", help="rl_zoo3 log folder")
    parser.add_argument("--exp-id", type=int, default=0, help="run id (0: the latest)")
    parser.add_argument("--load-best", action="store_true")
    parser.add_argument("--load-checkpoint", default=None, help="steps of an rl_model_<steps>_steps.zip checkpoint")
    parser.add_argument("--load-last-checkpoint", action="store_true")
    parser.add_argument("-n", "--n-episodes", type=int, default=1)
    parser.add_argument("-o", "--output", default=None, help="the .mp4 (default: <run>/videos/<model name>.mp4)")
    parser.add_argument("--scale", type=int, default=4, help="upscaling of the 48x48 frames")
    parser.add_argument("--fps", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--env-kwargs", type=str, nargs="+", default=None, help="env keyword arguments key:value")
    args = parser.parse_args(argv)
    check_algo(args.algo)
    check_env_id(args.env)
    import numpy as np
    from rl_zoo3.utils import EnvironmentName, StoreDict, get_model_path

    from sb3_skewfit.vae.checkpoint import find_vae_checkpoint
    from sb3_skewfit.video import record_video

    env_kwargs: dict[str, Any] = {}
    if args.env_kwargs:
        holder = argparse.Namespace()
        StoreDict(option_strings=[], dest="env_kwargs")(parser, holder, args.env_kwargs)
        env_kwargs = holder.env_kwargs
    try:
        name_prefix, model_path, log_path = get_model_path(
            args.exp_id, args.folder, args.algo, EnvironmentName(args.env),
            args.load_best, args.load_checkpoint, args.load_last_checkpoint,
        )
    except (AssertionError, ValueError) as e:
        raise CLIError(str(e).strip().splitlines()[0] if str(e).strip() else f"no trained {args.algo} model for {args.env}") from None
    vae_path = find_vae_checkpoint(model_path, required=False)
    if vae_path is None:
        raise CLIError(f"no VAE checkpoint (vae.pt or <model>_vae.pt) beside {model_path}: the policy needs its VAE")
    output = args.output or os.path.join(log_path, "videos", f"{name_prefix}.mp4")
    result = record_video(
        model_path, args.env, output, algo=args.algo, n_episodes=args.n_episodes, env_kwargs=env_kwargs,
        scale=args.scale, fps=args.fps, seed=args.seed, vae_path=vae_path,
    )
    metrics = ", ".join(
        f"{k} {np.mean([e[k] for e in result['episodes']]):.4f}" for k in result["episodes"][0] if k != "length"
    )
    print(f"wrote {result['n_frames']} frames of {len(result['episodes'])} episodes to {result['path']} ({result['kind']})")
    if metrics:
        print(f"final metrics (mean over episodes): {metrics}")


def cmd_oracle(argv: list[str]) -> None:
    from sb3_skewfit.oracle import main as oracle_main

    oracle_main(argv)


def cmd_plot(argv: list[str]) -> None:
    from sb3_skewfit.plotting import main as plot_main

    plot_main(argv)


def cmd_sweep(argv: list[str]) -> None:
    from sb3_skewfit.sweep import main as sweep_main

    sweep_main(argv)


COMMANDS = {
    "train": cmd_train,
    "sweep": cmd_sweep,
    "enjoy": cmd_enjoy,
    "record-video": cmd_record_video,
    "oracle": cmd_oracle,
    "plot": cmd_plot,
}


def _plain(text: str | None) -> str:
    """A docstring without its reStructuredText markup, for --help."""
    text = re.sub(r":\w+:`~?(?:[\w.]+\.)?(\w+)`", r"\1", text or "")
    return text.replace("``", "")


def main(argv: list[str] | None = None) -> None:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(f"usage: sb3_skewfit {{{','.join(COMMANDS)}}} ... | --version\n\n{_plain(__doc__)}")
        sys.exit(0 if argv else 2)
    if argv[0] == "--version":
        from sb3_skewfit.version import __version__

        print(f"sb3_skewfit {__version__}")
        sys.exit(0)
    command, rest = argv[0], argv[1:]
    if command not in COMMANDS:
        print(f"sb3_skewfit: error: unknown command {command!r}: use one of {sorted(COMMANDS)}", file=sys.stderr)
        sys.exit(2)
    try:
        COMMANDS[command](rest)
    except KeyboardInterrupt:
        print(f"sb3_skewfit {command}: interrupted", file=sys.stderr)
        sys.exit(130)
    except CLIError as e:
        print(f"sb3_skewfit {command}: error: {e}", file=sys.stderr)
        sys.exit(2)
    except (ValueError, FileNotFoundError, TypeError, KeyError, NameError, SyntaxError, AttributeError, ImportError) as e:
        # NameError / SyntaxError: a -params or config value that is not Python (learning_starts:abc);
        # AttributeError / ImportError: a config naming a class that does not exist.
        if os.environ.get("SB3_SKEWFIT_DEBUG"):
            raise
        message = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        if isinstance(e, (NameError, SyntaxError)):
            message += (" (in a -params or config value: a misspelt class name, or a string without quotes;"
                        " values are Python expressions: numbers, 'quoted strings', dict(...))")
        elif isinstance(e, (AttributeError, ImportError)):
            message += " (check the class and module names in the config and -params)"
        print(f"sb3_skewfit {command}: error: {message} (set SB3_SKEWFIT_DEBUG=1 for the traceback)", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
