"""State-based goal scenes (App. D): builder, spaces, goals, rewards, metrics, dynamics."""

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.env_checker import check_env
from stable_baselines3.common.vec_env import DummyVecEnv

import sb3_skewfit.envs  # noqa: F401  (registers the envs)
from sb3_skewfit.envs.ant_goal import AntGoalEnv
from sb3_skewfit.envs.mujoco_utils import get_sim_state
from sb3_skewfit.envs.tabletop import (
    ASSET_DIR,
    SCENES,
    DoorEnv,
    PickupEnv,
    PusherEnv,
    SceneCompileError,
    build_scene_xml,
    load_scene_model,
)

STATE_IDS = ["SkewFit/Pusher-v0", "SkewFit/Door-v0", "SkewFit/Pickup-v0", "SkewFit/AntGoal-v0"]
SCENE_CLASSES = [PusherEnv, DoorEnv, PickupEnv]
METRIC = {PusherEnv: "puck_distance", DoorEnv: "angle_difference", PickupEnv: "object_distance"}


def drive(env, target, steps, grip=None):
    """Proportional controller moving the hand to ``target`` (on the controlled axes)."""
    for _ in range(steps):
        delta = np.asarray(target) - env.hand_position[list(env.controlled_axes)]
        action = np.clip(delta / env.action_scale, -1, 1)
        if grip is not None:
            action = np.append(action, grip)
        obs, *_ = env.step(action.astype(np.float32))
    return obs


@pytest.mark.parametrize("name", sorted(SCENES))
def test_builder_compiles_and_assets_are_current(name):
    spec = SCENES[name]
    xml = build_scene_xml(spec)
    model = load_scene_model(spec)
    assert model.ncam >= 1 and model.nmocap >= 3
    # The shipped asset is the builder's default output (regenerate with write_scene_assets()).
    assert (ASSET_DIR / f"{name}.xml").read_text() == xml


def test_compile_errors_name_the_scene_and_file(tmp_path):
    bad = SCENES["pusher"].replace(name="broken_pusher", puck_radius=-1.0)
    with pytest.raises(SceneCompileError, match="broken_pusher"):
        load_scene_model(bad)
    path = tmp_path / "bad.xml"
    path.write_text("<mujoco><worldbody><geom type='sphere'/></worldbody>")
    with pytest.raises(SceneCompileError, match=r"bad.xml"):
        PusherEnv(model_path=path)


def test_model_file_without_required_names():
    path = ASSET_DIR / "door.xml"
    with pytest.raises(ValueError, match="no joint named 'puck_x'"):
        PusherEnv(model_path=path)


@pytest.mark.parametrize("env_id", STATE_IDS)
def test_check_env_and_time_limit(env_id):
    env = gym.make(env_id)
    check_env(env.unwrapped, warn=False)
    obs, _info = env.reset(seed=0)
    for key in ("observation", "achieved_goal", "desired_goal"):
        assert env.observation_space[key].contains(obs[key])
    steps, truncated = 0, False
    while not truncated:
        obs, _reward, terminated, truncated, _info = env.step(env.action_space.sample())
        assert not terminated  # episodes end by the time limit only
        assert env.observation_space.contains(obs)
        steps += 1
    assert steps == env.spec.max_episode_steps


@pytest.mark.parametrize("cls", SCENE_CLASSES)
def test_vectorised_reward_and_metrics(cls):
    for reward_type in ("dense", "metric", "sparse"):
        env = cls(reward_type=reward_type)
        obs, info = env.reset(seed=1)
        assert METRIC[cls] in info and "is_success" in info
        goals = np.stack([env.sample_goal(np.random.default_rng(i)) for i in range(15)]).reshape(3, 5, -1)
        achieved = np.broadcast_to(obs["achieved_goal"], goals.shape)
        rewards = env.compute_reward(achieved, goals, None)
        assert rewards.shape == (3, 5)
        single = [env.compute_reward(achieved[i, j], goals[i, j], None) for i in range(3) for j in range(5)]
        np.testing.assert_allclose(rewards.ravel(), single)
        metrics = env.goal_metrics(achieved, goals)
        assert metrics[METRIC[cls]].shape == (3, 5)


def test_pusher_metrics_match_state():
    env = PusherEnv()
    _obs, info = env.reset(seed=0)
    state, goal = env.achieved_state(), env.goal
    assert info["puck_distance"] == pytest.approx(np.linalg.norm(state[2:] - goal[2:]))
    assert info["hand_distance"] == pytest.approx(np.linalg.norm(state[:2] - goal[:2]))
    assert info["is_success"] == float(info["puck_distance"] < 0.05)


