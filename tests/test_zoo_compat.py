"""One test per reach into rl_zoo3 (sb3_skewfit.zoo._zoo_compat), each failing if the installed rl_zoo3
stops behaving the way that reach relies on; and the resolved configs plain rl_zoo3 trains from."""

import os
import subprocess
import sys
import types
from typing import ClassVar

import numpy as np
import pytest

from sb3_skewfit.zoo import _zoo_compat
from sb3_skewfit.zoo.config import CLIError, config_dir, load_config, resolve_entry, split_dotted_params


def test_params_values_can_name_the_package():
    from rl_zoo3.utils import StoreDict

    from sb3_skewfit.buffers import SkewFitReplayBuffer

    _zoo_compat.name_package_in_params()
    parsed = types.SimpleNamespace()
    value = "replay_buffer_class:sb3_skewfit.buffers.SkewFitReplayBuffer"
    StoreDict(option_strings=[], dest="hyperparams")(None, parsed, [value])
    assert parsed.hyperparams == {"replay_buffer_class": SkewFitReplayBuffer}


def test_run_train_builds_the_given_experiment_manager_from_argv():
    import rl_zoo3.train

    class Built(Exception):
        pass

    class Manager:
        def __init__(self, args, *rest, **kwargs):
            raise Built(args)

    before = rl_zoo3.train.ExperimentManager, sys.argv
    with pytest.raises(Built) as built:
        _zoo_compat.run_train(Manager, ["x", "--algo", "td3", "--env", "SkewFit/FourRooms-v0", "-n", "7"])
    args = built.value.args[0]
    assert (args.algo, args.env, args.n_timesteps) == ("td3", "SkewFit/FourRooms-v0", 7)
    assert (rl_zoo3.train.ExperimentManager, sys.argv) == before  # restored


def test_zoo_learn_resets_the_step_count_unless_continued():
    from rl_zoo3.exp_manager import ExperimentManager

    class Model:
        calls: ClassVar[list] = []
        env = types.SimpleNamespace(close=lambda: None)

        def learn(self, total_timesteps, **kwargs):
            self.calls.append(kwargs)

    manager = types.SimpleNamespace(log_interval=-1, callbacks=[], algo="sac", n_envs=1, n_timesteps=5)
    model = Model()
    ExperimentManager.learn(manager, model)  # type: ignore[arg-type]
    # rl_zoo3 does not pass reset_num_timesteps (the reason for the reach); if it starts to, drop it.
    assert "reset_num_timesteps" not in Model.calls[-1]
    with _zoo_compat.continued_num_timesteps(model):
        ExperimentManager.learn(manager, model)  # type: ignore[arg-type]
    assert Model.calls[-1]["reset_num_timesteps"] is False
    assert "learn" in Model.__dict__ and Model.learn.__name__ == "learn"
    ExperimentManager.learn(manager, model)  # type: ignore[arg-type]
    assert "reset_num_timesteps" not in Model.calls[-1]  # the class is as it was


def test_enjoy_looks_up_the_three_hooked_functions_at_call_time():
    import rl_zoo3.enjoy

    names = {"get_saved_hyperparams", "get_model_path", "create_test_env"}
    assert names <= set(rl_zoo3.enjoy.enjoy.__code__.co_names)  # module globals, read when enjoy() runs
    assert all(callable(getattr(rl_zoo3.enjoy, name)) for name in names)
    before = {name: getattr(rl_zoo3.enjoy, name) for name in names}
    seen = []
    with pytest.raises(SystemExit):  # argparse: --algo nothing
        _zoo_compat.run_enjoy(["x", "--algo", "nothing"], seen.append, seen.append, seen.append)
    assert {name: getattr(rl_zoo3.enjoy, name) for name in names} == before and seen == []


def test_enjoy_passes_the_env_to_load_only_for_her_named_configs():
    """Why enjoy's saved hyperparameters name our buffers "HerReplayBuffer" (cli.cmd_enjoy)."""
    import inspect

    import rl_zoo3.enjoy

    assert '"HerReplayBuffer"' in inspect.getsource(rl_zoo3.enjoy.enjoy)


