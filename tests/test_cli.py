import json
import os

import numpy as np
import pytest
import yaml
from cli_helpers import run_cli as run

from sb3_skewfit.vae.checkpoint import find_vae_checkpoint
from sb3_skewfit.zoo.config import CLIError, config_dir, load_config

# A tiny network and VAE schedule so a CLI run takes seconds (the bundled values are the paper's).
TINY_SAC = ["-params", "policy_kwargs:dict(net_arch=[32,32])", "learning_starts:100", "batch_size:64"]
FAST = [
    *TINY_SAC,
    "callback:[{'sb3_skewfit.callbacks.VAETrainingCallback': dict(schedule=[dict(until=None, every=100, batches=5)], "
    "vae_kwargs=dict(hidden_sizes=[32, 32]), entropy_samples=200)}]",
]


def test_config_inheritance(tmp_path):
    tqc = load_config(os.path.join(config_dir(), "tqc.yml"))
    sac = load_config(os.path.join(config_dir(), "sac.yml"))
    assert set(tqc) == set(sac)  # every entry and variant
    for key, entry in sac.items():
        assert tqc[key] == {**entry, "top_quantiles_to_drop_per_net": 2}
    td3 = load_config(os.path.join(config_dir(), "td3.yml"))
    assert set(td3) == set(sac)
    for key, entry in sac.items():  # SAC's entropy target dropped, TD3's action noise added
        plain = {k: v for k, v in entry.items() if k != "target_entropy"}
        assert td3[key] == {**plain, "noise_type": "normal", "noise_std": 0.1}
    (tmp_path / "base.yml").write_text("A: {x: 1, y: 2}\nB: {x: 3}\n")
    (tmp_path / "child.yml").write_text("_inherit: base.yml\n_overrides: {y: 5}\nB: {x: 4}\nC: {z: 0}\n")
    assert load_config(str(tmp_path / "child.yml")) == {"A": {"x": 1, "y": 5}, "B": {"x": 4}, "C": {"z": 0}}
    (tmp_path / "drop.yml").write_text("_inherit: base.yml\n_drop: [y]\n_overrides: {z: 6}\n")
    assert load_config(str(tmp_path / "drop.yml")) == {"A": {"x": 1, "z": 6}, "B": {"x": 3, "z": 6}}
    (tmp_path / "bad_drop.yml").write_text("_inherit: base.yml\n_drop: y\n")
    with pytest.raises(CLIError, match=r"_drop in .* must be a list of keys"):
        load_config(str(tmp_path / "bad_drop.yml"))
    (tmp_path / "loop.yml").write_text("_inherit: loop.yml\n")
    with pytest.raises(CLIError, match="inherits from itself"):
        load_config(str(tmp_path / "loop.yml"))
    (tmp_path / "missing.yml").write_text("_inherit: nowhere.yml\n")
    with pytest.raises(CLIError, match=r"cannot read config .*nowhere.yml"):
        load_config(str(tmp_path / "missing.yml"))


