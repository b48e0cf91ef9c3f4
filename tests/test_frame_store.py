"""Frame store: image keys stored about once per transition, exactly, inside SkewFitReplayBuffer."""

import pickle

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3 import SAC, HerReplayBuffer
from stable_baselines3.common.envs import BitFlippingEnv
from stable_baselines3.common.vec_env import DummyVecEnv

from sb3_skewfit.buffers import FrameStore, SkewFitReplayBuffer, default_episode_frames_capacity, select_frame_keys


class TinyImageGoalEnv(gym.Env):
    """Image goal env with random frames: episodes of random length (truncated), the achieved goal
    is the observation image, the desired goal is one frame per episode.

    :param shape: frame shape
    :param min_len: shortest episode
    :param max_len: longest episode (also ``max_steps``, as BitFlippingEnv names it)
    :param repeat_prob: probability that a step keeps the same frame (equal consecutive frames)
    :param goal_switch_prob: probability that the desired goal changes at a step
    :param achieved_differs: the achieved goal is the inverted observation image
    """

    def __init__(self, shape=(6, 5, 3), min_len=2, max_len=7, repeat_prob=0.2, goal_switch_prob=0.0, achieved_differs=False):
        image = spaces.Box(0, 255, shape=shape, dtype=np.uint8)
        self.observation_space = spaces.Dict({"observation": image, "achieved_goal": image, "desired_goal": image})
        self.action_space = spaces.Box(-1, 1, shape=(2,), dtype=np.float32)
        self.shape, self.min_len, self.max_steps = shape, min_len, max_len
        self.repeat_prob, self.goal_switch_prob, self.achieved_differs = repeat_prob, goal_switch_prob, achieved_differs

    def _frame(self):
        return self.np_random.integers(0, 256, size=self.shape, dtype=np.uint8)

    def _obs(self):
        achieved = 255 - self.image if self.achieved_differs else self.image.copy()
        return {"observation": self.image.copy(), "achieved_goal": achieved, "desired_goal": self.goal.copy()}

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t, self.length = 0, int(self.np_random.integers(self.min_len, self.max_steps + 1))
        self.image, self.goal = self._frame(), self._frame()
        return self._obs(), {}

    def step(self, action):
        self.t += 1
        if self.np_random.random() >= self.repeat_prob:
            self.image = self._frame()
        if self.np_random.random() < self.goal_switch_prob:
            self.goal = self._frame()
        obs = self._obs()
        reward = float(self.compute_reward(obs["achieved_goal"], obs["desired_goal"], {}))
        return obs, reward, False, self.t >= self.length, {}

    def compute_reward(self, achieved_goal, desired_goal, info):
        diff = np.abs(np.asarray(achieved_goal, np.float32) - np.asarray(desired_goal, np.float32))
        return -(diff.reshape(*diff.shape[:-3], -1).mean(-1) > 60).astype(np.float32)


def make_venv(n_envs=2, **env_kwargs):
    return DummyVecEnv([lambda: TinyImageGoalEnv(**env_kwargs)] * n_envs)


class Reference:
    """What a plain copy of every transition would hold, per ring slot (the test's ground truth)."""

    def __init__(self, buffer):
        shapes = {k: s.shape for k, s in buffer.observation_space.spaces.items()}
        size, n = buffer.buffer_size, buffer.n_envs
        self.obs = {k: np.zeros((size, n, *s), np.uint8) for k, s in shapes.items()}
        self.next_obs = {k: np.zeros((size, n, *s), np.uint8) for k, s in shapes.items()}

    def add(self, pos, obs, next_obs):
        for k in self.obs:
            self.obs[k][pos] = obs[k]
            self.next_obs[k][pos] = next_obs[k]