# ------------------------------------------------------------------ resolved configs
def _exec_resolved(text: str) -> dict:
    namespace: dict = {}
    exec(text, namespace)  # what rl_zoo3 does with a python -conf file
    return namespace["hyperparams"]


@pytest.mark.parametrize("algo", ["sac", "td3", "tqc"])
def test_every_bundled_entry_resolves_to_the_same_hyperparameters(algo):
    import sb3_skewfit.policies
    from sb3_skewfit.buffers import LatentSkewFitReplayBuffer, SkewFitReplayBuffer

    entries = load_config(os.path.join(config_dir(), f"{algo}.yml"))
    names = {"SkewFitReplayBuffer": SkewFitReplayBuffer, "LatentSkewFitReplayBuffer": LatentSkewFitReplayBuffer}
    for key, entry in entries.items():
        env_id, _, variant = key.partition("#")
        resolved = resolve_entry(os.path.join(config_dir(), f"{algo}.yml"), env_id, variant or None, algo=algo)
        (hyperparams,) = _exec_resolved(resolved.python_source()).values()
        expected = {k: v for k, v in entry.items() if k != "eval_env_kwargs"}
        assert set(hyperparams) == set(expected), key
        for name, value in expected.items():
            if name == "replay_buffer_class":
                from stable_baselines3 import HerReplayBuffer

                assert hyperparams[name] is {**names, "HerReplayBuffer": HerReplayBuffer}[value], key
            elif name == "policy_kwargs" and isinstance(value, str):
                assert hyperparams[name] == eval(value, {"sb3_skewfit": sb3_skewfit}), key
            else:
                assert hyperparams[name] == value, (key, name)
        assert resolved.eval_env_kwargs == entry.get("eval_env_kwargs", {})


def test_resolution_applies_dotted_params_and_checks_values(tmp_path):
    plain, dotted = split_dotted_params(["learning_starts:100", "replay_buffer_kwargs.alpha:-0.25"])
    assert plain == ["learning_starts:100"] and dotted == {"replay_buffer_kwargs.alpha": -0.25}
    sac = os.path.join(config_dir(), "sac.yml")
    resolved = resolve_entry(sac, "SkewFit/FourRooms-v0", "mle", dotted, algo="sac")
    (hyperparams,) = _exec_resolved(resolved.python_source()).values()
    assert hyperparams["replay_buffer_kwargs"]["alpha"] == -0.25
    assert resolved.eval_env_kwargs_args() == ["reward_type:'sparse'"]
    assert resolved.eval_env_kwargs_args({"reward_type": "dense"}) == ["reward_type:'dense'"]
    door = resolve_entry(sac, "SkewFit/VisualDoor-v0", None, algo="sac")
    assert "eval_goals:True" in door.eval_env_kwargs_args() and "eval_goals" not in door.hyperparams
    # The same entry and overrides give one file; other overrides another.
    assert resolved.write(str(tmp_path)) == resolved.write(str(tmp_path))
    assert door.write(str(tmp_path)) != resolved.write(str(tmp_path)) and len(os.listdir(tmp_path)) == 2
    message = r"no --variant 'nope' for SkewFit/FourRooms-v0 in .*sac\.yml: variants are \[.*'her', 'mle'\]"
    with pytest.raises(CLIError, match=message):
        resolve_entry(sac, "SkewFit/FourRooms-v0", "nope")
    (tmp_path / "bad.yml").write_text("E: {n_timesteps: 1, policy_kwargs: 'dict(net_arch=[1,'}\n")
    with pytest.raises(CLIError, match=r"policy_kwargs of E in .*bad\.yml is not a Python expression"):
        resolve_entry(str(tmp_path / "bad.yml"), "E", None).python_source()
    (tmp_path / "kw.yml").write_text("E: {n_timesteps: 1, env_kwargs: 'dict(a=1)'}\n")
    with pytest.raises(CLIError, match=r"env_kwargs of E in .*kw\.yml must be a mapping"):
        resolve_entry(str(tmp_path / "kw.yml"), "E", None)


