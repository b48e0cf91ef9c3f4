import numpy as np
import pytest
import torch as th
from stable_baselines3 import SAC, HerReplayBuffer
from stable_baselines3.common.env_util import make_vec_env

import sb3_skewfit.envs  # noqa: F401
from sb3_skewfit.buffers import SkewFitReplayBuffer
from sb3_skewfit.callbacks import SCHEDULES, VAETrainingCallback, resolve_schedule
from sb3_skewfit.envs.four_rooms import FourRoomsEnv
from sb3_skewfit.vae import MlpVAE
from sb3_skewfit.vec_env import ExplorationGoalVecEnv
import itertools


def test_presets_follow_the_appendix():
    # App. C.5 schedule 2: MLE every 500 steps x 1000 batches for 5K steps, Skew-Fit every 500 x 200
    # until 50K, then every 1000 x 200.
    # Alg. 2 l. 29-30: the skew phases fine-tune on uniform AND p_skewed data (half of each batch).
    assert resolve_schedule("c5_2") == [
        {"until": 5000, "every": 500, "batches": 1000, "skew": False, "uniform_fraction": 1.0},
        {"until": 50000, "every": 500, "batches": 200, "skew": True, "uniform_fraction": 0.5},
        {"until": None, "every": 1000, "batches": 200, "skew": True, "uniform_fraction": 0.5},
    ]
    assert resolve_schedule("c5_1")[1] == {"until": None, "every": 500, "batches": 200, "skew": True, "uniform_fraction": 0.5}
    assert resolve_schedule("c5_3")[0] == {
        "until": 40000,
        "every": 4000,
        "batches": 1000,
        "skew": False,
        "uniform_fraction": 1.0,
    }
    assert resolve_schedule([{"until": None, "every": 1, "batches": 1, "uniform_fraction": 0}])[0]["uniform_fraction"] == 0.0
    assert SCHEDULES["four_rooms"]["batch_size"] == 256 and SCHEDULES["c5_1"]["batch_size"] == 64
    cb = VAETrainingCallback(schedule="c5_2")
    assert cb.batch_size == 64
    assert cb.phase_at(0)["batches"] == 1000 and cb.phase_at(4999)["skew"] is False
    assert cb.phase_at(5000)["skew"] is True and cb.phase_at(60000)["every"] == 1000


@pytest.mark.parametrize(
    "schedule, match",
    [
        ("c7", "unknown VAE schedule"),
        ([], "at least one phase"),
        ([{"until": None, "every": 0, "batches": 1}], "every"),
        ([{"until": None, "every": 10, "batches": 1}, {"until": None, "every": 1, "batches": 1}], "only the last"),
        ([{"until": 10, "every": 1, "batches": 1}, {"until": 5, "every": 1, "batches": 1}], "increasing"),
        ([{"every": 1, "batches": 1, "often": True}], "unknown keys"),
        ([{"every": 1, "batches": 1, "uniform_fraction": 1.5}], "uniform_fraction"),
        ([{"every": 1, "batches": 1, "uniform_fraction": "half"}], "uniform_fraction"),
    ],
)
def test_bad_schedules(schedule, match):
    with pytest.raises(ValueError, match=match):
        resolve_schedule(schedule)


def test_requires_skewfit_buffer():
    env = FourRoomsEnv()
    model = SAC("MultiInputPolicy", env, replay_buffer_class=HerReplayBuffer, buffer_size=100, learning_starts=10)
    with pytest.raises(TypeError, match="SkewFitReplayBuffer"):
        model.learn(20, callback=VAETrainingCallback())


class _FixedGoals:
    """A goal sampler that always proposes the same goal."""

    def __init__(self, goal):
        self.goal = np.asarray(goal, dtype=np.float32)

    def sample_exploration_goals(self, n, source="skewed"):
        return np.repeat(self.goal[None], n, axis=0)


def test_exploration_goals_replace_env_goals_and_rewards():
    venv = ExplorationGoalVecEnv(make_vec_env("SkewFit/FourRooms-v0", n_envs=2, seed=0), source="skewed")
    obs = venv.reset()
    assert not np.allclose(obs["desired_goal"], [5.0, 5.0])  # no sampler: the env's own goals
    venv.attach(_FixedGoals([5.0, 5.0]))
    obs = venv.reset()
    np.testing.assert_allclose(obs["desired_goal"], [[5.0, 5.0]] * 2)
    seen_done = False
    for _ in range(25):
        obs, rewards, dones, infos = venv.step(np.zeros((2, 2), dtype=np.float32))
        np.testing.assert_allclose(obs["desired_goal"], [[5.0, 5.0]] * 2)
        achieved = obs["achieved_goal"].copy()
        for i in np.flatnonzero(dones):
            seen_done = True
            terminal = infos[i]["terminal_observation"]
            np.testing.assert_allclose(terminal["desired_goal"], [5.0, 5.0])
            achieved[i] = terminal["achieved_goal"]
        np.testing.assert_allclose(rewards, -np.linalg.norm(achieved - 5.0, axis=-1), rtol=1e-5)
    assert seen_done and venv.n_exploration_goals >= 4


