"""Resuming a pixel run from a checkpoint restores the buffer, the VAE, its optimizer and the schedule."""

import copy
import hashlib
import os
import sys

import numpy as np
import pytest
import torch as th
from cli_helpers import run_cli as _run_cli
from cli_helpers import tiny_pixel_args
from stable_baselines3.common.save_util import load_from_pkl

from sb3_skewfit.callbacks import VAETrainingCallback
from sb3_skewfit.vae import load_vae, save_vae
from sb3_skewfit.zoo import cli

ENV_ID = "SkewFit/VisualDoor-v0"
TINY = [
    "--eval-freq",
    "-1",
    "--verbose",
    "0",
    *tiny_pixel_args("[dict(until=100, every=100, batches=3, skew=False), dict(until=None, every=100, batches=3)]"),
]


def run_cli(args, cwd):
    return _run_cli(args, cwd, isolated_cache=True)


def digest(path):
    return hashlib.sha256(open(path, "rb").read()).hexdigest()


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("resume")
    result = run_cli(
        [
            "train",
            "--env",
            ENV_ID,
            "-n",
            "400",
            "-f",
            "logs",
            "--save-freq",
            "200",
            "--save-replay-buffer",
            "--seed",
            "1",
            *TINY,
        ],
        tmp,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    run_dir = tmp / "logs" / "sac" / "SkewFit-VisualDoor-v0_1"
    for name in ("rl_model_200_steps.zip", "rl_model_200_steps_vae.pt", "rl_model_replay_buffer_200_steps.pkl", "vae.pt"):
        assert (run_dir / name).is_file(), sorted(os.listdir(run_dir))
    return tmp, run_dir


def test_resume_restores_buffer_vae_optimizer_and_schedule(trained, monkeypatch):
    tmp, run_dir = trained
    saved_buffer = load_from_pkl(str(run_dir / "rl_model_replay_buffer_200_steps.pkl"))
    saved_vae, saved_ckpt = load_vae(run_dir / "rl_model_200_steps_vae.pt")
    extra = saved_ckpt["extra"]
    assert extra["n_trainings"] >= 1 and extra["num_timesteps"] == 200
    seen = {}
    original = VAETrainingCallback._on_training_start

    def snapshot(self):
        buf = self.buffer
        seen.update(
            frames=buf.frames.next_frames.copy(),
            latents=buf.next_observations["observation"].copy(),
            log_density=buf.log_density.copy(),
            pos=buf.pos,
            skew_active=buf.skew_active,
            vae={k: v.clone() for k, v in self.vae.state_dict().items()},
            optimizer=copy.deepcopy(self.optimizer.state_dict()),
            last_train_step=self.last_train_step,
            n_trainings=self.n_trainings,
            num_timesteps=self.model.num_timesteps,
            encoder_is_env_vae=self.vae is self.latent_env.vae,
        )
        original(self)

    monkeypatch.setattr(VAETrainingCallback, "_on_training_start", snapshot)
    monkeypatch.chdir(tmp)
    monkeypatch.setenv("SB3_SKEWFIT_CACHE", str(tmp / "cache"))
    monkeypatch.setattr(sys, "argv", sys.argv[:1])
    cli.main(
        [
            "train",
            "--env",
            ENV_ID,
            "-n",
            "200",
            "-f",
            "logs",
            "--save-freq",
            "100",
            "-i",
            str(run_dir / "rl_model_200_steps.zip"),
            *TINY,
        ]
    )

    # The replay buffer of the checkpoint (not the run's final one): frames, latents, priorities.
    np.testing.assert_array_equal(seen["frames"], saved_buffer.frames.next_frames)
    np.testing.assert_array_equal(seen["latents"], saved_buffer.next_observations["observation"])
    np.testing.assert_array_equal(seen["log_density"], saved_buffer.log_density)
    assert np.isfinite(seen["log_density"]).any() and seen["skew_active"] == saved_buffer.skew_active
    assert seen["pos"] == saved_buffer.pos
    # The VAE, its Adam state and the schedule position.
    assert seen["encoder_is_env_vae"]
    for k, v in saved_vae.state_dict().items():
        th.testing.assert_close(seen["vae"][k], v)
    opt_saved, opt_seen = saved_ckpt["optimizer"], seen["optimizer"]
    assert opt_seen["state"].keys() == opt_saved["state"].keys()
    for i in opt_saved["state"]:
        for key in ("step", "exp_avg", "exp_avg_sq"):
            th.testing.assert_close(th.as_tensor(opt_seen["state"][i][key]), th.as_tensor(opt_saved["state"][i][key]))
    assert seen["last_train_step"] == extra["last_train_step"] and seen["n_trainings"] == extra["n_trainings"]
    assert seen["num_timesteps"] == 200  # the step count continues, so the schedule does
    resumed = tmp / "logs" / "sac" / "SkewFit-VisualDoor-v0_2"
    # Checkpoint names continue the step count.
    assert (resumed / "rl_model_300_steps.zip").is_file() and (resumed / "rl_model_400_steps_vae.pt").is_file()
    _, final = load_vae(resumed / "vae.pt")
    assert final["extra"]["num_timesteps"] == 400
    assert final["extra"]["n_trainings"] == extra["n_trainings"] + 2  # trainings at 201 and 301 steps


def test_corrupt_vae_checkpoint_is_one_line_and_leaves_files(trained, tmp_path):
    _, run_dir = trained
    bad_dir = tmp_path / "bad"
    bad_dir.mkdir()
    model = bad_dir / "rl_model_200_steps.zip"
    model.write_bytes((run_dir / "rl_model_200_steps.zip").read_bytes())
    corrupt = bad_dir / "rl_model_200_steps_vae.pt"
    corrupt.write_bytes((run_dir / "rl_model_200_steps_vae.pt").read_bytes()[:500])  # truncated
    before = {p: digest(p) for p in (model, corrupt, run_dir / "vae.pt")}
    result = run_cli(["train", "--env", ENV_ID, "-n", "100", "-f", "logs", "-i", str(model), *TINY], tmp_path)
    assert result.returncode == 2, result.stderr[-3000:]
    errors = [line for line in result.stderr.splitlines() if "error" in line]
    assert len(errors) == 1 and "corrupt or truncated" in errors[0] and "Traceback" not in result.stderr
    assert {p: digest(p) for p in before} == before


def test_failed_vae_save_keeps_the_previous_checkpoint(trained, tmp_path, monkeypatch):
    _, run_dir = trained
    path = tmp_path / "vae.pt"
    path.write_bytes((run_dir / "vae.pt").read_bytes())
    good = digest(path)
    vae, _ = load_vae(path)

    def failing_save(obj, f, *a, **kw):
        f.write(b"partial")
        raise OSError("disk full")

    monkeypatch.setattr(th, "save", failing_save)
    with pytest.raises(OSError, match="disk full"):
        save_vae(path, vae)
    assert digest(path) == good and sorted(os.listdir(tmp_path)) == ["vae.pt"]


def test_a_resumed_run_keeps_the_grid_of_its_evaluations_and_saves(tmp_path):
    """13 steps, then 12 more with reset_num_timesteps=False: saves and evaluations every 5 steps
    fall at 15, 20, 25 (the fresh run's grid), not at 18 and 23 (counted from the resume)."""
    import gymnasium as gym
    from stable_baselines3 import SAC

    from sb3_skewfit.callbacks import GoalEvalCallback
    from sb3_skewfit.callbacks.checkpoint_sets import SetCheckpointCallback

    model = SAC("MlpPolicy", "Pendulum-v1", learning_starts=1000, seed=0, policy_kwargs=dict(net_arch=[8]))
    model.learn(13)
    saves = SetCheckpointCallback(save_freq=5, save_path=str(tmp_path))
    evals = GoalEvalCallback(
        gym.make("Pendulum-v1", max_episode_steps=3),
        eval_freq=5,
        n_eval_episodes=1,
        log_path=str(tmp_path / "eval"),
        verbose=0,
    )
    model.learn(12, reset_num_timesteps=False, callback=[saves, evals])
    assert model.num_timesteps == 25
    assert list(evals.evaluations_timesteps) == [15, 20, 25]
    steps = sorted(int(f.split("_")[2]) for f in os.listdir(tmp_path) if f.endswith("_steps.zip"))
    assert steps == [15, 20, 25]
