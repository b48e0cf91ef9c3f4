import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.env_checker import check_env

import sb3_skewfit.envs  # noqa: F401  (registers SkewFit/FourRooms-v0)
from sb3_skewfit.envs.four_rooms import FourRoomsEnv, step_dynamics
from sb3_skewfit.envs.walls import (
    WALL_EPS,
    four_rooms_walls,
    free_cell_mask,
    in_wall,
    move_with_walls,
    project_to_free,
    sample_free,
)

WALLS = four_rooms_walls()
LEFT, RIGHT, BOTTOM, TOP = -5.5, 3.5, -4.0, 6.0  # default doorway centres
H = 0.25


def room_of(points):
    """0: bottom-left, 1: bottom-right, 2: top-left, 3: top-right."""
    return (points[:, 0] > 0).astype(int) + 2 * (points[:, 1] > 0).astype(int)


# --------------------------------------------------------------------------------------------
# Layout and dynamics
# --------------------------------------------------------------------------------------------
def test_default_layout_is_a_cross_with_four_doors():
    assert WALLS.shape == (6, 4)
    # On the wall lines, the doorways are free and the rest is wall.
    xs = np.linspace(-9.99, 9.99, 2001)
    on_h = in_wall(np.stack([xs, np.zeros_like(xs)], axis=1), WALLS)
    on_v = in_wall(np.stack([np.zeros_like(xs), xs], axis=1), WALLS)
    door_h = (np.abs(xs - LEFT) < 0.75) | (np.abs(xs - RIGHT) < 0.75)
    door_v = (np.abs(xs - BOTTOM) < 0.75) | (np.abs(xs - TOP) < 0.75)
    np.testing.assert_array_equal(on_h, ~door_h)
    np.testing.assert_array_equal(on_v, ~door_v)
    # Doorways are off-centre and not all at the same offset.
    assert len({abs(LEFT), abs(RIGHT), abs(BOTTOM), abs(TOP)}) == 4


def test_move_into_wall_stops_before_it():
    out = move_with_walls([[-3.0, -3.0]], [[3.0, -3.0]], WALLS)
    np.testing.assert_allclose(out, [[-H - WALL_EPS, -3.0]], atol=1e-12)
    assert not in_wall(out, WALLS).any()
    # Moving into (not through) a wall also stops at its face.
    out = move_with_walls([[-3.0, 2.0]], [[0.1, 2.0]], WALLS)
    np.testing.assert_allclose(out, [[-H - WALL_EPS, 2.0]], atol=1e-12)
    # Vertical approach of the horizontal wall.
    out = move_with_walls([[-8.0, -5.0]], [[-8.0, 5.0]], WALLS)
    np.testing.assert_allclose(out, [[-8.0, -H - WALL_EPS]], atol=1e-12)
    # Diagonal into the junction stops at the first face entered.
    out = move_with_walls([[-3.0, -3.0]], [[3.0, 3.0]], WALLS)
    assert out[0, 0] < -H and out[0, 1] < -H and np.allclose(out, -H - WALL_EPS, atol=1e-9)


def test_move_through_doorways_passes():
    starts = np.array([[LEFT, -3.0], [RIGHT, 3.0], [-3.0, BOTTOM], [3.0, TOP]])
    targets = np.array([[LEFT, 3.0], [RIGHT, -3.0], [3.0, BOTTOM], [-3.0, TOP]])
    out = move_with_walls(starts, targets, WALLS)
    np.testing.assert_array_equal(out, targets)
    # Each doorway joins two different rooms; together they touch all four.
    assert np.all(room_of(starts) != room_of(out))
    assert set(room_of(starts)) | set(room_of(out)) == {0, 1, 2, 3}


def test_sliding_along_wall_faces_and_boundary_does_not_leak():
    # Exactly on a wall face (free: walls are open boxes), moving along it into the junction.
    out = move_with_walls([[-H, 3.0]], [[-H, -3.0]], WALLS)
    assert out[0, 1] > H
    # Along the outer boundary through the end of a wall.
    out = move_with_walls([[-10.0, 5.0]], [[-10.0, -5.0]], WALLS)
    np.testing.assert_allclose(out, [[-10.0, H + WALL_EPS]])