def test_success_follows_the_exploration_goal():
    # Goal (3, -8) is in the start room: action (0.3, -0.8) reaches it (noise 0.06 << radius 0.5).
    venv = ExplorationGoalVecEnv(make_vec_env("SkewFit/FourRooms-v0", n_envs=2, seed=0), source="skewed")
    venv.attach(_FixedGoals([-3.0, -8.0]))
    obs = venv.reset()
    env = venv.venv.envs[0].unwrapped
    for _ in range(3):
        obs, _, _, infos = venv.step(np.array([[-0.3, -0.8], [0.9, 0.9]], dtype=np.float32))
        for i, info in enumerate(infos):
            own = env.compute_success(obs["achieved_goal"][i], venv.venv.envs[i].unwrapped._goal, None)
            assert info["is_success"] == float(np.linalg.norm(obs["achieved_goal"][i] - [-3.0, -8.0]) < 0.5)
            assert info["env_goal_is_success"] == own  # the env's verdict on its own goal, renamed
    assert infos[0]["is_success"] == 1.0 and infos[1]["is_success"] == 0.0
    # Without a sampler (evaluation) the env's own is_success passes through untouched.
    plain = ExplorationGoalVecEnv(make_vec_env("SkewFit/FourRooms-v0", n_envs=1, seed=0), source="skewed")
    plain.reset()
    _, _, _, infos = plain.step(np.zeros((1, 2), dtype=np.float32))
    assert "is_success" in infos[0] and "env_goal_is_success" not in infos[0]


def test_restart_goals_only_at_episode_start():
    venv = ExplorationGoalVecEnv(make_vec_env("SkewFit/FourRooms-v0", n_envs=2, seed=0), source="skewed")
    obs = venv.reset()
    assert venv.restart_goals() is None  # no sampler yet
    venv.attach(_FixedGoals([5.0, 5.0]))
    restarted = venv.restart_goals()  # a sampler attached right after reset (as in learn())
    np.testing.assert_allclose(restarted["desired_goal"], [[5.0, 5.0]] * 2)
    np.testing.assert_array_equal(restarted["observation"], obs["observation"])
    obs, rewards, _, _ = venv.step(np.zeros((2, 2), dtype=np.float32))
    np.testing.assert_allclose(rewards, -np.linalg.norm(obs["achieved_goal"] - 5.0, axis=-1), rtol=1e-5)
    venv.attach(_FixedGoals([1.0, 1.0]))
    assert venv.restart_goals() is None and venv.n_exploration_goals == 2  # mid-episode: kept


def test_bad_exploration_source():
    with pytest.raises(ValueError, match="exploration goal source"):
        ExplorationGoalVecEnv(make_vec_env("SkewFit/FourRooms-v0", n_envs=1), source="uniform")


def make_model(tmp_path, alpha=-1.0, seed=0):
    venv = ExplorationGoalVecEnv(make_vec_env("SkewFit/FourRooms-v0", n_envs=1, seed=seed), source="skewed")
    model = SAC(
        "MultiInputPolicy",
        venv,
        replay_buffer_class=SkewFitReplayBuffer,
        replay_buffer_kwargs=dict(alpha=alpha),
        learning_starts=200,
        batch_size=64,
        buffer_size=5000,
        policy_kwargs=dict(net_arch=[32, 32]),
        seed=seed,
    )
    callback = VAETrainingCallback(
        schedule=[
            {"until": 400, "every": 200, "batches": 30, "skew": False},
            {"until": None, "every": 300, "batches": 20, "skew": True},
        ],
        batch_size=64,
        vae_kwargs=dict(hidden_sizes=[32, 32], latent_dim=4),
        save_path=str(tmp_path),
        save_freq=500,
        entropy_samples=500,
    )
    return model, callback, venv


def test_sac_skewfit_four_rooms_end_to_end(tmp_path):
    th.manual_seed(0)
    model, callback, venv = make_model(tmp_path)
    model.learn(1500, callback=callback)
    buffer = model.replay_buffer
    steps = [h["num_timesteps"] for h in callback.history]
    # First training when the first episode (20 steps) ends, then per schedule.
    assert steps[0] == 20
    assert all(b - a >= 200 for a, b in itertools.pairwise(steps))
    assert [h["vae/skewed_training"] for h in callback.history][:2] == [0.0, 0.0]
    assert callback.history[-1]["vae/skewed_training"] == 1.0
    assert buffer.skew_active and buffer.n_refreshes >= len(steps)
    assert 0 < callback.history[-1]["skew/ess_fraction"] <= 1
    for key in ("goals/skewed_entropy", "goals/visited_entropy", "goals/prior_entropy", "vae/loss", "vae/kl"):
        assert np.isfinite(callback.history[-1][key])
    assert venv.n_exploration_goals > 0
    # Every stored slot of a complete episode has a finite log density after the last refresh.
    in_table = buffer._in_table & (buffer.ep_length > 0)
    assert np.isfinite(buffer.log_density[in_table]).all()
    # VAE checkpoints: periodic and final; loading restores the weights and schedule position.
    assert (tmp_path / "rl_model_1000_steps_vae.pt").is_file() and (tmp_path / "vae.pt").is_file()
    restored = VAETrainingCallback(schedule=callback.phases, load_path=str(tmp_path / "vae.pt"))
    restored.model = model
    restored._init_callback()
    for a, b in zip(callback.vae.state_dict().values(), restored.vae.state_dict().values(), strict=False):
        th.testing.assert_close(a, b)
    assert restored.last_train_step == callback.last_train_step
    assert restored.n_trainings == callback.n_trainings
    assert restored.optimizer.state_dict()["state"].keys() == callback.optimizer.state_dict()["state"].keys()


