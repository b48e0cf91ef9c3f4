"""Pusher (App. D "Visual Pusher"): push a puck to a goal position."""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from sb3_skewfit.envs.tabletop.base import TabletopGoalEnv
from sb3_skewfit.envs.tabletop.model_builder import SceneSpec

# The default scene: its boxes follow App. D; the camera was chosen so that the workspace fills a
# 48 x 48 frame.
PUSHER_SCENE = SceneSpec(
    name="pusher",
    task="pusher",
    # Hand motion box: the puck box grown by the hand radius, so the hand can get behind the puck.
    hand_low=(-0.17, -0.12, 0.016),
    hand_high=(0.17, 0.12, 0.016),
    hand_start=(0.0, -0.1, 0.016),
    camera={"lookat": (0.0, 0.0, 0.0), "distance": 0.58, "azimuth": 90.0, "elevation": -80.0},
    table_half_size=(0.35, 0.35),
    # A low SCARA-like arm from the side: it hides the table only where it lies, not the puck's start.
    arm_base=(0.45, 0.1, 0.136),
    arm_lengths=(0.35, 0.35),
    wrist_length=0.12,
    arm_bend=(0.0, -1.0, 0.0),
)


class PusherEnv(TabletopGoalEnv):
    """Pusher (App. D "Visual Pusher", state-based): push a puck to a goal position.

    - Action: ``(dx, dy)`` in [-1, 1], a hand displacement of up to ``action_scale`` (3 cm) per step.
    - State / goal vector: ``(hand x, hand y, puck x, puck y)``.
    - Goals: hand in a 10 x 10 cm box, puck in a 30 x 20 cm box, both centred on the origin
      (App. D), drawn without hand-puck overlap. The hand moves in a larger box (the puck box grown
      by the hand radius) so it can get behind the puck anywhere in its box.
    - Reset: hand at ``(0, -0.1)``, puck at the origin. Path length 50 (Table 3).
    - ``info``: ``puck_distance`` (the paper's metric, m), ``hand_distance``, ``is_success``
      (``puck_distance < 0.05`` by default).
    """

    default_scene = PUSHER_SCENE
    default_success_threshold = 0.05
    metric_name = "puck_distance"
    controlled_axes = (0, 1)
    default_action_scale = 0.03
    #: App. D goal boxes (centred on the origin).
    hand_goal_half_size = (0.05, 0.05)
    puck_goal_half_size = (0.15, 0.10)

    def _setup_task(self) -> None:
        m = self.model
        self._puck_qpos = [int(m.jnt_qposadr[self._id(mujoco.mjtObj.mjOBJ_JOINT, j)]) for j in ("puck_x", "puck_y")]
        self._puck_qvel = [int(m.jnt_dofadr[self._id(mujoco.mjtObj.mjOBJ_JOINT, j)]) for j in ("puck_x", "puck_y")]
        s = self.scene
        self.state_low = np.array([*self.hand_low[:2], *s.puck_low], dtype=np.float64)
        self.state_high = np.array([*self.hand_high[:2], *s.puck_high], dtype=np.float64)
        self.obs_low, self.obs_high = self.state_low, self.state_high
        hg, pg = np.array(self.hand_goal_half_size), np.array(self.puck_goal_half_size)
        self.goal_low = np.maximum(np.concatenate([-hg, -pg]), self.state_low)
        self.goal_high = np.minimum(np.concatenate([hg, pg]), self.state_high)

    def initial_state(self) -> np.ndarray:
        return np.array([*self.scene.hand_start[:2], *self.scene.puck_start], dtype=np.float64)

    def achieved_state(self) -> np.ndarray:
        q = self.data.qpos
        h = self._hand_qpos
        return np.array([q[h], q[h + 1], q[self._puck_qpos[0]], q[self._puck_qpos[1]]])

    def _hand_of(self, state: np.ndarray) -> np.ndarray:
        return np.array([state[0], state[1], self.scene.hand_start[2]])

    def write_state(self, data: mujoco.MjData, state: np.ndarray) -> None:
        self._write_hand(data, self._hand_of(state))
        data.qpos[self._puck_qpos] = state[2:4]
        data.qvel[self._puck_qvel] = 0.0

    def sample_goal(self, rng: np.random.Generator | None = None) -> np.ndarray:
        rng = self.np_random if rng is None else rng
        min_gap = self.scene.hand_radius + self.scene.puck_radius
        while True:  # goals with the hand inside the puck are not states; redraw them
            goal = rng.uniform(self.goal_low, self.goal_high)
            if np.linalg.norm(goal[:2] - goal[2:]) >= min_gap:
                return goal

    def goal_metrics(self, achieved: np.ndarray, desired: np.ndarray) -> dict[str, np.ndarray]:
        diff = np.asarray(achieved, dtype=np.float64) - np.asarray(desired, dtype=np.float64)
        return {
            "puck_distance": np.linalg.norm(diff[..., 2:4], axis=-1),
            "hand_distance": np.linalg.norm(diff[..., 0:2], axis=-1),
        }

    def _object_marker(self, goal: np.ndarray) -> Sequence[float]:
        return (goal[2], goal[3], 2 * self.scene.puck_half_height + 0.01)