def test_move_in_free_space_reaches_target_exactly():
    rng = np.random.default_rng(0)
    s = rng.uniform(-10, 10, (1000, 2))
    t = rng.uniform(-10, 10, (1000, 2))
    np.testing.assert_array_equal(move_with_walls(s, t, []), t)
    # Inside one room of the default layout.
    s = rng.uniform(-9.5, -1.0, (200, 2))
    t = rng.uniform(-9.5, -1.0, (200, 2))
    np.testing.assert_array_equal(move_with_walls(s, t, WALLS), t)


def test_move_stops_at_arena_boundary():
    out = move_with_walls([[-3.0, -3.0], [5.0, 5.0]], [[-30.0, -3.0], [15.0, 10.0]], WALLS)
    np.testing.assert_allclose(out, [[-10.0, -3.0], [10.0, 7.5]])


def test_random_moves_never_end_inside_walls_nor_cross_them():
    rng = np.random.default_rng(1)
    s = sample_free(10_000, rng, WALLS)
    t = rng.uniform(-12, 12, (10_000, 2))
    out = move_with_walls(s, t, WALLS)
    assert not in_wall(out, WALLS).any()
    assert not in_wall(out.astype(np.float32), WALLS).any()  # also after the float32 observation cast
    assert np.all(out >= -10) and np.all(out <= 10)
    # The travelled segment never enters a wall (checked at 100 points along each).
    frac = np.linspace(0.0, 1.0, 100)[:, None, None]
    path = s[None] + frac * (out - s)[None]
    assert not in_wall(path.reshape(-1, 2), WALLS).any()
    # Chained moves (the environment's use) stay free too.
    pos = s[:2000]
    for _ in range(10):
        pos = step_dynamics(pos, rng.uniform(-10, 10, pos.shape), rng, WALLS, noise_std=0.5)
        assert not in_wall(pos, WALLS).any()


def test_project_to_free_output_is_free_and_nearest():
    rng = np.random.default_rng(2)
    pts = rng.uniform(-11, 11, (5000, 2))
    out = project_to_free(pts, WALLS)
    assert not in_wall(out, WALLS).any()
    assert np.all(out >= -10) and np.all(out <= 10)
    clipped = np.clip(pts, -10, 10)
    free = ~in_wall(clipped, WALLS)
    np.testing.assert_array_equal(out[free], clipped[free])
    # Exact cases, including the junction where the nearest free point is a corner.
    cases = np.array([[-8.0, 0.1], [-0.1, -5.0], [0.0, 0.0], [0.05, -0.2]])
    expected = np.array([[-8.0, H], [-H, -5.0], [-H, -H], [H, -H]]) + np.array([[0, 1], [-1, 0], [-1, -1], [1, -1]]) * WALL_EPS
    np.testing.assert_allclose(project_to_free(cases, WALLS), expected, atol=1e-12)
    # Nearest: no free point of a dense grid is closer than the projection.
    inside = clipped[~free][:200]
    g = np.linspace(-1.5, 1.5, 121)
    offsets = np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2)
    proj = project_to_free(inside, WALLS)
    for p, q in zip(inside, proj, strict=False):
        cand = p + offsets
        cand = cand[~in_wall(cand, WALLS)]
        assert np.linalg.norm(q - p) <= np.linalg.norm(cand - p, axis=1).min() + 1e-4


def test_sample_free_is_free_uniform_and_covers_all_rooms():
    pts = sample_free(20_000, np.random.default_rng(3), WALLS)
    assert pts.shape == (20_000, 2)
    assert not in_wall(pts, WALLS).any()
    frac = np.bincount(room_of(pts), minlength=4) / len(pts)
    np.testing.assert_allclose(frac, 0.25, atol=0.02)
    assert sample_free(0, 0, WALLS).shape == (0, 2)


