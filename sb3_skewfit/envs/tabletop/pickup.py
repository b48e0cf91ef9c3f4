"""Pickup (App. D "Visual Pickup"): lift a cube to a goal position in the y-z plane."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import mujoco
import numpy as np
from gymnasium import spaces

from sb3_skewfit.envs.tabletop.base import TabletopGoalEnv
from sb3_skewfit.envs.tabletop.model_builder import SceneSpec

# The default scene: its boxes follow App. D; the camera was chosen so that the workspace fills a
# 48 x 48 frame.
PICKUP_SCENE = SceneSpec(
    name="pickup",
    task="pickup",
    # App. D: hand and object in a 10 cm (y) x 13 cm (z) box, x fixed; z is the grasp point height.
    hand_low=(0.0, -0.05, 0.02),
    hand_high=(0.0, 0.05, 0.15),
    hand_start=(0.0, 0.0, 0.12),
    camera={"lookat": (0.0, 0.0, 0.09), "distance": 0.33, "azimuth": 180.0, "elevation": -8.0},
    table_half_size=(0.2, 0.25),
    arm_base=(-0.1, -0.3, 0.3),
    arm_lengths=(0.25, 0.25),
    wrist_length=0.1,
)


class PickupEnv(TabletopGoalEnv):
    """Pickup (App. D "Visual Pickup", state-based): lift a cube to a goal position in the y-z plane.

    - Action: ``(dy, dz, grip)`` in [-1, 1]. The paper lists only y and z; the third dimension is
      the grasp of this implementation: while ``grip > 0`` a "magnetic" grasp (a MuJoCo connect
      constraint switched on through ``eq_active``) holds the cube at the grasp point, engaging
      when the cube centre is within ``grasp_radius`` of it; ``grip <= 0`` releases the cube.
      x is fixed for the hand and the cube (App. D).
    - State / goal vector: ``(hand y, hand z, cube y, cube z)``, hand and cube in a 10 cm (y) x
      13 cm (z) box; z of the hand is its grasp point. The observation adds the grasp flag.
    - Goals: 75% with the cube held in the air, 25% with the cube on the ground (App. D, for
      evaluation; the env uses the same mix for its own goals). Path length 50 (Table 3).
    - ``info``: ``object_distance`` (the paper's metric, m), ``hand_distance``, ``grasped``,
      ``is_success`` (``object_distance < 0.03`` by default).

    :param grasp_radius: engagement distance of the grasp (m)
    :param air_goal_fraction: fraction of goals with the cube in the air
    :param kwargs: see :class:`TabletopGoalEnv`
    """

    default_scene = PICKUP_SCENE
    default_success_threshold = 0.03
    metric_name = "object_distance"
    controlled_axes = (1, 2)
    default_action_scale = 0.02

    def __init__(self, *, grasp_radius: float = 0.03, air_goal_fraction: float = 0.75, **kwargs: Any) -> None:
        if not 0.0 <= air_goal_fraction <= 1.0:
            raise ValueError(f"air_goal_fraction must be in [0, 1], got {air_goal_fraction}")
        self.grasp_radius = float(grasp_radius)
        self.air_goal_fraction = float(air_goal_fraction)
        super().__init__(**kwargs)

    def _make_action_space(self) -> spaces.Box:
        return spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)

    def _setup_task(self) -> None:
        m = self.model
        self._obj_qpos = [int(m.jnt_qposadr[self._id(mujoco.mjtObj.mjOBJ_JOINT, j)]) for j in ("object_y", "object_z")]
        self._obj_qvel = [int(m.jnt_dofadr[self._id(mujoco.mjtObj.mjOBJ_JOINT, j)]) for j in ("object_y", "object_z")]
        self._grasp_eq = self._id(mujoco.mjtObj.mjOBJ_EQUALITY, "grasp")
        s = self.scene
        self.rest_height = s.cube_half_size
        low = np.array([self.hand_low[1], self.hand_low[2], self.hand_low[1], self.rest_height], dtype=np.float64)
        high = np.array([self.hand_high[1], self.hand_high[2], self.hand_high[1], self.hand_high[2]], dtype=np.float64)
        # The cube can sink slightly into the table and be carried a little past the box edge.
        self.state_low = low - np.array([0.0, 0.0, 0.01, 0.005])
        self.state_high = high + np.array([0.0, 0.0, 0.01, 0.01])
        self.obs_low = np.append(self.state_low, 0.0)
        self.obs_high = np.append(self.state_high, 1.0)
        self.goal_low, self.goal_high = low, high

    def initial_state(self) -> np.ndarray:
        return np.array([*self.scene.hand_start[1:], *self.scene.object_start], dtype=np.float64)

    @property
    def grasped(self) -> bool:
        """Whether the grasp constraint is engaged."""
        return bool(self.data.eq_active[self._grasp_eq])

    def achieved_state(self) -> np.ndarray:
        q = self.data.qpos
        h = self._hand_qpos
        return np.array([q[h + 1], q[h + 2], q[self._obj_qpos[0]], q[self._obj_qpos[1]]])

    def _observation_vector(self, achieved: np.ndarray) -> np.ndarray:
        return np.append(achieved, float(self.grasped))

    def _hand_of(self, state: np.ndarray) -> np.ndarray:
        return np.array([self.scene.object_x, state[0], state[1]])

    def _in_air(self, state: np.ndarray) -> bool:
        return bool(state[3] > self.rest_height + 0.01)

    def write_state(self, data: mujoco.MjData, state: np.ndarray) -> None:
        self._write_hand(data, self._hand_of(state))
        data.qpos[self._obj_qpos] = state[2:4]
        data.qvel[self._obj_qvel] = 0.0
        # A lifted cube is one that is held.
        data.eq_active[self._grasp_eq] = self._in_air(state)

    def _before_physics(self, action: np.ndarray) -> None:
        if action[2] <= 0.0:
            self.data.eq_active[self._grasp_eq] = 0
        elif not self.data.eq_active[self._grasp_eq]:
            q = self.data.qpos
            h = self._hand_qpos
            dy, dz = q[h + 1] - q[self._obj_qpos[0]], q[h + 2] - q[self._obj_qpos[1]]
            if dy * dy + dz * dz < self.grasp_radius**2:
                self.data.eq_active[self._grasp_eq] = 1

    def _settle_action(self, goal: np.ndarray) -> np.ndarray:
        return np.array([0.0, 0.0, 1.0 if self._in_air(goal) else -1.0], dtype=np.float32)

    def sample_goal(self, rng: np.random.Generator | None = None) -> np.ndarray:
        rng = self.np_random if rng is None else rng
        hand = rng.uniform(self.goal_low[:2], self.goal_high[:2])
        if rng.uniform() < self.air_goal_fraction:
            # Held in the air: the cube is at the grasp point, at least 3 cm above the table.
            hand[1] = rng.uniform(self.rest_height + 0.03, self.goal_high[1])
            return np.concatenate([hand, hand])
        # On the ground, released; the hand anywhere in its box.
        return np.array([hand[0], hand[1], rng.uniform(self.goal_low[2], self.goal_high[2]), self.rest_height])

    def goal_metrics(self, achieved: np.ndarray, desired: np.ndarray) -> dict[str, np.ndarray]:
        diff = np.asarray(achieved, dtype=np.float64) - np.asarray(desired, dtype=np.float64)
        return {
            "object_distance": np.linalg.norm(diff[..., 2:4], axis=-1),
            "hand_distance": np.linalg.norm(diff[..., 0:2], axis=-1),
        }

    def _info(self, achieved: np.ndarray) -> dict[str, Any]:
        info = super()._info(achieved)
        info["grasped"] = self.grasped
        return info

    def _object_marker(self, goal: np.ndarray) -> Sequence[float]:
        return (self.scene.object_x, goal[2], goal[3])
