"""SkewFitReplayBuffer as a drop-in HerReplayBuffer: every scenario of SB3's tests/test_her.py.

Each test builds its case as SB3's test_her.py does for HerReplayBuffer (every off-policy
algorithm on vector and image BitFlipping, SubprocVecEnv, every goal selection strategy, one and
two envs, model and buffer save/load, a full buffer, the truncation of the last trajectory, the
DQN learning check), with ``replay_buffer_class=SkewFitReplayBuffer`` and HER's own arguments
(``n_sampled_goal``, ``goal_selection_strategy``) passed as SB3 passes them. HER's sampling is
online only since SB3 2.0, as is this buffer's. SB3's ``test_import_error`` (the removed ``HER``
class) is not about the buffer. The last tests check that HER's arguments alone draw exactly
HerReplayBuffer's transitions and goals from the same numpy seed.
"""

import os
import pathlib
import warnings
from copy import deepcopy

import numpy as np
import pytest
import torch as th
from stable_baselines3 import DDPG, DQN, SAC, TD3, HerReplayBuffer
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.envs import BitFlippingEnv
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv
from stable_baselines3.her.goal_selection_strategy import GoalSelectionStrategy
from test_buffer import fill  # the same random rollout into several buffers

from sb3_skewfit.buffers import SkewFitReplayBuffer

KEYS = ("observation", "desired_goal", "achieved_goal")
STRATEGIES = ["final", "episode", "future", *GoalSelectionStrategy]


def bit_flipping(discrete: bool = False, image: bool = False, n_bits: int = 4):
    return lambda: BitFlippingEnv(n_bits=n_bits, continuous=not discrete, image_obs_space=image)


@pytest.mark.parametrize("model_class", [SAC, TD3, DDPG, DQN])
@pytest.mark.parametrize("image_obs_space", [True, False])
def test_her(model_class, image_obs_space):
    env_fn = bit_flipping(discrete=model_class is DQN, image=image_obs_space)
    model = model_class(
        "MultiInputPolicy",
        make_vec_env(env_fn, 1),
        replay_buffer_class=SkewFitReplayBuffer,
        replay_buffer_kwargs=dict(n_sampled_goal=2, goal_selection_strategy="future", copy_info_dict=True),
        train_freq=4,
        gradient_steps=1,
        policy_kwargs=dict(net_arch=[64]),
        learning_starts=100,
        buffer_size=int(2e4),
    )
    buffer = model.replay_buffer
    assert buffer.goal_fractions["skewed_goal_fraction"] == 0 and buffer.goal_fractions["rollout_goal_fraction"] == 1 / 3
    model.learn(total_timesteps=150)
    if image_obs_space:
        assert buffer.frames is not None  # image keys in the frame store
    evaluate_policy(model, Monitor(env_fn()))


@pytest.mark.parametrize("model_class", [TD3, DQN])
@pytest.mark.parametrize("image_obs_space", [True, False])
def test_multiprocessing(model_class, image_obs_space):
    env = make_vec_env(bit_flipping(discrete=model_class is DQN, image=image_obs_space), n_envs=2, vec_env_cls=SubprocVecEnv)
    try:
        # As SB3's: no buffer argument (here the paper's goal mix, skewed goals uniform without a density model).
        model = model_class(
            "MultiInputPolicy", env, replay_buffer_class=SkewFitReplayBuffer, buffer_size=int(2e4), train_freq=4
        )
        model.learn(total_timesteps=150)
    finally:
        env.close()


@pytest.mark.parametrize("goal_selection_strategy", STRATEGIES)
def test_goal_selection_strategy(goal_selection_strategy):
    n_envs = 2
    model = SAC(
        "MultiInputPolicy",
        make_vec_env(lambda: BitFlippingEnv(continuous=True), n_envs),
        replay_buffer_class=SkewFitReplayBuffer,
        replay_buffer_kwargs=dict(goal_selection_strategy=goal_selection_strategy, n_sampled_goal=2),
        train_freq=4,
        gradient_steps=n_envs,
        policy_kwargs=dict(net_arch=[64]),
        learning_starts=100,
        buffer_size=int(1e5),
        action_noise=NormalActionNoise(np.zeros(1), 0.1 * np.ones(1)),
    )
    assert model.action_noise is not None
    strategy = goal_selection_strategy
    assert model.replay_buffer.goal_selection_strategy == (
        strategy if isinstance(strategy, GoalSelectionStrategy) else GoalSelectionStrategy[strategy.upper()]
    )
    model.learn(total_timesteps=150)