def fill(buffers, venv, n_steps, seed=0, start_obs=None, reference=None, check_every_step=False, stats=None):
    """Random actions in ``venv``; each transition goes to every buffer (and to the reference);
    ``stats["episodes"]`` counts the episodes ended."""
    rng = np.random.default_rng(seed)
    if start_obs is None:
        venv.seed(seed)
        obs = venv.reset()
    else:
        obs = start_obs
    for _ in range(n_steps):
        actions = rng.uniform(-1, 1, size=(venv.num_envs, *venv.action_space.shape)).astype(np.float32)
        next_obs, rewards, dones, infos = venv.step(actions)
        real_next = {k: v.copy() for k, v in next_obs.items()}
        for i, done in enumerate(dones):
            if done:
                for k in real_next:
                    real_next[k][i] = infos[i]["terminal_observation"][k]
        if reference is not None:
            reference.add(buffers[0].pos, obs, real_next)
        for b in buffers:
            b.add(obs, real_next, actions, rewards, dones, infos)
        if check_every_step:
            assert_exact(buffers[0], reference)
        if stats is not None:
            stats["episodes"] = stats.get("episodes", 0) + int(np.sum(dones))
        obs = next_obs
    return obs


def readable_slots(buffer):
    """(pos, env) of slots whose frames must be exact: complete episodes and episodes in progress."""
    valid = buffer.ep_length > 0
    for env in range(buffer.n_envs):
        if not buffer.frames.episode_lost(env):
            start, pos = int(buffer._current_ep_start[env]), buffer.pos
            n = (pos - start) % buffer.buffer_size
            valid[(start + np.arange(n)) % buffer.buffer_size, env] = True
    return np.nonzero(valid)


def assert_exact(buffer, reference):
    b, e = readable_slots(buffer)
    for next_obs, ref in ((False, reference.obs), (True, reference.next_obs)):
        got = buffer.stored_observations(b, e, next_obs=next_obs)
        for key in ref:
            np.testing.assert_array_equal(got[key], ref[key][b, e], err_msg=f"{key} next_obs={next_obs}")


def make_buffers(venv, size, her=True, **kwargs):
    skew = SkewFitReplayBuffer(
        size,
        venv.observation_space,
        venv.action_space,
        env=venv,
        n_envs=venv.num_envs,
        rollout_goal_fraction=0.2,
        future_goal_fraction=0.8,
        skewed_goal_fraction=0.0,
        prior_goal_fraction=0.0,
        **kwargs,
    )
    if not her:
        return skew
    plain = HerReplayBuffer(size, venv.observation_space, venv.action_space, env=venv, n_envs=venv.num_envs, n_sampled_goal=4)
    return skew, plain


def assert_samples_match_her(her, skew, batch_size, n_seeds):
    """Under the same global seed both buffers draw identical batches."""
    for seed in range(n_seeds):
        np.random.seed(seed)
        a = her.sample(batch_size)
        np.random.seed(seed)
        assert_same_samples(a, skew.sample(batch_size))


def assert_same_samples(a, b):
    for key in a.observations:
        th.testing.assert_close(a.observations[key], b.observations[key], rtol=0, atol=0)
        th.testing.assert_close(a.next_observations[key], b.next_observations[key], rtol=0, atol=0)
    for field in ("actions", "rewards", "dones"):
        th.testing.assert_close(getattr(a, field), getattr(b, field), rtol=0, atol=0)


# ------------------------------------------------------------------ exactness
def test_exact_under_wraparound_with_two_envs_and_varying_episodes():
    venv = make_venv(2)
    skew, her = make_buffers(venv, size=74, episode_frames_capacity=200)  # 37 slots per env
    ref = Reference(skew)
    fill([skew, her], venv, 400, reference=ref, check_every_step=True)  # ~10 wrap-arounds, stops mid-episode
    assert skew.n_episodes_lost == 0
    np.testing.assert_array_equal(skew.ep_length, her.ep_length)
    assert (skew.ep_length == 0).any()  # in-progress and overwritten remainders are not sampleable
    # Usual pattern: one ring frame per slot, at most two episode entries (first obs, goal) per
    # episode (one when the first step repeats the first frame, which is then this slot's frame).
    n_episodes = skew.n_complete_episodes + 2
    assert n_episodes < skew.frames.n_episode_entries <= 2 * n_episodes
    assert skew.frames.next_frames.shape == (1, 37, 2, 6, 5, 3)
    assert set(skew.observations) == set(skew.next_observations) == set()


