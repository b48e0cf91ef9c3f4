"""SkewFitReplayBuffer as a drop-in HerReplayBuffer: the scenarios SB3 checks for its HER buffer.

With ``skewed_goal_fraction = prior_goal_fraction = 0``, ``rollout_goal_fraction = 1 / (k + 1)``
and ``future_goal_fraction = k / (k + 1)`` the buffer is HER with ``n_sampled_goal = k``. Each test
below runs a scenario SB3 runs for HerReplayBuffer (every off-policy algorithm on vector and image
BitFlipping, SubprocVecEnv, the goal strategies, model and buffer save/load, a full buffer, the
truncation of the last trajectory, a learning check) with this buffer in that configuration.
"""

import pathlib
from copy import deepcopy

import numpy as np
import pytest
import torch as th
from stable_baselines3 import DDPG, DQN, SAC, TD3
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.envs import BitFlippingEnv
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.vec_env import SubprocVecEnv
from stable_baselines3.her.goal_selection_strategy import GoalSelectionStrategy

from sb3_skewfit.buffers import SkewFitReplayBuffer

KEYS = ("observation", "desired_goal", "achieved_goal")


def her_config(k: int = 2, **kwargs) -> dict:
    """The goal mix of HerReplayBuffer(n_sampled_goal=k)."""
    return dict(
        rollout_goal_fraction=1 / (k + 1),
        future_goal_fraction=k / (k + 1),
        skewed_goal_fraction=0.0,
        prior_goal_fraction=0.0,
        **kwargs,
    )


def bit_flipping(discrete: bool = False, image: bool = False, n_bits: int = 4):
    return lambda: BitFlippingEnv(n_bits=n_bits, continuous=not discrete, image_obs_space=image)


@pytest.mark.parametrize("algo", [SAC, TD3, DDPG, DQN])
@pytest.mark.parametrize("image", [False, True])
def test_every_algorithm_on_vector_and_image_goals(algo, image):
    env_fn = bit_flipping(discrete=algo is DQN, image=image)
    model = algo(
        "MultiInputPolicy",
        make_vec_env(env_fn, 1),
        replay_buffer_class=SkewFitReplayBuffer,
        replay_buffer_kwargs=her_config(2, copy_info_dict=True),
        train_freq=4,
        policy_kwargs=dict(net_arch=[64]),
        learning_starts=100,
        buffer_size=20_000,
    )
    model.learn(150)
    if image:
        assert model.replay_buffer.frames is not None  # image keys in the frame store
    evaluate_policy(model, Monitor(env_fn()))


@pytest.mark.parametrize("algo", [TD3, DQN])
@pytest.mark.parametrize("image", [False, True])
def test_subprocess_envs(algo, image):
    env = make_vec_env(bit_flipping(discrete=algo is DQN, image=image), n_envs=2, vec_env_cls=SubprocVecEnv)
    try:
        model = algo(
            "MultiInputPolicy",
            env,
            replay_buffer_class=SkewFitReplayBuffer,
            replay_buffer_kwargs=her_config(4),
            buffer_size=20_000,
            train_freq=4,
        )
        model.learn(150)
    finally:
        env.close()


@pytest.mark.parametrize("strategy", ["final", "episode", "future", *GoalSelectionStrategy])
def test_goal_selection_strategies(strategy):
    model = SAC(
        "MultiInputPolicy",
        make_vec_env(bit_flipping(), 2),
        replay_buffer_class=SkewFitReplayBuffer,
        replay_buffer_kwargs=her_config(2, goal_selection_strategy=strategy),
        train_freq=4,
        gradient_steps=2,
        policy_kwargs=dict(net_arch=[64]),
        learning_starts=100,
        buffer_size=100_000,
        action_noise=NormalActionNoise(np.zeros(1), 0.1 * np.ones(1)),
    )
    model.learn(150)


@pytest.mark.parametrize("algo, use_sde", [(SAC, False), (SAC, True), (TD3, False), (DDPG, False), (DQN, False)])
def test_model_save_load(tmp_path, algo, use_sde):
    env = make_vec_env(bit_flipping(discrete=algo is DQN), 2)
    model = algo(
        "MultiInputPolicy",
        env,
        replay_buffer_class=SkewFitReplayBuffer,
        replay_buffer_kwargs=her_config(2),
        tau=0.05,
        batch_size=128,
        learning_rate=1e-3,
        policy_kwargs=dict(net_arch=[64]),
        buffer_size=100_000,
        gamma=0.98,
        gradient_steps=2,
        train_freq=4,
        learning_starts=100,
        **(dict(use_sde=True) if use_sde else {}),
    )
    model.learn(150)
    env.reset()
    obs = env.step(np.array([env.action_space.sample() for _ in range(2)]))[0]
    model.policy.load_state_dict({k: th.rand_like(v) for k, v in model.policy.state_dict().items()})
    params = deepcopy(model.policy.state_dict())
    actions, _ = model.predict(obs, deterministic=True)
    model.save(tmp_path / "model.zip")
    del model
    loaded = algo.load(tmp_path / "model.zip", env=env, custom_objects=dict(learning_rate=2e-5, unused=1.0))
    assert loaded.learning_rate == 2e-5 and not hasattr(loaded, "unused")
    assert isinstance(loaded.replay_buffer, SkewFitReplayBuffer)
    for key, value in loaded.policy.state_dict().items():
        th.testing.assert_close(value, params[key])
    np.testing.assert_allclose(loaded.predict(obs, deterministic=True)[0], actions, atol=1e-4)
    loaded.learn(150)  # training goes on after loading