# SB3 parametrizes use_sde for every algorithm and skips it for all but SAC (gSDE).
@pytest.mark.parametrize("model_class, use_sde", [(SAC, False), (SAC, True), (TD3, False), (DDPG, False), (DQN, False)])
def test_save_load(tmp_path, model_class, use_sde):
    n_envs = 2
    env = make_vec_env(bit_flipping(discrete=model_class is DQN), n_envs)
    model = model_class(
        "MultiInputPolicy",
        env,
        replay_buffer_class=SkewFitReplayBuffer,
        replay_buffer_kwargs=dict(n_sampled_goal=2, goal_selection_strategy="future"),
        verbose=0,
        tau=0.05,
        batch_size=128,
        learning_rate=0.001,
        policy_kwargs=dict(net_arch=[64]),
        buffer_size=int(1e5),
        gamma=0.98,
        gradient_steps=n_envs,
        train_freq=4,
        learning_starts=100,
        **(dict(use_sde=True) if use_sde else {}),
    )
    model.learn(total_timesteps=150)
    env.reset()
    observations = env.step(np.array([env.action_space.sample() for _ in range(n_envs)]))[0]
    params = deepcopy(model.policy.state_dict())
    model.policy.load_state_dict({name: th.rand_like(param) for name, param in params.items()})
    new_params = model.policy.state_dict()
    for key in params:
        assert not th.allclose(params[key], new_params[key]), "Parameters did not change as expected."
    params = deepcopy(new_params)
    selected_actions, _ = model.predict(observations, deterministic=True)
    model.save(tmp_path / "test_save.zip")
    del model

    custom_objects = dict(learning_rate=2e-5, dummy=1.0)
    model_ = model_class.load(str(tmp_path / "test_save.zip"), env=env, custom_objects=custom_objects, verbose=2)
    assert model_.verbose == 2
    assert model_.learning_rate == custom_objects["learning_rate"]
    assert not hasattr(model_, "dummy")

    model = model_class.load(str(tmp_path / "test_save.zip"), env=env)
    assert isinstance(model.replay_buffer, SkewFitReplayBuffer)
    assert model.replay_buffer.goal_fractions["future_goal_fraction"] == pytest.approx(2 / 3)
    for key, value in model.policy.state_dict().items():
        assert th.allclose(params[key], value), "Model parameters not the same after save and load."
    new_selected_actions, _ = model.predict(observations, deterministic=True)
    assert np.allclose(selected_actions, new_selected_actions, 1e-4)
    model.learn(total_timesteps=150)

    model = model_class.load(str(tmp_path / "test_save.zip"), env=env, verbose=3, learning_rate=2.0)
    assert model.learning_rate == 2.0
    assert model.verbose == 3
    os.remove(tmp_path / "test_save.zip")