@pytest.mark.parametrize("cls", SCENE_CLASSES)
def test_goal_outside_goal_space_is_rejected(cls):
    env = cls()
    env.reset(seed=0)
    bad = env.state_high + 0.5
    with pytest.raises(ValueError, match=r"outside the goal space.*low .*high"):
        env.set_goal(bad)
    with pytest.raises(ValueError, match="shape"):
        env.set_goal(np.zeros(7))
    goal = env.sample_goal(np.random.default_rng(0))
    obs, _ = env.reset(options={"goal": goal})
    np.testing.assert_allclose(obs["desired_goal"], goal, atol=1e-6)


@pytest.mark.parametrize("cls", SCENE_CLASSES)
def test_goals_inside_the_paper_boxes(cls):
    env = cls()
    goals = np.stack([env.sample_goal(np.random.default_rng(i)) for i in range(200)])
    assert np.all(goals >= env.goal_low - 1e-12) and np.all(goals <= env.goal_high + 1e-12)
    assert env.observation_space["desired_goal"].contains(goals[0].astype(np.float32))


def test_app_d_boxes():
    pusher, door, pickup = PusherEnv(), DoorEnv(), PickupEnv()
    np.testing.assert_allclose(pusher.goal_high - pusher.goal_low, [0.1, 0.1, 0.3, 0.2])  # 10x10, 30x20 cm
    np.testing.assert_allclose(pusher.goal_high + pusher.goal_low, 0.0)  # centred on the origin
    np.testing.assert_allclose(door.state_high - door.state_low, [0.05, 0.2, 0.15, 0.83])
    np.testing.assert_allclose(pickup.goal_high[:2] - pickup.goal_low[:2], [0.1, 0.13])
    goals = np.stack([pickup.sample_goal(np.random.default_rng(i)) for i in range(600)])
    in_air = goals[:, 3] > pickup.rest_height + 0.01
    assert 0.68 < in_air.mean() < 0.82  # 75% of the goals in the air (App. D)
    np.testing.assert_allclose(goals[in_air, :2], goals[in_air, 2:])  # held at the grasp point


def test_door_is_reset_free():
    env = gym.make("SkewFit/Door-v0")
    env.reset(seed=0)
    for _ in range(10):
        obs, *_ = env.step(np.array([0.5, 0.8, -0.7], dtype=np.float32))
    data = env.unwrapped.data
    qpos, qvel = data.qpos.copy(), data.qvel.copy()
    old_goal = obs["desired_goal"].copy()
    obs2, _ = env.reset()
    np.testing.assert_array_equal(data.qpos, qpos)
    np.testing.assert_array_equal(data.qvel, qvel)
    np.testing.assert_array_equal(obs2["achieved_goal"], obs["achieved_goal"])
    assert not np.array_equal(obs2["desired_goal"], old_goal)  # only a new goal
    obs3, _ = env.reset(options={"reinitialise": True})
    np.testing.assert_allclose(obs3["achieved_goal"], env.unwrapped.initial_state(), atol=1e-6)
    resetting = DoorEnv(reset_free=False)
    resetting.reset(seed=0)
    resetting.step(np.ones(3, dtype=np.float32))
    obs4, _ = resetting.reset()
    np.testing.assert_allclose(obs4["achieved_goal"], resetting.initial_state(), atol=1e-6)


def test_pusher_pushes_the_puck():
    env = PusherEnv()
    env.reset(seed=0)
    drive(env, [0.0, -0.1], 5)
    obs = drive(env, [0.0, 0.12], 15)  # straight through the puck at the origin
    assert obs["achieved_goal"][3] > 0.05


def test_door_opens_with_the_hook_and_closes():
    env = DoorEnv()
    env.reset(seed=0)
    drive(env, [0.0, 0.09, 0.2], 12)  # above the handle bar
    drive(env, [0.0, 0.09, 0.1], 8)  # down behind it
    obs = drive(env, [0.02, -0.1, 0.1], 20)  # pull
    assert obs["achieved_goal"][3] > 0.7
    drive(env, [0.0, -0.1, 0.2], 8)
    drive(env, [0.0, -0.1, 0.1], 8)
    obs = drive(env, [0.0, 0.1, 0.1], 20)  # push it shut
    assert obs["achieved_goal"][3] < 0.1