@pytest.mark.parametrize("n_envs", [1, 2])
@pytest.mark.parametrize("truncate", [False, True])
def test_replay_buffer_save_load(tmp_path, n_envs, truncate):
    model = SAC(
        "MultiInputPolicy",
        make_vec_env(bit_flipping(), n_envs),
        replay_buffer_class=SkewFitReplayBuffer,
        replay_buffer_kwargs=her_config(2),
        gradient_steps=n_envs,
        train_freq=4,
        buffer_size=20_000,
        policy_kwargs=dict(net_arch=[64]),
        seed=0,
    )
    model.learn(200)
    old = deepcopy(model.replay_buffer)
    path = pathlib.Path(tmp_path / "buffer.pkl")
    model.save_replay_buffer(path)
    del model.replay_buffer
    unfinished = (old.dones[old.pos - 1] == 0).any()
    if truncate and unfinished:
        with pytest.warns(UserWarning, match="last trajectory in the replay buffer will be truncated"):
            model.load_replay_buffer(path, truncate_last_traj=True)
    else:
        model.load_replay_buffer(path, truncate_last_traj=truncate)
    new, pos = model.replay_buffer, old.pos
    for key in KEYS:
        np.testing.assert_array_equal(new.observations[key][:pos], old.observations[key][:pos])
        np.testing.assert_array_equal(new.next_observations[key][:pos], old.next_observations[key][:pos])
    np.testing.assert_array_equal(new.actions[:pos], old.actions[:pos])
    np.testing.assert_array_equal(new.rewards[:pos], old.rewards[:pos])
    np.testing.assert_array_equal(new.dones[: pos - 1], old.dones[: pos - 1])  # the last done may be truncated
    model.learn(200, reset_num_timesteps=truncate)


def test_full_buffer_never_samples_the_episode_in_progress():
    model = SAC(
        "MultiInputPolicy",
        make_vec_env(bit_flipping(), 2),
        replay_buffer_class=SkewFitReplayBuffer,
        replay_buffer_kwargs=her_config(2),
        train_freq=4,
        policy_kwargs=dict(net_arch=[64]),
        learning_starts=8,
        buffer_size=40,
        seed=757,
    )
    model.learn(100)
    buffer = model.replay_buffer
    assert buffer.full
    for env_idx in range(2):
        start, pos = int(buffer._current_ep_start[env_idx]), buffer.pos
        in_progress = (start + np.arange((pos - start) % buffer.buffer_size)) % buffer.buffer_size
        assert (buffer.ep_length[in_progress, env_idx] == 0).all()


@pytest.mark.parametrize("n_envs", [1, 2])
@pytest.mark.parametrize("n_steps", [4, 5])
@pytest.mark.parametrize("handle_timeout_termination", [False, True])
def test_truncate_last_trajectory(n_envs, n_steps, handle_timeout_termination, recwarn):
    venv = make_vec_env(bit_flipping(), n_envs)
    buffer = SkewFitReplayBuffer(
        10_000,
        venv.observation_space,
        venv.action_space,
        env=venv,
        n_envs=n_envs,
        handle_timeout_termination=handle_timeout_termination,
        **her_config(2),
    )
    obs = venv.reset()

    def roll(n):
        nonlocal obs
        for _ in range(n):
            actions = np.random.rand(n_envs, 4)
            next_obs, rewards, dones, infos = venv.step(actions)
            buffer.add(obs, next_obs, actions, rewards, dones, infos)
            obs = next_obs

    roll(n_steps)
    old, pos = deepcopy(buffer), buffer.pos
    unfinished = np.flatnonzero(buffer._current_ep_start != pos)
    assert len(recwarn) == 0
    buffer.truncate_last_trajectory()
    if (old.dones[pos - 1] == 0).any():
        assert any("will be truncated" in str(w.message) for w in recwarn)
    assert (buffer._current_ep_start == pos).all() and (buffer.dones[pos - 1] == 1).all()
    if handle_timeout_termination:
        assert (buffer.timeouts[pos - 1, unfinished] == 1).all()
    assert (buffer.ep_length[pos - 1] != 0).all()  # the truncated episodes can be sampled
    np.testing.assert_array_equal(buffer.dones[: pos - 1], old.dones[: pos - 1])
    roll(10)
    end = buffer.pos
    for key in KEYS:  # old transitions unchanged, new ones written after them
        np.testing.assert_array_equal(buffer.observations[key][:pos], old.observations[key][:pos])
        np.testing.assert_array_equal(buffer.observations[key][end:], old.observations[key][end:])
    assert not np.allclose(buffer.actions[pos:end], old.actions[pos:end])
    assert buffer.sample(16).observations["observation"].shape == (16, 4)


def test_dqn_learns_bit_flipping_with_her_goals():
    model = DQN(
        "MultiInputPolicy",
        make_vec_env(bit_flipping(discrete=True, n_bits=10), 2),
        replay_buffer_class=SkewFitReplayBuffer,
        replay_buffer_kwargs=her_config(5),
        learning_rate=2e-3,
        train_freq=1,
        gradient_steps=2,
        learning_starts=20,
        exploration_final_eps=0.02,
        target_update_interval=100,
        seed=0,
        batch_size=32,
        buffer_size=100_000,
        stats_window_size=50,
    )
    model.learn(1500)
    assert np.mean(model.ep_success_buffer) > 0.90