def test_density_model_must_match_goal_space(tmp_path):
    model, _, _ = make_model(tmp_path)
    cb = VAETrainingCallback(vae=MlpVAE(3))
    with pytest.raises(ValueError, match=r"\(3,\).*\(2,\)"):
        model.learn(10, callback=cb)


def test_skew_phase_batches_mix_uniform_and_p_skewed_samples(tmp_path):
    # Alg. 2 l. 29-30: after the MLE phase the VAE is fine-tuned on uniform AND on p_skewed data.
    model, callback, _ = make_model(tmp_path)
    model.learn(450, callback=callback)
    calls = []
    original = model.replay_buffer.sample_density_data

    def record(n, skewed=True):
        calls.append((n, skewed))
        return original(n, skewed=skewed)

    model.replay_buffer.sample_density_data = record
    callback.train_vae(3, skewed=True)
    assert calls == [(32, False), (32, True)] * 3
    calls.clear()
    callback.train_vae(2, skewed=True, uniform_fraction=0.0)  # p_skewed alone (Alg. 1 form)
    assert calls == [(64, True)] * 2
    calls.clear()
    callback.train_vae(2, skewed=False)
    assert calls == [(64, False)] * 2


def test_logged_noise_and_change_of_p_skewed(tmp_path):
    th.manual_seed(0)
    model, callback, _ = make_model(tmp_path)
    model.learn(1300, callback=callback)
    last = callback.history[-1]
    assert last["vae/skewed_training"] == 1.0
    assert 0.0 <= last["skew/estimator_noise_tv"] <= 1.0 and last["skew/log_density_noise"] >= 0.0
    assert 0.0 < last["skew/estimator_noise_ess_fraction"] <= 1.0
    assert 0.0 <= last["skew/refresh_change_tv"] <= 1.0 and last["skew/refresh_change_slots"] >= 2
    assert last["skew/n_unusable_log_density"] == 0.0


def test_spearman_rank_correlation():
    from sb3_skewfit.callbacks.goal_eval import spearman

    assert spearman(np.array([1.0, 2, 3, 4]), np.array([10.0, 20, 35, 40])) == pytest.approx(1.0)
    assert spearman(np.array([1.0, 2, 3, 4]), np.array([4.0, 3, 2, 1])) == pytest.approx(-1.0)
    # Ties take average ranks: scipy.stats.spearmanr gives 0.9486832980505138 here.
    assert spearman(np.array([1.0, 1, 2, 3]), np.array([1.0, 2, 3, 4])) == pytest.approx(0.9486832980505138)
    assert spearman(np.ones(4), np.arange(4.0)) == 0.0


def test_resume_checks_the_vae_and_restarts_a_stale_schedule(tmp_path):
    th.manual_seed(0)
    model, callback, _ = make_model(tmp_path)
    model.learn(450, callback=callback)
    assert callback.last_train_step is not None and callback.last_train_step > 0
    # Another latent size than the checkpoint's: a clear error, not a silent switch.
    other = VAETrainingCallback(
        schedule=callback.phases, load_path=str(tmp_path / "vae.pt"), vae_kwargs=dict(hidden_sizes=[32, 32], latent_dim=8)
    )
    other.model = model
    with pytest.raises(ValueError, match="latent_dim 4 in the checkpoint but 8 in the config"):
        other._init_callback()
    # The same VAE on a model whose step count restarted at 0 (resumed without its buffer): the
    # schedule restarts instead of waiting for a step it already passed.
    fresh, _, _ = make_model(tmp_path / "fresh", seed=1)
    resumed = VAETrainingCallback(
        schedule=callback.phases, load_path=str(tmp_path / "vae.pt"), vae_kwargs=dict(hidden_sizes=[32, 32], latent_dim=4)
    )
    with pytest.warns(UserWarning, match="schedule restarts from here"):
        fresh.learn(250, callback=resumed)
    assert resumed.history and resumed.history[0]["num_timesteps"] == 20  # trained at the first episode's end
