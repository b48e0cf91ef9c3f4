"""Checks of HerReplayBuffer's own arguments as the Skew-Fit replay buffers take them
(:func:`check_n_sampled_goal`, :func:`check_goal_selection_strategy`, the observation spaces), and
the goal mix (:func:`goal_mix`) those arguments and the goal fractions of
:class:`~sb3_skewfit.buffers.SkewFitReplayBufferOptions` make:

- no fraction and no ``n_sampled_goal``: the paper's mix, ``DEFAULT_GOAL_FRACTIONS`` (App. C.3);
- ``n_sampled_goal=k`` and no fraction: HER's mix, rollout ``1/(k+1)``, future ``k/(k+1)``;
- fractions: those not passed take ``DEFAULT_GOAL_FRACTIONS`` (``rollout_goal_fraction``:
  ``1/(k+1)`` when ``n_sampled_goal=k`` is passed), all four sum to 1, and ``n_sampled_goal=k``
  must agree with them: ``rollout_goal_fraction = 1/(k+1)`` (HER: k relabelled transitions per
  rollout one, whatever their source);
- ``goal_selection_strategy`` (``"future"``, ``"final"``, ``"episode"`` or a
  :class:`~stable_baselines3.her.goal_selection_strategy.GoalSelectionStrategy`) is how the
  ``future`` share is relabelled; it never changes the mix.
"""

from __future__ import annotations

import math
from typing import Any, cast

import numpy as np
from gymnasium import spaces

from stable_baselines3.her.goal_selection_strategy import KEY_TO_GOAL_STRATEGY, GoalSelectionStrategy

from sb3_skewfit.buffers.storage import GOAL_ENV_KEYS

GOAL_SOURCES = ("rollout", "future", "skewed", "prior")
# The paper's relabelling (App. C.3): 20% rollout, 30% future, 50% exploration (p_skewed) goals.
DEFAULT_GOAL_FRACTIONS = {
    "rollout_goal_fraction": 0.2,
    "future_goal_fraction": 0.3,
    "skewed_goal_fraction": 0.5,
    "prior_goal_fraction": 0.0,
}


def check_fractions(**fractions: float) -> dict[str, float]:
    """Validate goal-source fractions: each in [0, 1], summing to 1."""
    out = {}
    for name, value in fractions.items():
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be a number in [0, 1], got {value!r}") from None
        if math.isnan(v) or not 0.0 <= v <= 1.0:
            raise ValueError(f"{name} must be in [0, 1], got {value!r}")
        out[name] = v
    total = sum(out.values())
    if abs(total - 1.0) > 1e-6:
        listing = ", ".join(f"{k}={v:g}" for k, v in out.items())
        raise ValueError(f"goal fractions must sum to 1, got {listing} (sum {total:g})")
    return out


def her_goal_fractions(n_sampled_goal: int) -> dict[str, float]:
    """The goal fractions of ``HerReplayBuffer(n_sampled_goal=k)``: rollout ``1/(k+1)``, future
    ``k/(k+1)`` (computed as HerReplayBuffer computes its ``her_ratio``, so batches split alike)."""
    rollout = 1.0 / (n_sampled_goal + 1)
    return {
        "rollout_goal_fraction": rollout,
        "future_goal_fraction": 1.0 - rollout,
        "skewed_goal_fraction": 0.0,
        "prior_goal_fraction": 0.0,
    }


def _agreeing_n_sampled_goal(rollout: float) -> int | None:
    """The n_sampled_goal a rollout fraction means, if it means an integer one."""
    if rollout <= 0:
        return None
    k = (1.0 - rollout) / rollout
    return round(k) if abs(k - round(k)) < 1e-6 else None


