"""Helpers for MuJoCo simulations: saving and restoring the full simulation state."""

from __future__ import annotations

import mujoco
import numpy as np


def get_sim_state(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """:return: the full integration state (``mjSTATE_INTEGRATION``: time, qpos, qvel, act,
    warm start, controls, applied forces, ``eq_active``, mocap poses, user data, plugin state)"""
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    state = np.empty(mujoco.mj_stateSize(model, spec), dtype=np.float64)
    mujoco.mj_getState(model, data, state, spec)
    return state


def set_sim_state(model: mujoco.MjModel, data: mujoco.MjData, state: np.ndarray) -> None:
    """Restore a state from :func:`get_sim_state` bit-exactly and recompute the derived quantities."""
    mujoco.mj_setState(model, data, state, mujoco.mjtState.mjSTATE_INTEGRATION)
    mujoco.mj_forward(model, data)