@pytest.mark.parametrize("n_envs", [1, 2])
@pytest.mark.parametrize("truncate_last_trajectory", [False, True])
def test_save_load_replay_buffer(n_envs, tmp_path, recwarn, truncate_last_trajectory):
    warnings.filterwarnings(action="ignore", category=DeprecationWarning)
    warnings.filterwarnings(action="ignore", category=UserWarning, module="gym")
    path = pathlib.Path(tmp_path / "replay_buffer.pkl")
    path.parent.mkdir(exist_ok=True, parents=True)
    model = SAC(
        "MultiInputPolicy",
        make_vec_env(lambda: BitFlippingEnv(n_bits=4, continuous=True), n_envs),
        replay_buffer_class=SkewFitReplayBuffer,
        replay_buffer_kwargs=dict(n_sampled_goal=2, goal_selection_strategy="future"),
        gradient_steps=n_envs,
        train_freq=4,
        buffer_size=int(2e4),
        policy_kwargs=dict(net_arch=[64]),
        seed=0,
    )
    model.learn(200)
    old_replay_buffer = deepcopy(model.replay_buffer)
    model.save_replay_buffer(path)
    del model.replay_buffer
    with pytest.raises(AttributeError):
        model.replay_buffer  # noqa: B018
    assert len(recwarn) == 0

    model.load_replay_buffer(path, truncate_last_traj=truncate_last_trajectory)
    if truncate_last_trajectory and (old_replay_buffer.dones[old_replay_buffer.pos - 1] == 0).any():
        assert len(recwarn) == 1
        warning = recwarn.pop(UserWarning)
        assert "The last trajectory in the replay buffer will be truncated" in str(warning.message)
    else:
        assert len(recwarn) == 0

    replay_buffer = model.replay_buffer
    assert isinstance(replay_buffer, SkewFitReplayBuffer)
    assert replay_buffer.goal_fractions == old_replay_buffer.goal_fractions
    pos = replay_buffer.pos
    for key in KEYS:
        assert np.allclose(old_replay_buffer.observations[key][:pos], replay_buffer.observations[key][:pos])
        assert np.allclose(old_replay_buffer.next_observations[key][:pos], replay_buffer.next_observations[key][:pos])
    assert np.allclose(old_replay_buffer.actions[:pos], replay_buffer.actions[:pos])
    assert np.allclose(old_replay_buffer.rewards[:pos], replay_buffer.rewards[:pos])
    assert np.allclose(old_replay_buffer.dones[: pos - 1], replay_buffer.dones[: pos - 1])
    model.learn(200, reset_num_timesteps=truncate_last_trajectory)


def test_full_replay_buffer():
    n_bits, n_envs = 4, 2
    model = SAC(
        "MultiInputPolicy",
        make_vec_env(lambda: BitFlippingEnv(n_bits=n_bits, continuous=True), n_envs),
        replay_buffer_class=SkewFitReplayBuffer,
        replay_buffer_kwargs=dict(n_sampled_goal=2, goal_selection_strategy="future"),
        gradient_steps=1,
        train_freq=4,
        policy_kwargs=dict(net_arch=[64]),
        learning_starts=n_bits * n_envs,
        buffer_size=20 * n_envs,
        seed=757,
    )
    model.learn(total_timesteps=100)
    buffer = model.replay_buffer
    assert buffer.full
    for env_idx in range(n_envs):  # the episode in progress is never sampleable
        start, pos = int(buffer._current_ep_start[env_idx]), buffer.pos
        in_progress = (start + np.arange((pos - start) % buffer.buffer_size)) % buffer.buffer_size
        assert (buffer.ep_length[in_progress, env_idx] == 0).all()