def test_pickup_grasps_lifts_and_drops():
    env = PickupEnv()
    env.reset(seed=0)
    drive(env, [0.0, env.rest_height], 8, grip=-1.0)
    obs = drive(env, [0.0, env.rest_height], 2, grip=1.0)
    assert obs["observation"][4] == 1.0  # grasped
    obs = drive(env, [0.04, 0.14], 12, grip=1.0)
    assert obs["achieved_goal"][3] > 0.12 and abs(obs["achieved_goal"][2] - 0.04) < 0.01
    obs = drive(env, [0.04, 0.14], 12, grip=-1.0)
    assert obs["achieved_goal"][3] < env.rest_height + 0.005 and obs["observation"][4] == 0.0


@pytest.mark.parametrize("cls", SCENE_CLASSES)
def test_settle_goal_is_deterministic_and_restores(cls):
    env = cls()
    env.reset(seed=0)
    goal = env.sample_goal(np.random.default_rng(3))
    first = env.settle_goal(goal)
    for _ in range(5):
        env.step(env.action_space.sample())
    before = get_sim_state(env.model, env.data)
    second = env.settle_goal(goal)
    np.testing.assert_array_equal(first, second)  # independent of the current state
    np.testing.assert_array_equal(get_sim_state(env.model, env.data), before)


def test_seeded_reset_is_reproducible():
    for cls in SCENE_CLASSES:
        a, b = cls(), cls()
        oa, _ = a.reset(seed=7)
        ob, _ = b.reset(seed=7)
        for key in oa:
            np.testing.assert_array_equal(oa[key], ob[key])


def test_ant_goal_env():
    env = AntGoalEnv()
    obs, info = env.reset(seed=0)
    assert obs["observation"].shape == (29,)  # App. D
    assert env.action_space.shape == (8,)
    np.testing.assert_allclose(obs["achieved_goal"], obs["observation"][:2])
    obs, reward, _terminated, _truncated, info = env.step(env.action_space.sample())
    assert reward == pytest.approx(-np.linalg.norm(obs["achieved_goal"] - obs["desired_goal"]), rel=1e-6)
    assert info["xy_distance"] == pytest.approx(-reward, rel=1e-5)
    with pytest.raises(ValueError, match="outside the goal space"):
        env.set_goal([10.0, 0.0])
    assert gym.spec("SkewFit/AntGoal-v0").max_episode_steps == 300  # Table 4
    # Table 4's reward scaling 10, applied in compute_reward so relabelled rewards are scaled too.
    scaled = AntGoalEnv(reward_scale=10.0)
    a, d = np.array([[1.0, 2.0], [0.0, 0.0]]), np.array([[1.0, -1.0], [3.0, 4.0]])
    np.testing.assert_allclose(scaled.compute_reward(a, d, None), [-30.0, -50.0])
    with pytest.raises(ValueError, match="reward_scale must be a finite number > 0"):
        AntGoalEnv(reward_scale=0.0)


def test_registered_path_lengths():
    # Table 3.
    assert gym.spec("SkewFit/Pusher-v0").max_episode_steps == 50
    assert gym.spec("SkewFit/Door-v0").max_episode_steps == 100
    assert gym.spec("SkewFit/Pickup-v0").max_episode_steps == 50


def test_dummy_vec_env_state():
    vec = DummyVecEnv([lambda: gym.make("SkewFit/Pusher-v0") for _ in range(2)])
    vec.seed(0)
    obs = vec.reset()
    assert obs["observation"].shape == (2, 4)
    for _ in range(60):
        obs, _rewards, _dones, infos = vec.step(np.stack([vec.action_space.sample() for _ in range(2)]))
    assert "puck_distance" in infos[0]
    vec.close()


@pytest.mark.parametrize("env_id", STATE_IDS)
def test_compute_success_agrees_with_info(env_id):
    # ExplorationGoalVecEnv scores is_success against exploration goals with compute_success.
    env = gym.make(env_id)
    obs, _ = env.reset(seed=0)
    for _ in range(5):
        obs, _, _, _, info = env.step(env.action_space.sample())
        own = env.unwrapped.compute_success(obs["achieved_goal"], obs["desired_goal"], info)
        assert float(own) == float(info["is_success"])
    batch = env.unwrapped.compute_success(np.stack([obs["achieved_goal"]] * 3), np.stack([obs["achieved_goal"]] * 3), None)
    np.testing.assert_array_equal(np.asarray(batch, dtype=float), [1.0, 1.0, 1.0])  # a state reaches itself
