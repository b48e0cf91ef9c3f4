"""Door (App. D "Visual Door"): pull a door open to a goal angle with a hook handle."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import mujoco
import numpy as np

from sb3_skewfit.envs.tabletop.base import TabletopGoalEnv
from sb3_skewfit.envs.tabletop.model_builder import SceneSpec

# The default scene: its boxes follow App. D; the camera was chosen so that the workspace fills a
# 48 x 48 frame.
DOOR_SCENE = SceneSpec(
    name="door",
    task="door",
    # App. D: a 5 x 20 x 15 cm hand box in x, y, z.
    hand_low=(-0.025, -0.1, 0.05),
    hand_high=(0.025, 0.1, 0.2),
    hand_start=(0.0, -0.05, 0.15),
    camera={"lookat": (0.0, 0.02, 0.11), "distance": 0.6, "azimuth": 30.0, "elevation": -30.0},
    table_half_size=(0.3, 0.3),
    hand_radius=0.02,
    arm_base=(-0.05, -0.4, 0.25),
    arm_lengths=(0.3, 0.3),
    wrist_length=0.1,
)


class DoorEnv(TabletopGoalEnv):
    """Door (App. D "Visual Door", state-based): pull a door open to a goal angle with a hook handle.

    - Action: ``(dx, dy, dz)`` in [-1, 1], up to ``action_scale`` (2 cm) per step.
    - State / goal vector: ``(hand x, hand y, hand z, door angle)``; hand box 5 x 20 x 15 cm,
      angle in [0, 0.83] rad (App. D). The hand reaches behind the handle bar to pull the door
      towards itself and pushes the door to close it.
    - Reset-free (App. D): after the first reset, ``reset()`` keeps the hand and the door where
      they are and only draws a new goal. A reset with an explicit ``seed`` or with
      ``options={"reinitialise": True}`` restarts from the initial state (door closed).
      Pass ``reset_free=False`` to reset every episode. Path length 100 (Table 3).
    - ``info``: ``angle_difference`` (the paper's metric, rad), ``hand_distance``, ``is_success``
      (``angle_difference < 0.1`` by default).

    :param reset_free: keep the state across resets
    :param kwargs: see :class:`TabletopGoalEnv`
    """

    default_scene = DOOR_SCENE
    default_success_threshold = 0.1
    metric_name = "angle_difference"
    controlled_axes = (0, 1, 2)
    default_action_scale = 0.02

    def __init__(self, *, reset_free: bool = True, **kwargs: Any) -> None:
        self.reset_free = reset_free
        self._initialised = False
        super().__init__(**kwargs)

    def _setup_task(self) -> None:
        m = self.model
        joint = self._id(mujoco.mjtObj.mjOBJ_JOINT, "door_hinge")
        self._door_qpos = int(m.jnt_qposadr[joint])
        self._door_qvel = int(m.jnt_dofadr[joint])
        self.max_angle = float(m.jnt_range[joint][1])
        self.state_low = np.array([*self.hand_low, 0.0], dtype=np.float64)
        self.state_high = np.array([*self.hand_high, self.max_angle], dtype=np.float64)
        self.obs_low, self.obs_high = self.state_low, self.state_high
        self.goal_low, self.goal_high = self.state_low.copy(), self.state_high.copy()

    def initial_state(self) -> np.ndarray:
        return np.array([*self.scene.hand_start, 0.0], dtype=np.float64)

    def achieved_state(self) -> np.ndarray:
        q = self.data.qpos
        h = self._hand_qpos
        return np.array([q[h], q[h + 1], q[h + 2], q[self._door_qpos]])

    def _hand_of(self, state: np.ndarray) -> np.ndarray:
        return np.asarray(state[:3], dtype=np.float64)

    def write_state(self, data: mujoco.MjData, state: np.ndarray) -> None:
        self._write_hand(data, state[:3])
        data.qpos[self._door_qpos] = state[3]
        data.qvel[self._door_qvel] = 0.0

    def sample_goal(self, rng: np.random.Generator | None = None) -> np.ndarray:
        rng = self.np_random if rng is None else rng
        return rng.uniform(self.goal_low, self.goal_high)

    def goal_metrics(self, achieved: np.ndarray, desired: np.ndarray) -> dict[str, np.ndarray]:
        diff = np.asarray(achieved, dtype=np.float64) - np.asarray(desired, dtype=np.float64)
        return {
            "angle_difference": np.abs(diff[..., 3]),
            "hand_distance": np.linalg.norm(diff[..., 0:3], axis=-1),
        }

    def _object_marker(self, goal: np.ndarray) -> Sequence[float]:
        # Centre of the handle bar at the goal angle.
        s = self.scene
        r, dep = sum(s.handle_span) / 2, s.handle_depth
        c, si = math.cos(goal[3]), math.sin(goal[3])
        return (s.door_hinge[0] - r * c + dep * si, s.door_hinge[1] - r * si - dep * c, s.handle_height)

    def _keep_state_on_reset(self, seed: int | None, options: dict[str, Any]) -> bool:
        keep = self.reset_free and self._initialised and seed is None and not options.get("reinitialise", False)
        self._initialised = True
        return keep
