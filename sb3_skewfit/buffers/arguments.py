"""Checks of the Skew-Fit replay buffers' arguments: :func:`check_buffer_arguments`.

HER's own arguments and the goal fractions (:func:`goal_mix`):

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
from collections.abc import Callable
from typing import Any, cast

import numpy as np
from gymnasium import spaces

from stable_baselines3.her.goal_selection_strategy import KEY_TO_GOAL_STRATEGY, GoalSelectionStrategy

from sb3_skewfit.buffers.storage import GOAL_ENV_KEYS
from sb3_skewfit.skew import check_alpha
from sb3_skewfit.vae import LOG_PROB_PRECISIONS

GOAL_SOURCES = ("rollout", "future", "skewed", "prior")
PRIOR_GOAL_DISTRIBUTIONS = ("standard", "fitted")
DENSITY_ESTIMATORS = ("iwae", "elbo")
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


def _n_sampled_goal(value: Any) -> int | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
        raise ValueError(f"n_sampled_goal must be an integer >= 0 (HER's relabelled goals per rollout goal), got {value!r}")
    return int(value)


def _goal_selection_strategy(value: Any) -> GoalSelectionStrategy:
    if isinstance(value, GoalSelectionStrategy):
        return value
    if isinstance(value, str) and value.lower() in KEY_TO_GOAL_STRATEGY:
        return KEY_TO_GOAL_STRATEGY[value.lower()]
    raise ValueError(
        f"goal_selection_strategy must be 'future', 'final' or 'episode' (or a GoalSelectionStrategy), got {value!r}"
    )


def _max_weight_ratio(value: float | None) -> float | None:
    if value is not None and not float(value) >= 1.0:
        raise ValueError(f"max_weight_ratio must be None or >= 1 (1 = uniform), got {value!r}")
    return None if value is None else float(value)


def _hazan_lambda(value: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"hazan_lambda must be a number >= 0, got {value!r}") from None
    if not v >= 0 or not math.isfinite(v):
        raise ValueError(f"hazan_lambda must be a finite number >= 0 (C.3 tunes 100 ... 0.0001), got {value!r}")
    return v


def _n_importance_samples(value: Any) -> int:
    if int(value) < 1:
        raise ValueError(f"n_importance_samples must be an integer >= 1, got {value!r}")
    return int(value)


def _refresh_chunk_size(value: Any) -> int:
    if int(value) < 1:
        raise ValueError(f"refresh_chunk_size must be >= 1, got {value!r}")
    return int(value)


def _density_estimator(value: Any) -> str:
    if value not in DENSITY_ESTIMATORS:
        raise ValueError(f"density_estimator must be 'iwae' or 'elbo', got {value!r}")
    return value


def _density_candidates(value: Any) -> int | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 2:
        raise ValueError(
            f"density_candidates must be None (every stored state) or an integer >= 2 (states per refresh), got {value!r}"
        )
    return int(value)


def _estimator_noise_samples(value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
        raise ValueError(f"estimator_noise_samples must be an integer >= 0 (0 disables the diagnostic), got {value!r}")
    return int(value)


def _one_of(name: str, choices: tuple[str, ...]) -> Callable[[Any], str]:
    def check(value: Any) -> str:
        if value not in choices:
            raise ValueError(f"{name} must be one of {choices}, got {value!r}")
        return value

    return check


def _goal_observation_space(space: spaces.Space) -> spaces.Dict:
    if not isinstance(space, spaces.Dict) or "achieved_goal" not in space.spaces:
        raise ValueError("SkewFitReplayBuffer needs a Dict goal observation space with an 'achieved_goal' key")
    return space


def _latent_observation_space(space: spaces.Space) -> spaces.Dict:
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


_CHECKS: dict[str, Callable[[Any], Any]] = {
    "alpha": check_alpha,
    "n_sampled_goal": _n_sampled_goal,
    "goal_selection_strategy": _goal_selection_strategy,
    "max_weight_ratio": _max_weight_ratio,
    "hazan_lambda": _hazan_lambda,
    "n_importance_samples": _n_importance_samples,
    "density_estimator": _density_estimator,
    "log_prob_precision": _one_of("log_prob_precision", LOG_PROB_PRECISIONS),
    "refresh_chunk_size": _refresh_chunk_size,
    "prior_pool_size": int,
    "estimator_noise_samples": _estimator_noise_samples,
    "density_candidates": _density_candidates,
    "observation_space": _goal_observation_space,
    "latent_observation_space": _latent_observation_space,
    "prior_goal_distribution": _one_of("prior_goal_distribution", PRIOR_GOAL_DISTRIBUTIONS),
}


def check_buffer_arguments(**arguments: Any) -> dict[str, Any]:
    """Check arguments of the Skew-Fit replay buffers by name, in the order given.

    The goal fractions (``rollout_goal_fraction``, ``future_goal_fraction``, ``skewed_goal_fraction``,
    ``prior_goal_fraction``; None: not passed) are checked together with ``n_sampled_goal``
    (:func:`goal_mix`) and returned as one entry, ``goal_fractions``.

    :param arguments: argument name -> value (``latent_observation_space``: the observation space
        of a latent buffer; ``n_sampled_goal``: None when not passed)
    :return: the values, normalised (floats, ints, ``goal_selection_strategy`` a GoalSelectionStrategy)
    :raises ValueError: for the first argument out of its range
    """
    fractions = {f"{s}_goal_fraction" for s in GOAL_SOURCES}
    checked: dict[str, Any] = {}
    for name, value in arguments.items():
        if name in fractions:
            if "goal_fractions" not in checked:
                n_sampled_goal = _n_sampled_goal(arguments.get("n_sampled_goal"))
                checked["goal_fractions"] = goal_mix(n_sampled_goal, **{k: v for k, v in arguments.items() if k in fractions})
            continue
        checked[name] = _CHECKS[name](value)
    return checked