@pytest.mark.parametrize("n_envs", [1, 2])
@pytest.mark.parametrize("n_steps", [4, 5])
@pytest.mark.parametrize("handle_timeout_termination", [False, True])
def test_truncate_last_trajectory(n_envs, recwarn, n_steps, handle_timeout_termination):
    warnings.filterwarnings(action="ignore", category=DeprecationWarning)
    warnings.filterwarnings(action="ignore", category=UserWarning, module="gym")
    n_bits = 4
    venv = make_vec_env(lambda: BitFlippingEnv(n_bits=n_bits, continuous=True), n_envs)
    replay_buffer = SkewFitReplayBuffer(
        buffer_size=int(1e4),
        observation_space=venv.observation_space,
        action_space=venv.action_space,
        env=venv,
        n_envs=n_envs,
        n_sampled_goal=2,
        goal_selection_strategy="future",
        handle_timeout_termination=handle_timeout_termination,
    )
    observations = venv.reset()

    def roll(n):
        nonlocal observations
        for _ in range(n):
            actions = np.random.rand(n_envs, n_bits)
            next_observations, rewards, dones, infos = venv.step(actions)
            replay_buffer.add(observations, next_observations, actions, rewards, dones, infos)
            observations = next_observations

    roll(n_steps)
    old_replay_buffer = deepcopy(replay_buffer)
    pos = replay_buffer.pos
    env_idx_not_finished = np.where(replay_buffer._current_ep_start != pos)[0]
    assert len(recwarn) == 0
    replay_buffer.truncate_last_trajectory()
    if (old_replay_buffer.dones[pos - 1] == 0).any():
        assert len(recwarn) == 1
        warning = recwarn.pop(UserWarning)
        assert "The last trajectory in the replay buffer will be truncated" in str(warning.message)
    else:
        assert len(recwarn) == 0
    assert (replay_buffer._current_ep_start == pos).all()
    assert (replay_buffer.dones[pos - 1] == 1).all()
    if handle_timeout_termination:
        assert (replay_buffer.timeouts[pos - 1, env_idx_not_finished] == 1).all()
    assert (replay_buffer.ep_length[pos - 1] != 0).all()  # the truncated episodes can be sampled
    for key in KEYS:
        assert np.allclose(old_replay_buffer.observations[key], replay_buffer.observations[key])
        assert np.allclose(old_replay_buffer.next_observations[key], replay_buffer.next_observations[key])
    assert np.allclose(old_replay_buffer.actions, replay_buffer.actions)
    assert np.allclose(old_replay_buffer.rewards, replay_buffer.rewards)
    assert np.allclose(old_replay_buffer.dones[: pos - 1], replay_buffer.dones[: pos - 1])
    assert np.allclose(old_replay_buffer.dones[pos:], replay_buffer.dones[pos:])

    roll(10)
    end_pos = replay_buffer.pos
    for key in KEYS:  # old transitions unchanged, new ones written after them, the rest untouched
        assert np.allclose(old_replay_buffer.observations[key][:pos], replay_buffer.observations[key][:pos])
        assert np.allclose(old_replay_buffer.next_observations[key][:pos], replay_buffer.next_observations[key][:pos])
        assert not np.allclose(old_replay_buffer.observations[key][pos:end_pos], replay_buffer.observations[key][pos:end_pos])
        assert not np.allclose(
            old_replay_buffer.next_observations[key][pos:end_pos], replay_buffer.next_observations[key][pos:end_pos]
        )
        assert np.allclose(old_replay_buffer.observations[key][end_pos:], replay_buffer.observations[key][end_pos:])
        assert np.allclose(old_replay_buffer.next_observations[key][end_pos:], replay_buffer.next_observations[key][end_pos:])
    assert np.allclose(old_replay_buffer.actions[:pos], replay_buffer.actions[:pos])
    assert np.allclose(old_replay_buffer.rewards[:pos], replay_buffer.rewards[:pos])
    assert np.allclose(old_replay_buffer.dones[: pos - 1], replay_buffer.dones[: pos - 1])
    assert not np.allclose(old_replay_buffer.actions[pos:end_pos], replay_buffer.actions[pos:end_pos])
    assert not np.allclose(old_replay_buffer.rewards[pos:end_pos], replay_buffer.rewards[pos:end_pos])
    assert not np.allclose(old_replay_buffer.dones[pos - 1 : end_pos], replay_buffer.dones[pos - 1 : end_pos])
    assert np.allclose(old_replay_buffer.actions[end_pos:], replay_buffer.actions[end_pos:])
    assert np.allclose(old_replay_buffer.rewards[end_pos:], replay_buffer.rewards[end_pos:])
    assert np.allclose(old_replay_buffer.dones[end_pos:], replay_buffer.dones[end_pos:])
    assert replay_buffer.sample(16).observations["observation"].shape == (16, n_bits)


@pytest.mark.parametrize("n_bits", [10])
def test_performance_her(n_bits):
    n_envs = 2
    model = DQN(
        "MultiInputPolicy",
        make_vec_env(lambda: BitFlippingEnv(n_bits=n_bits, continuous=False), n_envs),
        replay_buffer_class=SkewFitReplayBuffer,
        replay_buffer_kwargs=dict(n_sampled_goal=5, goal_selection_strategy="future"),
        learning_rate=2e-3,
        train_freq=1,
        gradient_steps=n_envs,
        learning_starts=20,
        exploration_final_eps=0.02,
        target_update_interval=100,
        seed=0,
        batch_size=32,
        buffer_size=int(1e5),
        stats_window_size=50,
    )
    model.learn(total_timesteps=1500, log_interval=50)
    assert np.mean(model.ep_success_buffer) > 0.90  # 90% training success