def test_goal_changing_within_an_episode_is_stored_as_new_entries():
    venv = make_venv(2, goal_switch_prob=0.3)
    skew, her = make_buffers(venv, size=60, episode_frames_capacity=400)
    ref = Reference(skew)
    fill([skew, her], venv, 300, reference=ref, check_every_step=True)
    assert skew.n_episodes_lost == 0
    assert skew.frames.n_episode_entries > 2 * (skew.n_complete_episodes + 2)
    np.testing.assert_array_equal(skew.ep_length, her.ep_length)


@pytest.mark.parametrize("shared", [True, False])
def test_achieved_goal_differing_from_observation(shared):
    venv = make_venv(2, achieved_differs=True)
    skew, her = make_buffers(venv, size=60, episode_frames_capacity=600, achieved_goal_is_observation=shared)
    ref = Reference(skew)
    fill([skew, her], venv, 150, reference=ref, check_every_step=True)
    assert skew.n_episodes_lost == 0
    # Its own ring when not shared; found nowhere (episode entries) when wrongly assumed shared.
    assert set(skew.frames.ring_keys) == ({"observation"} if shared else {"observation", "achieved_goal"})
    np.random.seed(0)
    a = her.sample(64)
    np.random.seed(0)
    assert_same_samples(a, skew.sample(64))


@pytest.mark.parametrize("capacity", [5, 9])
def test_small_episode_ring_drops_episodes_and_never_samples_them(capacity):
    venv = make_venv(2)
    stats = {}
    with pytest.warns(UserWarning, match="episode_frames_capacity"):
        skew, her = make_buffers(venv, size=74, episode_frames_capacity=capacity)
        ref = Reference(skew)
        # Exact at every step: a dropped episode that came back would show overwritten frames.
        obs = fill([skew, her], venv, 300, reference=ref, check_every_step=True, stats=stats)
    assert skew.n_episodes_lost > 0 and skew.valid_slots().size > 0
    if capacity == 5:  # so small that episodes in progress lose frames and are dropped at their end
        assert skew.n_complete_episodes < stats["episodes"]
    # Dropped episodes are a subset of what HerReplayBuffer holds; the rest is identical.
    assert not ((skew.ep_length > 0) & (her.ep_length == 0)).any()
    assert ((skew.ep_length == 0) & (her.ep_length > 0)).any()
    # Every frame a batch or a skewed draw returns is the frame of a valid slot.
    b, e = np.nonzero(skew.ep_length > 0)
    valid_frames = {f.tobytes() for f in ref.next_obs["achieved_goal"][b, e]}
    valid_obs = {f.tobytes() for f in ref.obs["observation"][b, e]}
    np.random.seed(1)
    s = skew.sample(256)
    assert {f.tobytes() for f in s.next_observations["achieved_goal"].numpy()} <= valid_frames
    assert {f.tobytes() for f in s.observations["observation"].numpy()} <= valid_obs
    assert {f.tobytes() for f in skew.sample_skewed_goals(500)} <= valid_frames
    # Going on from the episodes in progress: still exact at every step.
    fill([skew, her], venv, 50, seed=3, start_obs=obs, reference=ref, check_every_step=True)


