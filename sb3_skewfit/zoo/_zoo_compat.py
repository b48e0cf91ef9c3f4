"""Where ``sb3_skewfit`` reaches into rl_zoo3 beyond its documented use.

rl_zoo3 is used as a command line (``train``, ``enjoy``) with ordinary configs (see
:mod:`sb3_skewfit.zoo.config`) and extended by subclassing its ``ExperimentManager``
(:mod:`sb3_skewfit.zoo.exp_manager`). What is left is here, one function per reach: each relies on a
detail of rl_zoo3's code, named in its docstring, and ``tests/test_zoo_compat.py`` checks each
detail against the installed rl_zoo3, so that a release that changes one fails a test instead of
a training run. setup.cfg bounds rl_zoo3 to the versions checked.
"""

from __future__ import annotations

import os
import re
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any


def name_package_in_params() -> None:
    """Let ``-params`` values name the package's classes (``replay_buffer_class:sb3_skewfit.buffers.
    SkewFitReplayBuffer``): rl_zoo3's ``StoreDict`` evaluates them in ``rl_zoo3.utils``' globals."""
    import rl_zoo3.utils

    import sb3_skewfit

    rl_zoo3.utils.sb3_skewfit = sb3_skewfit  # type: ignore[attr-defined]


def run_train(manager_class: Callable[..., Any], argv: list[str]) -> None:
    """``rl_zoo3.train.train()`` on ``argv`` with ``manager_class`` as its ExperimentManager (a
    subclass, or a :func:`functools.partial` of one binding its own options).

    ``train()`` takes no arguments: it parses ``sys.argv`` and builds the ``ExperimentManager``
    that its module imported, with ``ExperimentManager``'s arguments. Both are set for the call and
    restored after it.
    """
    import rl_zoo3.train

    saved = rl_zoo3.train.ExperimentManager, sys.argv
    rl_zoo3.train.ExperimentManager = manager_class  # type: ignore[misc,assignment]
    sys.argv = list(argv)
    try:
        rl_zoo3.train.train()
    finally:
        rl_zoo3.train.ExperimentManager, sys.argv = saved  # type: ignore[misc]


def claim_run_folder(manager: Any) -> None:
    """Create the run folder ``manager.save_path`` exclusively (then ``manager.params_path`` in it),
    taking the next free run number if another run took this one.

    ``ExperimentManager.__init__`` names the folder ``<log_path>/<env_name>_<N><uuid_str>``, N one
    more than ``get_latest_run_id``, and ``create_log_folder`` makes it later with
    ``os.makedirs(params_path, exist_ok=True)``: two runs started together could take the same N.
    Nothing reads ``save_path`` / ``params_path`` before ``create_log_folder``, so both are
    updated here. ``os.mkdir`` fails if the folder exists: the folder is this run's alone.
    """
    from rl_zoo3.utils import get_latest_run_id

    env_name = str(manager.env_name)
    match = re.fullmatch(rf"{re.escape(env_name)}_(\d+)(.*)", os.path.basename(manager.save_path))
    if match is None:  # a save_path not of rl_zoo3's form: as rl_zoo3 makes it
        os.makedirs(manager.params_path, exist_ok=True)
        return
    number, suffix = int(match.group(1)), match.group(2)
    os.makedirs(manager.log_path, exist_ok=True)
    while True:
        try:
            os.mkdir(manager.save_path)
            break
        except FileExistsError:
            number = max(number + 1, get_latest_run_id(manager.log_path, manager.env_name) + 1)
            manager.save_path = os.path.join(manager.log_path, f"{env_name}_{number}{suffix}")
            manager.params_path = f"{manager.save_path}/{env_name}"
    os.makedirs(manager.params_path, exist_ok=True)


def final_save_writes(manager: Any, model: Any) -> list[tuple[str, str, Callable[[str], Any]]]:
    """The files ``ExperimentManager.save_trained_model`` writes, as ``(key, path, write)`` for
    :func:`sb3_skewfit.checkpoint_files.write_set`, the model last.

    rl_zoo3 writes ``<save_path>/<env_name>.zip`` (``model.save``), with ``save_replay_buffer``
    ``<save_path>/replay_buffer.pkl`` (``model.save_replay_buffer``) and with ``normalize``
    ``<params_path>/vecnormalize.pkl`` (the model's VecNormalize), each in place.
    """
    writes: list[tuple[str, str, Callable[[str], Any]]] = []
    if hasattr(model, "save_replay_buffer") and manager.save_replay_buffer:
        writes.append(("replay_buffer", os.path.join(manager.save_path, "replay_buffer.pkl"), model.save_replay_buffer))
    if manager.normalize:
        vec_normalize = model.get_vec_normalize_env()
        assert vec_normalize is not None
        writes.append(("vecnormalize", os.path.join(manager.params_path, "vecnormalize.pkl"), vec_normalize.save))
    writes.append(("model", os.path.join(manager.save_path, f"{manager.env_name}.zip"), model.save))
    return writes