@pytest.mark.parametrize(
    "algo, env_id", [("tqc", "SkewFit/FourRooms-v0"), ("sac", "SkewFit/AntGoal-v0"), ("td3", "SkewFit/AntGoal-v0")]
)
def test_tqc_and_ant_entries_train(algo, env_id, tmp_path):
    fast = list(FAST)
    if "Ant" in env_id:  # episodes of 300 steps: the VAE trains once the first one has ended
        fast += ["learning_starts:310", "train_freq:4"]
    result = run(
        [
            "train",
            "--algo",
            algo,
            "--env",
            env_id,
            "-n",
            "320" if "Ant" in env_id else "200",
            "-f",
            "logs",
            "--eval-freq",
            "-1",
            "--final-eval-episodes",
            "1",
            "--verbose",
            "0",
            *fast,
        ],
        tmp_path,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    name = env_id.replace("/", "-")
    run_dir = tmp_path / "logs" / algo / f"{name}_1"
    assert (run_dir / f"{name}.zip").is_file() and (run_dir / "vae.pt").is_file()
    config = (run_dir / name / "config.yml").read_text()
    if algo == "tqc":
        assert "top_quantiles_to_drop_per_net" in config
    else:
        assert "alpha: -2.5" in config and "reward_scale" in config


def test_ant_her_entry_trains_sac_her_on_the_env_goals(tmp_path):
    """Table 4's reference: SAC + HER on the env's goals, no density model."""
    args = ["train", "--algo", "sac", "--env", "SkewFit/AntGoal-v0", "--variant", "her", "-n", "320", "-f", "logs"]
    args += ["--eval-freq", "-1", "--final-eval-episodes", "1", "--verbose", "0", *TINY_SAC, "learning_starts:310"]
    result = run(args, tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    run_dir = tmp_path / "logs" / "sac" / "SkewFit-AntGoal-v0_1"
    assert not (run_dir / "vae.pt").exists()
    config = (run_dir / "SkewFit-AntGoal-v0" / "config.yml").read_text()
    assert "HerReplayBuffer" in config and "reward_scale" in config
    final = json.loads((run_dir / "final_evaluation.json").read_text())
    assert final["n_episodes"] == 1 and len(final["final_xy_distance_values"]) == 1


@pytest.mark.parametrize("variant", [None, "her-metric"])
def test_state_reference_entries_train(variant, tmp_path):
    # The tabletop scenes on their true state: Skew-Fit (MlpVAE over the achieved goals) and SAC + HER.
    args = ["train", "--algo", "sac", "--env", "SkewFit/Pickup-v0", "-n", "200", "-f", "logs", "--eval-freq", "-1"]
    args += ["--final-eval-episodes", "2", "--verbose", "0"]
    args += FAST if variant is None else ["--variant", variant, *TINY_SAC]
    result = run(args, tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    run_dir = tmp_path / "logs" / "sac" / "SkewFit-Pickup-v0_1"
    assert (run_dir / "vae.pt").is_file() == (variant is None)
    assert ("reward_type: metric" in (run_dir / "SkewFit-Pickup-v0" / "config.yml").read_text()) == (variant is not None)
    final = json.loads((run_dir / "final_evaluation.json").read_text())
    assert final["n_episodes"] == 2 and len(final["final_object_distance_values"]) == 2
    assert 0.0 <= final["final_object_distance"] < 0.3


def test_bundled_configs_are_installed():
    for algo in ("sac", "td3"):
        assert os.path.isfile(os.path.join(config_dir(), f"{algo}.yml"))
        entries = load_config(os.path.join(config_dir(), f"{algo}.yml"))  # td3.yml inherits sac.yml's
        assert "SkewFit/FourRooms-v0" in entries and "SkewFit/FourRooms-v0#mle" in entries
        assert entries["SkewFit/FourRooms-v0#mle"]["replay_buffer_kwargs"]["alpha"] == 0.0
    with open(os.path.join(config_dir(), "sac.yml")) as f:
        sac = yaml.safe_load(f)
    # The state pusher: the env id entry keeps the env's reward; #metric changes only the reward and budget.
    metric, default = sac["SkewFit/Pusher-v0#metric"], sac["SkewFit/Pusher-v0"]
    assert default["env_kwargs"] == {"reward_type": "dense"} and metric["env_kwargs"] == {"reward_type": "metric"}
    rest = ("env_kwargs", "n_timesteps")
    assert {k: v for k, v in metric.items() if k not in rest} == {k: v for k, v in default.items() if k not in rest}
    # The state pickup: #alpha-2 changes only the skew (alpha, its cap) and the budget.
    skew, default = sac["SkewFit/Pickup-v0#alpha-2"], sac["SkewFit/Pickup-v0"]
    assert default["replay_buffer_kwargs"]["alpha"] == -1.0 and default["replay_buffer_kwargs"]["max_weight_ratio"] == 10
    changed = {"alpha": -2.0, "max_weight_ratio": 100}
    assert skew["replay_buffer_kwargs"] == {**default["replay_buffer_kwargs"], **changed}
    rest = ("replay_buffer_kwargs", "n_timesteps")
    assert {k: v for k, v in skew.items() if k not in rest} == {k: v for k, v in default.items() if k not in rest}


# Bad input (one line, no traceback): tests/test_cli_errors.py.


def test_train_then_enjoy_and_resume(tmp_path):
    result = run(
        ["train", "--algo", "sac", "-n", "300", "--seed", "1", "-f", "logs", "--save-freq", "200", "--eval-freq", "-1", *FAST],
        tmp_path,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    run_dir = tmp_path / "logs" / "sac" / "SkewFit-FourRooms-v0_1"
    assert (run_dir / "SkewFit-FourRooms-v0.zip").is_file()
    assert (run_dir / "vae.pt").is_file() and (run_dir / "rl_model_200_steps_vae.pt").is_file()
    assert find_vae_checkpoint(str(run_dir / "rl_model_200_steps.zip")) == str(run_dir / "rl_model_200_steps_vae.pt")
    # The trained policy is evaluated on the env's own goals: one line, and the numbers in a file.
    line = [ln for ln in result.stdout.splitlines() if ln.startswith("Final evaluation:")]
    assert line and "100 episodes on the env's goals, success " in line[0] and "final_distance mean" in line[0]
    final = json.loads((run_dir / "final_evaluation.json").read_text())
    assert final["n_episodes"] == 100 and len(final["successes"]) == 100 and final["num_timesteps"] == 300
    assert 0.0 <= final["success_rate"] <= 1.0 and final["final_distance"] > 0
    assert np.mean(final["successes"]) == final["success_rate"]
    # Where each goal was and where its episode ended (2D goals): the picture of what the agent reaches.
    goals, ends = np.array(final["desired_goals"]), np.array(final["final_achieved_goals"])
    assert goals.shape == ends.shape == (100, 2)
    np.testing.assert_allclose(np.linalg.norm(goals - ends, axis=1), final["final_distance_values"], rtol=1e-4, atol=1e-4)

    result = run(["enjoy", "--algo", "sac", "-f", "logs", "--no-render", "-n", "30"], tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]

    # Continue training from the checkpoint: the VAE saved beside it is restored.
    result = run(
        [
            "train",
            "--algo",
            "sac",
            "-n",
            "150",
            "-f",
            "logs",
            "--eval-freq",
            "-1",
            "--verbose",
            "0",
            "-i",
            str(run_dir / "rl_model_200_steps.zip"),
            "--final-eval-episodes",
            "0",
            *FAST,
        ],
        tmp_path,
    )
    assert result.returncode == 0, result.stderr[-3000:]


def test_td3_and_mle_variant(tmp_path):
    result = run(
        [
            "train",
            "--algo",
            "td3",
            "--variant",
            "mle",
            "-n",
            "200",
            "-f",
            "logs",
            "--eval-freq",
            "-1",
            "--final-eval-episodes",
            "0",
            "--verbose",
            "0",
            *FAST,
        ],
        tmp_path,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    config = (tmp_path / "logs" / "td3" / "SkewFit-FourRooms-v0_1" / "SkewFit-FourRooms-v0" / "config.yml").read_text()
    assert "alpha: 0.0" in config


def test_plot_learning_curves(tmp_path):
    import numpy as np

    for method, offset in (("skewfit", 0.0), ("rig", -1.0)):
        for seed in range(2):
            run_dir = tmp_path / method / f"run_{seed}"
            run_dir.mkdir(parents=True)
            np.savez(
                run_dir / "evaluations.npz",
                timesteps=np.array([100, 200, 300]),
                results=np.array([[1.0, 2.0], [2.0, 3.0], [3.0, 4.0]]) + offset + seed,
                ep_lengths=np.ones((3, 2)),
            )
    out = tmp_path / "curves.png"
    result = run(["plot", str(tmp_path / "skewfit"), str(tmp_path / "rig"), "-o", str(out)], tmp_path)
    assert result.returncode == 0, result.stderr
    assert out.stat().st_size > 1000
    # mean over 2 seeds of the final evaluation: ((3 + 4) / 2 + (4 + 5) / 2) / 2 = 4.0
    assert "skewfit: 2 runs, final results 4.0000 at 300 steps" in result.stdout
    result = run(["plot", str(tmp_path / "nothing")], tmp_path)
    assert result.returncode == 2 and "does not exist" in result.stderr


def test_version_and_train_help(tmp_path):
    from sb3_skewfit.version import __version__

    result = run(["--version"], tmp_path, timeout=60)
    assert result.returncode == 0 and result.stdout.strip() == f"sb3_skewfit {__version__}"
    result = run(["train", "--help"], tmp_path, timeout=120)
    assert result.returncode == 0
    for flag in ("--variant NAME", "--final-eval-episodes N", "--no-progress", "rl_zoo3 flags", "--eval-freq"):
        assert flag in result.stdout
    assert "``" not in result.stdout and ":class:" not in result.stdout


def test_sigterm_saves_then_exits_143_and_resume_takes_that_save(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    from sb3_skewfit.checkpoint_files import complete_sets, final_save
    from sb3_skewfit.zoo.resume import resolve_resume

    env = dict(os.environ, PYTHONWARNINGS="ignore")
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "sb3_skewfit.cli",
            "train",
            "-n",
            "200000",
            "-f",
            "logs",
            "--eval-freq",
            "-1",
            "--verbose",
            "0",
            "--final-eval-episodes",
            "0",
            "--no-progress",
            "--save-freq",
            "150",
            *FAST,
        ],
        cwd=tmp_path,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    run_dir = tmp_path / "logs" / "sac" / "SkewFit-FourRooms-v0_1"
    deadline = time.time() + 120
    while not (run_dir / "0.monitor.csv").is_file() or len((run_dir / "0.monitor.csv").read_text().splitlines()) < 12:
        assert time.time() < deadline and proc.poll() is None, proc.communicate()
        time.sleep(0.5)
    proc.send_signal(signal.SIGTERM)
    _, stderr = proc.communicate(timeout=120)
    # Saved, then the exit status of a terminated process, and one line saying where.
    assert proc.returncode == 128 + signal.SIGTERM, stderr[-2000:]
    steps, files = final_save(str(run_dir))
    line = f"sb3_skewfit train: stopped by SIGTERM; saved {steps} steps to logs/sac/SkewFit-FourRooms-v0_1"
    assert stderr.strip().splitlines() == [f"{line} (resume with -i logs/sac/SkewFit-FourRooms-v0_1)"]
    assert files["model"] == str(run_dir / "SkewFit-FourRooms-v0.zip") and files["vae"] == str(run_dir / "vae.pt")
    # The save at the signal is newer than the last checkpoint set: -i RUN_FOLDER takes it, and says so.
    assert steps > complete_sets(str(run_dir))[0][0]
    model, note = resolve_resume(str(run_dir), final=True)
    assert model == files["model"] and note == f"resuming from the final save at {steps} steps ({model})"


def test_dotted_params_set_one_keyword_of_a_dict_entry():
    from sb3_skewfit.zoo.config import apply_dotted_params

    entry = {"replay_buffer_kwargs": "dict(alpha=-1.0, n_importance_samples=10)", "env_kwargs": {"reward_type": "sparse"}}
    out = apply_dotted_params(entry, {"replay_buffer_kwargs.alpha": -0.5, "env_kwargs.n_rooms": 4, "policy_kwargs.x": 1}, "E")
    assert eval(out["replay_buffer_kwargs"]) == {"alpha": -0.5, "n_importance_samples": 10}
    assert out["env_kwargs"] == {"reward_type": "sparse", "n_rooms": 4} and out["policy_kwargs"] == {"x": 1}
    assert entry["env_kwargs"] == {"reward_type": "sparse"}  # the config entry itself is untouched
    with pytest.raises(CLIError, match=r"gamma of E is 0.95, not a dict"):
        apply_dotted_params({"gamma": 0.95}, {"gamma.x": 1}, "E")
    with pytest.raises(CLIError, match="one dot"):
        apply_dotted_params(entry, {"a.b.c": 1}, "E")


def test_dotted_params_reach_the_trained_buffer(tmp_path):
    result = run(
        [
            "train",
            "-n",
            "200",
            "--seed",
            "0",
            "-f",
            "logs",
            "--final-eval-episodes",
            "0",
            "--eval-freq",
            "-1",
            *FAST,
            "replay_buffer_kwargs.alpha:-0.25",
            "--save-replay-buffer",
        ],
        tmp_path,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    from stable_baselines3.common.save_util import load_from_pkl

    buffer = load_from_pkl(str(tmp_path / "logs" / "sac" / "SkewFit-FourRooms-v0_1" / "replay_buffer.pkl"))
    assert buffer.alpha == -0.25 and buffer.n_importance_samples == 10  # the rest of the config's kwargs kept


def test_a_signal_during_the_final_save_waits_for_it():
    import signal

    from sb3_skewfit.zoo.exp_manager import RunRecord, signals_stop_training

    before = signal.getsignal(signal.SIGTERM), signal.getsignal(signal.SIGINT)
    run = RunRecord(save_path="run")
    with signals_stop_training(run):
        run.saving = True
        os.kill(os.getpid(), signal.SIGTERM)  # recorded; the save goes on
        assert run.signal == signal.SIGTERM
        run.saving = False
        os.kill(os.getpid(), signal.SIGINT)  # a second signal: ignored
    assert run.signal == signal.SIGTERM
    run = RunRecord(save_path="run")
    with pytest.raises(KeyboardInterrupt), signals_stop_training(run):
        os.kill(os.getpid(), signal.SIGTERM)  # during training: ends it, as Ctrl-C does
    assert run.signal == signal.SIGTERM
    assert (signal.getsignal(signal.SIGTERM), signal.getsignal(signal.SIGINT)) == before  # restored
