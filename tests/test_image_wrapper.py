"""Image goal wrapper, fast renderer, goal-image render/restore and presampled goal sets."""

import os

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from stable_baselines3.common.env_checker import check_env
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

import sb3_skewfit.envs  # noqa: F401  (registers the envs)
from sb3_skewfit.envs import rendering
from sb3_skewfit.envs.ant_goal import AntGoalEnv
from sb3_skewfit.envs.goal_sets import GoalSet, cache_dir, generate_goal_set, goal_set_for
from sb3_skewfit.envs.image_goal import ImageGoalWrapper, get_image_goal_wrapper
from sb3_skewfit.envs.mujoco_utils import get_sim_state, set_sim_state
from sb3_skewfit.envs.rendering import OffscreenRenderer, RenderingBackendError, check_gl_backend, make_camera
from sb3_skewfit.envs.tabletop import PusherEnv

SCENE_IDS = ["SkewFit/VisualPusher-v0", "SkewFit/VisualDoor-v0", "SkewFit/VisualPickup-v0"]
FETCH_IDS = [
    "SkewFit/VisualFetchPush-v0",
    "SkewFit/VisualFetchPickAndPlace-v0",
    "SkewFit/VisualFetchReach-v0",
    "SkewFit/VisualFetchSlide-v0",
]
METRIC = {
    "SkewFit/VisualPusher-v0": "puck_distance",
    "SkewFit/VisualDoor-v0": "angle_difference",
    "SkewFit/VisualPickup-v0": "object_distance",
}


@pytest.fixture(autouse=True)
def _private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SB3_SKEWFIT_CACHE", str(tmp_path / "cache"))


def make_vec_env():
    return gym.make("SkewFit/VisualPusher-v0")


def test_gl_backend_available():
    """The EGL context draws: a lit red box on an empty (black) background, seen from above."""
    assert check_gl_backend() == "egl"
    model = mujoco.MjModel.from_xml_string(
        "<mujoco><worldbody><light pos='0 0 2'/>"
        "<geom type='box' size='0.1 0.1 0.1' rgba='1 0 0 1'/>"
        "<camera name='top' pos='0 0 1'/></worldbody></mujoco>"
    )
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    renderer = OffscreenRenderer(model, 32, 32, "top")
    try:
        image = renderer.render(data).astype(int)
    finally:
        renderer.close()
    assert image.shape == (32, 32, 3)
    centre, corner = image[16, 16], image[0, 0]
    assert centre[0] > 100 and centre[0] > centre[1] + 50 and centre[0] > centre[2] + 50  # the box: red
    assert corner.sum() < 30  # the background, not the box
    assert check_gl_backend() == "egl"  # the context was freed: another one can be made


@pytest.mark.parametrize("env_id", SCENE_IDS + FETCH_IDS)
def test_check_env_visual(env_id):
    env = gym.make(env_id)
    wrapper = get_image_goal_wrapper(env)
    check_env(wrapper, warn=False)
    obs, info = env.reset(seed=0)
    assert obs["observation"].shape == (48, 48, 3) and obs["observation"].dtype == np.uint8
    np.testing.assert_array_equal(obs["observation"], obs["achieved_goal"])
    for key in ("state_observation", "state_achieved_goal", "state_desired_goal"):
        assert key in info
    obs, _reward, terminated, _truncated, info = env.step(env.action_space.sample())
    assert not terminated and "state_reward" in info and "is_success" in info
    if env_id in METRIC:
        assert METRIC[env_id] in info
    env.close()


@pytest.mark.parametrize("env_id", SCENE_IDS + FETCH_IDS[:1])
def test_goal_image_round_trip_is_bit_exact(env_id):
    env = gym.make(env_id)
    wrapper = get_image_goal_wrapper(env)
    env.reset(seed=0)
    for _ in range(7):
        env.step(env.action_space.sample())
    model, data = wrapper.sim_model, wrapper.sim_data
    qpos, qvel, state = data.qpos.copy(), data.qvel.copy(), get_sim_state(model, data)
    image = wrapper.render_frame()
    goal = wrapper.adapter.sample_goal(wrapper.env, np.random.default_rng(1))
    goal_image = wrapper.render_goal_image(goal)
    np.testing.assert_array_equal(data.qpos, qpos)
    np.testing.assert_array_equal(data.qvel, qvel)
    np.testing.assert_array_equal(get_sim_state(model, data), state)
    np.testing.assert_array_equal(wrapper.render_frame(), image)
    assert not np.array_equal(goal_image, image)
    env.close()