def test_free_cell_mask():
    assert free_cell_mask(WALLS, bins=20).all()
    assert free_cell_mask([], bins=7).all()
    mask = free_cell_mask(WALLS, bins=80)  # cells of 0.25: some lie entirely inside the walls
    # x in [-0.25, 0], y in [1, 1.25] is inside the vertical wall; the door cell at y ~ -4 is free.
    assert not mask[39, 44]
    assert mask[39, 24]
    assert mask[38, 44]


# --------------------------------------------------------------------------------------------
# Environment
# --------------------------------------------------------------------------------------------
def test_check_env_passes():
    check_env(FourRoomsEnv(), warn=True)
    check_env(FourRoomsEnv(walls=[], render_mode="rgb_array"), warn=True)


def test_registered_env_time_limit_and_no_termination():
    env = gym.make("SkewFit/FourRooms-v0")
    obs, _info = env.reset(seed=0)
    for t in range(20):
        obs, _reward, terminated, truncated, _info = env.step(env.action_space.sample())
        assert not terminated
        assert truncated == (t == 19)
    np.testing.assert_array_equal(obs["observation"], obs["achieved_goal"])
    env.close()


def test_reset_start_goal_and_observation():
    env = FourRoomsEnv()
    for seed in range(20):
        obs, _info = env.reset(seed=seed)
        for key in ("observation", "achieved_goal", "desired_goal"):
            assert obs[key].dtype == np.float32 and obs[key] in env.observation_space[key]
        np.testing.assert_array_equal(obs["observation"], obs["achieved_goal"])
        assert np.all(np.abs(obs["observation"] - (-8.5)) <= 0.5)
        assert not in_wall(obs["desired_goal"], WALLS)
    obs, _ = env.reset(options={"goal": [5.0, 5.0], "position": [-2.0, 3.0]})
    np.testing.assert_array_equal(obs["desired_goal"], [5.0, 5.0])
    np.testing.assert_array_equal(obs["observation"], [-2.0, 3.0])


def test_goals_cover_all_rooms():
    env = FourRoomsEnv()
    env.reset(seed=0)
    goals = np.array([env.reset()[0]["desired_goal"] for _ in range(400)])
    assert set(room_of(goals)) == {0, 1, 2, 3}


def test_seeding_reproducible():
    def rollout(seed):
        env = FourRoomsEnv()
        obs, _ = env.reset(seed=seed)
        env.action_space.seed(seed)
        traj = [obs["observation"], obs["desired_goal"]]
        for _ in range(10):
            obs, *_ = env.step(env.action_space.sample())
            traj.append(obs["observation"])
        return np.array(traj)

    np.testing.assert_array_equal(rollout(7), rollout(7))
    assert not np.array_equal(rollout(7), rollout(8))


def test_action_is_target_position_over_ten_and_noise_free_step_is_exact():
    env = FourRoomsEnv(noise_std=0.0)
    env.reset(seed=0)
    obs, *_ = env.step(np.array([-0.3, -0.6], dtype=np.float32))
    np.testing.assert_allclose(obs["observation"], [-3.0, -6.0], atol=1e-6)
    # Blocked by the vertical wall on the way to the bottom-right room.
    obs, *_ = env.step(np.array([0.5, -0.6], dtype=np.float32))
    np.testing.assert_allclose(obs["observation"], [-H - WALL_EPS, -6.0], atol=1e-6)
    # Through the bottom doorway.
    env.step(np.array([-0.3, BOTTOM / 10], dtype=np.float32))
    obs, *_ = env.step(np.array([0.3, BOTTOM / 10], dtype=np.float32))
    np.testing.assert_allclose(obs["observation"], [3.0, BOTTOM], atol=1e-6)


