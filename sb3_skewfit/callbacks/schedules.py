"""VAE training schedules: when the density model trains, on how many batches, and on what data.

A schedule is a list of phases; a phase lasts while (steps since start_step) < until (None: for
ever) and trains the VAE every ``every`` env steps for ``batches`` batches, uniformly (MLE) if
not ``skew``. In a ``skew`` phase each batch mixes uniform buffer samples (a fraction
``uniform_fraction``, default :data:`~sb3_skewfit.skew.SKEW_PHASE_UNIFORM_FRACTION`) with p_skewed
samples: Alg. 2 l. 29-30 fine-tunes the VAE on uniform data AND on p_skewed data after the MLE phase.
"""

from __future__ import annotations

import copy
from typing import Any

from sb3_skewfit.skew import SKEW_PHASE_UNIFORM_FRACTION

SCHEDULES: dict[str, dict[str, Any]] = {
    # App. C.2: batch 256, 1000 batches each time. The first training is MLE: the density estimates
    # of an untrained VAE are meaningless, so skewing by them would be noise.
    "four_rooms": {
        "batch_size": 256,
        "phases": [
            {"until": 1000, "every": 1000, "batches": 1000, "skew": False},
            {"until": None, "every": 1000, "batches": 1000, "skew": True},
        ],
    },
    # App. C.5 schedule 1 (Visual Door): MLE every 500 steps for 1000 batches for the first 5K
    # steps, then Skew-Fit every 500 steps for 200 batches. VAE batch 64 (Table 2).
    "c5_1": {
        "batch_size": 64,
        "phases": [
            {"until": 5000, "every": 500, "batches": 1000, "skew": False},
            {"until": None, "every": 500, "batches": 200, "skew": True},
        ],
    },
    # App. C.5 schedule 2 (Visual Pusher, Visual Pickup): as 1 until 50K steps, then every 1000.
    "c5_2": {
        "batch_size": 64,
        "phases": [
            {"until": 5000, "every": 500, "batches": 1000, "skew": False},
            {"until": 50000, "every": 500, "batches": 200, "skew": True},
            {"until": None, "every": 1000, "batches": 200, "skew": True},
        ],
    },
    # App. C.5 schedule 3 (Ant, Table 4): MLE every 4000 steps for 1000 batches for 40K steps, then
    # Skew-Fit every 4000 steps for 200 batches.
    "c5_3": {
        "batch_size": 64,
        "phases": [
            {"until": 40000, "every": 4000, "batches": 1000, "skew": False},
            {"until": None, "every": 4000, "batches": 200, "skew": True},
        ],
    },
}


def resolve_schedule(schedule: str | list[dict[str, Any]]) -> list[dict[str, Any]]:
    """A named preset (see :data:`SCHEDULES`) or a list of phase dicts, validated."""
    if isinstance(schedule, str):
        if schedule not in SCHEDULES:
            raise ValueError(f"unknown VAE schedule {schedule!r}: use one of {sorted(SCHEDULES)} or a list of phases")
        phases = copy.deepcopy(SCHEDULES[schedule]["phases"])
    else:
        phases = [dict(p) for p in schedule]
    if not phases:
        raise ValueError("VAE schedule needs at least one phase")
    previous = -1
    for i, p in enumerate(phases):
        unknown = set(p) - {"until", "every", "batches", "skew", "uniform_fraction"}
        if unknown:
            raise ValueError(
                f"VAE schedule phase {i} has unknown keys {sorted(unknown)} "
                "(allowed: until, every, batches, skew, uniform_fraction)"
            )
        for key in ("every", "batches"):
            if not isinstance(p.get(key), int) or p[key] < 1:
                raise ValueError(f"VAE schedule phase {i}: {key} must be an integer >= 1, got {p.get(key)!r}")
        p.setdefault("skew", True)
        p["skew"] = bool(p["skew"])
        fraction = p.get("uniform_fraction", SKEW_PHASE_UNIFORM_FRACTION if p["skew"] else 1.0)
        if isinstance(fraction, bool) or not isinstance(fraction, (int, float)) or not 0.0 <= fraction <= 1.0:
            raise ValueError(f"VAE schedule phase {i}: uniform_fraction must be a number in [0, 1], got {fraction!r}")
        p["uniform_fraction"] = float(fraction) if p["skew"] else 1.0
        until = p.get("until")
        if until is None and i != len(phases) - 1:
            raise ValueError(f"VAE schedule phase {i}: only the last phase may have until=None")
        if until is not None and (not isinstance(until, int) or until <= previous):
            raise ValueError(f"VAE schedule phase {i}: until must be an increasing integer, got {until!r}")
        p["until"] = until
        previous = until if until is not None else previous
    return phases