def test_frame_store_reports_lost_episodes_directly():
    # 4 slots, 1 env, 3 episode entries; frames of shape (2,).
    store = FrameStore(4, 1, (2,), ["desired_goal", "observation"], ["observation"], episode_frames_capacity=3)

    def step(pos, a, b, goal=7):
        g = np.full((1, 2), goal, np.uint8)
        obs, next_obs = np.full((1, 2), a, np.uint8), np.full((1, 2), b, np.uint8)
        return store.add(pos, {"observation": obs, "desired_goal": g}, {"observation": next_obs, "desired_goal": g})

    def frames(key, slots, next_obs=False):
        slots = np.asarray(slots)
        return store.get(key, slots, np.zeros_like(slots), next_obs=next_obs)[:, 0].tolist()

    # Episode A (slots 0, 1): entries 0 (goal) and 1 (first obs); obs_1 is slot 0's next frame.
    assert step(0, 0, 1) == [] and step(1, 1, 2) == []
    assert frames("observation", [0, 1]) == [0, 1] and frames("observation", [0, 1], True) == [1, 2]
    assert frames("desired_goal", [0, 1], True) == [7, 7] and store.entry_pos == 2
    assert store.obs_refs["observation"][1, 0] == store.next_refs["observation"][0, 0] >= 0
    store.end_episode(0, 2)
    # Episode B (slots 2, 3): its goal takes entry 2, its first obs entry 0 (episode A's goal).
    assert step(2, 5, 6) == [(0, 0)]  # A is still stored: reported, to be dropped
    assert step(3, 6, 6) == []  # nothing new: the obs is slot 2's next frame, the goal unchanged
    assert frames("observation", [2, 3]) == [5, 6] and frames("desired_goal", [2, 3], True) == [7, 7]
    store.end_episode(0, 0)
    # Episode C at slot 0 overwrites A's first slot: its goal takes A's last entry (1) silently,
    # its first obs B's goal entry (2): B is reported.
    assert step(0, 9, 8) == [(0, 2)]
    assert not store.episode_lost(0)
    # A goal change in C evicts entry 0 (B again: reported again, dropping it twice is harmless),
    # a second one evicts C's own goal entry: C is flagged while in progress.
    assert step(1, 8, 8, goal=3) == [(0, 2)] and not store.episode_lost(0)
    assert frames("desired_goal", [0, 1]) == [7, 3]
    step(2, 8, 8, goal=4)
    assert store.episode_lost(0)
    store.end_episode(0, 3)
    assert not store.episode_lost(0)
    assert store.frames_per_transition == pytest.approx((4 + 3) / 4)


# ------------------------------------------------------------------ drop-in equivalence
@pytest.mark.parametrize("strategy", ["future", "final", "episode"])
def test_samples_equal_her_on_bitflipping_images(strategy):
    venv = DummyVecEnv([lambda: BitFlippingEnv(n_bits=4, continuous=True, max_steps=5, image_obs_space=True)])
    assert select_frame_keys(venv.observation_space, "auto") == ["achieved_goal", "desired_goal", "observation"]
    skew, her = make_buffers(venv, size=200, episode_frames_capacity=500, goal_selection_strategy=strategy)
    her.goal_selection_strategy = skew.goal_selection_strategy
    ref = Reference(skew)
    fill([skew, her], venv, 260, reference=ref)
    assert_exact(skew, ref)
    np.testing.assert_array_equal(skew.ep_length, her.ep_length)
    assert_samples_match_her(her, skew, 64, 3)


def test_samples_equal_her_with_two_envs_after_wraparound():
    venv = make_venv(2, shape=(8, 8, 1))
    skew, her = make_buffers(venv, size=50, episode_frames_capacity=200)
    fill([skew, her], venv, 133)
    assert_samples_match_her(her, skew, 96, 4)


def test_frame_keys_selection():
    venv = make_venv(1)
    plain = make_buffers(venv, size=20, her=False, frame_keys=None)
    assert plain.frames is None and set(plain.observations) == {"observation", "achieved_goal", "desired_goal"}
    only_obs = make_buffers(venv, size=20, her=False, frame_keys=["observation"])
    assert only_obs.frame_keys == ["observation"] and set(only_obs.observations) == {"achieved_goal", "desired_goal"}
    ref = Reference(only_obs)
    fill([only_obs], venv, 30, reference=ref)
    assert_exact(only_obs, ref)
    with pytest.raises(ValueError, match="not a Box key"):
        make_buffers(venv, size=20, her=False, frame_keys=["image"])
    with pytest.raises(ValueError, match="frame_keys"):
        make_buffers(venv, size=20, her=False, frame_keys="all")
    # Vector goal envs have no frame keys: nothing changes.
    bits = DummyVecEnv([lambda: BitFlippingEnv(n_bits=4, continuous=True)])
    assert select_frame_keys(bits.observation_space, "auto") == []