def test_goal_rendering_does_not_change_the_trajectory():
    a, b = gym.make("SkewFit/VisualPickup-v0"), gym.make("SkewFit/VisualPickup-v0")
    a.reset(seed=2)
    b.reset(seed=2)
    wa = get_image_goal_wrapper(a)
    rng = np.random.default_rng(0)
    for _ in range(20):
        action = rng.uniform(-1, 1, size=3).astype(np.float32)
        oa, *_ = a.step(action)
        ob, *_ = b.step(action)
        np.testing.assert_array_equal(oa["observation"], ob["observation"])
        wa.render_goal_image(wa.adapter.sample_goal(wa.env, rng))  # only in a
    np.testing.assert_array_equal(wa.sim_data.qpos, get_image_goal_wrapper(b).sim_data.qpos)


def test_goal_image_shows_the_goal_state():
    env = gym.make("SkewFit/VisualPusher-v0")
    wrapper = get_image_goal_wrapper(env)
    obs, info = env.reset(seed=4)
    scene = wrapper.env.unwrapped
    scene.write_state(scene.data, info["state_desired_goal"].astype(np.float64))
    mujoco.mj_forward(scene.model, scene.data)
    # The state (and so the frame) of the goal written into the simulator equals the goal image.
    np.testing.assert_array_equal(wrapper.render_frame(), obs["desired_goal"])


def test_image_reward_is_vectorised():
    env = gym.make("SkewFit/VisualDoor-v0")
    wrapper = get_image_goal_wrapper(env)
    obs, _ = env.reset(seed=0)
    obs, reward, *_ = env.step(env.action_space.sample())
    batch_a = np.stack([obs["achieved_goal"]] * 6).reshape(2, 3, 48, 48, 3)
    batch_d = np.stack([obs["desired_goal"]] * 6).reshape(2, 3, 48, 48, 3)
    rewards = wrapper.compute_reward(batch_a, batch_d, None)
    assert rewards.shape == (2, 3)
    np.testing.assert_allclose(rewards, reward)
    expected = -np.linalg.norm((obs["achieved_goal"].astype(float) - obs["desired_goal"]) / 255.0)
    assert reward == pytest.approx(expected, rel=1e-5)
    assert wrapper.compute_reward(obs["achieved_goal"], obs["achieved_goal"], None) == 0.0


def test_goal_set_is_reproducible_and_cached():
    env = gym.make("SkewFit/VisualPickup-v0")
    env.reset(seed=0)
    first = generate_goal_set(env, 12, seed=5)
    for _ in range(10):  # a different current state must not change the goals
        env.step(env.action_space.sample())
    second = generate_goal_set(env, 12, seed=5)
    np.testing.assert_array_equal(first.states, second.states)
    np.testing.assert_array_equal(first.images, second.images)
    other = gym.make("SkewFit/VisualPickup-v0")  # a fresh env, same seed: same goals
    np.testing.assert_array_equal(generate_goal_set(other, 12, seed=5).images, first.images)
    assert not np.array_equal(generate_goal_set(env, 12, seed=6).states, first.states)

    cached = goal_set_for(env, 12, seed=5)
    files = list(cache_dir().glob("*.npz"))
    assert len(files) == 1 and str(cache_dir()).startswith(os.environ["SB3_SKEWFIT_CACHE"])
    again = goal_set_for(env, 12, seed=5)
    np.testing.assert_array_equal(cached.states, again.states)
    np.testing.assert_array_equal(cached.images, first.images)
    loaded = GoalSet.load(files[0])
    assert loaded.metadata["seed"] == 5 and len(loaded) == 12


def test_pickup_goal_set_is_corrected():
    env = gym.make("SkewFit/VisualPickup-v0")
    scene = get_image_goal_wrapper(env).env.unwrapped
    goals = generate_goal_set(env, 40, seed=0).states
    in_air = goals[:, 3] > scene.rest_height + 0.01
    assert in_air.any() and (~in_air).any()
    # A held cube hangs at the grasp point; a cube on the table rests on it.
    assert np.all(np.linalg.norm(goals[in_air, :2] - goals[in_air, 2:], axis=1) < 0.01)
    assert np.all(np.abs(goals[~in_air, 3] - scene.rest_height) < 0.003)
    # Corrected goals are states the simulator holds: settling them again changes almost nothing.
    for goal in goals[:5]:
        np.testing.assert_allclose(scene.settle_goal(goal), goal, atol=2e-3)