def test_plain_rl_zoo3_trains_from_a_resolved_config(tmp_path):
    sac = os.path.join(config_dir(), "sac.yml")
    resolved = resolve_entry(sac, "SkewFit/FourRooms-v0", "mle", {"replay_buffer_kwargs.alpha": -0.5}, algo="sac")
    path = resolved.write(str(tmp_path / "configs"))
    command = [
        *("-m", "rl_zoo3.train", "--algo", "sac", "--env", "SkewFit/FourRooms-v0", "--gym-packages", "sb3_skewfit"),
        *("-conf", path, "-n", "200", "-f", "logs", "--num-threads", "1", "--eval-freq", "-1", "--save-replay-buffer"),
        *("-params", "policy_kwargs:dict(net_arch=[32, 32])", "learning_starts:100", "batch_size:64"),
        "callback:[{'sb3_skewfit.callbacks.VAETrainingCallback': dict(schedule=[dict(until=None, every=100, batches=5)], "
        "vae_kwargs=dict(hidden_sizes=[32, 32]), entropy_samples=200)}]",
    ]
    env = dict(os.environ, PYTHONWARNINGS="ignore")
    result = subprocess.run([sys.executable, *command], cwd=tmp_path, capture_output=True, text=True, timeout=300, env=env)
    assert result.returncode == 0, result.stderr[-3000:]
    run_dir = tmp_path / "logs" / "sac" / "SkewFit-FourRooms-v0_1"
    assert (run_dir / "SkewFit-FourRooms-v0.zip").is_file()
    from stable_baselines3.common.save_util import load_from_pkl

    from sb3_skewfit.buffers import SkewFitReplayBuffer

    buffer = load_from_pkl(str(run_dir / "replay_buffer.pkl"))
    assert type(buffer) is SkewFitReplayBuffer and buffer.alpha == -0.5
    # The VAE callback trained the density model and refreshed the buffer's log densities.
    assert np.isfinite(buffer.log_density[: buffer.pos]).any()


# ------------------------------------------------------------------ run folders and the final save
def _manager(log_folder, uuid_str=""):
    import argparse

    from rl_zoo3.exp_manager import ExperimentManager

    import sb3_skewfit.envs  # noqa: F401  (registers the env id)

    return ExperimentManager(argparse.Namespace(), "sac", "SkewFit/FourRooms-v0", str(log_folder), uuid_str=uuid_str)


def test_rl_zoo3_names_the_run_folder_early_and_creates_it_late(tmp_path):
    """What claim_run_folder relies on: the name is picked in __init__, nothing is created there, and
    setup_experiment creates the folder (create_log_folder) before anything uses it."""
    import inspect

    from rl_zoo3.exp_manager import ExperimentManager

    (tmp_path / "sac" / "SkewFit-FourRooms-v0_4").mkdir(parents=True)
    manager = _manager(tmp_path)
    assert manager.save_path == os.path.join(f"{tmp_path}/sac/", "SkewFit-FourRooms-v0_5")
    assert manager.params_path == f"{manager.save_path}/SkewFit-FourRooms-v0"
    assert sorted(os.listdir(tmp_path / "sac")) == ["SkewFit-FourRooms-v0_4"]  # nothing created yet
    assert _manager(tmp_path, "_abc").save_path.endswith("SkewFit-FourRooms-v0_5_abc")
    source = inspect.getsource(ExperimentManager.setup_experiment)
    assert source.index("self.create_log_folder()") < source.index("self.create_callbacks()")
    assert source.index("self.create_log_folder()") < source.index("self.create_envs(")
    assert "makedirs(self.params_path, exist_ok=True)" in inspect.getsource(ExperimentManager.create_log_folder)