# ------------------------------------------------------------------ memory
@pytest.mark.parametrize("n_envs", [1, 2])
def test_frames_per_transition_at_most_1_1_for_50_step_episodes(n_envs):
    shape = (48, 48, 3)
    venv = make_venv(n_envs, shape=shape, min_len=50, max_len=50, repeat_prob=0.0)
    skew, her = make_buffers(venv, size=1000)  # capacity from the env's max_steps = 50
    frame_bytes = int(np.prod(shape))
    n_slots = skew.buffer_size * n_envs
    frame_arrays = skew.frames.next_frames.nbytes + skew.frames.episode_frames.nbytes
    assert frame_arrays / (n_slots * frame_bytes) <= 1.1
    assert skew.frames_per_transition <= 1.1
    # The parent keeps no frames; HerReplayBuffer keeps 6 per transition.
    assert sum(a.nbytes for a in [*skew.observations.values(), *skew.next_observations.values()]) == 0
    her_frames = sum(a.nbytes for a in [*her.observations.values(), *her.next_observations.values()])
    assert her_frames / (n_slots * frame_bytes) == 6
    ref = Reference(skew)
    fill([skew, her], venv, 1100 // n_envs + 30, reference=ref)  # wraps, no episode lost
    assert skew.n_episodes_lost == 0
    assert_exact(skew, ref)
    np.testing.assert_array_equal(skew.ep_length, her.ep_length)
    assert default_episode_frames_capacity(1000 // n_envs, n_envs, 50) == skew.frames.capacity


# ------------------------------------------------------------------ pickling
class TinyDensity:
    def __init__(self, input_shape):
        self.input_shape = tuple(input_shape)

    def log_prob(self, x, n_samples=10, estimator="iwae"):
        x = th.as_tensor(np.asarray(x, dtype=np.float32)) / 255
        return -(x.reshape(len(x), -1) ** 2).mean(-1)

    def sample(self, n, noise=True):
        return th.full((n, *self.input_shape), 128.0)


def assert_same_draws(a, b, seed, n=64):
    """The same global seed gives the same samples from buffers a and b."""
    np.random.seed(seed)
    first = a.sample(n)
    np.random.seed(seed)
    assert_same_samples(first, b.sample(n))


def test_pickle_round_trip():
    venv = make_venv(2)
    skew, her = make_buffers(venv, size=60, episode_frames_capacity=200)
    ref = Reference(skew)
    obs = fill([skew, her], venv, 100, reference=ref)
    skew.refresh(TinyDensity(venv.observation_space["achieved_goal"].shape))
    loaded = pickle.loads(pickle.dumps(skew))
    loaded.set_env(venv)
    frames, new = skew.frames, loaded.frames
    for name in ("next_frames", "episode_frames", "entry_env", "entry_episode", "entry_start", "slot_episode"):
        np.testing.assert_array_equal(getattr(new, name), getattr(frames, name))
    for key in frames.keys:
        np.testing.assert_array_equal(new.obs_refs[key], frames.obs_refs[key])
        np.testing.assert_array_equal(new.next_refs[key], frames.next_refs[key])
    np.testing.assert_array_equal(loaded.log_density, skew.log_density)
    np.testing.assert_array_equal(loaded._sir.cdf, skew._sir.cdf)
    np.testing.assert_array_equal(loaded.prior_goals, skew.prior_goals)
    assert_same_draws(skew, loaded, 0)
    # Episodes in progress continue identically in the copy.
    fill([skew, loaded], venv, 40, seed=1, start_obs=obs, reference=ref)
    assert_exact(loaded, ref)
    assert_same_draws(skew, loaded, 1)


def test_truncate_last_trajectory_after_load_matches_her():
    venv = make_venv(2)
    skew, her = make_buffers(venv, size=60, episode_frames_capacity=200)
    ref = Reference(skew)
    obs = fill([skew, her], venv, 93, reference=ref)
    skew, her = pickle.loads(pickle.dumps(skew)), pickle.loads(pickle.dumps(her))
    skew.set_env(venv)
    her.set_env(venv)
    assert (skew._current_ep_start != skew.pos).any()  # episodes in progress
    with pytest.warns(UserWarning, match="truncated"):
        skew.truncate_last_trajectory()
    with pytest.warns(UserWarning, match="truncated"):
        her.truncate_last_trajectory()
    np.testing.assert_array_equal(skew.ep_length, her.ep_length)
    assert_exact(skew, ref)
    # The env goes on from where it was; the buffers see a new episode starting mid-trajectory.
    fill([skew, her], venv, 70, seed=2, start_obs=obs, reference=ref, check_every_step=True)
    np.testing.assert_array_equal(skew.ep_length, her.ep_length)
    assert_samples_match_her(her, skew, 64, 3)


def test_sac_save_and_load_replay_buffer(tmp_path):
    env = BitFlippingEnv(n_bits=4, continuous=True, max_steps=5, image_obs_space=True)
    model = SAC(
        "MultiInputPolicy",
        env,
        replay_buffer_class=SkewFitReplayBuffer,
        replay_buffer_kwargs=dict(alpha=-1.0, episode_frames_capacity=200),
        learning_starts=20,
        buffer_size=150,
        batch_size=16,
        gradient_steps=1,
        train_freq=4,
        policy_kwargs=dict(net_arch=[16], features_extractor_kwargs=dict(cnn_output_dim=8)),
        seed=0,
    )
    model.learn(43)
    buf = model.replay_buffer
    assert buf.frames is not None and buf.frames.ring_keys == ("observation",)
    buf.refresh(TinyDensity(env.observation_space["achieved_goal"].shape))
    model.learn(160, reset_num_timesteps=False)  # wraps the 150-slot ring
    path = tmp_path / "buffer.pkl"
    model.save_replay_buffer(path)
    model.save(tmp_path / "model.zip")

    loaded = SAC.load(tmp_path / "model.zip", env=env)
    loaded.load_replay_buffer(path, truncate_last_traj=False)
    new = loaded.replay_buffer
    assert isinstance(new, SkewFitReplayBuffer) and new.frames.capacity == 200
    for name in ("next_frames", "episode_frames", "entry_episode", "slot_episode"):
        np.testing.assert_array_equal(getattr(new.frames, name), getattr(buf.frames, name))
    for key in buf.frame_keys:
        np.testing.assert_array_equal(new.frames.obs_refs[key], buf.frames.obs_refs[key])
        np.testing.assert_array_equal(new.frames.next_refs[key], buf.frames.next_refs[key])
    np.testing.assert_array_equal(new.ep_length, buf.ep_length)
    np.testing.assert_array_equal(new.log_density, buf.log_density)
    np.testing.assert_array_equal(new._sir.cdf, buf._sir.cdf)
    np.testing.assert_array_equal(new.sample_skewed_goals(50), buf.sample_skewed_goals(50))
    np.random.seed(3)
    a = buf.sample(32)
    np.random.seed(3)
    assert_same_samples(a, new.sample(32))
    # Truncating on load equals truncating the original.
    assert (buf._current_ep_start != buf.pos).any()
    with pytest.warns(UserWarning, match="truncated"):
        loaded.load_replay_buffer(path, truncate_last_traj=True)
    with pytest.warns(UserWarning, match="truncated"):
        buf.truncate_last_trajectory()
    np.testing.assert_array_equal(loaded.replay_buffer.ep_length, buf.ep_length)
    loaded.learn(10, reset_num_timesteps=False)


def test_episode_longer_than_the_ring_is_dropped():
    venv = make_venv(1, min_len=7, max_len=7)
    with pytest.warns(UserWarning, match="episode_frames_capacity"):
        skew, her = make_buffers(venv, size=4, episode_frames_capacity=10)
        fill([skew, her], venv, 15)
    # HerReplayBuffer keeps such episodes (their first slots overwritten); they are dropped here.
    assert (her.ep_length > 0).any() and not (skew.ep_length > 0).any()
    assert skew.n_episodes_lost == 2


def test_subproc_image_env_without_time_limit_keeps_its_workers():
    # BitFlippingEnv(image_obs_space=True) has no registered TimeLimit: asking a worker for a missing
    # attribute used to kill it, and the next reset failed with BrokenPipeError.
    from stable_baselines3.common.envs import BitFlippingEnv
    from stable_baselines3.common.vec_env import SubprocVecEnv

    from sb3_skewfit.buffers import SkewFitReplayBuffer

    venv = SubprocVecEnv([lambda: BitFlippingEnv(n_bits=4, image_obs_space=True, max_steps=5)] * 2, start_method="spawn")
    try:
        buffer = SkewFitReplayBuffer(100, venv.observation_space, venv.action_space, env=venv, n_envs=2)
        assert buffer.frames is not None
        venv.reset()
        venv.step(np.array([venv.action_space.sample() for _ in range(2)]))
    finally:
        venv.close()


@pytest.mark.parametrize("goal_switch_prob", [0.0, 0.3])
def test_default_ring_grows_instead_of_dropping_short_or_changing_episodes(goal_switch_prob):
    # Episodes of 2-7 steps while the env says max_steps = 50 (the default ring assumes 50-step
    # episodes), and goals that may change every step: nothing HerReplayBuffer samples is lost.
    venv = make_venv(2, min_len=2, max_len=7, goal_switch_prob=goal_switch_prob)
    for env in venv.envs:
        env.max_steps = 50
    skew, her = make_buffers(venv, size=200)
    capacity = skew.frames.capacity
    assert capacity == default_episode_frames_capacity(100, 2, 50)
    ref = Reference(skew)
    fill([skew, her], venv, 700, reference=ref)
    assert_exact(skew, ref)
    assert skew.n_episodes_lost == 0 and skew.frames.capacity > capacity
    assert skew.frames.capacity <= skew.frames.max_capacity
    np.testing.assert_array_equal(skew.ep_length, her.ep_length)
    if goal_switch_prob:
        return  # goals changing within an episode: frames are exact (above); samples are compared for constant goals
    for seed in range(5):
        np.random.seed(seed)
        a = her.sample(64)
        np.random.seed(seed)
        assert_same_samples(a, skew.sample(64))


def test_pickle_of_a_partly_filled_ring_holds_only_its_filled_part():
    venv = make_venv(2, shape=(24, 24, 3))
    skew = make_buffers(venv, size=2000, her=False)
    ref = Reference(skew)
    obs = fill([skew], venv, 50, reference=ref)
    skew.refresh(TinyDensity(venv.observation_space["achieved_goal"].shape))
    full_bytes = skew.frames.next_frames.nbytes + skew.frames.episode_frames.nbytes
    data = pickle.dumps(skew)
    # 50 of 2000 slots written (the pool of prior goals is pickled as it is)
    assert len(data) - skew.prior_goals.nbytes < 0.1 * full_bytes
    loaded = pickle.loads(data)
    loaded.set_env(venv)
    frames, new = skew.frames, loaded.frames
    assert new.capacity == frames.capacity and new.next_frames.shape == frames.next_frames.shape
    for name in ("next_frames", "episode_frames", "entry_env", "entry_episode", "entry_start", "slot_episode"):
        np.testing.assert_array_equal(getattr(new, name), getattr(frames, name))
    for key in frames.keys:
        np.testing.assert_array_equal(new.obs_refs[key], frames.obs_refs[key])
        np.testing.assert_array_equal(new.next_refs[key], frames.next_refs[key])
    for name in ("actions", "rewards", "dones", "timeouts", "ep_start", "ep_length", "log_density", "_in_table"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(skew, name))
    assert loaded.infos.shape == skew.infos.shape
    assert_same_draws(skew, loaded, 0)
    # The copy goes on filling (and wraps) exactly as the original.
    fill([skew, loaded], venv, 2100, seed=1, start_obs=obs, reference=ref)
    assert_exact(loaded, ref)
    assert_same_draws(skew, loaded, 1)