def test_wrapper_uses_the_goal_set():
    env = gym.make("SkewFit/VisualPickup-v0", eval_goals=True, n_eval_goals=8)
    wrapper = get_image_goal_wrapper(env)
    obs, info = env.reset(seed=0)
    goal_set = wrapper.goal_set
    assert goal_set is not None and len(goal_set) == 8
    index = info["goal_index"]
    np.testing.assert_array_equal(obs["desired_goal"], goal_set.images[index])
    np.testing.assert_allclose(info["state_desired_goal"], goal_set.states[index], rtol=1e-6)
    np.testing.assert_allclose(wrapper.env.unwrapped.goal, goal_set.states[index])
    obs, _reward, _terminated, _truncated, info = env.step(env.action_space.sample())
    assert info["object_distance"] == pytest.approx(
        np.linalg.norm(info["state_achieved_goal"][2:] - goal_set.states[index][2:]), abs=1e-6
    )
    cyclic = ImageGoalWrapper(PusherEnv(), goal_set_order="cycle")
    cyclic.use_goal_set(generate_goal_set(cyclic, 3, seed=0))
    assert [cyclic.reset()[1]["goal_index"] for _ in range(4)] == [0, 1, 2, 0]


def test_bad_inputs_give_clear_errors():
    with pytest.raises(ValueError, match=r"Unknown camera 'nope'.*\['main'\]"):
        gym.make("SkewFit/VisualPusher-v0", camera="nope")
    with pytest.raises(ValueError, match="Unknown free-camera key"):
        ImageGoalWrapper(PusherEnv(), camera={"zoom": 2})
    with pytest.raises(ValueError, match="image_size"):
        ImageGoalWrapper(PusherEnv(), image_size=3)
    with pytest.raises(TypeError, match="No goal adapter known for AdapterLessAnt: pass adapter="):
        ImageGoalWrapper(AdapterLessAnt())
    with pytest.raises(ValueError, match="outside the goal space"):
        ImageGoalWrapper(PusherEnv()).adapter.set_env_goal(PusherEnv(), [1.0, 1.0, 1.0, 1.0])
    # Other image sizes and free cameras work (the ConvVAE needs 48).
    env = ImageGoalWrapper(PusherEnv(), image_size=32, camera={"lookat": (0, 0, 0), "distance": 0.8, "elevation": -90})
    obs, _ = env.reset(seed=0)
    assert obs["observation"].shape == (32, 32, 3)


class AdapterLessAnt(AntGoalEnv):
    goal_adapter = None  # a MuJoCo goal env the wrapper knows nothing about


def _ant_centroid(image):
    """(row, column) of the ant's pixels: orange over the grey and black floor."""
    rgb = image.astype(int)
    rows, cols = np.nonzero((rgb[..., 0] - rgb[..., 2] > 60) & (rgb[..., 0] > 120))
    assert rows.size > 5, "no ant in the frame"
    return rows.mean(), cols.mean()


def test_ant_is_imaged_from_above_with_the_goal_at_its_target():
    # record-video's frames of the Ant: a camera above the arena; the goal image is the ant moved
    # to the target (x to the right, y up), the simulation restored after drawing it.
    env = ImageGoalWrapper(gym.make("SkewFit/AntGoal-v0"), image_size=64)
    obs, info = env.reset(seed=0, options={"goal": [2.5, -2.0]})
    assert obs["observation"].shape == (64, 64, 3)
    row, col = _ant_centroid(obs["observation"])
    assert abs(row - 31.5) < 3 and abs(col - 31.5) < 3  # the start, under the camera
    goal_row, goal_col = _ant_centroid(obs["desired_goal"])
    pixels_per_m = (goal_col - col) / 2.5
    assert pixels_per_m > 4 and abs((goal_row - row) / 2.0 - pixels_per_m) < 1.0  # same scale both ways, y up
    np.testing.assert_allclose(env.unwrapped.data.qpos[:2], info["state_achieved_goal"], atol=1e-6)  # restored
    assert info["xy_distance"] == pytest.approx(np.linalg.norm(info["state_achieved_goal"] - [2.5, -2.0]), abs=1e-5)
    obs, *_ = env.step(env.action_space.sample())
    assert obs["desired_goal"].tobytes() == env.goal_image.tobytes()
    env.close()


def test_backend_errors_are_one_clear_line(monkeypatch):
    def broken(*args, **kwargs):
        raise RuntimeError("Cannot initialize a EGL device display.\nsecond line")

    monkeypatch.setattr(rendering.mujoco, "Renderer", broken)
    renderer = OffscreenRenderer(PusherEnv().model)
    with pytest.raises(RenderingBackendError) as excinfo:
        renderer.render(PusherEnv().data)
    message = str(excinfo.value)
    assert "\n" not in message and "MUJOCO_GL=egl" in message and "apt-get install libegl1 libgl1-mesa-dri" in message