def goal_mix(n_sampled_goal: int | None = None, **fractions: float | None) -> dict[str, float]:
    """The goal fractions of a buffer from HER's ``n_sampled_goal`` and the fractions passed.

    :param n_sampled_goal: HER's relabelled transitions per rollout one; None: not passed
    :param fractions: ``rollout_goal_fraction``, ... (None or absent: not passed)
    :return: the four fractions (see the module text)
    :raises ValueError: fractions out of range, not summing to 1, or disagreeing with ``n_sampled_goal``
    """
    given = {k: v for k, v in fractions.items() if v is not None}
    if not given:
        return dict(DEFAULT_GOAL_FRACTIONS) if n_sampled_goal is None else her_goal_fractions(n_sampled_goal)
    mix = dict(DEFAULT_GOAL_FRACTIONS)
    if n_sampled_goal is not None:
        mix["rollout_goal_fraction"] = 1.0 / (n_sampled_goal + 1)
    mix = check_fractions(**{**mix, **given})
    if n_sampled_goal is None:
        return mix
    her = her_goal_fractions(n_sampled_goal)
    rollout = mix["rollout_goal_fraction"]
    if abs(rollout - her["rollout_goal_fraction"]) > 1e-6:
        k = n_sampled_goal
        other = _agreeing_n_sampled_goal(rollout)
        raise ValueError(
            f"n_sampled_goal={k} and rollout_goal_fraction={rollout:g} disagree (n_sampled_goal=k keeps 1/(k+1) of "
            f"each batch on its rollout goal): pass rollout_goal_fraction=1/{k + 1} with the other fractions summing "
            f"to {k}/{k + 1}, " + (f"or n_sampled_goal={other}, " if other is not None else "") + "or leave out n_sampled_goal"
        )
    # Agreeing fractions are HER's exactly, so that batches split as HerReplayBuffer's do.
    mix["rollout_goal_fraction"] = her["rollout_goal_fraction"]
    if mix["skewed_goal_fraction"] == 0 and mix["prior_goal_fraction"] == 0:
        mix["future_goal_fraction"] = her["future_goal_fraction"]
    return mix


def check_n_sampled_goal(value: Any) -> int | None:
    """HerReplayBuffer's ``n_sampled_goal``: None (not passed) or an integer >= 0."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
        raise ValueError(f"n_sampled_goal must be an integer >= 0 (HER's relabelled goals per rollout goal), got {value!r}")
    return int(value)


def check_goal_selection_strategy(value: Any) -> GoalSelectionStrategy:
    """HerReplayBuffer's ``goal_selection_strategy``: ``"future"``, ``"final"``, ``"episode"`` or a GoalSelectionStrategy."""
    if isinstance(value, GoalSelectionStrategy):
        return value
    if isinstance(value, str) and value.lower() in KEY_TO_GOAL_STRATEGY:
        return KEY_TO_GOAL_STRATEGY[value.lower()]
    raise ValueError(
        f"goal_selection_strategy must be 'future', 'final' or 'episode' (or a GoalSelectionStrategy), got {value!r}"
    )


def check_goal_observation_space(space: spaces.Space) -> spaces.Dict:
    """A Dict observation space with an ``achieved_goal`` key."""
    if not isinstance(space, spaces.Dict) or "achieved_goal" not in space.spaces:
        raise ValueError("SkewFitReplayBuffer needs a Dict goal observation space with an 'achieved_goal' key")
    return space


def check_latent_observation_space(space: spaces.Space) -> spaces.Dict:
    """The observation space of a LatentGoalVecEnv: observation, achieved_goal, desired_goal float32 vectors of one size."""
    ok = isinstance(space, spaces.Dict) and set(GOAL_ENV_KEYS) <= set(space.spaces)
    if ok:
        assert isinstance(space, spaces.Dict)
        shapes = {space.spaces[k].shape for k in GOAL_ENV_KEYS}
        ok = len(shapes) == 1 and all(
            len(space.spaces[k].shape or ()) == 1 and space.spaces[k].dtype == np.float32 for k in GOAL_ENV_KEYS
        )
    if not ok:
        raise ValueError(
            "LatentSkewFitReplayBuffer needs the latent observation space of a LatentGoalVecEnv "
            f"(observation, achieved_goal, desired_goal: float32 vectors of one size), got {space}"
        )
    return cast(spaces.Dict, space)