def create_zoo_callbacks(manager: Any, checkpoint_callback: Callable[..., Any], eval_callback: Callable[..., Any]) -> None:
    """``ExperimentManager.create_callbacks`` with ``checkpoint_callback`` and ``eval_callback``
    built where it builds SB3's ``CheckpointCallback`` and ``EvalCallback``, with the same arguments.

    rl_zoo3 appends to ``manager.callbacks`` (the config's callbacks) a ``ProgressBarCallback``
    (``show_progress``), a ``CheckpointCallback`` every ``save_freq // n_envs`` steps and an
    ``EvalCallback`` every ``eval_freq // n_envs`` steps on ``create_envs(n_eval_envs,
    eval_env=True)``, saving VecNormalize with each new best (``SaveVecNormalizeCallback``); it has
    no hook for the two classes, so the method is followed here.
    """
    from rl_zoo3.callbacks import SaveVecNormalizeCallback
    from stable_baselines3.common.callbacks import ProgressBarCallback

    if manager.show_progress:
        manager.callbacks.append(ProgressBarCallback())
    if manager.save_freq > 0:
        # Account for the number of parallel environments
        manager.save_freq = max(manager.save_freq // manager.n_envs, 1)
        manager.callbacks.append(
            checkpoint_callback(save_freq=manager.save_freq, save_path=manager.save_path, name_prefix="rl_model", verbose=1)
        )
    if manager.eval_freq > 0 and not manager.optimize_hyperparameters:
        manager.eval_freq = max(manager.eval_freq // manager.n_envs, 1)
        if manager.verbose > 0:
            print("Creating test environment")
        save_vec_normalize = SaveVecNormalizeCallback(save_freq=1, save_path=manager.params_path)
        manager.callbacks.append(
            eval_callback(
                manager.create_envs(manager.n_eval_envs, eval_env=True),
                callback_on_new_best=save_vec_normalize,
                best_model_save_path=manager.save_path,
                n_eval_episodes=manager.n_eval_episodes,
                log_path=manager.save_path,
                eval_freq=manager.eval_freq,
                deterministic=manager.deterministic_eval,
            )
        )


@contextmanager
def continued_num_timesteps(model: Any) -> Iterator[None]:
    """Within the block, ``model.learn(...)`` keeps the model's step count (``reset_num_timesteps=False``).

    ``ExperimentManager.learn`` calls ``model.learn(self.n_timesteps, **kwargs)`` without
    ``reset_num_timesteps``, so a resumed run would count its steps from 0 again. The method is set
    on the class for the block: an instance attribute would be saved in checkpoints.
    """
    cls = type(model)
    own, original = cls.__dict__.get("learn"), cls.learn

    def learn(self_, *args, **kwargs):
        return original(self_, *args, **{**kwargs, "reset_num_timesteps": False})

    cls.learn = learn
    try:
        yield
    finally:
        if own is None:
            del cls.learn
        else:
            cls.learn = own


def run_enjoy(
    argv: list[str],
    fix_hyperparams: Callable[[dict[str, Any]], dict[str, Any]],
    on_model_path: Callable[[str], None],
    on_test_env: Callable[[Any], Any],
) -> None:
    """``rl_zoo3.enjoy.enjoy()`` on ``argv``, with three hooks into the module functions it calls.

    - ``fix_hyperparams``: the saved hyperparameters, as ``get_saved_hyperparams`` returns them.
    - ``on_model_path``: the model file that ``get_model_path`` found.
    - ``on_test_env``: the env that ``create_test_env`` made; its return value is used instead.
      The env is seeded with :func:`sb3_skewfit.seeding.evaluation_seed` of ``--seed``.

    ``enjoy()`` looks the three up in its module's globals at call time and parses ``sys.argv``.
    All of them are restored after the call.
    """
    import rl_zoo3.enjoy as enjoy_module

    from sb3_skewfit.seeding import evaluation_seed

    names = ("get_saved_hyperparams", "get_model_path", "create_test_env")
    saved = {name: getattr(enjoy_module, name) for name in names}
    saved_argv = sys.argv

    def get_saved_hyperparams(*args, **kwargs):
        hyperparams, stats_path = saved["get_saved_hyperparams"](*args, **kwargs)
        return fix_hyperparams(hyperparams), stats_path

    def get_model_path(*args, **kwargs):
        found = saved["get_model_path"](*args, **kwargs)
        on_model_path(found[1])
        return found

    def create_test_env(*args, **kwargs):
        # Goals from the evaluation stream of --seed, never the training episodes' goals of that seed.
        kwargs["seed"] = evaluation_seed(kwargs.get("seed"))
        return on_test_env(saved["create_test_env"](*args, **kwargs))

    enjoy_module.get_saved_hyperparams = get_saved_hyperparams  # type: ignore[assignment]
    enjoy_module.get_model_path = get_model_path  # type: ignore[assignment]
    enjoy_module.create_test_env = create_test_env  # type: ignore[assignment]
    sys.argv = list(argv)
    try:
        enjoy_module.enjoy()
    finally:
        for name, function in saved.items():
            setattr(enjoy_module, name, function)
        sys.argv = saved_argv