def test_noise_std_matches_app_d():
    env = FourRoomsEnv(walls=[])
    env.reset(seed=0)
    target = np.array([0.1, 0.2], dtype=np.float32)
    pos = np.array([env.step(target)[0]["observation"] for _ in range(4000)], dtype=np.float64)
    np.testing.assert_allclose(pos.mean(axis=0), [1.0, 2.0], atol=0.01)
    np.testing.assert_allclose(pos.std(axis=0), 0.0605, rtol=0.06)


def test_compute_reward_batched_equals_per_sample():
    env = FourRoomsEnv()
    rng = np.random.default_rng(4)
    a = rng.uniform(-10, 10, (64, 2)).astype(np.float32)
    d = rng.uniform(-10, 10, (64, 2)).astype(np.float32)
    batched = env.compute_reward(a, d, [{}] * 64)
    assert batched.shape == (64,) and batched.dtype == np.float32
    single = np.array([env.compute_reward(a[i], d[i], {}) for i in range(64)])
    np.testing.assert_array_equal(batched, single)
    np.testing.assert_allclose(batched, -np.linalg.norm(a - d, axis=1), rtol=1e-6)
    assert np.ndim(env.compute_reward(a[0], d[0], {})) == 0
    assert env.compute_reward(a[None, :4], d[None, :4], None).shape == (1, 4)


def test_step_reward_and_success_info():
    env = FourRoomsEnv(noise_std=0.0, distance_threshold=0.5)
    env.reset(seed=0, options={"goal": [-5.0, -5.0]})
    obs, reward, terminated, truncated, info = env.step(np.array([-0.52, -0.5], dtype=np.float32))
    assert reward == pytest.approx(-0.2, abs=1e-5) and info["distance"] == pytest.approx(0.2, abs=1e-5)
    assert info["is_success"] and not terminated and not truncated
    assert reward == env.compute_reward(obs["achieved_goal"], obs["desired_goal"], info)
    _, reward, _, _, info = env.step(np.array([-0.6, -0.5], dtype=np.float32))
    assert not info["is_success"] and reward == pytest.approx(-1.0, abs=1e-5)


def test_sparse_reward_is_minus_one_until_success():
    env = FourRoomsEnv(noise_std=0.0, distance_threshold=0.5, reward_type="sparse")
    env.reset(seed=0, options={"goal": [-5.0, -5.0]})
    _obs, reward, _, _, info = env.step(np.array([-0.52, -0.5], dtype=np.float32))  # 0.2 from the goal
    assert info["is_success"] and reward == 0.0
    _obs, reward, _, _, info = env.step(np.array([-0.6, -0.5], dtype=np.float32))  # 1.0 from the goal
    assert not info["is_success"] and reward == -1.0
    achieved = np.array([[-5.0, -5.0], [-5.49, -5.0], [-5.5, -5.0], [0.0, 0.0]])
    rewards = env.compute_reward(achieved, np.array([-5.0, -5.0]), None)
    # The radius is exclusive, as is_success: distance 0.5 is not a success.
    np.testing.assert_array_equal(rewards, [0.0, 0.0, -1.0, -1.0])
    assert rewards.dtype == np.float32


def test_coverage_entropy():
    env = FourRoomsEnv()
    uniform = sample_free(50_000, np.random.default_rng(5), WALLS)
    assert env.coverage_entropy(uniform) > 0.99
    assert env.coverage_entropy(np.tile([[-8.5, -8.5]], (100, 1))) == 0.0
    assert env.coverage_entropy(uniform, normalise=False) == pytest.approx(np.log(400), rel=0.01)
    assert env.valid_cell_mask(20).shape == (20, 20)
    assert env.valid_cell_mask(80).sum() < 80 * 80