# ------------------------------------------------------------------ exact equivalence
def assert_same_samples(her, skew, batch_size, n_seeds=3):
    for seed in range(n_seeds):
        np.random.seed(seed)
        a = her.sample(batch_size)
        np.random.seed(seed)
        b = skew.sample(batch_size)
        for key in a.observations:
            th.testing.assert_close(a.observations[key], b.observations[key], rtol=0, atol=0)
            th.testing.assert_close(a.next_observations[key], b.next_observations[key], rtol=0, atol=0)
        for name in ("actions", "rewards", "dones"):
            th.testing.assert_close(getattr(a, name), getattr(b, name), rtol=0, atol=0)


@pytest.mark.parametrize("goal_selection_strategy", STRATEGIES)
@pytest.mark.parametrize("n_sampled_goal", [1, 2, 4, 5])
@pytest.mark.parametrize("n_envs", [1, 2])
def test_her_arguments_alone_sample_as_her_replay_buffer(goal_selection_strategy, n_sampled_goal, n_envs):
    venv = DummyVecEnv([lambda: BitFlippingEnv(n_bits=4, continuous=True, max_steps=5)] * n_envs)
    her_kwargs = dict(n_sampled_goal=n_sampled_goal, goal_selection_strategy=goal_selection_strategy)
    args = (50, venv.observation_space, venv.action_space)
    her = HerReplayBuffer(*args, env=venv, n_envs=n_envs, **her_kwargs)
    skew = SkewFitReplayBuffer(*args, env=venv, n_envs=n_envs, **her_kwargs)
    # The same mix from fractions that agree with the HER arguments.
    agreeing = SkewFitReplayBuffer(
        *args,
        env=venv,
        n_envs=n_envs,
        **her_kwargs,
        rollout_goal_fraction=1 / (n_sampled_goal + 1),
        future_goal_fraction=n_sampled_goal / (n_sampled_goal + 1),
        skewed_goal_fraction=0.0,
    )
    fill([her, skew, agreeing], venv, 73)  # wraps around the ring of 50
    for buffer in (skew, agreeing):
        assert buffer.goal_selection_strategy == her.goal_selection_strategy
        for batch_size in (7, 64):  # HerReplayBuffer cannot sample a batch without virtual transitions
            assert_same_samples(her, buffer, batch_size)


def test_n_sampled_goal_zero_keeps_every_rollout_goal():
    venv = DummyVecEnv([lambda: BitFlippingEnv(n_bits=4, continuous=True, max_steps=5)])
    buffer = SkewFitReplayBuffer(50, venv.observation_space, venv.action_space, env=venv, n_sampled_goal=0)
    assert buffer.goal_fractions["rollout_goal_fraction"] == 1.0
    fill([buffer], venv, 30)
    np.random.seed(0)
    batch = buffer.sample(32)
    b_idx, e_idx = np.unravel_index(np.random.RandomState(0).choice(buffer.valid_slots(), 32), buffer.ep_length.shape)
    np.testing.assert_array_equal(
        batch.observations["desired_goal"].numpy(), buffer.observations["desired_goal"][b_idx, e_idx]
    )
    np.testing.assert_array_equal(batch.rewards.numpy(), buffer.rewards[b_idx, e_idx].reshape(-1, 1))


@pytest.mark.parametrize("goal_selection_strategy", ["final", "episode", "future"])
def test_her_arguments_alone_train_as_her_replay_buffer(goal_selection_strategy):
    """Under model.learn with the model's seed: exactly HerReplayBuffer's parameters at the end."""

    def trained(buffer_class):
        model = SAC(
            "MultiInputPolicy",
            make_vec_env(lambda: BitFlippingEnv(n_bits=4, continuous=True, max_steps=5), 1),
            replay_buffer_class=buffer_class,
            replay_buffer_kwargs=dict(n_sampled_goal=2, goal_selection_strategy=goal_selection_strategy),
            learning_starts=20,
            batch_size=16,
            buffer_size=500,
            policy_kwargs=dict(net_arch=[8]),
            seed=3,
        )
        model.learn(100)
        return th.cat([p.detach().flatten() for p in model.policy.parameters()])

    assert th.equal(trained(HerReplayBuffer), trained(SkewFitReplayBuffer))