def test_renderer_settings_and_closing():
    env = PusherEnv()
    model = env.model
    offwidth, offsamples = model.vis.global_.offwidth, model.vis.quality.offsamples
    a = OffscreenRenderer(model, 48, 48, "main")
    b = OffscreenRenderer(model, 48, 48, "main")
    image = b.render(env.data)
    a.render(env.data)
    assert (model.vis.global_.offwidth, model.vis.quality.offsamples) == (offwidth, offsamples)  # restored
    assert not a._renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW]
    assert not a.option.sitegroup.any()  # goal markers hidden
    a.close()  # must not free b's GL objects
    np.testing.assert_array_equal(b.render(env.data), image)
    free = make_camera(model, {"lookat": (0, 0, 0), "distance": 0.6, "azimuth": 90.0, "elevation": -72.0})
    assert free.type == mujoco.mjtCamera.mjCAMERA_FREE


def test_named_camera_matches_its_free_camera():
    env = PusherEnv()
    spec = env.scene.camera
    named = OffscreenRenderer(env.model, 48, 48, "main").render(env.data)
    free = OffscreenRenderer(env.model, 48, 48, dict(spec)).render(env.data)
    assert np.abs(named.astype(int) - free).mean() < 1.0


def test_dummy_vec_env_images():
    vec = DummyVecEnv([make_vec_env])
    vec.seed(0)
    obs = vec.reset()
    for _ in range(55):  # past one episode: auto-reset renders a new goal image
        obs, _rewards, _dones, infos = vec.step(np.stack([vec.action_space.sample()]))
    assert obs["desired_goal"].shape == (1, 48, 48, 3) and "puck_distance" in infos[0]
    vec.close()


def test_subproc_vec_env_images():
    # forkserver (SB3's default on Linux): workers do not inherit this process's EGL state.
    vec = SubprocVecEnv([make_vec_env, make_vec_env], start_method="forkserver")
    vec.seed(0)
    obs = vec.reset()
    for _ in range(10):
        obs, _rewards, _dones, infos = vec.step(np.stack([vec.action_space.sample() for _ in range(2)]))
    assert obs["observation"].shape == (2, 48, 48, 3)
    assert obs["observation"].std() > 0 and "state_desired_goal" in infos[1]
    vec.close()


@pytest.mark.slow
def test_pusher_step_and_render_rate():
    # Target of the scene design: >= 1000 step + 48 px render per second on one core.
    import time

    env = get_image_goal_wrapper(gym.make("SkewFit/VisualPusher-v0"))
    env.reset(seed=0)
    actions = np.random.default_rng(0).uniform(-1, 1, size=(1000, 2)).astype(np.float32)
    best = 0.0
    for _ in range(3):
        start = time.perf_counter()
        for action in actions:
            env.step(action)
        best = max(best, len(actions) / (time.perf_counter() - start))
    assert best >= 1000


@pytest.mark.parametrize("task", ["reach", "push", "slide", "pick_and_place"])
def test_every_fetch_task_builds_and_steps_without_touching_gymnasium_robotics(task):
    from gymnasium_robotics.utils import mujoco_utils

    from sb3_skewfit.envs.fetch import make_fetch_env

    before = mujoco_utils.set_joint_qpos
    env = make_fetch_env(task)
    obs, _ = env.reset(seed=0)
    for _ in range(3):
        obs, _reward, _terminated, _truncated, info = env.step(env.action_space.sample())
    assert set(obs) == {"observation", "achieved_goal", "desired_goal"} and "is_success" in info
    assert mujoco_utils.set_joint_qpos is before  # the fix is this env's own, not a global patch
    with pytest.raises(ValueError, match="task must be one of"):
        make_fetch_env("stack")


def test_fetch_reach_goal_image_shows_the_gripper_at_the_goal():
    env = gym.make("SkewFit/VisualFetchReach-v0")
    wrapper = get_image_goal_wrapper(env)
    obs, _info = env.reset(seed=0)
    model, data = wrapper.sim_model, wrapper.sim_data
    state = get_sim_state(model, data)
    rng = np.random.default_rng(0)
    goals = [g for g in (wrapper.adapter.sample_goal(wrapper.env, rng) for _ in range(12)) if g[2] > 0.45][:5]
    for goal in goals:  # goals above the table (FetchReach also draws some the table blocks)
        wrapper.adapter.write_goal(model, data, goal)
        mujoco.mj_forward(model, data)
        assert np.linalg.norm(data.site("robot0:grip").xpos - goal) < 0.01
        set_sim_state(model, data, state)
    image = wrapper.render_goal_image(goals[0])
    np.testing.assert_array_equal(get_sim_state(model, data), state)
    assert np.abs(image.astype(int) - obs["observation"].astype(int)).mean() > 1  # the arm moved in the picture
    assert set(wrapper.adapter.metrics(wrapper.env, goals[0], goals[0])) == {"hand_distance", "is_success"}
