"""Four Rooms: a 20 x 20 2D point mass in four rooms (App. D; Sutton et al., 1999).

The agent picks a target position; it is teleported toward it and then perturbed by Gaussian
noise of std 0.0605, and both moves are stopped by walls (App. D). The dynamics are pure,
vectorised numpy functions (:func:`step_dynamics`, on the wall geometry of
:mod:`sb3_skewfit.envs.walls`) so that the oracle experiment of App. C.2 can move many points at
once with exactly the environment's dynamics.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from sb3_skewfit.envs.walls import (
    ARENA_HIGH,
    ARENA_LOW,
    WALL_EPS,
    _as_bounds,
    _as_points,
    _as_walls,
    _move,
    _point_pair,
    four_rooms_walls,
    free_cell_mask,
    in_wall,
    named_walls,
    project_to_free,
    sample_free,
)
from sb3_skewfit.metrics import grid_entropy

__all__ = [
    "ACTION_SCALE",
    "DEFAULT_NOISE_STD",
    "REWARD_TYPES",
    "FourRoomsEnv",
    "step_dynamics",
]

# Actions in [-1, 1] are target positions divided by this, so SB3's action scaling stays standard.
ACTION_SCALE = 10.0
# App. D: std of the Gaussian change in position.
DEFAULT_NOISE_STD = 0.0605
# Rewards: "dense" = -distance, "sparse" = -1 outside the success radius, 0 inside.
REWARD_TYPES = ("dense", "sparse")


# --------------------------------------------------------------------------------------------
# Validation
# --------------------------------------------------------------------------------------------
def _check_number(name: str, value, positive: bool) -> float:
    allowed = "a finite number > 0" if positive else "a finite number >= 0"
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be {allowed}, got {value!r}") from None
    if not np.isfinite(number) or number < 0 or (positive and number == 0):
        raise ValueError(f"{name} must be {allowed}, got {value!r}")
    return number


def _check_noise_std(noise_std) -> float:
    return _check_number("noise_std", noise_std, positive=False)


# --------------------------------------------------------------------------------------------
# Dynamics
# --------------------------------------------------------------------------------------------
def _dynamics(pos, target, gen, boxes, noise_std, lo, hi) -> np.ndarray:
    teleported = _move(pos, target, boxes, lo, hi, WALL_EPS)
    if noise_std == 0:
        return teleported
    noisy = teleported + gen.normal(0.0, noise_std, size=teleported.shape)
    return _move(teleported, noisy, boxes, lo, hi, WALL_EPS)


def step_dynamics(
    position, target, rng, walls, noise_std: float = DEFAULT_NOISE_STD, low=ARENA_LOW, high=ARENA_HIGH
) -> np.ndarray:
    """The Four Rooms transition (App. D) for ``(N, 2)`` positions and target positions.

    Teleport toward the target, stopped by walls; then add Gaussian noise of std ``noise_std`` and
    move to the noisy position, again stopped by walls.
    """
    noise_std = _check_noise_std(noise_std)
    boxes = _as_walls(walls)
    lo, hi = _as_bounds(low, high)
    pos, tgt = _point_pair(position, "position", target, "target")
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    out = _dynamics(pos.reshape(-1, 2), tgt.reshape(-1, 2), gen, boxes, noise_std, lo, hi)
    return out.reshape(pos.shape)


# --------------------------------------------------------------------------------------------
# Environment
# --------------------------------------------------------------------------------------------
class FourRoomsEnv(gym.Env):
    """Goal-conditioned Four Rooms point mass (App. D), a GoalEnv with Dict observations.

    Observation ``{"observation", "achieved_goal", "desired_goal"}``, each a 2D position in
    ``[-10, 10]^2`` (``achieved_goal == observation``). The action is the TARGET POSITION divided
    by 10 (``target = 10 * action``, action in ``[-1, 1]^2``). Reward: negative Euclidean distance
    to the goal (``reward_type="dense"``), or -1 until the goal is within ``distance_threshold`` and
    0 there (``"sparse"``, as Gymnasium-Robotics' goal envs). Episodes never terminate; the
    registered ``SkewFit/FourRooms-v0`` truncates after 20 steps.

    :param walls: wall boxes ``(W, 4)`` ``[x_min, y_min, x_max, y_max]``, the name of a map of
        :data:`~sb3_skewfit.envs.walls.WALL_MAPS` (``"four_rooms"``, ``"u_shape"``, ``"serpentine"``,
        ``"open"``), ``None`` for :func:`~sb3_skewfit.envs.walls.four_rooms_walls`, or ``[]`` for an
        open room.
    :param noise_std: std of the Gaussian change in position after the teleport (App. D: 0.0605).
    :param distance_threshold: ``info["is_success"]`` is ``distance < distance_threshold``.
    :param reward_type: ``"dense"`` (negative distance) or ``"sparse"`` (``-1`` unless successful).
    :param start_center: centre of the start box (App. C.2: bottom-left corner).
    :param start_radius: half-width of the square start box; starts are uniform in it.
    :param render_mode: ``None`` or ``"rgb_array"``.
    :param render_size: side in pixels of the rendered square image.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        walls=None,
        noise_std: float = DEFAULT_NOISE_STD,
        distance_threshold: float = 0.5,
        reward_type: str = "dense",
        start_center: tuple[float, float] = (-8.5, -8.5),
        start_radius: float = 0.5,
        render_mode: str | None = None,
        render_size: int = 84,
    ) -> None:
        super().__init__()
        self.low = np.full(2, ARENA_LOW, dtype=np.float64)
        self.high = np.full(2, ARENA_HIGH, dtype=np.float64)
        if isinstance(walls, str):
            walls = named_walls(walls)
        self.walls = four_rooms_walls() if walls is None else _as_walls(walls)
        self.noise_std = _check_noise_std(noise_std)
        self.distance_threshold = _check_number("distance_threshold", distance_threshold, positive=True)
        if reward_type not in REWARD_TYPES:
            raise ValueError(f"reward_type must be one of {REWARD_TYPES}, got {reward_type!r}")
        self.reward_type = reward_type
        self.start_radius = _check_number("start_radius", start_radius, positive=False)
        center = np.asarray(start_center, dtype=np.float64)
        if center.shape != (2,) or not np.all(np.isfinite(center)):
            raise ValueError(f"start_center must be a finite point (x, y), got {start_center!r}")
        if np.any(center < self.low) or np.any(center > self.high) or in_wall(center, self.walls):
            raise ValueError(f"start_center must be a free point in [-10, 10]^2 (not inside a wall), got {start_center!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        if isinstance(render_size, bool) or not isinstance(render_size, (int, np.integer)) or render_size < 8:
            raise ValueError(f"render_size must be an integer >= 8, got {render_size!r}")
        self.start_center = center
        # Start box (App. C.2: the bottom-left corner); samples overlapping a wall are projected out.
        self.start_low = np.clip(center - self.start_radius, self.low, self.high)
        self.start_high = np.clip(center + self.start_radius, self.low, self.high)
        self.render_mode = render_mode
        self.render_size = int(render_size)

        low32, high32 = self.low.astype(np.float32), self.high.astype(np.float32)
        self.observation_space = spaces.Dict(
            {key: spaces.Box(low32, high32, dtype=np.float32) for key in ("observation", "achieved_goal", "desired_goal")}
        )
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)

        self._position = self.start_center.copy()
        self._goal = np.zeros(2, dtype=np.float64)
        self._mask_cache: dict[int, np.ndarray] = {}
        self._background: np.ndarray | None = None

    # ----------------------------------------------------------------------------------------
    def _get_obs(self) -> dict[str, np.ndarray]:
        pos = self._position.astype(np.float32)
        return {
            "observation": pos.copy(),
            "achieved_goal": pos.copy(),
            "desired_goal": self._goal.astype(np.float32),
        }

    def _get_info(self, obs: dict[str, np.ndarray]) -> dict[str, Any]:
        distance = float(np.linalg.norm(obs["achieved_goal"].astype(np.float64) - obs["desired_goal"]))
        return {"distance": distance, "is_success": bool(distance < self.distance_threshold)}

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start uniform in the start box, goal uniform over free space.

        ``options`` may fix ``"goal"`` and/or ``"position"`` (2D points, projected to free space).
        """
        super().reset(seed=seed)
        options = options or {}
        if options.get("position") is not None:
            start = _as_points(options["position"], "options['position']").reshape(1, 2)
        else:
            start = self.np_random.uniform(self.start_low, self.start_high, size=(1, 2))
        self._position = project_to_free(start, self.walls, self.low, self.high)[0]
        if options.get("goal") is not None:
            goal = _as_points(options["goal"], "options['goal']").reshape(1, 2)
            self._goal = project_to_free(goal, self.walls, self.low, self.high)[0]
        else:
            self._goal = sample_free(1, self.np_random, self.walls, self.low, self.high)[0]
        obs = self._get_obs()
        return obs, self._get_info(obs)

    def step(self, action):
        act = np.asarray(action, dtype=np.float64)
        if act.size != 2:
            raise ValueError(f"action must have 2 entries (target position / 10), got shape {act.shape}")
        if not np.all(np.isfinite(act)):
            raise ValueError(f"action must be finite, got {action!r}")
        target = ACTION_SCALE * np.clip(act.reshape(1, 2), -1.0, 1.0)
        self._position = _dynamics(
            self._position.reshape(1, 2), target, self.np_random, self.walls, self.noise_std, self.low, self.high
        )[0]
        obs = self._get_obs()
        info = self._get_info(obs)
        reward = float(self.compute_reward(obs["achieved_goal"], obs["desired_goal"], info))
        return obs, reward, False, False, info

    def compute_reward(self, achieved_goal, desired_goal, info) -> np.ndarray | np.float32:
        """Negative Euclidean distance over the last axis (dense), or -1 / 0 for outside / inside
        ``distance_threshold`` (sparse); float32 scalar or ``(B,)``."""
        a = np.asarray(achieved_goal, dtype=np.float64)
        d = np.asarray(desired_goal, dtype=np.float64)
        distance = np.linalg.norm(a - d, axis=-1)
        if self.reward_type == "sparse":
            reward = -(distance >= self.distance_threshold).astype(np.float32)
        else:
            reward = -distance.astype(np.float32)
        return reward if reward.ndim else np.float32(reward)

    def compute_success(self, achieved_goal, desired_goal, info) -> np.ndarray | bool:
        """``info["is_success"]`` for any goal pair: distance below ``distance_threshold``."""
        a = np.asarray(achieved_goal, dtype=np.float64)
        d = np.asarray(desired_goal, dtype=np.float64)
        success = np.linalg.norm(a - d, axis=-1) < self.distance_threshold
        return success if success.ndim else bool(success)

    def compute_terminated(self, achieved_goal, desired_goal, info) -> np.ndarray | bool:
        """Never terminates (App. D tasks run for a fixed horizon)."""
        shape = np.broadcast_shapes(np.shape(achieved_goal), np.shape(desired_goal))[:-1]
        return np.zeros(shape, dtype=bool) if shape else False

    def compute_truncated(self, achieved_goal, desired_goal, info) -> np.ndarray | bool:
        """Truncation comes only from the TimeLimit wrapper."""
        return self.compute_terminated(achieved_goal, desired_goal, info)

    # ----------------------------------------------------------------------------------------
    def valid_cell_mask(self, bins: int = 20) -> np.ndarray:
        """Bool ``(bins, bins)`` mask of grid cells over ``[-10, 10]^2`` not entirely inside walls."""
        if bins not in self._mask_cache:
            self._mask_cache[bins] = free_cell_mask(self.walls, self.low, self.high, bins)
        return self._mask_cache[bins].copy()

    def coverage_entropy(self, points, bins: int = 20, normalise: bool = True) -> float:
        """Entropy of the histogram of ``points`` ``(N, 2)`` on a ``bins x bins`` grid (App. C.2).

        Restricted to the valid cells and, with ``normalise``, divided by log(number of valid cells).
        """
        return grid_entropy(points, self.low, self.high, bins, self.valid_cell_mask(bins), normalise)

    # ----------------------------------------------------------------------------------------
    def _to_pixels(self, xy: np.ndarray) -> np.ndarray:
        """World coordinates -> (column, row) pixel coordinates, y axis pointing up."""
        size = self.render_size
        col = (xy[..., 0] - self.low[0]) / (self.high[0] - self.low[0]) * size
        row = (self.high[1] - xy[..., 1]) / (self.high[1] - self.low[1]) * size
        return np.stack([col, row], axis=-1)

    def _render_background(self) -> np.ndarray:
        size = self.render_size
        img = np.full((size, size, 3), 235, dtype=np.uint8)
        for x0, y0, x1, y1 in self.walls:
            (c0, r1), (c1, r0) = self._to_pixels(np.array([[x0, y0], [x1, y1]]))
            c0, c1 = int(np.clip(np.floor(c0), 0, size)), int(np.clip(np.ceil(c1), 0, size))
            r0, r1 = int(np.clip(np.floor(r0), 0, size)), int(np.clip(np.ceil(r1), 0, size))
            img[r0:r1, c0:c1] = (60, 60, 60)
        return img

    def render(self) -> np.ndarray | None:
        """``rgb_array``: uint8 ``(render_size, render_size, 3)``; walls dark grey, goal green, agent blue."""
        if self.render_mode != "rgb_array":
            return None
        import cv2

        if self._background is None:
            self._background = self._render_background()
        img = self._background.copy()
        radius = max(1, round(self.render_size / 40))
        for point, colour in ((self._goal, (30, 170, 60)), (self._position, (40, 80, 220))):
            col, row = self._to_pixels(point)
            centre = (int(np.clip(col, 0, self.render_size - 1)), int(np.clip(row, 0, self.render_size - 1)))
            cv2.circle(img, centre, radius, colour, thickness=-1, lineType=cv2.LINE_AA)
        return img