def _claim_after(barrier, log_folder, queue):
    manager = _manager(log_folder)  # every process picks its number before any creates a folder
    barrier.wait()
    _zoo_compat.claim_run_folder(manager)
    queue.put((manager.save_path, manager.params_path, os.path.isdir(manager.params_path)))


def test_runs_started_together_get_their_own_folders(tmp_path):
    import multiprocessing

    n = 6
    context = multiprocessing.get_context("fork")
    barrier, queue = context.Barrier(n), context.Queue()
    workers = [context.Process(target=_claim_after, args=(barrier, tmp_path, queue)) for _ in range(n)]
    for worker in workers:
        worker.start()
    claimed = [queue.get(timeout=60) for _ in workers]
    for worker in workers:
        worker.join(timeout=60)
    assert all(worker.exitcode == 0 for worker in workers)
    folders = sorted(os.path.basename(save_path) for save_path, _, _ in claimed)
    assert folders == sorted(f"SkewFit-FourRooms-v0_{i}" for i in range(1, n + 1))
    assert all(params == f"{save}/SkewFit-FourRooms-v0" and made for save, params, made in claimed)
    # The same with a uuid suffix and a folder of another number in the way.
    manager = _manager(tmp_path, "_x")
    (tmp_path / "sac" / "SkewFit-FourRooms-v0_7_x").mkdir()
    _zoo_compat.claim_run_folder(manager)
    assert manager.save_path.endswith("SkewFit-FourRooms-v0_8_x") and os.path.isdir(manager.params_path)


def test_final_save_writes_are_the_files_rl_zoo3_saves(tmp_path):
    """final_save_writes lists, in order, exactly what ExperimentManager.save_trained_model writes."""
    from rl_zoo3.exp_manager import ExperimentManager

    written: list[str] = []

    class VecNormalize:
        def save(self, path):
            written.append(str(path))

    class Model:
        def save(self, path):
            written.append(str(path) if str(path).endswith(".zip") else f"{path}.zip")  # SB3 adds .zip

        def save_replay_buffer(self, path):
            written.append(str(path))

        def get_vec_normalize_env(self):
            return VecNormalize()

    manager = types.SimpleNamespace(
        save_path=str(tmp_path / "run_1"),
        params_path=str(tmp_path / "run_1" / "Env-v0"),
        env_name="Env-v0",
        save_replay_buffer=True,
        normalize=True,
    )
    ExperimentManager.save_trained_model(manager, Model())  # type: ignore[arg-type]
    ours = _zoo_compat.final_save_writes(manager, Model())
    assert sorted(os.path.normpath(p) for _, p, _ in ours) == sorted(os.path.normpath(p) for p in written)
    assert [key for key, _, _ in ours] == ["replay_buffer", "vecnormalize", "model"]
    manager.save_replay_buffer = manager.normalize = False
    assert [key for key, _, _ in _zoo_compat.final_save_writes(manager, Model())] == ["model"]


def test_rl_zoo3_creates_the_callbacks_that_create_zoo_callbacks_follows():
    """What create_zoo_callbacks relies on: create_callbacks builds these four callbacks and no
    other, with the arguments it passes on."""
    import inspect
    import re

    from rl_zoo3.exp_manager import ExperimentManager

    source = inspect.getsource(ExperimentManager.create_callbacks)
    assert sorted(set(re.findall(r"(\w+Callback)\(", source))) == [
        "CheckpointCallback",
        "EvalCallback",
        "ProgressBarCallback",
        "SaveVecNormalizeCallback",
    ]
    for text in (
        "self.save_freq = max(self.save_freq // self.n_envs, 1)",
        "self.eval_freq = max(self.eval_freq // self.n_envs, 1)",
        "self.eval_freq > 0 and not self.optimize_hyperparameters",
        'name_prefix="rl_model"',
        "self.create_envs(self.n_eval_envs, eval_env=True)",
        "deterministic=self.deterministic_eval",
    ):
        assert text in source, text