def test_render_rgb_array(tmp_path):
    env = FourRoomsEnv(render_mode="rgb_array", render_size=84)
    env.reset(seed=0, options={"goal": [5.0, 5.0]})
    img = env.render()
    assert img.shape == (84, 84, 3) and img.dtype == np.uint8
    assert (img[42, :] == 60).all(axis=-1).sum() > 40  # the horizontal wall row is mostly dark
    assert FourRoomsEnv().render() is None


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"walls": np.zeros((3, 3))}, "walls"),
        ({"walls": [[1.0, 1.0, 0.0, 2.0]]}, "walls"),
        ({"walls": [[0.0, 0.0, np.nan, 1.0]]}, "walls"),
        ({"noise_std": -0.1}, "noise_std"),
        ({"noise_std": float("inf")}, "noise_std"),
        ({"distance_threshold": 0.0}, "distance_threshold"),
        ({"start_center": (-8.5,)}, "start_center"),
        ({"start_center": (20.0, 0.0)}, "start_center"),
        ({"start_center": (0.0, 1.0), "start_radius": 0.1}, "start_center"),
        ({"start_radius": -1.0}, "start_radius"),
        ({"render_mode": "human"}, "render_mode"),
        ({"render_size": 2}, "render_size"),
        ({"reward_type": "shaped"}, "reward_type"),
    ],
)
def test_env_bad_input_raises(kwargs, name):
    with pytest.raises(ValueError, match=name):
        FourRoomsEnv(**kwargs)


def test_functions_bad_input_raises():
    with pytest.raises(ValueError, match="door_centers"):
        four_rooms_walls(door_centers=(-0.1, 3.5, -4.0, 6.0))
    with pytest.raises(ValueError, match="half_thickness"):
        four_rooms_walls(half_thickness=0.0)
    with pytest.raises(ValueError, match="door_width"):
        four_rooms_walls(door_width=-1.0)
    with pytest.raises(ValueError, match="walls"):
        in_wall(np.zeros((2, 2)), np.zeros(5))
    with pytest.raises(ValueError, match="start"):
        move_with_walls(np.zeros((2, 3)), np.zeros((2, 2)), WALLS)
    with pytest.raises(ValueError, match="low"):
        project_to_free(np.zeros((2, 2)), WALLS, low=1.0, high=-1.0)
    with pytest.raises(ValueError, match="n must"):
        sample_free(-1, 0, WALLS)
    with pytest.raises(ValueError, match="noise_std"):
        step_dynamics(np.zeros((1, 2)), np.zeros((1, 2)), 0, WALLS, noise_std=-1.0)
    with pytest.raises(ValueError, match="bins"):
        free_cell_mask(WALLS, bins=0)
    env = FourRoomsEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(np.zeros(3))


@pytest.mark.parametrize("name", ["four_rooms", "u_shape", "serpentine", "open"])
def test_named_wall_maps_leave_the_start_free_and_every_room_reachable(name):
    from sb3_skewfit.envs.walls import named_walls

    env = FourRoomsEnv(walls=name)
    np.testing.assert_array_equal(env.walls, named_walls(name).reshape(-1, 4))
    obs, _ = env.reset(seed=0)
    assert not in_wall(obs["observation"], env.walls)
    # Random teleports from the start reach every free grid cell's neighbourhood: one connected space.
    rng = np.random.default_rng(0)
    pos = np.repeat(obs["observation"][None].astype(np.float64), 2000, axis=0)
    visited = [pos]
    for _ in range(150):
        pos = move_with_walls(pos, rng.uniform(-10, 10, size=pos.shape), env.walls)
        visited.append(pos)
    counts = np.histogram2d(*np.concatenate(visited).T, bins=10, range=[[-10, 10], [-10, 10]])[0]
    assert (counts[env.valid_cell_mask(10)] > 0).all()


def test_unknown_wall_map():
    with pytest.raises(ValueError, match="unknown wall map 'spiral'"):
        FourRoomsEnv(walls="spiral")


def test_importing_the_package_registers_the_envs_cheaply():
    import subprocess
    import sys

    code = (
        "import sys, gymnasium as gym, sb3_skewfit; gym.register_envs(sb3_skewfit); "
        "env = gym.make('SkewFit/FourRooms-v0'); env.reset(seed=0); "
        "print('torch' in sys.modules, 'stable_baselines3' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["False", "False"]
